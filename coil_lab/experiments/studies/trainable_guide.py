"""Study ``trainable-guide`` (the paper's third question): the centre guide's lookahead and gain tuned by an outer
loop on training reward, then COIL on the tuned guide against COIL on the fixed one.

The outer loop is a grid search: every (lookahead, gain) of the scale's grid
drives the training tracks as a guide (``tuned:LOOKAHEAD:GAIN``, see
:mod:`coil_lab.guides.tuned`), and the candidate with the highest mean
training-track reward is the tuned guide. Then COIL trains over seeds with
the tuned guide and with the fixed centre guide (lookahead 2 m, gain 1), and
both guides and both COIL agents drive the test tracks.
"""

from __future__ import annotations

from pathlib import Path

from coil_lab.experiments.manifest import RunSpec, read_result
from coil_lab.experiments.studies import common
from coil_lab.guides.tuned import spec as tuned_spec

DESCRIPTION = ("the centre guide's lookahead and gain tuned on training reward (outer grid search), then COIL on "
               "the tuned vs the fixed guide")

SCALES = {
    "smoke": {"lookaheads": [1.5, 2.0], "gains": [1.0, 1.2], "tune_tracks": "lagoon", "tune_laps": 1,
              "seeds": 1, "steps": 128, "tracks": "lagoon", "test_tracks": "lagoon", "trials": 1, "laps": 1,
              "overrides": {"n_steps": 128, "batch_size": 64, "n_epochs": 1}},
    "quick": {"lookaheads": [1.0, 1.5, 2.0, 3.0, 4.0], "gains": [0.8, 1.0, 1.2, 1.5], "tune_tracks": "train",
              "tune_laps": 3, "seeds": 3, "steps": 100_000, "tracks": "train", "test_tracks": "test", "trials": 3,
              "laps": 3, "overrides": {}},
    "full": {"lookaheads": [1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0], "gains": [0.6, 0.8, 1.0, 1.2, 1.5, 2.0],
             "tune_tracks": "train", "tune_laps": 3, "seeds": 6, "steps": 500_000, "tracks": "train",
             "test_tracks": "test", "trials": 10, "laps": 3, "overrides": {}},
}
FIXED = "centre"


def candidates(cfg: dict) -> list[str]:
    return [tuned_spec(look, gain) for look in cfg["lookaheads"] for gain in cfg["gains"]]


def plan(cfg: dict) -> list[RunSpec]:
    runs, cand_ids = [], []
    for spec in candidates(cfg):
        rid = f"candidate-{spec.replace(':', '_')}"
        cand_ids.append(rid)
        runs.append(RunSpec(rid, common.call(common.eval_job), {"policy": f"guide:{spec}", "tracks":
                            cfg["tune_tracks"], "trials": 1, "laps": cfg["tune_laps"], "world": "paper"}))
    runs.append(RunSpec("tune", common.call(tune_job), {"candidates": cand_ids}, depends=tuple(cand_ids)))
    ev = {"tracks": cfg["test_tracks"], "trials": cfg["trials"], "laps": cfg["laps"], "world": "paper"}
    runs.append(RunSpec("eval-guide-fixed", common.call(common.eval_job), {"policy": f"guide:{FIXED}", **ev}))
    runs.append(RunSpec("eval-guide-tuned", common.call(tuned_eval_job), ev, depends=("tune",)))
    for which in ("fixed", "tuned"):
        for seed in range(cfg["seeds"]):
            tid = f"train-{which}-s{seed}"
            config = {"method": "coil", "guides": [FIXED], "steps": cfg["steps"], "seed": seed, "preset": "fast",
                      "tracks": cfg["tracks"], "overrides": cfg["overrides"], "env_config": {"world": "paper"},
                      "checkpoint_every": max(cfg["steps"] // 10, 1)}
            if which == "fixed":
                runs.append(RunSpec(tid, common.call(common.train_job), {"config": config}, steps=cfg["steps"]))
            else:
                runs.append(RunSpec(tid, common.call(tuned_train_job), {"config": config}, depends=("tune",),
                                    steps=cfg["steps"]))
            runs.append(RunSpec(f"eval-{which}-s{seed}", common.call(common.eval_job),
                                {"policy": f"run:{tid}/model.zip", **ev}, depends=(tid,)))
    return runs


def tune_job(params: dict, run_dir: Path, root: Path) -> dict:
    """The outer loop's choice: the candidate guide with the highest mean training-track reward."""
    scores = {}
    for rid in params["candidates"]:
        r = read_result(Path(root) / "runs" / rid)
        scores[r["params"]["policy"].split(":", 1)[1]] = r["reward"]
    best = max(scores, key=lambda s: (scores[s], s == "tuned:2:1"))
    return {"best": best, "scores": scores}


def _tuned(root: Path) -> str:
    return read_result(Path(root) / "runs" / "tune")["best"]


def tuned_train_job(params: dict, run_dir: Path, root: Path) -> dict:
    config = {**params["config"], "guides": [_tuned(root)]}
    return {"guide": config["guides"][0], **common.train_job({"config": config}, run_dir, root)}


def tuned_eval_job(params: dict, run_dir: Path, root: Path) -> dict:
    spec = _tuned(root)
    return {"guide": spec, **common.eval_job({**params, "policy": f"guide:{spec}"}, run_dir, root)}


def report(cfg: dict, res: dict) -> tuple[str, dict]:
    tune = res.get("tune")
    md = ["# Study: the guide's parameters as trainable\n", common.scale_line(cfg),
          "\nOuter loop: each (lookahead, gain) drives the training tracks as a guide; the highest mean training "
          "reward is the tuned guide. Then COIL trains with the tuned and with the fixed centre guide "
          "(lookahead 2 m, gain 1) on the same seeds. *Test reward*: mean ± 95 % CI over seeds (the agents) or over "
          "trials (the guides); *p*: two-sided Welch t-test, tuned vs fixed.\n\n"]
    data: dict = {"tune": tune}
    if tune:
        rows = sorted(tune["scores"].items(), key=lambda kv: -kv[1])
        md.append(common.table(["candidate guide", "training-track reward"],
                               [[f"`{s}`" + (" (tuned)" if s == tune["best"] else ""), f"{v:.1f}"]
                                for s, v in rows]) + "\n")
    g_fixed, g_tuned = res.get("eval-guide-fixed"), res.get("eval-guide-tuned")
    agents = {w: [res[f"eval-{w}-s{s}"]["reward"] for s in range(cfg["seeds"]) if f"eval-{w}-s{s}" in res]
              for w in ("fixed", "tuned")}
    first = {w: [res[f"train-{w}-s{s}"].get("first_success_step") for s in range(cfg["seeds"])
                 if f"train-{w}-s{s}" in res] for w in ("fixed", "tuned")}
    p_agents = common.welch_p(agents["tuned"], agents["fixed"])
    p_guides = common.welch_p(g_tuned["rewards"], g_fixed["rewards"]) if g_fixed and g_tuned else float("nan")
    rows = [["fixed guide (`centre`)", common.fmt_ci(g_fixed["rewards"]) if g_fixed else "–", "", ""],
            [f"tuned guide (`{tune['best']}`)" if tune else "tuned guide",
             common.fmt_ci(g_tuned["rewards"]) if g_tuned else "–", "", common.fmt_p(p_guides)],
            ["COIL on the fixed guide", common.fmt_ci(agents["fixed"]),
             common.fmt_steps(first["fixed"], cfg["steps"]) if first["fixed"] else "–", ""],
            ["COIL on the tuned guide", common.fmt_ci(agents["tuned"]),
             common.fmt_steps(first["tuned"], cfg["steps"]) if first["tuned"] else "–", common.fmt_p(p_agents)]]
    md.append(common.table(["driver", "test reward", "first 3-lap episode", "p (tuned vs fixed)"], rows))
    data.update({"guide_fixed": g_fixed and g_fixed["reward"], "guide_tuned": g_tuned and g_tuned["reward"],
                 "coil_fixed": agents["fixed"], "coil_tuned": agents["tuned"], "p_agents": p_agents,
                 "p_guides": p_guides, "first_success_step": first})
    md.append("\n## Verdict\n\n")
    cf, ct = common.mean_ci(agents["fixed"])[0], common.mean_ci(agents["tuned"])[0]
    if tune and g_fixed and g_tuned and cf == cf and ct == ct:
        md.append(f"- The outer loop chose `{tune['best']}`; on the test tracks it scores {g_tuned['reward']:.1f} "
                  f"against the fixed guide's {g_fixed['reward']:.1f} (p = {common.fmt_p(p_guides)}).\n"
                  f"- COIL on the tuned guide: {ct:.1f} vs {cf:.1f} on the fixed one "
                  f"({'significant' if p_agents == p_agents and p_agents < 0.05 else 'not significant'}, "
                  f"p = {common.fmt_p(p_agents)}, {len(agents['tuned'])} seeds).\n")
    else:
        md.append("- Not enough finished runs.\n")
    if cfg["scale"] == "smoke":
        md.append("- Smoke scale: a few hundred steps, it checks the pipeline only.\n")
    return "".join(md), data


def run(scale: str, out, workers: int = 1):
    return common.run_study("trainable-guide", scale, SCALES, plan, report, out, workers)
