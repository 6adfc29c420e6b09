"""PPO's own diagnostics, one row per update: ``iterations.csv`` beside ``episodes.csv``.

An on-policy algorithm (PPO, A2C) alternates a rollout (``n_steps × n_envs``
steps with the current policy) and an update on it. :class:`IterationLog`
writes one row per update:

* ``step``: the steps trained on when the update ran (the rollout's end);
  ``update``: its number (1, 2, …: ``step // (n_steps × n_envs)``); ``wall_s``: wall-clock seconds (the one
  column a resumed run does not repeat exactly);
* ``episodes`` and ``mean_reward``: the training episodes that ended in the
  rollout and their mean reward (the paper's "average episode reward" of an
  iteration, its Figure 6; empty when no episode ended);
* SB3's logger values for the update, read from SB3's own logger and not
  recomputed: ``approx_kl``, ``clip_fraction``, ``entropy_loss``,
  ``policy_gradient_loss`` (A2C's ``policy_loss``), ``value_loss``,
  ``explained_variance``, ``learning_rate``, ``loss`` and ``n_updates``
  (the gradient steps so far); a value the algorithm does not log is empty;
* ``sigma_deg``: the policy's exploration noise σ = exp(log_std) in degrees of
  steering, after the update;
* ``clipped_share``: the share of the rollout's sampled actions outside the
  action bounds (±1), which the environment clips; ``mean_beyond_share``: the
  share of the policy's means on the rollout's observations outside ±1 (for a
  squashed policy, the Gaussian's mean before tanh).

SB3 logs an update's values after it and clears them at the next rollout's
end, so a row is written at the next rollout's start (before the checkpoint
there, which therefore covers it) or at the end of training. A resumed run
drops the rows after its checkpoint and goes on: its file equals an
uninterrupted run's but for ``wall_s``.
"""

from __future__ import annotations

import math

import numpy as np

ITERATION_FIELDS = ["step", "update", "wall_s", "episodes", "mean_reward", "approx_kl", "clip_fraction",
                    "entropy_loss", "policy_gradient_loss", "value_loss", "explained_variance", "learning_rate",
                    "loss", "n_updates", "sigma_deg", "clipped_share", "mean_beyond_share"]
#: SB3 logger keys -> columns (A2C logs its policy loss as ``policy_loss``)
LOGGER_KEYS = {"approx_kl": "approx_kl", "clip_fraction": "clip_fraction", "entropy_loss": "entropy_loss",
               "policy_gradient_loss": "policy_gradient_loss", "policy_loss": "policy_gradient_loss",
               "value_loss": "value_loss", "explained_variance": "explained_variance",
               "learning_rate": "learning_rate", "loss": "loss", "n_updates": "n_updates"}


def _cell(v) -> str | float | int:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    v = float(v)
    return repr(v) if math.isfinite(v) else ""


def rollout_stats(model) -> dict:
    """Of the rollout just collected (``model.rollout_buffer``): the share of sampled actions outside the
    action bounds and of the policy's means outside ±1 (a forward pass without gradients: no random draw)."""
    import torch  # noqa: PLC0415 - heavy: torch

    buf = model.rollout_buffer
    actions = np.asarray(buf.actions, dtype=np.float64).reshape(-1)
    space = model.action_space
    lo, hi = float(np.min(space.low)), float(np.max(space.high))
    clipped = float(np.mean((actions < lo) | (actions > hi))) if actions.size else None
    policy = model.policy
    obs = torch.as_tensor(np.asarray(buf.observations).reshape(-1, *model.observation_space.shape),
                          device=policy.device)
    with torch.no_grad():
        latent = policy.mlp_extractor.forward_actor(policy.extract_features(obs, policy.pi_features_extractor))
        mean = policy.action_net(latent).cpu().numpy().reshape(-1)
    return {"clipped_share": clipped, "mean_beyond_share": float(np.mean(np.abs(mean) > 1.0)) if mean.size else None}


class IterationLog:
    """Collects one row per update (see the module docstring); ``max_steer_deg`` turns σ into degrees."""

    def __init__(self, max_steer_deg: float) -> None:
        self.max_steer_deg = float(max_steer_deg)
        self.rows: list[dict] = []
        self._pending: dict | None = None  # the rollout's figures, waiting for its update's logger values
        self._episode_rewards: list[float] = []
        self._last_n_updates = None

    def episode(self, reward: float) -> None:
        """A training episode ended (in the rollout being collected)."""
        self._episode_rewards.append(float(reward))

    def rollout_end(self, model, step: int) -> float | None:
        """The rollout is complete (its update comes next): keep its figures; return its mean episode reward
        (None when no episode ended in it)."""
        r = self._episode_rewards
        mean = float(np.mean(r)) if r else None
        self._pending = {"step": int(step), "episodes": len(r), "mean_reward": mean, **rollout_stats(model)}
        self._episode_rewards = []
        return mean

    def rollout_start(self, model, wall_s: float) -> None:
        """Before the next rollout, or at the end of training: the update ran; write its row."""
        values = model.logger.name_to_value
        n_updates = values.get("train/n_updates")
        if self._pending is None or n_updates is None or n_updates == self._last_n_updates:
            return
        self._last_n_updates = n_updates
        row = dict(self._pending, wall_s=round(wall_s, 2))
        self._pending = None
        for key, column in LOGGER_KEYS.items():
            if f"train/{key}" in values:
                row[column] = values[f"train/{key}"]
        log_std = getattr(model.policy, "log_std", None)
        if log_std is not None:
            row["sigma_deg"] = float(np.exp(log_std.detach().cpu().numpy().astype(np.float64)).mean()) \
                * self.max_steer_deg
        row["update"] = int(row["step"]) // max(1, int(model.n_steps) * int(model.n_envs))
        self.rows.append({k: _cell(row.get(k)) for k in ITERATION_FIELDS})

    def take(self) -> list[dict]:
        rows, self.rows = self.rows, []
        return rows
