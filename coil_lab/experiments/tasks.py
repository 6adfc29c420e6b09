"""One run of a sweep, executed in a worker: demos, BC, a training run, or an evaluation.

``run_task(spec, root)`` does the work in ``root/runs/<id>/`` and writes
``result.json`` there last (atomically): a run with a result is done, a run
without one is redone — a training run resumes from its last checkpoint.
Each result is self-contained (the run's config is in it), so folders from
different machines can be merged and reported together.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from coil_lab.agents.bc import collect_demos, load_demos, save_demos, train_bc
from coil_lab.agents.dagger import train_dagger
from coil_lab.agents.evaluate import (
    EVAL_START_NOISE,  # trials start from seeded, slightly perturbed poses
    evaluate,
)
from coil_lab.agents.modelfile import library_versions
from coil_lab.agents.training import hyperparameters, train_ppo
from coil_lab.experiments.bc_tracks import leave_one_track_out
from coil_lab.experiments.manifest import read_result, write_json

# A sweep's evaluation measures a COIL model's influence (how its steering follows the guide's suggestion,
# about 2.6 ms a step: 2-4 hours over the paper scale's COIL evaluations) on the first trial of each track
# only; agreement and every Table 2 figure come from all of its trials.
SWEEP_INFLUENCE_TRIALS = 1


def environment_versions() -> dict:
    return library_versions()


def run_task(spec: dict, root: str) -> dict:
    run_dir = Path(root) / "runs" / spec["id"]
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json(run_dir / "spec.json", spec)
    kind = spec["kind"]
    if kind == "demos":
        result = _demos(spec["params"], run_dir)
    elif kind == "bc":
        result = _bc(spec, run_dir, Path(root))
    elif kind == "bc-tracks":
        result = _bc_tracks(spec, run_dir, Path(root))
    elif kind == "train":
        result = _train(spec["params"], run_dir)
    elif kind == "eval":
        result = _eval(spec["params"], run_dir, Path(root))
    elif kind == "dagger":
        result = _dagger(spec["params"], run_dir)
    else:
        raise ValueError(f"unknown run kind {kind!r}")
    result = {"kind": kind, "id": spec["id"], "params": spec["params"], **result}
    write_json(run_dir / "result.json", result)
    return result


def _demos(params: dict, run_dir: Path) -> dict:
    demos = collect_demos(guide=params["guide"], tracks=params["tracks"], laps=params["laps"],
                          config={"world": params.get("world", "paper")})
    save_demos(run_dir / "demos.npz", demos)
    return {"pairs": int(len(demos["observations"])), "path": "demos.npz"}


def _bc(spec: dict, run_dir: Path, root: Path) -> dict:
    demos = root / "runs" / spec["depends"][0] / "demos.npz"
    result = train_bc(demos, out=run_dir / "bc")
    return {"mse": float(result.mse_test), "mse_train": float(result.mse_train), "pairs": int(result.pairs),
            "model": "bc.skops"}


def _bc_tracks(spec: dict, run_dir: Path, root: Path) -> dict:
    """Leave-one-track-out BC error; rebuilds the demonstrations when the demos run's file is gone
    (a committed folder leaves it out): the guide's laps are deterministic, so they are the same pairs."""
    params = spec["params"]
    file = root / "runs" / spec["depends"][0] / "demos.npz"
    demos = load_demos(file) if file.exists() else None
    rebuilt = demos is None or "track_index" not in demos  # gone, or written before pairs named their track
    if rebuilt:
        demos = collect_demos(guide=params["guide"], tracks=params["tracks"], laps=params["laps"],
                              config={"world": params.get("world", "paper")})
    tracks = len(np.unique(demos["track_index"]))
    if tracks < 2:  # one training track: nothing to leave out (the report says so)
        return {"folds": [], "mse_mean": None, "mse_pooled": None, "pairs": int(len(demos["actions"])),
                "skipped": f"leave-one-track-out needs 2 training tracks or more, the demonstrations cover {tracks}",
                "demos_rebuilt": rebuilt}
    out = leave_one_track_out(demos)
    return {**out, "demos_rebuilt": rebuilt}


def iteration_rewards(episodes_csv: Path, iteration_steps: int) -> tuple[list[int], list[float]]:
    """The average reward of the episodes that ended in each PPO iteration, against the steps at its end.

    This is the paper's "average episode reward" (its footnote 1: the average
    over all training episodes in the given iteration).
    """
    steps, rewards = [], []
    try:
        with open(episodes_csv, newline="", encoding="utf-8") as fh:
            for row in csv.DictReader(fh):
                step = int(float(row["step"]))
                # A resumed run logs again from its last checkpoint: the rows the killed
                # attempt wrote after that checkpoint are superseded.
                while steps and steps[-1] >= step:
                    steps.pop()
                    rewards.pop()
                steps.append(step)
                rewards.append(float(row["reward"]))
    except FileNotFoundError:
        return [], []
    if not steps:
        return [], []
    it = (np.asarray(steps) - 1) // iteration_steps
    r = np.asarray(rewards)
    ts, means = [], []
    for k in np.unique(it):
        ts.append(int((k + 1) * iteration_steps))
        means.append(float(r[it == k].mean()))
    return ts, means


def first_success_step(episodes_csv: Path) -> int | None:
    """The training step at which the first episode completed all its laps (None if none did)."""
    try:
        with open(episodes_csv, newline="", encoding="utf-8") as fh:
            for row in csv.DictReader(fh):
                if str(row.get("success", "0")).strip() in ("1", "True", "true"):
                    return int(float(row["step"]))
    except (FileNotFoundError, KeyError, ValueError):
        return None
    return None


def _train(params: dict, run_dir: Path) -> dict:
    out = run_dir / "model"
    resume = (run_dir / "model.run" / "checkpoints" / "last.zip").exists()
    overrides = params.get("overrides") or None
    result = train_ppo(
        method=params["method"], guides=params["guides"] or (), steps=params["steps"], seed=params["seed"],
        n_envs=1, preset=params["preset"], out=out, resume=resume, tracks=params["tracks"], eval_tracks=None,
        env_config={"world": params.get("world", "paper")},
        checkpoint_every=params["checkpoint_every"], overrides=overrides, vec="dummy", threads=1, progress=False,
        command=f"python main.py reproduce (run {run_dir.name})")
    if result.interrupted:
        raise RuntimeError(f"training interrupted by {result.interrupted}; it resumes on the next run")
    hp = hyperparameters("ppo", params["preset"], overrides)
    t, r = iteration_rewards(run_dir / "model.run" / "episodes.csv", int(hp["n_steps"]))
    return {"label": params["label"], "seed": params["seed"], "steps": int(result.steps),
            "first_success_step": first_success_step(run_dir / "model.run" / "episodes.csv"),
            "wall_s": float(result.wall_s), "max_avg_reward": max(r) if r else None,
            "best_checkpoint_reward": result.best_reward if math.isfinite(result.best_reward) else None,
            "curve_t": t, "curve_r": r, "model": "model.zip"}


def _dagger(params: dict, run_dir: Path) -> dict:
    r = train_dagger(guide=params["guide"], tracks=params["tracks"], steps=int(params["steps"]),
                     seed=int(params["seed"]), out=run_dir / "dagger", env_config={"world": params.get("world", "paper")},
                     command=f"python main.py reproduce (run {run_dir.name})")
    return {"label": params["label"], "seed": params["seed"], "steps": r.steps, "first_success_step":
            r.first_success_step, "wall_s": r.wall_s, "max_avg_reward": None, "curve_t": [], "curve_r": [],
            "mse": r.mse_test, "iterations": r.iterations, "model": "dagger.skops"}


def _policy_spec(params: dict, root: Path) -> str:
    if params["driver"] == "guide":
        return params["policy"]
    source = root / "runs" / params["from_run"]
    if params["driver"] == "oil":
        return f"bc:{source / 'bc.skops'}"
    if params["driver"] == "dagger":
        return f"bc:{source / 'dagger.skops'}"
    return str(source / "model.zip")


def _eval(params: dict, run_dir: Path, root: Path) -> dict:
    spec = _policy_spec(params, root)
    report = evaluate(spec, tracks=params["tracks"], trials=params["trials"], laps=params["laps"],
                      seed=int(params.get("eval_seed", 1000)), workers=1,
                      config={**EVAL_START_NOISE, "world": params.get("world", "paper")},
                      influence_trials=SWEEP_INFLUENCE_TRIALS)
    write_json(run_dir / "eval.json", report)
    trials = [{"track": r["track"], "trial_seed": r["seed"], "completed": bool(r["success"]),
               "crashed": r["crash"] is not None,
               "lap_times": r["lap_times"], "smoothness": r["smoothness"], "reward": r["reward"]}
              for r in report["records"]]
    return {"driver": params["driver"], "split": params["split"], "seed": params.get("seed"), "policy": spec,
            "trials": trials}


def training_progress(run_dir: Path) -> int:
    """Steps a training run has done so far (from its state file and episode log), 0 if none."""
    if read_result(run_dir) is not None:
        return 10 ** 12
    steps = 0
    state = run_dir / "model.run" / "state.json"
    try:
        steps = int(json.loads(state.read_text(encoding="utf-8")).get("steps", 0))
    except (OSError, json.JSONDecodeError, ValueError):
        pass
    log = run_dir / "model.run" / "episodes.csv"
    try:
        with open(log, "rb") as fh:
            fh.seek(0, 2)
            size = fh.tell()
            fh.seek(max(0, size - 512))
            last = fh.read().decode("utf-8", "ignore").strip().splitlines()[-1]
        steps = max(steps, int(float(last.split(",")[0])))
    except (OSError, IndexError, ValueError):
        pass
    return steps
