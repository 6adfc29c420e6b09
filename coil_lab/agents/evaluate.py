"""Evaluation: ``evaluate(policy_spec, tracks, trials, laps, seed, workers)`` — the API behind ``python main.py eval``.

Each trial drives one episode of ``laps`` laps on one track with a driver
loaded by :func:`~coil_lab.agents.loading.load_policy`, through the one
rollout loop (:mod:`coil_lab.agents.rollout`). Trials are seeded: trial k of
track i gets ``derive_seed(seed, "trial", i, k)`` (:mod:`coil_lab.seeding`)
for the environment's reset (its start noise), and the driver is seeded from
it (a noisy guide's noise; with ``deterministic=False``, a model's sampling:
torch's generator is seeded per trial). Trials run in ``workers`` processes
and the result does not depend on ``workers``.

Start noise: the simulator is deterministic, so a deterministic driver (a
guide, BC, a model's mean action) from a fixed start drives every trial of a
track identically. So that trials differ as the reproduction's do, each trial
starts from a seeded, slightly perturbed pose (:data:`EVAL_START_NOISE`)
unless ``start_noise=False`` or the config sets its own; the result says
which (``start_noise``), and ``identical_trials`` is True when the trials of
a track cannot differ (a deterministic driver from a fixed start).

Per track and overall (the paper's Table 2): completion rate (3 laps without
crash or time-out), crash rate, lap time (mean ± std over completed laps),
smoothness (mean |r_Ω3| over the trial's steps, then mean ± std over
trials), episode reward (mean ± std over trials). And ``listening``, two
separate figures on straights and in corners: ``listening.agreement``, how
closely the driver's steering matches its guide's suggestion (a COIL model's
own guides, else the centre guide; the share of steps within 2°,
:mod:`coil_lab.agents.listening`), and ``listening.influence``, how much its
steering depends on the suggestion (degrees per degree, and the change when
the suggestion is replaced by 0; :mod:`coil_lab.agents.influence`) — not
applicable, in words, for a driver that has no guide input.

``guide_input`` (``eval --guide-input``): what a COIL model's guide inputs
hold during the trials — the real suggestion, or a replacement
(:mod:`coil_lab.agents.guide_input`): the ablation that asks whether the
model uses its guide.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing as mp
import os
from pathlib import Path

import numpy as np

from coil_lab.agents import influence, listening
from coil_lab.agents.envs import exit_with_parent, safe_start_method
from coil_lab.agents.guide_input import parse_guide_input
from coil_lab.agents.influence import has_guide_input
from coil_lab.agents.listening import EpisodeListener, guide_specs_of
from coil_lab.agents.loading import load_policy
from coil_lab.agents.modelfile import check_world, find_model, trained_config
from coil_lab.agents.rollout import Rollout
from coil_lab.env import ConeTrackEnv, EnvConfig
from coil_lab.seeding import derive_seed
from coil_lab.tracks import resolve_tracks

# Evaluation trials start from slightly perturbed poses so that the paper's 10 trials per track differ.
EVAL_START_NOISE = {"start_noise_m": 0.3, "start_noise_deg": 4.0}

# Loaded drivers, one per (spec, deterministic, the files' size and mtime): a retrained model at the same
# path is loaded afresh. Module-level so that forked worker processes inherit what the parent loaded.
_DRIVERS: dict = {}


def _files_of(spec: str) -> tuple:
    """(path, size, mtime_ns) of the model file a spec names and of its metadata; () for a guide."""
    text = str(spec).strip()
    if text.startswith("guide:"):
        return ()
    for prefix in ("bc:", "model:"):
        if text.startswith(prefix):
            text = text[len(prefix):]
    try:
        file = find_model(text)
    except Exception:  # noqa: BLE001 - load_policy reports a bad spec itself
        return ()
    out = []
    for f in (Path(file), Path(file).with_suffix(".json")):
        try:
            st = f.stat()
            out.append((str(f.resolve()), st.st_size, st.st_mtime_ns))
        except OSError:
            pass
    return tuple(out)


def _driver(spec: str, deterministic: bool):
    key = (spec, deterministic, _files_of(spec))
    if key not in _DRIVERS:
        for stale in [k for k in _DRIVERS if k[:2] == key[:2]]:
            del _DRIVERS[stale]
        _DRIVERS[key] = load_policy(spec, deterministic=deterministic)
    return _DRIVERS[key]


def trial_seed(seed: int, track_index: int, trial: int) -> int:
    """Trial ``trial`` of track ``track_index``'s seed (:func:`coil_lab.seeding.derive_seed`)."""
    return derive_seed(int(seed), "trial", int(track_index), int(trial))


def run_trial(task: tuple) -> dict:
    """One trial: ``(spec, track, track_index, trial, seed, laps, config_dict, deterministic[, guide_input
    [, measure_influence]])`` → its record."""
    spec, track, ti, trial, seed, laps, config, deterministic = task[:8]
    guide_input = task[8] if len(task) > 8 else "real"
    measure_influence = bool(task[9]) if len(task) > 9 else True
    cfg = EnvConfig.coerce(config)
    cfg = dataclasses.replace(cfg, laps=int(laps))
    env = ConeTrackEnv(tracks=[track], config=cfg)
    driver = _driver(spec, deterministic)
    s = trial_seed(seed, ti, trial)
    _set_guide_input(driver, guide_input, s)
    if not deterministic:  # a model's sampling draws from torch's global generator: seed it per trial
        import torch  # noqa: PLC0415 - heavy: torch

        torch.manual_seed(derive_seed(s, "sampling"))
    smooth = [0.0]
    listener = EpisodeListener(env.tracks[0], guide_specs_of(driver), seed=s,  # agents.listening
                               driver=driver if measure_influence else None)

    def on_step(obs, action, reward, info):
        smooth[0] += abs(info["reward_terms"]["omega3"])
        listener.on_step(obs, action, reward, info)

    run = Rollout(env, driver, on_step=on_step)
    listener.start(*run.reset(seed=s, options={"track": env.tracks[0].name}))
    try:
        ep = run.run()
    finally:
        _set_guide_input(driver, "real", s)  # the cached driver drives the next trial with its real input
    info, steps = ep.info, ep.steps
    return {"track": env.tracks[0].name, "trial": trial, "seed": s, "success": bool(info["is_success"]),
            "crash": info["crash"], "truncated": bool(ep.truncated), "laps": int(info["laps"]),
            "lap_times": [round(t, 4) for t in info["lap_times"]], "reward": float(ep.reward),
            "smoothness": smooth[0] / max(steps, 1), "steps": steps, "time": float(info["time"]),
            "guide_input": guide_input, "listening": listener.report()}


def _set_guide_input(driver, spec: str, trial_seed_: int) -> None:
    """Give a model's guide inputs ``spec`` (agents.guide_input), seeded from the trial; "real" = unchanged."""
    if not hasattr(driver, "guide_input"):
        return
    if spec == "real":
        driver.guide_input = None
        return

    g = parse_guide_input(spec)
    g.seed(derive_seed(trial_seed_, "guide-input"))
    driver.guide_input = g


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
        "listening": _listening([r.get("listening") for r in records]),
    }


def _listening(reports):
    """The trials' listening figures merged: ``{"agreement", "influence"}`` (each None where they do not merge)."""
    reports = [r for r in reports if r]

    def merged(fn, key):
        try:
            return fn([r.get(key) for r in reports])
        except ValueError:  # trials that listened to different guides
            return None

    return {"agreement": merged(listening.merge, "agreement"), "influence": merged(influence.merge, "influence")}


def _init_worker() -> None:
    exit_with_parent()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        import torch  # noqa: PLC0415 - optional: may be missing

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass


def evaluate(policy_spec: str, tracks="test", trials: int = 10, laps: int = 3, seed: int = 0, workers: int = 1,
             config=None, deterministic: bool = True, start_noise: bool = True, guide_input: str = "real",
             influence_trials: int | None = None) -> dict:
    """Drive ``trials`` seeded episodes of ``laps`` laps on each track; per-track and overall statistics.

    ``policy_spec``: anything :func:`~coil_lab.agents.loading.load_policy` takes.
    ``tracks``: a track spec (``"test"``, names, paths). ``workers``: processes
    (1 = in this process). ``config``: an environment config (dict or
    :class:`~coil_lab.env.EnvConfig`). ``start_noise``: with more than one
    trial and a config without start noise of its own, trials start from
    seeded perturbed poses (:data:`EVAL_START_NOISE`); False keeps the
    config's start. ``guide_input``: one of :mod:`coil_lab.agents.guide_input`'s
    replacements (``"real"``, ``"zero"``, ``"flip"``, ``"noise:5"``, ``"random"``,
    ``"offset:20"``), for a model with guide inputs only. ``influence_trials``:
    measure a COIL model's influence (:mod:`coil_lab.agents.influence`, about
    2.6 ms a step) on the first that many trials of each track only (None:
    every trial; 0: none) — its result says which (``influence_trials``).
    A model file drives in its own world unless ``config`` names one; a model
    asked to drive in another world is refused (the message names both).
    Returns ``{"policy", "tracks", "trials", "laps", "seed", "world", "paper_clock", "start_noise", "identical_trials",
    "per_track": {name: summary}, "overall": summary, "records": [...]}``. Raises ``ValueError``
    for a bad spec before starting any worker.
    """
    if trials < 1 or laps < 1:
        raise ValueError(f"trials and laps must be >= 1 (got trials={trials}, laps={laps})")
    driver = _driver(policy_spec, deterministic)  # fail here, clearly, on a bad spec
    guide_input = _check_guide_input(driver, policy_spec, guide_input)
    paths = resolve_tracks(tracks)
    names = [t.name for t in paths]
    cfg = config.to_dict() if hasattr(config, "to_dict") else dict(config or {})
    meta = getattr(driver, "meta", None)
    trained = trained_config(meta, f"model {policy_spec}") if isinstance(meta, dict) else None
    if "world" not in cfg and trained is not None:
        cfg = {"world": trained.world, **cfg}  # no world asked for: a model drives in the world it was trained in
    env_cfg = EnvConfig.from_dict(cfg)
    if isinstance(meta, dict):
        check_world(meta, env_cfg, what=f"model {policy_spec}")
    noise = {"start_noise_m": env_cfg.start_noise_m, "start_noise_deg": env_cfg.start_noise_deg}
    if start_noise and trials > 1 and not any(noise.values()):
        cfg = {**cfg, **EVAL_START_NOISE}
        noise = dict(EVAL_START_NOISE)
    random_driver = (not deterministic) or _is_random(driver) or guide_input.split(":")[0] in ("noise", "random")
    identical = trials > 1 and not any(noise.values()) and not random_driver
    if influence_trials is not None and int(influence_trials) < 0:
        raise ValueError(f"influence_trials must be >= 0 or None (got {influence_trials})")
    measured = trials if influence_trials is None else min(trials, int(influence_trials))
    tasks = [(policy_spec, paths[i], i, k, seed, laps, cfg, deterministic, guide_input, k < measured)
             for i in range(len(paths)) for k in range(trials)]
    if workers <= 1 or len(tasks) == 1:
        records = [run_trial(t) for t in tasks]
    else:
        ctx = mp.get_context(safe_start_method())  # never plain fork: this process may run threads
        with ctx.Pool(min(workers, len(tasks)), initializer=_init_worker) as pool:
            records = pool.map(run_trial, tasks, chunksize=1)
    names = track_labels(names)  # two tracks of one name are two rows, not one merged row
    for task, record in zip(tasks, records, strict=True):
        record["track"] = names[task[2]]
    per_track = {name: summarise([r for r, t in zip(records, tasks, strict=True) if t[2] == i])
                 for i, name in enumerate(names)}
    return {"policy": policy_spec, "tracks": names, "trials": trials, "laps": laps, "seed": seed,
            "world": env_cfg.world, "paper_clock": env_cfg.sim.paper_clock, "deterministic": deterministic,
            "start_noise": noise, "identical_trials": identical, "guide_input": guide_input,
            "influence_trials": measured,
            "per_track": per_track, "overall": summarise(records), "records": records}


def track_labels(names: list[str]) -> list[str]:
    """One label per track: its name, and ``name#2``, ``name#3``... for later tracks of a name already used."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}#{seen[name]}")
    return out


def _check_guide_input(driver, spec: str, guide_input: str) -> str:
    """The canonical guide-input spec; a one-line ValueError for a bad one or a driver without guide inputs."""
    g = parse_guide_input(guide_input)
    if g.kind != "real" and not has_guide_input(driver):
        raise ValueError(f"--guide-input {g.spec}: {spec} has no guide input to replace "
                         "(only a COIL model's network reads guide suggestions)")
    return g.spec


def _is_random(driver) -> bool:
    """Whether a driver draws random numbers (it has a ``seed`` method: noisy and random guides, models' guides)."""
    if hasattr(driver, "guides"):
        return any(_is_random(g) for g in driver.guides)
    return hasattr(driver, "seed") and not hasattr(driver, "model")
