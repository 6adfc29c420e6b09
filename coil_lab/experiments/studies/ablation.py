"""Study ``ablation``: does a COIL model use its guide? Its guide input replaced at test time, nothing else.

Each COIL model drives the test tracks with its guide input holding the real
suggestion, then zero, the sign flipped, noise, uniform random values and a
constant offset (:mod:`coil_lab.agents.guide_input`); the same trial seeds
for every input, so each trial is paired with its real-input twin.
Completion, reward (mean, 95 % CI, paired t-test against the real input),
how each trial ended, and the model's two listening figures under each input
(agreement, |A − G| within 2°, and influence, dA/dG).

Models: the shipped ``models/coil.zip`` at every scale; at ``full`` also COIL
models trained here on 3 seeds (the fast preset, 150,000 steps), so the
verdict is not one model's.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from coil_lab.agents.evaluate import EVAL_START_NOISE, evaluate
from coil_lab.agents.guide_input import parse_guide_input
from coil_lab.experiments.manifest import RunSpec, write_json
from coil_lab.experiments.studies import common
from coil_lab.fileio import atomic_output
from coil_lab.tracks import resolve_tracks

DESCRIPTION = ("COIL's guide input replaced at test time (zero, flipped, noise, random, offset): completion and "
               "reward beside the real input, paired over the same trials")

INPUTS = ["real", "zero", "flip", "noise:10", "noise:30", "random", "offset:20"]

SCALES = {
    "smoke": {"models": {"shipped": "models/coil.zip"}, "train_seeds": 0, "train_steps": 0, "tracks": "lagoon",
              "trials": 1, "laps": 1, "inputs": ["real", "flip"], "time_limit_factor": 0.15},
    "quick": {"models": {"shipped": "models/coil.zip"}, "train_seeds": 0, "train_steps": 0, "tracks": "test",
              "trials": 3, "laps": 1, "inputs": INPUTS, "time_limit_factor": None},
    "full": {"models": {"shipped": "models/coil.zip"}, "train_seeds": 3, "train_steps": 150_000, "tracks": "test",
             "trials": 10, "laps": 3, "inputs": INPUTS, "time_limit_factor": None},
}
EVAL_SEED = 1000


def run(scale: str, out: Path, workers: int = 1) -> Path:
    out = Path(out)
    return common.run_study("ablation", scale, SCALES, plan, lambda cfg, res: report(cfg, res, out), out, workers)


def models(cfg: dict) -> dict[str, str]:
    """Label -> policy spec of every model the study ablates."""
    out = dict(cfg["models"])
    for s in range(cfg["train_seeds"]):
        out[f"trained-s{s}"] = f"run:train-coil-s{s}/model.zip"
    return out


def plan(cfg: dict) -> list[RunSpec]:
    runs = []
    for s in range(cfg["train_seeds"]):
        runs.append(RunSpec(f"train-coil-s{s}", common.call(common.train_job), {"config": {
            "method": "coil", "guides": ["centre"], "steps": cfg["train_steps"], "seed": s, "preset": "fast",
            "tracks": "train", "env_config": {"world": "paper"}}}, steps=cfg["train_steps"]))
    env = {"time_limit_factor": cfg["time_limit_factor"]} if cfg["time_limit_factor"] else {}
    for label, spec in models(cfg).items():
        depends = (spec[4:].split("/")[0],) if spec.startswith("run:") else ()
        for g in cfg["inputs"]:
            runs.append(RunSpec(f"eval-{label}-{g.replace(':', '')}", common.call(ablation_eval),
                                {"policy": spec, "guide_input": g, "tracks": cfg["tracks"], "trials": cfg["trials"],
                                 "laps": cfg["laps"], "eval_seed": EVAL_SEED, "env": env}, depends=depends))
    return runs


def ablation_eval(params: dict, run_dir: Path, root: Path) -> dict:
    """One model, one guide input, every track and trial; the trials' outcomes and the listening figures."""
    report_ = evaluate(common.policy_of(params["policy"], root), tracks=params["tracks"],
                       trials=int(params["trials"]), laps=int(params["laps"]), seed=int(params["eval_seed"]),
                       workers=1, config={**EVAL_START_NOISE, **params.get("env", {})},
                       guide_input=params["guide_input"])
    write_json(run_dir / "eval.json", report_)
    return {"guide_input": report_["guide_input"],
            "trials": [{"track": r["track"], "seed": r["seed"], "completed": bool(r["success"]), "crash": r["crash"],
                        "truncated": r["truncated"], "reward": float(r["reward"]), "steps": int(r["steps"])}
                       for r in report_["records"]],
            "listening": {"overall": _slim(report_["overall"]["listening"]),
                          **{t: _slim(v["listening"]) for t, v in report_["per_track"].items()}}}


def _slim(listening: dict) -> dict:
    """A listening entry without its raw counts."""
    return {k: ({kk: vv for kk, vv in v.items() if kk != "counts"} if isinstance(v, dict) else v)
            for k, v in (listening or {}).items()}


# ---------------------------------------------------------------------- report
def guide_mean(ls: dict, key: str = "mean_abs_deg_per_deg") -> float | None:
    """The mean over guides of one influence figure (``mean_abs_deg_per_deg``: influence; ``neutral_mean_abs_deg``:
    the effect of a neutral suggestion), or None for a driver without guide inputs or without the figure."""
    inf = (ls or {}).get("influence") or {}
    if not inf.get("applicable"):
        return None
    vals = [v[key] for v in inf["per_guide"].values() if v[key] is not None]
    return float(np.mean(vals)) if vals else None


def _agreement(ls: dict) -> float | None:
    return ((ls or {}).get("agreement") or {}).get("within")


def _paired(a: list[float], b: list[float]) -> tuple[float, float, float]:
    """Mean of b − a, its 95 % CI half-width and the two-sided paired t-test's p."""
    from scipy import stats  # noqa: PLC0415 - heavy: scipy

    d = np.asarray(b, float) - np.asarray(a, float)
    if len(d) < 2:
        return (float(d.mean()) if len(d) else math.nan), math.nan, math.nan
    half = float(stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d)))
    p = math.nan if np.all(d == d[0]) else float(stats.ttest_rel(b, a).pvalue)
    return float(d.mean()), half, p


def _ended(trials: list[dict]) -> str:
    counts: dict[str, int] = {}
    for t in trials:
        key = "completed" if t["completed"] else (t["crash"] or "time limit").replace("_", " ")
        counts[key] = counts.get(key, 0) + 1
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))


def model_rows(cfg: dict, res: dict, label: str) -> tuple[list[list], dict]:
    rows, data = [], {}
    base = res.get(f"eval-{label}-real")
    for g in cfg["inputs"]:
        r = res.get(f"eval-{label}-{g.replace(':', '')}")
        if r is None:
            continue
        rewards = [t["reward"] for t in r["trials"]]
        done = [t["completed"] for t in r["trials"]]
        d, half, p = (math.nan, math.nan, math.nan)
        if base is not None and g != "real":
            d, half, p = _paired([t["reward"] for t in base["trials"]], rewards)
        ls = r["listening"]["overall"]
        data[g] = {"completion": float(np.mean(done)), "reward": common.mean_ci(rewards)[:2],
                   "reward_vs_real": [d, half, p], "ended": _ended(r["trials"]),
                   "influence_deg_per_deg": guide_mean(ls), "agreement_within_2deg": _agreement(ls),
                   "per_track": {t: {"completion": float(np.mean([x["completed"] for x in r["trials"]
                                                                  if x["track"] == t])),
                                     "reward": float(np.mean([x["reward"] for x in r["trials"] if x["track"] == t]))}
                                 for t in dict.fromkeys(x["track"] for x in r["trials"])}}
        vs = "–" if g == "real" or not math.isfinite(d) else (
            f"{d:+.1f}" + (f" ± {half:.1f}" if math.isfinite(half) else "") + f" (p = {common.fmt_p(p)})")
        inf = data[g]["influence_deg_per_deg"]
        agr = data[g]["agreement_within_2deg"]
        rows.append([parse_guide_input(g).words, f"{sum(done)}/{len(done)}", common.fmt_ci(rewards), vs,
                     data[g]["ended"], "–" if inf is None else f"{inf:.2f}",
                     "–" if agr is None else f"{100 * agr:.0f} %"])
    return rows, data


def _figure(out_dir: Path, label: str, data: dict, tracks: list[str]) -> str | None:
    if not data or not tracks:
        return None
    import matplotlib  # noqa: PLC0415 - heavy: matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - heavy: matplotlib

    inputs = list(data)
    fig, ax = plt.subplots(figsize=(7.2, 3.8), dpi=100)
    w = 0.8 / max(1, len(tracks))
    x = np.arange(len(inputs))
    for i, t in enumerate(tracks):
        ax.bar(x + i * w - 0.4 + w / 2, [data[g]["per_track"].get(t, {}).get("completion", 0.0) * 100 for g in inputs],
               w, label=t)
    ax.set_xticks(x, [parse_guide_input(g).words for g in inputs], rotation=25, ha="right", fontsize=8)
    ax.set_ylabel("trials completed (%)")
    ax.set_ylim(0, 125)
    ax.set_yticks([0, 20, 40, 60, 80, 100])
    ax.set_title(f"{label}: the guide's input replaced at test time")
    ax.legend(fontsize=8, ncol=len(tracks), loc="upper center")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    name = f"ablation-{label}.png"
    with atomic_output(out_dir / name, ".tmp.png") as tmp:
        fig.savefig(tmp, metadata={"Software": None})
    plt.close(fig)
    return name


def verdict(label: str, data: dict) -> str:
    """A plain sentence from the figures (no claim the numbers do not carry)."""
    if "real" not in data:
        return f"{label}: no real-input run yet."
    real = data["real"]
    base = abs(real["reward"][0]) or 1.0
    fails, slight, same = [], [], []
    for g, d in data.items():
        if g == "real":
            continue
        diff, half, _ = d["reward_vs_real"]
        if d["completion"] < real["completion"] - 1e-9:
            fails.append(f"{parse_guide_input(g).words} ({100 * d['completion']:.0f} % completed)")
        elif math.isfinite(half) and diff + half < 0:
            slight.append(f"{parse_guide_input(g).words} ({100 * diff / base:+.1f} % reward)")
        else:
            same.append(parse_guide_input(g).words)
    text = (f"**{label}**: with the real suggestion it completes {100 * real['completion']:.0f} % of trials. "
            f"Fewer trials completed with: {', '.join(fails) or 'none'}. "
            f"All completed, with a lower reward (paired 95 % CI below 0): {', '.join(slight) or 'none'}. "
            f"No measurable change: {', '.join(same) or 'none'}. ")
    if fails:
        text += "So the model **uses** its guide's input: changing only that number changes whether it gets round. "
    else:
        text += "No replacement stopped it completing at this scale. "
    inf, agr = real["influence_deg_per_deg"], real["agreement_within_2deg"]
    if inf is not None and agr is not None:
        text += (f"With the real input its steering moves {inf:.2f}° per degree of suggestion (influence) while it "
                 f"is within 2° of the suggestion on only {100 * agr:.0f} % of steps (agreement): ")
        text += ("it depends on the guide without copying it." if inf >= 0.1 and agr < 0.5 else
                 "influence and agreement tell the same story here." if agr >= 0.5 else
                 "it neither copies the guide nor moves much with it.")
    return text


def report(cfg: dict, res: dict, out_dir: Path | None = None) -> tuple[str, dict]:
    """The report's markdown and data; with ``out_dir``, a completion figure per model is drawn there."""
    tracks = [t.name for t in resolve_tracks(cfg["tracks"])]
    md = ["# Ablation: the guide's input replaced at test time\n",
          common.scale_line(cfg),
          "Each COIL model drives with its guide input (the centre guide's suggestion / 80°) replaced by another "
          "value, and nothing else changed. Every guide input drives the same trials (seeded starts, eval seed "
          f"{EVAL_SEED}), so the reward difference against the real input is paired trial by trial (mean ± 95 % "
          "CI, two-sided paired t-test). *Influence*: mean |dA/dG|, degrees of steering per degree of "
          "suggestion, at the input the network saw. *Agreement*: the share of steps within 2° of the real "
          "suggestion.\n"]
    data = {}
    verdicts = []
    for label in models(cfg):
        rows, d = model_rows(cfg, res, label)
        if not rows:
            continue
        data[label] = d
        md.append(f"## {label} (`{models(cfg)[label]}`)\n")
        md.append(common.table(["guide input", "completed", "reward (mean ± CI)", "reward vs real", "how trials ended",
                                "influence (°/°)", "agreement (within 2°)"], rows))
        per = [[parse_guide_input(g).words] + [f"{100 * d[g]['per_track'].get(t, {}).get('completion', 0):.0f} % / "
                      f"{d[g]['per_track'].get(t, {}).get('reward', math.nan):.1f}" for t in tracks] for g in d]
        md.append("Per track (completed / mean reward):\n")
        md.append(common.table(["guide input", *tracks], per))
        if out_dir is not None:
            fig = _figure(out_dir, label, d, tracks)
            if fig:
                md.append(f"![{label}: completion per guide input]({fig})\n")
        verdicts.append(verdict(label, d))
    md.append("## Verdict\n")
    md.extend(v + "\n" for v in verdicts)
    return "\n".join(md), {"models": models(cfg), "ablation": data}
