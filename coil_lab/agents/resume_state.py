"""The exact-resume file of a training run (``checkpoints/last.resume.pt``): what it holds, writing it atomically,
reading it weights-only, and putting a fresh model where the checkpoint was.

Tensors and JSON text only, so it loads with ``torch.load(weights_only=True)``: the policy and optimizer state,
the model's counters and last observations, the random generators of torch, numpy and Python, each
environment's episode (:class:`~coil_lab.agents.envs.Resumable`) and, off-policy, the replay buffer
(:mod:`coil_lab.agents.offpolicy_state`).
"""

from __future__ import annotations

import errno
import json
import random
import shutil
from collections import deque
from pathlib import Path

import numpy as np

from coil_lab.agents.offpolicy_state import counters_state, replay_state, restore_counters
from coil_lab.fileio import atomic_output


def _tensor(a):
    import torch  # noqa: PLC0415 - heavy: torch; heavy: loaded by training only

    return torch.from_numpy(np.ascontiguousarray(a))


def _torch_parts(model) -> tuple[dict, dict]:
    """The model's optimizers and extra tensors beside ``policy`` (SB3's own save list): PPO and A2C have
    ``policy.optimizer``; SAC ``actor.optimizer``, ``critic.optimizer``, ``ent_coef_optimizer`` and
    ``log_ent_coef``; TD3 and DQN their own."""
    names, variables = model._get_torch_save_params()

    def attr(name):
        obj = model
        for part in name.split("."):
            obj = getattr(obj, part)
        return obj

    return {n: attr(n) for n in names if n != "policy"}, {n: attr(n) for n in (variables or [])}


def torch_save(data, path) -> None:
    """``torch.save(data, path)``, its write failures as :class:`OSError` (torch's zip writer reports a full
    disk as a ``RuntimeError`` such as "unexpected pos 704 vs 598"), so callers say it in one line."""
    import torch  # noqa: PLC0415 - heavy: torch; heavy: loaded by training only

    try:
        torch.save(data, path)
    except RuntimeError as exc:
        try:
            full = shutil.disk_usage(Path(path).parent).free < 2**20
        except OSError:
            full = False
        detail = " ".join(str(exc).split())[:120]
        if full:
            raise OSError(errno.ENOSPC, f"No space left on device (torch: {detail})", str(path)) from None
        raise OSError(errno.EIO, f"torch could not write the file ({detail})", str(path)) from None


def save_resume_state(path: Path, model, extra: dict, best_policy: dict | None) -> None:
    """Everything an exact resume needs, as one file (tensors and JSON text only: it loads weights-only).

    The policy and optimizer state, the model's counters and last observations, the episode-info buffer,
    the random generators of torch, numpy and Python, and each environment's current episode
    (:class:`~coil_lab.agents.envs.Resumable`); ``extra`` (steps, wall time, the run's and the callback's
    state) and the best checkpoint's weights.
    """
    import torch  # noqa: PLC0415 - heavy: torch; heavy: loaded by training only

    mt = np.random.get_state()
    optimizers, variables = _torch_parts(model)
    replay = replay_state(model)
    data = {
        "format": "coil-lab-resume", "version": 1,
        "policy": model.policy.state_dict(),
        "optimizers": {n: o.state_dict() for n, o in optimizers.items()},
        "variables": {n: v.detach().clone() for n, v in variables.items()},
        "best_policy": best_policy or {},
        "torch_rng": torch.get_rng_state(),
        "numpy_rng_keys": _tensor(np.asarray(mt[1], dtype=np.uint32).view(np.int32)),
        "last_obs": _tensor(np.asarray(model._last_obs)),
        "last_episode_starts": _tensor(np.asarray(model._last_episode_starts, dtype=np.bool_)),
        "json": json.dumps({
            "num_timesteps": int(model.num_timesteps), "n_updates": int(getattr(model, "_n_updates", 0)),
            "episode_num": int(getattr(model, "_episode_num", 0)),
            "progress_remaining": float(model._current_progress_remaining),
            "numpy_rng": [mt[0], int(mt[2]), int(mt[3]), float(mt[4])],
            "python_rng": random.getstate(),
            "ep_info_buffer": [dict(e) for e in (model.ep_info_buffer or [])],
            "ep_success_buffer": [bool(e) for e in (model.ep_success_buffer or [])],
            "envs": model.get_env().env_method("resume_state"),
            "off_policy": counters_state(model),
            "replay_buffer": replay[1] if replay else None,
            **extra,
        }, default=_json_default),
    }
    if replay:
        data["replay_buffer"] = replay[0]
    with atomic_output(path) as tmp:
        torch_save(data, tmp)


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def load_resume_state(path: Path) -> dict:
    """A resume file's tensors and its JSON part (``meta``), loaded weights-only; a one-line ``ValueError`` when it
    cannot be read or is not a COIL Lab resume file."""
    import torch  # noqa: PLC0415 - heavy: torch; heavy: loaded by training only

    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - a damaged file is reported in one line
        raise ValueError(f"--resume: cannot read {path} ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict) or data.get("format") != "coil-lab-resume":
        raise ValueError(f"--resume: {path} is not a COIL Lab resume file")
    data["meta"] = json.loads(data.pop("json"))
    return data


def restore_resume_state(model, data: dict) -> bool:
    """Put a fresh model (built with the run's settings on fresh environments) where the checkpoint was.

    Returns True when every environment's episode was rebuilt exactly (its replayed observation equals
    the saved one); False when one was not, and then the environments start new episodes instead.
    """
    import torch  # noqa: PLC0415 - heavy: torch; heavy: loaded by training only

    meta = data["meta"]
    model.policy.load_state_dict(data["policy"])
    optimizers, variables = _torch_parts(model)
    saved = data.get("optimizers") or {"policy.optimizer": data.get("optimizer")}  # older files: PPO's one
    for name, optimizer in optimizers.items():
        if saved.get(name) is not None:
            optimizer.load_state_dict(saved[name])
    with torch.no_grad():
        for name, variable in variables.items():
            if name in (data.get("variables") or {}):
                variable.copy_(data["variables"][name])
    model.num_timesteps = int(meta["num_timesteps"])
    model._n_updates = int(meta["n_updates"])
    model._episode_num = int(meta["episode_num"])
    model._current_progress_remaining = float(meta["progress_remaining"])
    model.ep_info_buffer = deque(meta["ep_info_buffer"], maxlen=model._stats_window_size)
    model.ep_success_buffer = deque(meta["ep_success_buffer"], maxlen=model._stats_window_size)
    last_obs = data["last_obs"].numpy()
    vec = model.get_env()
    exact = True
    try:
        obs = [vec.env_method("restore", state, indices=[i])[0] for i, state in enumerate(meta["envs"])]
        exact = len(obs) == vec.num_envs and np.array_equal(np.stack(obs).reshape(last_obs.shape), last_obs)
    except RuntimeError:
        exact = False
    if exact:
        model._last_obs = last_obs
        model._last_episode_starts = data["last_episode_starts"].numpy()
    else:
        model._last_obs = None  # SB3 resets the environments when learning starts
    torch.set_rng_state(data["torch_rng"])
    name, pos, has_gauss, cached = meta["numpy_rng"]
    np.random.set_state((name, data["numpy_rng_keys"].numpy().view(np.uint32), pos, has_gauss, cached))
    version, internal, gauss = meta["python_rng"]
    random.setstate((version, tuple(internal), gauss))
    restore_counters(model, meta.get("off_policy"))
    return exact
