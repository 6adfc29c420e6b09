"""Study ``algorithms``: COIL across SB3 algorithms — PPO, A2C, SAC (continuous steering) and DQN (9 discrete
steering angles, ``DiscreteSteering``) — each with the guide's suggestion in its observation (COIL) and without
(RL), on the same seeds: steps to the first 3-lap episode and the final model's test reward."""

from __future__ import annotations

from coil_lab.experiments.manifest import RunSpec
from coil_lab.experiments.studies import common

DESCRIPTION = "COIL vs no guide under PPO, A2C, SAC and DQN (discretised steering): steps to 3 laps, test reward"

ALGOS = ("ppo", "a2c", "sac", "dqn")
SMOKE = {"ppo": {"n_steps": 128, "batch_size": 64, "n_epochs": 1}, "a2c": {},
         "sac": {"learning_starts": 64}, "dqn": {"learning_starts": 64}}

SCALES = {
    "smoke": {"seeds": 1, "steps": 128, "tracks": "lagoon", "test_tracks": "lagoon", "trials": 1, "laps": 1,
              "overrides": SMOKE},
    "quick": {"seeds": 3, "steps": 100_000, "tracks": "train", "test_tracks": "test", "trials": 3, "laps": 3,
              "overrides": {a: {} for a in ALGOS}},
    "full": {"seeds": 6, "steps": 500_000, "tracks": "train", "test_tracks": "test", "trials": 10, "laps": 3,
             "overrides": {a: {} for a in ALGOS}},
}


def plan(cfg: dict) -> list[RunSpec]:
    runs = []
    ev = {"tracks": cfg["test_tracks"], "trials": cfg["trials"], "laps": cfg["laps"], "world": "paper"}
    for algo in ALGOS:
        for method in ("ppo", "coil"):
            for seed in range(cfg["seeds"]):
                tid = f"train-{algo}-{method}-s{seed}"
                runs.append(RunSpec(tid, common.call(common.train_job), {"config": {
                    "method": method, "guides": ["centre"] if method == "coil" else [], "algo": algo,
                    "steps": cfg["steps"], "seed": seed, "preset": "fast", "tracks": cfg["tracks"],
                    "overrides": cfg["overrides"][algo], "env_config": {"world": "paper"},
                    "checkpoint_every": max(cfg["steps"] // 10, 1)}}, steps=cfg["steps"]))
                runs.append(RunSpec(f"eval-{algo}-{method}-s{seed}", common.call(common.eval_job),
                                    {"policy": f"run:{tid}/model.zip", **ev}, depends=(tid,)))
    return runs


def report(cfg: dict, res: dict) -> tuple[str, dict]:
    rows, data = [], {}
    for algo in ALGOS:
        per = {}
        for method in ("ppo", "coil"):
            seeds = range(cfg["seeds"])
            per[method] = {
                "first": [res[f"train-{algo}-{method}-s{s}"].get("first_success_step") for s in seeds
                          if f"train-{algo}-{method}-s{s}" in res],
                "reward": [res[f"eval-{algo}-{method}-s{s}"]["reward"] for s in seeds
                           if f"eval-{algo}-{method}-s{s}" in res],
                "completion": [res[f"eval-{algo}-{method}-s{s}"]["completion"] for s in seeds
                               if f"eval-{algo}-{method}-s{s}" in res]}
        p = common.welch_p(per["coil"]["reward"], per["ppo"]["reward"])
        for method, label in (("ppo", "no guide"), ("coil", "COIL")):
            d = per[method]
            rows.append([algo.upper(), label, common.fmt_steps(d["first"], cfg["steps"]) if d["first"] else "–",
                         common.fmt_ci(d["reward"]), common.fmt_ci([100 * c for c in d["completion"]], 0),
                         common.fmt_p(p) if method == "coil" else ""])
        data[algo] = {**per, "p": p}
    md = ["# Study: COIL across algorithms\n", common.scale_line(cfg),
          "\nEach algorithm with SB3's defaults but the project's network (2×64, tanh) and learning rate (the fast "
          "preset's 3e-4); PPO with the fast preset. DQN steers with 9 angles from -80° to 80°. *COIL*: the centre "
          "guide's suggestion appended to the observation; *no guide*: the plain observation. *Test reward*: the "
          "final model (best checkpoint) on the test tracks, mean ± 95 % CI over seeds; *p*: two-sided Welch "
          "t-test, COIL vs no guide.\n\n",
          common.table(["algorithm", "observation", "first 3-lap episode", "test reward", "completion %",
                        "p (COIL vs no guide)"], rows), "\n## Verdict\n\n"]
    for algo in ALGOS:
        c, r = common.mean_ci(data[algo]["coil"]["reward"])[0], common.mean_ci(data[algo]["ppo"]["reward"])[0]
        if c != c or r != r:
            md.append(f"- {algo.upper()}: not enough finished runs.\n")
            continue
        sig = data[algo]["p"] == data[algo]["p"] and data[algo]["p"] < 0.05
        md.append(f"- {algo.upper()}: COIL {c:.1f} vs no guide {r:.1f} on the test tracks "
                  f"({'significant' if sig else 'not significant'}, p = {common.fmt_p(data[algo]['p'])}).\n")
    if cfg["scale"] == "smoke":
        md.append("- Smoke scale: a few hundred steps, it checks the pipeline only.\n")
    return "".join(md), data


def run(scale: str, out, workers: int = 1):
    return common.run_study("algorithms", scale, SCALES, plan, report, out, workers)
