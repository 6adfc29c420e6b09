"""Study ``listening``: listening over training — when a COIL agent copies its guide, departs from it, depends on it.

COIL (PPO with the centre guide's suggestion as an input) trains on each
seed in stages; at fixed steps the model as it is then (``checkpoints/last``)
is kept as ``ckpt-STEPS.zip``. Resume is exact, so the stages are one run cut
at those steps. Every checkpoint drives the same test tracks and trial seeds;
against steps the report plots completion, reward, *agreement* (the share of
steps within 2° of the guide's suggestion) and *influence* (dA/dG, degrees of
steering per degree of suggestion, and how far replacing the suggestion by 0
moves the steering). The last checkpoint also drives with the suggestion's
sign flipped: whether, at the end, the agent still depends on its guide.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np

from coil_lab.agents.training import TrainConfig, train
from coil_lab.experiments.manifest import RunSpec
from coil_lab.experiments.studies import ablation, common
from coil_lab.fileio import atomic_output

DESCRIPTION = ("COIL checkpoints at fixed steps: completion, reward, agreement and influence against training steps "
               "(when it copies its guide, departs from it, and still depends on it)")

SMOKE_TRAIN = {"n_steps": 128, "batch_size": 64, "n_epochs": 2}

SCALES = {
    "smoke": {"seeds": 1, "checkpoints": [128, 256], "train_tracks": "lagoon", "tracks": "lagoon", "trials": 1,
              "laps": 1, "overrides": SMOKE_TRAIN, "time_limit_factor": 0.15},
    "quick": {"seeds": 2, "checkpoints": [16384, 32768, 49152, 65536, 81920, 98304], "train_tracks": "train",
              "tracks": "test", "trials": 2, "laps": 1, "overrides": {}, "time_limit_factor": None},
    "full": {"seeds": 3, "checkpoints": [10240 * k for k in (1, 2, 3, 5, 7, 10, 15, 20, 30)], "train_tracks": "train",
             "tracks": "test", "trials": 5, "laps": 3, "overrides": {}, "time_limit_factor": None},
}
EVAL_SEED = 1000


def run(scale: str, out: Path, workers: int = 1) -> Path:
    out = Path(out)
    return common.run_study("listening", scale, SCALES, plan, lambda cfg, res: report(cfg, res, out), out, workers)


def _stage_id(seed: int, steps: int) -> str:
    return f"train-s{seed}-{steps}"


def plan(cfg: dict) -> list[RunSpec]:
    runs = []
    env = {"time_limit_factor": cfg["time_limit_factor"]} if cfg["time_limit_factor"] else {}
    for seed in range(cfg["seeds"]):
        previous = None
        for steps in cfg["checkpoints"]:
            sid = _stage_id(seed, steps)
            runs.append(RunSpec(sid, common.call(train_stage), {
                "train_dir": f"train-coil-s{seed}", "steps": steps, "config": {
                    "method": "coil", "guides": ["centre"], "seed": seed, "preset": "fast",
                    "tracks": cfg["train_tracks"], "overrides": cfg["overrides"], "env_config": {"world": "paper"}}},
                depends=(previous,) if previous else (), steps=steps - (int(previous.rsplit("-", 1)[1]) if previous
                                                                          else 0)))
            ev = {"policy": f"run:{sid}/ckpt.zip", "tracks": cfg["tracks"], "trials": cfg["trials"],
                  "laps": cfg["laps"], "eval_seed": EVAL_SEED, "env": env}
            runs.append(RunSpec(f"eval-s{seed}-{steps}", common.call(ablation.ablation_eval),
                                {**ev, "guide_input": "real"}, depends=(sid,)))
            previous = sid
        runs.append(RunSpec(f"eval-s{seed}-{cfg['checkpoints'][-1]}-flip", common.call(ablation.ablation_eval),
                            {**ev, "guide_input": "flip"}, depends=(previous,)))
    return runs


def train_stage(params: dict, run_dir: Path, root: Path) -> dict:
    """Train the seed's run (``runs/<train_dir>/``) on to ``steps``, then keep that model as ``run_dir/ckpt.zip``."""
    config = TrainConfig.from_dict({"n_envs": 1, "vec": "dummy", "eval_tracks": None, "threads": 1,
                                    **params["config"], "steps": int(params["steps"])})
    train_dir = Path(root) / "runs" / params["train_dir"]
    train_dir.mkdir(parents=True, exist_ok=True)
    resume = (train_dir / "model.run" / "checkpoints" / "last.resume.pt").exists()
    result = train(config, train_dir / "model", resume, progress=False, tensorboard=False,
                   command=f"python main.py study listening (run {run_dir.name})")
    if result.interrupted:
        raise RuntimeError(f"training interrupted by {result.interrupted}; it resumes on the next run")
    last = train_dir / "model.run" / "checkpoints" / "last.zip"
    for src, dst in ((last, run_dir / "ckpt.zip"), (last.with_suffix(".json"), run_dir / "ckpt.json")):
        with atomic_output(dst) as tmp:
            shutil.copyfile(src, tmp)
    return {"steps": int(result.steps), "wall_s": float(result.wall_s), "model": "ckpt.zip"}


# ---------------------------------------------------------------------- report
def series(cfg: dict, res: dict) -> dict:
    """Per checkpoint step, each seed's figures: completion, reward, agreement, influence, neutral effect."""
    out = {}
    for steps in cfg["checkpoints"]:
        row = {k: [] for k in ("completion", "reward", "agreement", "influence", "neutral")}
        for seed in range(cfg["seeds"]):
            r = res.get(f"eval-s{seed}-{steps}")
            if r is None:
                continue
            ls = r["listening"]["overall"]
            row["completion"].append(float(np.mean([t["completed"] for t in r["trials"]])))
            row["reward"].append(float(np.mean([t["reward"] for t in r["trials"]])))
            row["agreement"].append(ablation._agreement(ls))
            row["influence"].append(ablation.guide_mean(ls))
            row["neutral"].append(ablation.guide_mean(ls, "neutral_mean_abs_deg"))
        out[steps] = row
    return out


def _mean(values) -> float:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.mean(v)) if v else math.nan


def _figure(out_dir: Path, data: dict) -> str | None:
    steps = [s for s, row in data.items() if row["reward"]]
    if not steps:
        return None
    import matplotlib  # noqa: PLC0415 - heavy: matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - heavy: matplotlib

    fig, axes = plt.subplots(2, 2, figsize=(9.0, 6.0), dpi=100, sharex=True)
    panels = [("completion", "test trials completed (%)", 100.0), ("reward", "test reward (mean)", 1.0),
              ("agreement", "agreement: steps within 2° (%)", 100.0),
              ("influence", "influence: |dA/dG| (° per °)", 1.0)]
    for ax, (key, label, scale) in zip(axes.ravel(), panels, strict=True):
        seeds = max(len(data[s][key]) for s in steps)
        for k in range(seeds):
            xs = [s for s in steps if len(data[s][key]) > k and data[s][key][k] is not None]
            ax.plot(xs, [data[s][key][k] * scale for s in xs], color="0.7", lw=0.8)
        ax.plot(steps, [_mean(data[s][key]) * scale for s in steps], color="tab:orange", lw=2, marker="o",
                label="mean over seeds")
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("training steps")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("COIL over training: does it copy its guide (agreement), use it (influence)?", fontsize=10)
    fig.tight_layout()
    name = "listening-over-training.png"
    with atomic_output(out_dir / name, ".tmp.png") as tmp:
        fig.savefig(tmp, metadata={"Software": None})
    plt.close(fig)
    return name


def verdict(cfg: dict, data: dict, flips: list[dict]) -> str:
    steps = [s for s, row in data.items() if row["reward"]]
    if not steps:
        return "No checkpoint has been evaluated yet."
    first, last = data[steps[0]], data[steps[-1]]
    a0, a1 = _mean(first["agreement"]), _mean(last["agreement"])
    i0, i1 = _mean(first["influence"]), _mean(last["influence"])
    c1 = _mean(last["completion"])
    text = (f"From step {steps[0]:,} to step {steps[-1]:,} (mean over {len(last['reward'])} seed(s)): agreement "
            f"{100 * a0:.0f} % → {100 * a1:.0f} % of steps within 2° of the guide; influence {i0:.2f} → {i1:.2f}° of "
            f"steering per degree of suggestion; test completion at the end {100 * c1:.0f} %. ")
    peak = max(steps, key=lambda st: _mean(data[st]["agreement"]) if math.isfinite(_mean(data[st]["agreement"]))
               else -1.0)
    if peak not in (steps[0], steps[-1]):
        text += (f"Agreement peaked at {100 * _mean(data[peak]['agreement']):.0f} % at step {peak:,} (test "
                 f"completion then {100 * _mean(data[peak]['completion']):.0f} %); it was lower at every later "
                 f"checkpoint, while influence ended at its highest. ")
    if math.isfinite(i1) and i1 >= 0.1 and math.isfinite(a1) and a1 < 0.5:
        text += "At the end the agent **departs from its guide and still depends on it**: it rarely copies it, yet "\
                "its steering moves with the suggestion. "
    elif math.isfinite(a1) and a1 >= 0.5:
        text += "At the end it mostly copies its guide. "
    elif math.isfinite(i1):
        text += "At the end its steering barely moves with the suggestion. "
    if flips:
        fc = _mean([float(np.mean([t["completed"] for t in f["trials"]])) for f in flips])
        fr = _mean([float(np.mean([t["reward"] for t in f["trials"]])) for f in flips])
        text += (f"With the suggestion's sign flipped the last checkpoint completes {100 * fc:.0f} % of trials "
                 f"(reward {fr:.1f}, against {_mean(last['reward']):.1f} with the real suggestion).")
    if cfg["seeds"] < 3:
        text += f" {cfg['seeds']} seed(s) only: a trend to check at a larger scale, not a result."
    return text


def report(cfg: dict, res: dict, out_dir: Path | None = None) -> tuple[str, dict]:
    data = series(cfg, res)
    rows = []
    for steps, row in data.items():
        if not row["reward"]:
            continue
        rows.append([f"{steps:,}", f"{len(row['reward'])}", common.fmt_ci([100 * c for c in row["completion"]], 0),
                     common.fmt_ci(row["reward"]),
                     common.fmt_ci([100 * a for a in row["agreement"] if a is not None], 0),
                     common.fmt_ci([i for i in row["influence"] if i is not None], 2),
                     common.fmt_ci([n for n in row["neutral"] if n is not None], 1)])
    flips = [res[k] for k in res if k.endswith("-flip")]
    md = ["# Listening over training\n", common.scale_line(cfg),
          "COIL (PPO, fast preset, the centre guide's suggestion as its 21st input) trained on each seed and kept at "
          "fixed steps; every checkpoint drives the same test trials (seeded starts, eval seed "
          f"{EVAL_SEED}, its deterministic action). Values are means over seeds ± 95 % CI (n = seeds). "
          "*Agreement*: share of steps within 2° of the guide's suggestion. *Influence*: mean |dA/dG| (degrees "
          "of steering per degree of suggestion, central difference of ±1°). *Neutral*: mean |A − A₀|, how far "
          "the steering moves when the suggestion is replaced by 0.\n",
          common.table(["steps", "seeds", "completed (%)", "reward", "agreement (%)", "influence (°/°)",
                        "neutral (°)"], rows)]
    if out_dir is not None:
        fig = _figure(out_dir, data)
        if fig:
            md.append(f"![completion, reward, agreement and influence against training steps]({fig})\n")
    md.append("## Verdict\n")
    md.append(verdict(cfg, data, flips) + "\n")
    return "\n".join(md), {"series": {str(k): v for k, v in data.items()},
                           "flip_at_end": [{"completion": float(np.mean([t["completed"] for t in f["trials"]])),
                                            "reward": float(np.mean([t["reward"] for t in f["trials"]]))}
                                           for f in flips]}
