"""Study ``methods``: the ways to use a guide side by side, on the same seeds — the guide alone, OIL (BC), RL,
COIL, BC-initialised PPO, jump-start RL, residual RL and DAgger — as ``reproduce --methods`` runs them.

The runs are the reproduction sweep's (:func:`coil_lab.experiments.sweep.plan`
with every method of :data:`coil_lab.experiments.config.METHODS`); the report
puts each method's test-track reward and completion (mean ± 95 % CI over its
seeds' trials), its steps to the first 3-lap training episode and a Welch
test against COIL in one table.
"""

from __future__ import annotations

from coil_lab.experiments.config import METHODS, build_config
from coil_lab.experiments.report import DRIVER_NAMES, DRIVERS
from coil_lab.experiments.studies import common
from coil_lab.experiments.sweep import plan as sweep_plan

DESCRIPTION = ("every way to use the guide side by side (guide, OIL, RL, COIL, BC-PPO, JSRL, residual, DAgger): "
               "test reward, completion, steps to 3 laps")

SCALES = {
    "smoke": {"sweep_scale": "smoke", "seeds": 1, "steps": 256, "trials": 1, "train_tracks": "lagoon"},
    "quick": {"sweep_scale": "quick", "seeds": 3, "steps": 100_000},
    "full": {"sweep_scale": "paper", "seeds": 6, "steps": 1_000_000},
}


def sweep_config(cfg: dict):
    extra = {k: cfg[k] for k in ("trials", "train_tracks") if k in cfg}
    return build_config(cfg["sweep_scale"], {"seeds": cfg["seeds"], "steps": cfg["steps"], "methods": METHODS,
                                             "eval_on_train": False, **extra})


def plan(cfg: dict):
    # bc-tracks (BC's leave-one-track-out error) is the reproduction report's; this study does not read it
    return [r for r in sweep_plan(sweep_config(cfg)) if r.id != "bc-tracks"]


def report(cfg: dict, res: dict) -> tuple[str, dict]:
    trials: dict = {}
    for r in res.values():
        if r.get("kind") == "eval" and r.get("split") == "test":
            trials.setdefault(r["driver"], []).extend(r["trials"])
    first: dict = {}
    for r in res.values():
        if r.get("kind") in ("train", "dagger"):
            first.setdefault(r["label"], []).append(r.get("first_success_step"))
    coil_rewards = [t["reward"] for t in trials.get("coil", [])]
    rows, data = [], {}
    for d in DRIVERS:
        if d not in trials:
            continue
        rewards = [t["reward"] for t in trials[d]]
        completion = [100.0 * bool(t["completed"]) for t in trials[d]]
        p = common.welch_p(rewards, coil_rewards) if d != "coil" else float("nan")
        rows.append([DRIVER_NAMES[d], common.fmt_ci(rewards), common.fmt_ci(completion, 0),
                     common.fmt_steps(first[d], cfg["steps"]) if first.get(d) else "–",
                     common.fmt_p(p) if d != "coil" else ""])
        data[d] = {"rewards": rewards, "completion": completion, "first_success_step": first.get(d), "p_vs_coil": p}
    md = ["# Study: the ways to use a guide\n", common.scale_line(cfg),
          "\nAll trained on the same training tracks and seeds with the sweep's settings; the guide is the centre "
          "guide. *Test reward* and *completion*: every test trial of every seed, mean ± 95 % CI; *first 3-lap "
          "episode*: the training step of each seed's first training episode that completed every lap "
          "(for JSRL only episodes the agent drove alone count; DAgger counts forest-driven episodes, "
          "demonstrations included in its steps); *p vs COIL*: two-sided Welch t-test on the trials' reward.\n\n",
          common.table(["driver", "test reward", "completion %", "first 3-lap episode", "p vs COIL"], rows),
          "\n## Verdict\n\n"]
    if "coil" in data:
        cm = common.mean_ci(data["coil"]["rewards"])[0]
        for d, v in data.items():
            if d == "coil":
                continue
            m = common.mean_ci(v["rewards"])[0]
            sig = v["p_vs_coil"] == v["p_vs_coil"] and v["p_vs_coil"] < 0.05
            md.append(f"- {DRIVER_NAMES[d]}: {m:.1f} vs COIL's {cm:.1f} "
                      f"({'significantly ' if sig else ''}{'higher' if m > cm else 'lower'}"
                      f"{'' if sig else ', not significant'}; p = {common.fmt_p(v['p_vs_coil'])}).\n")
    if cfg["scale"] == "smoke":
        md.append("- Smoke scale: a few hundred steps, it checks the pipeline only.\n")
    return "".join(md), data


def run(scale: str, out, workers: int = 1):
    return common.run_study("methods", scale, SCALES, plan, report, out, workers)
