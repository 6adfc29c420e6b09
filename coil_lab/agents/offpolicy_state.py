"""What an off-policy run (SAC, TD3, DQN) needs beyond PPO's for an exact resume.

Its replay buffer (every stored transition, the write position, whether it wrapped), DQN's step counter
and exploration rate, and the action space's own generator (SB3 samples random actions from it: SAC and
TD3 before ``learning_starts``, DQN for every exploring step). They go into ``last.resume.pt`` beside the
rest (:func:`coil_lab.agents.training.save_resume_state`) as tensors and JSON, so the file still loads
weights-only. A resumed off-policy run then gives the numbers of an uninterrupted one, as PPO's does.
"""

from __future__ import annotations

import numpy as np

#: The replay buffer's arrays, first axis the buffer's slots (SB3's ``ReplayBuffer``; ``next_observations``
#: is None with ``optimize_memory_usage``).
REPLAY_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
#: The off-policy counters SB3 keeps on the model (DQN's; SAC and TD3 have none beyond the common ones).
COUNTERS = ("_n_calls", "exploration_rate")


def replay_state(model) -> tuple[dict, dict] | None:
    """``(tensors, meta)`` of ``model``'s replay buffer (only its filled slots), or None when it has none."""
    import torch  # noqa: PLC0415 - heavy: torch

    buf = getattr(model, "replay_buffer", None)
    if buf is None:
        return None
    filled = buf.buffer_size if buf.full else buf.pos
    tensors = {name: torch.from_numpy(np.ascontiguousarray(getattr(buf, name)[:filled]))
               for name in REPLAY_FIELDS if getattr(buf, name, None) is not None}
    meta = {"pos": int(buf.pos), "full": bool(buf.full), "buffer_size": int(buf.buffer_size),
            "n_envs": int(buf.n_envs)}
    return tensors, meta


def restore_replay(model, tensors: dict | None, meta: dict | None) -> bool:
    """Fill ``model``'s (fresh, empty) replay buffer from a resume file's. False when the file has none
    (written before it kept one); a buffer that does not fit this model's is a one-line ``ValueError``."""
    buf = getattr(model, "replay_buffer", None)
    if buf is None:
        return True
    if not meta:
        return False
    if (meta.get("buffer_size"), meta.get("n_envs")) != (buf.buffer_size, buf.n_envs):
        raise ValueError(f"the saved replay buffer has {meta.get('buffer_size')} slots x {meta.get('n_envs')} "
                         f"environments, this run's {buf.buffer_size} x {buf.n_envs}")
    pos, full = int(meta["pos"]), bool(meta["full"])
    filled = buf.buffer_size if full else pos
    if not 0 <= pos < buf.buffer_size:
        raise ValueError(f"the saved replay buffer's position {pos} is outside its {buf.buffer_size} slots")
    for name in REPLAY_FIELDS:
        target = getattr(buf, name, None)
        if target is None:
            continue
        saved = (tensors or {}).get(name)
        want = (filled,) + target.shape[1:]
        if saved is None or tuple(saved.shape) != want:
            got = "missing" if saved is None else "x".join(map(str, saved.shape))
            raise ValueError(f"the saved replay buffer's {name} is {got}, expected {'x'.join(map(str, want))}")
        target[:filled] = saved.numpy()
    buf.pos, buf.full = pos, full
    return True


def counters_state(model) -> dict:
    """DQN's step counter and exploration rate, and the action space's generator state (JSON-able)."""
    out = {name: getattr(model, name) for name in COUNTERS if hasattr(model, name)}
    space = getattr(model, "action_space", None)
    if space is not None:
        out["action_space_rng"] = space.np_random.bit_generator.state
    return out


def restore_counters(model, saved: dict | None) -> None:
    for name in COUNTERS:
        if saved and name in saved and hasattr(model, name):
            setattr(model, name, type(getattr(model, name))(saved[name]))
    if saved and saved.get("action_space_rng") is not None and getattr(model, "action_space", None) is not None:
        model.action_space.np_random.bit_generator.state = saved["action_space_rng"]
