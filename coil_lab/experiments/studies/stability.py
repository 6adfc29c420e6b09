"""Study ``stability``: why both learners fall back at the paper's scale, and whether COIL's advantage survives
when they do not.

At the paper's settings (learning rate 1e-5, initial log-std 0) PPO and COIL
both rise by about 0.5M steps, fall back between 0.75M and 1.5M, and rise
again (issue 29). Each method is trained here under five variants of the
paper preset, on the same seeds:

* ``paper``: the paper's settings;
* ``logstd``: the paper's, with ``log_std_init`` −1.6 (σ ≈ 0.2 of full lock,
  the fast preset's exploration noise, instead of ≈ 1);
* ``linear-lr``: the paper's, with the learning rate decaying linearly to 0;
* ``squashed``: the paper's, with a tanh-squashed Gaussian
  (:mod:`coil_lab.agents.squashed`): every sampled action inside ±1, so none
  is clipped by the environment and the mean cannot drift past the bounds
  where clipped actions stop giving gradient. Chosen over gSDE because it
  changes one thing, the bound, and keeps the noise as it is (gSDE also
  redraws the noise once per rollout and scales it by the features);
* ``logstd-squashed``: both; the fix the issue's own evidence points to before
  any diagnostics: σ ≈ 0.95 throughout the paper runs means about 29 % of the
  sampled steering is clipped at ±80° (P(|N(0, 0.95)| > 1)).

Every run writes ``iterations.csv`` (PPO's diagnostics per update), kept with
the run. The report gives, per variant and method: the fall-back (the largest
drop of the 10-update running mean of the per-update mean episode reward and
of the per-update 3-lap completion, from any earlier peak, with its 95 % CI
over seeds), the first 3-lap episode, the Table 1 figure (the highest
per-update mean episode reward), the test-track completion and reward of the
best checkpoint (the lab's best-of-10-episodes and the paper's best
iteration), what the diagnostics show around the fall-back, and COIL vs RL
with the reproduction's one-sided Welch tests.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
from pathlib import Path

import numpy as np

from coil_lab.agents.modelfile import write_metadata
from coil_lab.agents.training import TrainConfig, hyperparameters
from coil_lab.experiments import diagnostics
from coil_lab.experiments.manifest import RunSpec
from coil_lab.experiments.stats import fmt_p, welch_greater
from coil_lab.experiments.studies import common

DESCRIPTION = ("why PPO and COIL fall back at the paper's scale: paper settings vs lower noise, decaying learning "
               "rate, squashed Gaussian; fall-back size, first 3-lap, tests, COIL vs RL per variant")

VARIANTS = {
    "paper": {},
    "logstd": {"log_std_init": -1.6},
    "linear-lr": {"lr_schedule": "linear"},
    "squashed": {"squash_output": True},
    "logstd-squashed": {"log_std_init": -1.6, "squash_output": True},
}
VARIANT_NAMES = {"paper": "paper settings", "logstd": "log-std −1.6", "linear-lr": "linear LR decay",
                 "squashed": "squashed Gaussian", "logstd-squashed": "log-std −1.6 + squashed"}
METHODS = (("ppo", "RL"), ("coil", "COIL"))
RUNNING = 10  # updates in the running mean whose drop is the fall-back
FALL_BACK = 0.10  # a drop of 3-lap completion (share of episodes) that counts as a fall-back

SCALES = {
    "smoke": {"seeds": 1, "steps": 256, "tracks": "lagoon", "test_tracks": "lagoon", "trials": 1, "laps": 1,
              "smoke_overrides": {"n_steps": 64, "batch_size": 64, "n_epochs": 1}},
    "quick": {"seeds": 3, "steps": 1_000_000, "tracks": "train", "test_tracks": "test", "trials": 3, "laps": 3,
              "smoke_overrides": {}},
    "full": {"seeds": 6, "steps": 2_000_000, "tracks": "train", "test_tracks": "test", "trials": 10, "laps": 3,
             "smoke_overrides": {}},
}
DIAGNOSTICS = ("sigma_deg", "clipped_share", "mean_beyond_share", "approx_kl", "clip_fraction",
               "explained_variance", "value_loss", "entropy_loss")


def plan(cfg: dict) -> list[RunSpec]:
    runs = []
    ev = {"tracks": cfg["test_tracks"], "trials": cfg["trials"], "laps": cfg["laps"], "world": "paper"}
    for variant, overrides in VARIANTS.items():
        for method, _ in METHODS:
            for seed in range(cfg["seeds"]):
                tid = f"train-{variant}-{method}-s{seed}"
                runs.append(RunSpec(tid, common.call(train_job), {"config": {
                    "method": method, "guides": ["centre"] if method == "coil" else [], "steps": cfg["steps"],
                    "seed": seed, "preset": "paper", "tracks": cfg["tracks"],
                    "overrides": {**overrides, **cfg["smoke_overrides"]}, "env_config": {"world": "paper"},
                    "checkpoint_every": max(cfg["steps"] // 20, 1)}}, steps=cfg["steps"]))
                for which, policy in (("best", f"run:{tid}/model.zip"),
                                      ("iteration", f"run:{tid}/model.run/checkpoints/best-iteration.zip")):
                    runs.append(RunSpec(f"eval-{variant}-{method}-s{seed}-{which}", common.call(common.eval_job),
                                        {"policy": policy, **ev}, depends=(tid,)))
    return runs


def _per_update(run_dir: Path, n_steps: int) -> dict:
    """Per update (rollout of ``n_steps``), from the run's logs: the steps, the mean episode reward, the share of
    episodes that completed their laps, and the diagnostics of ``iterations.csv`` (rounded to 4 significant
    digits: the result stays small)."""
    t, r, s = [], [], []
    by_update: dict[int, list] = {}
    episodes = run_dir / "model.run" / "episodes.csv"
    with open(episodes, newline="", encoding="utf-8") if episodes.exists() else open(os.devnull) as fh:
        for row in csv.DictReader(fh):
            k = (int(float(row["step"])) - 1) // n_steps
            by_update.setdefault(k, []).append((float(row["reward"]), row["success"].strip() in ("1", "True")))
    for k in sorted(by_update):
        eps = by_update[k]
        t.append((k + 1) * n_steps)
        r.append(float(np.mean([e[0] for e in eps])))
        s.append(float(np.mean([e[1] for e in eps])))
    diag: dict[str, list] = {"step": []}
    path = run_dir / "model.run" / "iterations.csv"
    if path.exists():
        with open(path, newline="", encoding="utf-8") as fh:
            for row in csv.DictReader(fh):
                diag["step"].append(int(row["step"]))
                for key in DIAGNOSTICS:
                    v = row.get(key, "")
                    diag.setdefault(key, []).append(float(f"{float(v):.4g}") if v not in ("", None) else None)
    return {"curve_t": t, "curve_r": r, "curve_success": s, "diagnostics": diag}


def train_job(params: dict, run_dir: Path, root: Path) -> dict:
    """:func:`common.train_job`, and the run's per-update curves and diagnostics."""
    result = common.train_job(params, run_dir, root)
    config = TrainConfig.from_dict({"n_envs": 1, **params["config"]})
    n_steps = int(hyperparameters("ppo", config.preset, config.overrides)["n_steps"])
    best_iteration = run_dir / "model.run" / "checkpoints" / "best-iteration.zip"
    if not best_iteration.exists():  # no episode ended in any rollout (a smoke run): the final model stands in

        best_iteration.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(run_dir / "model.zip", best_iteration)
        write_metadata(best_iteration, json.loads((run_dir / "model.json").read_text(encoding="utf-8")))
    return {**result, **_per_update(run_dir, n_steps)}


def running_mean(values, n: int = RUNNING) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    if len(v) < n:
        return np.asarray([], dtype=float)
    c = np.cumsum(np.insert(v, 0, 0.0))
    return (c[n:] - c[:-n]) / n


def largest_drop(values) -> tuple[float, int | None, int | None]:
    """The largest fall of ``values`` below an earlier peak: (drop, index of the peak, index of the trough);
    (0, None, None) when it never falls."""
    best, peak_i, out = -math.inf, None, (0.0, None, None)
    for i, v in enumerate(values):
        if v > best:
            best, peak_i = v, i
        elif best - v > out[0]:
            out = (float(best - v), peak_i, i)
    return out


def fall_back(result: dict) -> dict:
    """The fall-back of one run: the largest drops of the 10-update running means, where they peak and bottom
    (in steps), and the diagnostics averaged over the updates from the peak to the trough of the reward's."""
    t = result.get("curve_t") or []
    out = {}
    for key, curve in (("reward", result.get("curve_r") or []), ("completion", result.get("curve_success") or [])):
        m = running_mean(curve)
        drop, a, b = largest_drop(m)
        out[key] = {"drop": drop, "peak_step": t[a + RUNNING - 1] if a is not None else None,
                    "trough_step": t[b + RUNNING - 1] if b is not None else None}
    diag = result.get("diagnostics") or {}
    lo, hi = out["reward"]["peak_step"], out["reward"]["trough_step"]
    steps = diag.get("step") or []
    for key in DIAGNOSTICS:
        values = diag.get(key) or []
        whole = [v for v in values if v is not None]
        inside = [v for s, v in zip(steps, values, strict=False)
                  if v is not None and lo is not None and lo <= s <= hi]
        out[key] = {"whole": float(np.mean(whole)) if whole else None,
                    "fall": float(np.mean(inside)) if inside else None,
                    "last": whole[-1] if whole else None}
    return out


def _num(v: float, spec: str) -> str:
    return format(v, spec) if math.isfinite(v) else "–"


def _get(res: dict, rid: str, key: str):
    r = res.get(rid)
    return None if r is None else r.get(key)


def report(cfg: dict, res: dict, out_dir: Path | None = None) -> tuple[str, dict]:
    seeds = range(cfg["seeds"])
    data: dict = {}
    rows, diag_rows, vs_rows, verdict_lines = [], [], [], []
    for variant in VARIANTS:
        per = {}
        for method, label in METHODS:
            d = per[method] = _method_figures(res, variant, method, seeds)
            rows.append(_summary_row(cfg, VARIANT_NAMES[variant], label, d))
            diag_rows.append(_diagnostics_row(VARIANT_NAMES[variant], label, d["falls"]))
        c, r = per["coil"], per["ppo"]
        tests = _coil_vs_rl(c, r)
        vs_rows.append([VARIANT_NAMES[variant]] + [fmt_p(tests[k]) for k in
                                                   ("table1", "first", "area", "test_reward_best",
                                                    "test_reward_iteration")])
        data[variant] = {"coil": {k: v for k, v in c.items() if k != "falls"},
                         "ppo": {k: v for k, v in r.items() if k != "falls"}, "p": tests}
        fb = [f"{label} {'falls back' if per[m]['fall_back'] else 'does not fall back'}"
              if per[m]["fall_back"] is not None else f"{label}: not run yet" for m, label in METHODS]
        verdict_lines.append(f"- **{VARIANT_NAMES[variant]}**: {', '.join(fb)}; COIL vs RL: Table 1 p = "
                             f"{fmt_p(tests['table1'])}, test reward (best checkpoint) p = "
                             f"{fmt_p(tests['test_reward_best'])}.\n")
    md = ["# Study: why both learners fall back at the paper's scale\n", common.scale_line(cfg),
          "\nPPO (*RL*, the plain observation) and COIL (the centre guide's suggestion in the observation) with "
          "the paper preset (learning rate 1e-5, SB3's PPO defaults) and one change per variant. "
          f"*Fall-back*: the largest drop of the {RUNNING}-update running mean below an earlier peak, of the mean "
          "training-episode reward per update and of the share of training episodes completing 3 laps per "
          f"update, mean ± 95 % CI over seeds; it *happens* when the completion drop is at least "
          f"{100 * FALL_BACK:.0f} points with its CI above 0. *Table 1*: the highest per-update mean episode "
          "reward. *Test*: the best checkpoint (the lab's best mean of 10 episodes / the paper's best "
          "iteration) on the test tracks.\n\n",
          common.table(["variant", "method", "reward drop", "3-lap drop (points)", "fall-back",
                        "first 3-lap episode", "Table 1", "test completion % (best / iteration)",
                        "test reward (best / iteration)"], rows),
          "\n## What PPO did\n\nFrom each run's `iterations.csv`, averaged over seeds: over the whole run / over "
          "the updates from the reward's peak to its trough (the fall-back). σ: whole-run mean / last update.\n\n",
          common.table(["variant", "method", "σ (°)", "clipped actions %", "mean beyond ±1 %", "approx KL",
                        "clip fraction", "explained variance"], diag_rows), *_figures(cfg, res, out_dir),
          "\n## COIL vs RL\n\nOne-sided Welch p-values over seeds (COIL better), as in the reproduction report: "
          "Table 1, first 3-lap episode (fewer steps; seeds that never lapped left out), Figure 6 over the whole "
          "run (mean per-update reward), test reward of each checkpoint.\n\n",
          common.table(["variant", "Table 1", "first 3-lap", "Figure 6 whole run", "test reward (best)",
                        "test reward (iteration)"], vs_rows),
          "\n## Verdict\n\n", *verdict_lines]
    if cfg["scale"] == "smoke":
        md.append("- Smoke scale: a few hundred steps, it checks the pipeline only.\n")
    return "".join(md), data


def _method_figures(res: dict, variant: str, method: str, seeds) -> dict:
    """One method under one variant, per seed: the fall-back, first 3-lap episode, Table 1, Figure 6's area and
    the test figures of both checkpoints; ``fall_back`` is the verdict (``None`` before any run finished)."""
    train = [f"train-{variant}-{method}-s{s}" for s in seeds]
    falls = [fall_back(res[t]) for t in train if t in res]
    d = {
        "first": [_get(res, t, "first_success_step") for t in train if t in res],
        "table1": [_get(res, t, "max_avg_reward") for t in train],
        "area": [float(np.mean(res[t]["curve_r"])) for t in train if (res.get(t) or {}).get("curve_r")],
        "reward_drop": [f["reward"]["drop"] for f in falls],
        "completion_drop": [f["completion"]["drop"] for f in falls],
        "falls": falls,
    }
    for which in ("best", "iteration"):
        d[f"test_reward_{which}"] = [_get(res, f"eval-{variant}-{method}-s{s}-{which}", "reward") for s in seeds]
        d[f"test_completion_{which}"] = [_get(res, f"eval-{variant}-{method}-s{s}-{which}", "completion")
                                         for s in seeds]
    c_mean, c_half, _ = common.mean_ci(d["completion_drop"])
    happens = (math.isfinite(c_mean) and c_mean >= FALL_BACK and (not math.isfinite(c_half) or c_mean - c_half > 0))
    d["fall_back"] = happens if math.isfinite(c_mean) else None
    return d


def _summary_row(cfg: dict, variant_name: str, label: str, d: dict) -> list[str]:
    return [variant_name, label, common.fmt_ci(d["reward_drop"]),
            common.fmt_ci([100 * v for v in d["completion_drop"]], 0),
            "yes" if d["fall_back"] else ("no" if d["fall_back"] is not None else "–"),
            common.fmt_steps(d["first"], cfg["steps"]) if d["first"] else "–",
            common.fmt_ci(d["table1"]),
            common.fmt_ci([100 * v for v in d["test_completion_best"] if v is not None], 0) + " / "
            + common.fmt_ci([100 * v for v in d["test_completion_iteration"] if v is not None], 0),
            common.fmt_ci(d["test_reward_best"]) + " / " + common.fmt_ci(d["test_reward_iteration"])]


def _diagnostics_row(variant_name: str, label: str, falls: list[dict]) -> list[str]:
    """PPO's diagnostics averaged over seeds: over the whole run / over the fall-back (σ: whole run / last)."""
    def avg(key, part):
        vals = [f[key][part] for f in falls if f[key][part] is not None]
        return float(np.mean(vals)) if vals else math.nan

    def pair(key, spec, scale=1.0, second="fall"):
        return " / ".join(_num(scale * avg(key, part), spec) for part in ("whole", second))

    return [variant_name, label, pair("sigma_deg", ".1f", second="last"), pair("clipped_share", ".0f", 100),
            pair("mean_beyond_share", ".0f", 100), pair("approx_kl", ".2g"), pair("clip_fraction", ".3f"),
            pair("explained_variance", ".2f")]


def _coil_vs_rl(c: dict, r: dict) -> dict:
    """One-sided Welch p-values over seeds, COIL better: Table 1, test reward of each checkpoint, first 3-lap
    episode (fewer steps), Figure 6's whole-run area."""
    return {
        "table1": welch_greater(c["table1"], r["table1"]),
        "test_reward_best": welch_greater(c["test_reward_best"], r["test_reward_best"]),
        "test_reward_iteration": welch_greater(c["test_reward_iteration"], r["test_reward_iteration"]),
        "first": welch_greater([-v for v in c["first"] if v is not None], [-v for v in r["first"] if v is not None]),
        "area": welch_greater(c["area"], r["area"]),
    }


def _figures(cfg: dict, res: dict, out_dir: Path | None) -> list[str]:
    """Per method, the diagnostics over training of each variant (mean over seeds), drawn into ``out_dir``."""
    if out_dir is None:
        return []
    lines = []
    for method, label in METHODS:
        groups = {VARIANT_NAMES[v]: [res[f"train-{v}-{method}-s{s}"]["diagnostics"] for s in range(cfg["seeds"])
                                     if (res.get(f"train-{v}-{method}-s{s}") or {}).get("diagnostics")]
                  for v in VARIANTS}
        name = diagnostics.draw(Path(out_dir) / f"diagnostics-{method}.png", groups,
                                f"{label}: PPO's diagnostics per update, mean over seeds")
        if name:
            lines.append(f"\n![{label}: σ, clipped actions, approx KL and explained variance over training]({name})\n")
    return lines


def run(scale: str, out, workers: int = 1):
    out = Path(out)
    return common.run_study("stability", scale, SCALES, plan, lambda cfg, res: report(cfg, res, out), out, workers)
