"""The reproduction's numbers from a results folder: the runs' results gathered, Tables 1 and 2, the
learning curves, the steps to the first 3-lap episode. :mod:`coil_lab.experiments.report` writes them.

``collect(root)`` gathers every finished run's ``result.json`` under
``root/runs/`` (runs from several machines can be merged by copying their
folders there), with the runs the manifest planned.

Run results (written by :mod:`coil_lab.experiments.tasks`):

* train: ``{"kind": "train", "label": "rl"|"coil", "seed", "steps", "max_avg_reward",
  "curve_t": [...], "curve_r": [...]}`` — the average episode reward of each
  PPO iteration (paper footnote 1) against the steps at its end.
* eval: ``{"kind": "eval", "driver": "guide"|"oil"|"rl"|"coil", "split": "test"|"train",
  "seed", "trials": [{"track", "completed", "crashed", "lap_times", "smoothness", "reward"}, ...]}``.
* bc: ``{"kind": "bc", "mse", "pairs"}`` — a random split of the pairs.
* bc-tracks: ``{"kind": "bc-tracks", "folds": [{"track", "pairs", "mse", "mse_zero"}], "mse_mean",
  "mse_pooled", "pairs"}`` — leave-one-track-out (:mod:`coil_lab.experiments.bc_tracks`).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from coil_lab.env.worlds import WORLDS
from coil_lab.experiments.manifest import check_result_file, read_json_file
from coil_lab.experiments.schema import eval_problem, manifest_problem
from coil_lab.experiments.stats import Summary, paired_greater, summarise, welch_greater

DRIVERS = ("guide", "oil", "rl", "coil", "bc-ppo", "jsrl", "residual", "dagger")  # reproduce --methods adds the last 4
DRIVER_NAMES = {"guide": "Guide policy", "oil": "OIL (BC)", "rl": "RL (PPO)", "coil": "COIL",
                "bc-ppo": "BC-initialised PPO", "jsrl": "Jump-start RL", "residual": "Residual RL",
                "dagger": "DAgger (RF)"}


def collect(root: str | Path) -> dict:
    """All finished runs of a results folder, grouped for the report.

    Every file read is data from elsewhere (:mod:`coil_lab.experiments.schema`): a ``result.json`` that fails
    its check leaves its run out, with the reason, in ``left_out`` (run id -> ``"field: reason"``); an
    ``eval.json`` that fails leaves its trial seeds unused, said in ``notes``; a ``manifest.json`` that fails
    is a one-line ``ValueError`` naming the file, the field and the reason (without it neither the settings nor
    the plan are known). ``plan`` (from the manifest) gives, per table, the runs it was to hold:
    ``{"training": {label: [ids]}, "eval": {split: {driver: [ids]}}}``.
    """
    root = Path(root)
    out: dict = {"training": {"rl": [], "coil": []}, "eval": {}, "bc": None, "bc_tracks": None, "demos": None,
                 "left_out": {}, "notes": []}
    manifest = root / "manifest.json"
    if manifest.exists():
        try:
            blob = read_json_file(manifest, "manifest")
        except (OSError, ValueError) as exc:
            raise ValueError(f"{manifest}: unreadable manifest ({exc})") from None
        problem = manifest_problem(blob, sweep=True)
        if problem:
            raise ValueError(f"{manifest}: invalid manifest ({problem}); the report needs its settings and plan")
        out["config"] = blob.get("config", {})
        runs = blob.get("runs", [])
        out["planned"] = sorted(r["id"] for r in runs)
        out["plan"] = _plan_by_table(runs)
    out["finished"] = []
    for run_dir in sorted((root / "runs").glob("*")):
        if not run_dir.is_dir():
            continue
        result, problem = check_result_file(run_dir)
        if result is not None and result.get("id", run_dir.name) != run_dir.name:
            result, problem = None, (f"id: {result['id'][:60]!r} is another run's result (this folder is "
                                     f"{run_dir.name!r})")
        if problem:
            out["left_out"][run_dir.name] = problem
        if result is None:
            continue
        out["finished"].append(run_dir.name)
        kind = result.get("kind")
        if kind in ("train", "dagger"):
            result.setdefault("id", run_dir.name)  # results written before they carried their id
            out["training"].setdefault(result["label"], []).append(result)
        elif kind == "eval":
            _backfill_trial_seeds(result, run_dir, out["notes"])
            split = out["eval"].setdefault(result["split"], {})
            split.setdefault(result["driver"], []).extend(
                dict(t, seed=result.get("seed"), run=run_dir.name) for t in result["trials"])
        elif kind == "bc":
            out["bc"] = result
        elif kind == "bc-tracks":
            out["bc_tracks"] = result
        elif kind == "demos":
            out["demos"] = result
    for runs in out["training"].values():
        runs.sort(key=lambda r: r.get("seed", 0))
    return out


def _plan_by_table(runs: list[dict]) -> dict:
    """The planned runs of each table: training runs by label, evaluations by split and driver."""
    plan: dict = {"training": {}, "eval": {}}
    for r in runs:
        params = r.get("params", {})
        if r.get("kind") in ("train", "dagger") and isinstance(params.get("label"), str):
            plan["training"].setdefault(params["label"], []).append(r["id"])
        elif r.get("kind") == "eval" and isinstance(params.get("driver"), str) and isinstance(params.get("split"), str):
            plan["eval"].setdefault(params["split"], {}).setdefault(params["driver"], []).append(r["id"])
    return plan


def _backfill_trial_seeds(result: dict, run_dir: Path, notes: list | None = None) -> None:
    """Results written before trials carried their seed: take it from the run's eval.json (same order)."""
    trials = result.get("trials", [])
    if not trials or all("trial_seed" in t for t in trials):
        return
    try:
        blob = read_json_file(run_dir / "eval.json", "eval.json")
    except FileNotFoundError:
        return
    except (OSError, ValueError) as exc:
        blob, problem = None, str(exc)
    else:
        problem = eval_problem(blob)
    if problem:
        if notes is not None:
            notes.append(f"{run_dir.name}/eval.json: {problem}; its trials' seeds are not used (no paired test)")
        return
    records = blob["records"]
    if len(records) == len(trials) and all(r.get("track") == t.get("track") for r, t in zip(records, trials, strict=False)):
        for r, t in zip(records, trials, strict=False):
            t["trial_seed"] = r.get("seed")


def left_out_of(data: dict, label: str) -> tuple[int, list[str]]:
    """Table 1's row ``label`` against the plan: (the seeds planned, why each planned or extra run is not
    one of the row's values). Empty when there is no plan or the row holds exactly the planned runs."""
    planned = (data.get("plan") or {}).get("training", {}).get(label)
    if planned is None:
        return 0, []
    used = {r.get("id") for r in data["training"].get(label, [])
            if r.get("max_avg_reward") is not None}
    reasons = [f"{rid} ({_why_missing(data, rid)})" for rid in planned if rid not in used]
    reasons += [f"{rid} (not in the plan, included)" for rid in sorted(used - set(planned)) if rid]
    return len(planned), reasons


def eval_left_out_of(data: dict, split: str, driver: str) -> tuple[int, list[str]]:
    """Table 2's row ``driver`` on ``split`` against the plan: (the evaluations planned, why each planned or
    extra one is not in the row)."""
    planned = (data.get("plan") or {}).get("eval", {}).get(split, {}).get(driver)
    if planned is None:
        return 0, []
    used = {t.get("run") for t in data["eval"].get(split, {}).get(driver, [])}
    reasons = [f"{rid} ({_why_missing(data, rid)})" for rid in planned if rid not in used]
    reasons += [f"{rid} (not in the plan, included)" for rid in sorted(used - set(planned)) if rid]
    return len(planned), reasons


def _why_missing(data: dict, run_id: str) -> str:
    if run_id in data.get("left_out", {}):
        return f"invalid result.json: {data['left_out'][run_id]}"
    if run_id in data.get("finished", []):
        return "no max_avg_reward: no training episode ended"
    return "not finished"


def table1(data: dict) -> dict:
    rl = [r["max_avg_reward"] for r in data["training"].get("rl", [])]
    coil = [r["max_avg_reward"] for r in data["training"].get("coil", [])]
    return {"rl": summarise(rl), "coil": summarise(coil), "p": welch_greater(coil, rl),
            "rl_values": rl, "coil_values": coil}


def driver_metrics(trials: list[dict]) -> dict[str, Summary]:
    lap_times = [t for trial in trials for t in trial.get("lap_times", [])]
    return {
        "lap_time": summarise(lap_times),
        "smoothness": summarise([t.get("smoothness") for t in trials]),
        "reward": summarise([t.get("reward") for t in trials]),
        "crash_rate": summarise([1.0 if t.get("crashed") else 0.0 for t in trials]),
        "completion": summarise([1.0 if t.get("completed") else 0.0 for t in trials]),
    }


def table2(data: dict, split: str = "test") -> dict:
    trials = data["eval"].get(split, {})
    rows = {d: driver_metrics(trials[d]) for d in DRIVERS if trials.get(d)}
    p, test = coil_vs_rl(trials.get("coil", []), trials.get("rl", []))
    return {"rows": rows, "p_reward": p, "test": test, "trials": trials}


def coil_vs_rl(coil: list[dict], rl: list[dict]) -> tuple[float, str]:
    """One-sided test that COIL's per-trial reward is higher than RL's: (p, the test's name).

    When every trial of one has a twin in the other — same model seed, track
    and trial seed, so the same start pose — the test is paired (track
    differences cancel); otherwise it is Welch's.
    """
    def key(t):
        return (t.get("seed"), t.get("track"), t.get("trial_seed"))

    rl_by_key = {key(t): t["reward"] for t in rl}
    paired = bool(coil) and len(coil) == len(rl) and all(t.get("trial_seed") is not None for t in coil) \
        and all(key(t) in rl_by_key for t in coil)
    if paired:
        return paired_greater([t["reward"] for t in coil], [rl_by_key[key(t)] for t in coil]), \
            f"paired t-test over {len(coil)} same-start trials"
    return welch_greater([t["reward"] for t in coil], [t["reward"] for t in rl]), "Welch test"


def learning_curves(data: dict, window: int | None, points: int = 50) -> dict:
    """Per method: a common step grid, the mean and std over seeds of the average episode reward."""
    out = {}
    runs_all = [r for runs in data["training"].values() for r in runs if r.get("curve_t")]
    if not runs_all:
        return out
    horizon = min(max(r["curve_t"]) for r in runs_all)
    if window:
        horizon = min(horizon, window)
    start = min(max(min(r["curve_t"]) for r in runs_all), horizon)
    grid = np.linspace(start, horizon, points)
    for label, runs in data["training"].items():
        ys = []
        for r in runs:
            t = np.asarray(r.get("curve_t", []), float)
            y = np.asarray(r.get("curve_r", []), float)
            if len(t) == 0:
                continue
            ys.append(np.interp(grid, t, y, left=np.nan))
        if ys:
            stack = np.vstack(ys)

            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # steps no seed has reached: nan
                mean = np.nanmean(stack, axis=0)
                std = np.nanstd(stack, axis=0)
            out[label] = {"t": grid, "mean": mean, "std": std, "runs": stack}
    return out


def early_areas(data: dict, window: int | None) -> dict[str, list[float]]:
    """Per method and seed, the mean of the learning curve over the early window (how fast it learns)."""
    curves = learning_curves(data, window)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a run with no episode in the window: nan, not a warning
        return {label: [float(np.nanmean(run)) for run in c["runs"]] for label, c in curves.items()}


def first_success(data: dict) -> dict:
    """Per method: the training step of each seed's first episode that completed every lap (None: never)."""
    return {label: [r.get("first_success_step") for r in runs] for label, runs in data["training"].items()}


def paper_clock(cfg: dict) -> float:
    """The paper's seconds per simulated second in the sweep's world (0.5 in the paper world)."""
    # a sweep recorded before worlds were named ran in the classic world
    world = WORLDS.get(cfg.get("world", "classic")) if isinstance(cfg, dict) else None
    return world.sim.paper_clock if world is not None else 1.0

