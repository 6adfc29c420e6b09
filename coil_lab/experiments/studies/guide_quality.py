"""Study ``guide-quality``: COIL with guides from good to bad (and one wrong on purpose in corners), against RL.

For each guide: the guide driving alone, then COIL trained with it over
seeds — steps to its first 3-lap training episode, and the final model's
test-track reward, completion and listening figures — beside PPO without a
guide (RL) on the same seeds.
"""

from __future__ import annotations

from coil_lab.experiments.manifest import RunSpec
from coil_lab.experiments.studies import common

DESCRIPTION = ("COIL with guides from good to bad (centre, racing, straights, noisy σ, random, wrong in corners) "
               "vs RL: steps to the first 3-lap episode, test reward")

ALL_GUIDES = ["centre", "racing", "straights", "noisy:0.1", "noisy:0.3", "noisy:0.6", "random", "wrong-corners"]
SMOKE_TRAIN = {"n_steps": 128, "batch_size": 64, "n_epochs": 2}

SCALES = {
    "smoke": {"seeds": 1, "steps": 128, "guides": ["centre", "wrong-corners"], "train_tracks": "lagoon",
              "test_tracks": "lagoon", "trials": 1, "laps": 1, "overrides": SMOKE_TRAIN},
    "quick": {"seeds": 3, "steps": 100_000, "guides": ALL_GUIDES, "train_tracks": "train", "test_tracks": "test",
              "trials": 3, "laps": 3, "overrides": {}},
    "full": {"seeds": 6, "steps": 500_000, "guides": ALL_GUIDES, "train_tracks": "train", "test_tracks": "test",
             "trials": 10, "laps": 3, "overrides": {}},
}


def conditions(cfg: dict) -> list[tuple[str, list[str]]]:
    """(label, guides) of each trained condition: RL, then COIL with each guide."""
    return [("rl", [])] + [(f"coil[{g}]", [g]) for g in cfg["guides"]]


def plan(cfg: dict) -> list[RunSpec]:
    runs = []
    ev = {"tracks": cfg["test_tracks"], "trials": cfg["trials"], "laps": cfg["laps"], "world": "paper"}
    for g in cfg["guides"]:
        runs.append(RunSpec(f"eval-guide[{g}]", common.call(common.eval_job), {"policy": f"guide:{g}", **ev}))
    for label, guides in conditions(cfg):
        for seed in range(cfg["seeds"]):
            train_id = f"train-{label}-s{seed}"
            runs.append(RunSpec(train_id, common.call(common.train_job), {"config": {
                "method": "coil" if guides else "ppo", "guides": guides, "steps": cfg["steps"], "seed": seed,
                "preset": "fast", "tracks": cfg["train_tracks"], "overrides": cfg["overrides"],
                "env_config": {"world": "paper"}, "checkpoint_every": max(cfg["steps"] // 10, 1)}},
                steps=cfg["steps"]))
            runs.append(RunSpec(f"eval-{label}-s{seed}", common.call(common.eval_job),
                                {"policy": f"run:{train_id}/model.zip", **ev}, depends=(train_id,)))
    return runs


def listening_cells(listening) -> tuple[str, str]:
    """(agreement on straights / in corners, influence) as short text from an eval's listening figures."""
    if not isinstance(listening, dict):
        return "–", "–"
    agreement = listening.get("agreement", listening)
    try:
        s, c = agreement["straights"]["within"], agreement["corners"]["within"]
        agree = f"{100 * (s or 0):.0f} % / {100 * (c or 0):.0f} %"
    except (KeyError, TypeError):
        agree = "–"
    influence = listening.get("influence")
    infl = "–"
    if isinstance(influence, dict) and influence.get("applicable") is False:
        infl = "n/a (no guide input)"
    elif isinstance(influence, dict):
        try:  # coil_lab.agents.influence: mean |dA/dG| of the first guide, deg per deg, straights / corners
            guide = next(iter(influence["per_guide"]))
            s, c = (influence[part][guide]["mean_abs_deg_per_deg"] for part in ("straights", "corners"))
            infl = " / ".join("–" if v is None else f"{v:.2f}" for v in (s, c))
        except (KeyError, TypeError, StopIteration):
            infl = "–"
    return agree, infl


def report(cfg: dict, res: dict) -> tuple[str, dict]:
    rows, data = [], {"conditions": {}}
    rl_rewards = [res[f"eval-rl-s{s}"]["reward"] for s in range(cfg["seeds"]) if f"eval-rl-s{s}" in res]
    for label, guides in conditions(cfg):
        trains = [res.get(f"train-{label}-s{s}") for s in range(cfg["seeds"])]
        evals = [res.get(f"eval-{label}-s{s}") for s in range(cfg["seeds"])]
        first = [t.get("first_success_step") for t in trains if t]
        rewards = [e["reward"] for e in evals if e]
        completion = [e["completion"] for e in evals if e]
        alone = res.get(f"eval-guide[{guides[0]}]") if guides else None
        agree, infl = listening_cells(evals[0].get("listening") if evals and evals[0] else None)
        p = common.welch_p(rewards, rl_rewards) if guides else float("nan")
        rows.append([label, f"{alone['reward']:.1f} ({100 * alone['completion']:.0f} %)" if alone else "–",
                     common.fmt_steps(first, cfg["steps"]) if trains and any(trains) else "–",
                     common.fmt_ci(rewards), common.fmt_ci([100 * c for c in completion], 0),
                     common.fmt_p(p) if guides else "", agree, infl])
        data["conditions"][label] = {"guides": guides, "first_success_step": first, "test_reward": rewards,
                                     "completion": completion, "guide_alone": alone, "p_vs_rl": p}
    md = ["# Study: guide quality\n", common.scale_line(cfg),
          "\nCOIL trained with each guide (one guide input), and RL (PPO, no guide), on the same seeds. "
          "*Guide alone*: the guide driving the test tracks itself (reward, completion). *First 3-lap episode*: "
          "the training step of the first training episode that completed all its laps. *Test reward*: the "
          "final model (best checkpoint) on the test tracks, mean ± 95 % CI over seeds; *p vs RL*: two-sided "
          "Welch t-test of test reward against RL. *Agreement*: share of steps within 2° of the guide, "
          "straights / corners (first seed); *influence*: mean |dA/dG| (degrees of steering per degree of suggestion, "
          "`eval`'s listening.influence), straights / corners (first seed).\n\n",
          common.table(["condition", "guide alone", "first 3-lap episode", "test reward", "completion %",
                        "p vs RL", "agreement straights / corners", "influence straights / corners"], rows)]
    md.append("\n## Verdict\n\n" + verdict(data, cfg) + "\n")
    return "".join(md), data


def verdict(data: dict, cfg: dict) -> str:
    conds = data["conditions"]
    rl = conds.get("rl", {})
    rl_mean = common.mean_ci(rl.get("test_reward", []))[0]
    lines = []
    for label, c in conds.items():
        if label == "rl":
            continue
        m = common.mean_ci(c["test_reward"])[0]
        if m != m or rl_mean != rl_mean:
            lines.append(f"- {label}: not enough finished runs to compare.")
            continue
        better = "above" if m > rl_mean else "below"
        sig = "significant" if c["p_vs_rl"] == c["p_vs_rl"] and c["p_vs_rl"] < 0.05 else "not significant"
        lines.append(f"- {label}: test reward {m:.1f}, {better} RL's {rl_mean:.1f} ({sig}, "
                     f"p = {common.fmt_p(c['p_vs_rl'])}, {cfg['seeds']} seeds).")
    if cfg["scale"] == "smoke":
        lines.append("- Smoke scale: a few hundred steps, too few for any conclusion; it checks the pipeline.")
    return "\n".join(lines)


def run(scale: str, out, workers: int = 1):
    return common.run_study("guide-quality", scale, SCALES, plan, report, out, workers)
