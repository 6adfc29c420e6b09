"""Evaluation: ``evaluate(policy_spec, tracks, trials, laps, seed, workers)`` — the API behind ``python main.py eval``.

Each trial drives one episode of ``laps`` laps on one track with a driver
loaded by :func:`~coil_lab.agents.loading.load_policy`. Trials are seeded
(trial k of track i gets ``seed·100003 + 1000·i + k`` for the environment and
for any noisy guide) and run in ``workers`` processes; the result does not
depend on ``workers``. The simulator is deterministic, so a deterministic
driver (a guide, BC, a model's mean action) drives every trial of a track
identically — their spread is 0; noisy guides and ``deterministic=False``
models differ from trial to trial.

Per track and overall (the paper's Table 2): completion rate (3 laps without
crash or time-out), crash rate, lap time (mean ± std over completed laps),
smoothness (mean |r_Ω3| over the trial's steps, then mean ± std over
trials), episode reward (mean ± std over trials).
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os

import numpy as np

_DRIVERS: dict = {}


def _driver(spec: str, deterministic: bool):
    key = (spec, deterministic)
    if key not in _DRIVERS:
        from coil_lab.agents.loading import load_policy

        _DRIVERS[key] = load_policy(spec, deterministic=deterministic)
    return _DRIVERS[key]


def trial_seed(seed: int, track_index: int, trial: int) -> int:
    return int(seed) * 100003 + 1000 * int(track_index) + int(trial)


def run_trial(task: tuple) -> dict:
    """One trial: ``(spec, track, track_index, trial, seed, laps, config_dict, deterministic)`` → its record."""
    import dataclasses

    from coil_lab.env import ConeTrackEnv, EnvConfig

    spec, track, ti, trial, seed, laps, config, deterministic = task
    cfg = EnvConfig.from_dict(config) if config else EnvConfig()
    cfg = dataclasses.replace(cfg, laps=int(laps))
    env = ConeTrackEnv(tracks=[track], config=cfg)
    driver = _driver(spec, deterministic)
    s = trial_seed(seed, ti, trial)
    if hasattr(driver, "seed"):
        driver.seed(s)
    driver.reset()
    obs, info = env.reset(seed=s, options={"track": env.tracks[0].name})
    total, smooth, steps = 0.0, 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step([driver.act(obs, info)])
        total += reward
        smooth += abs(info["reward_terms"]["omega3"])
        steps += 1
        if terminated or truncated:
            break
    return {"track": env.tracks[0].name, "trial": trial, "seed": s, "success": bool(info["is_success"]),
            "crash": info["crash"], "truncated": bool(truncated), "laps": int(info["laps"]),
            "lap_times": [round(t, 4) for t in info["lap_times"]], "reward": float(total),
            "smoothness": smooth / max(steps, 1), "steps": steps, "time": float(info["time"])}


def _stat(values) -> dict:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if not len(v):
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(v.mean()), "std": float(v.std()), "n": int(len(v))}


def summarise(records: list[dict]) -> dict:
    n = len(records)
    return {
        "trials": n,
        "completion_rate": sum(r["success"] for r in records) / n if n else None,
        "crash_rate": sum(r["crash"] is not None for r in records) / n if n else None,
        "lap_time": _stat([t for r in records for t in r["lap_times"]]),
        "smoothness": _stat([r["smoothness"] for r in records]),
        "reward": _stat([r["reward"] for r in records]),
        "laps": _stat([r["laps"] for r in records]),
    }


def _init_worker() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass


def evaluate(policy_spec: str, tracks="test", trials: int = 10, laps: int = 3, seed: int = 0, workers: int = 1,
             config=None, deterministic: bool = True) -> dict:
    """Drive ``trials`` seeded episodes of ``laps`` laps on each track; per-track and overall statistics.

    ``policy_spec``: anything :func:`~coil_lab.agents.loading.load_policy` takes.
    ``tracks``: a track spec (``"test"``, names, paths). ``workers``: processes
    (1 = in this process). ``config``: an environment config dict.
    Returns ``{"policy", "tracks", "trials", "laps", "seed", "per_track": {name: summary},
    "overall": summary, "records": [...]}``. Raises ``ValueError`` for a bad spec
    before starting any worker.
    """
    from coil_lab.tracks import resolve_tracks

    if trials < 1 or laps < 1:
        raise ValueError(f"trials and laps must be >= 1 (got trials={trials}, laps={laps})")
    _driver(policy_spec, deterministic)  # fail here, clearly, on a bad spec
    names = [t.name for t in resolve_tracks(tracks)]
    paths = resolve_tracks(tracks)
    cfg = config.to_dict() if hasattr(config, "to_dict") else config
    tasks = [(policy_spec, paths[i], i, k, seed, laps, cfg, deterministic)
             for i in range(len(paths)) for k in range(trials)]
    if workers <= 1 or len(tasks) == 1:
        records = [run_trial(t) for t in tasks]
    else:
        ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
        with ctx.Pool(min(workers, len(tasks)), initializer=_init_worker) as pool:
            records = pool.map(run_trial, tasks, chunksize=1)
    per_track = {name: summarise([r for r in records if r["track"] == name]) for name in dict.fromkeys(names)}
    return {"policy": policy_spec, "tracks": names, "trials": trials, "laps": laps, "seed": seed,
            "deterministic": deterministic, "per_track": per_track, "overall": summarise(records),
            "records": records}
