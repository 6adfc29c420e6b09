"""Residual RL: the action is the guide's suggestion plus a learned correction.

:class:`ResidualSteering` sits between :class:`~coil_lab.env.GuideObservation`
(whose suggestion it reads from ``info["guide_actions"]``) and the normalised
steering: the learner's action ``a`` (degrees, ±the limit) is applied as
``clip(guide + SCALE · a)``. The learner also sees the suggestion in its
observation, so the correction can depend on it. SB3's actor starts with a
mean near 0, so the untrained learner drives as the guide does.

A trained residual model is saved with metadata ``method: coil`` (its
observation holds the guide) and ``residual: {"scale": SCALE}``;
:func:`coil_lab.agents.loading.load_policy` returns it as a
:class:`ResidualDriver`, which adds the guide's suggestion back.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from coil_lab.agents.modelfile import ModelFileError

SCALE = 0.5  # the correction spans ±half the steering limit


class ResidualSteering(gym.ActionWrapper):
    """Applied steering = the first guide's suggestion + ``scale`` × the action (degrees, clipped to the limit)."""

    def __init__(self, env: gym.Env, scale: float = SCALE) -> None:
        super().__init__(env)
        box = env.action_space
        self.low, self.high = float(box.low[0]), float(box.high[0])
        self.scale = float(scale)
        self._guide = 0.0

    def _remember(self, info) -> None:
        self._guide = float(info["guide_actions"][0])

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._remember(info)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.action(action))
        self._remember(info)
        return obs, reward, terminated, truncated, info

    def action(self, action):
        a = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        return np.array([min(self.high, max(self.low, self._guide + self.scale * a))], dtype=np.float32)


class ResidualWrap:
    """The picklable ``wrap`` for training environments."""

    def __call__(self, env):
        return ResidualSteering(env)


class ResidualPolicy:
    """The residual model's network with the guide added back, in the network's own units: ``predict(x)`` is
    ``clip(x[guide] + scale × network(x), -1, 1)`` (the first guide's input, normalised). So whatever probes a
    model through ``model.predict`` (the influence of :mod:`coil_lab.agents.influence`) sees the steering the
    residual driver applies, guide included."""

    def __init__(self, policy, guide_index: int, scale: float) -> None:
        self.policy, self.guide_index, self.scale = policy, int(guide_index), float(scale)

    def __getattr__(self, name):
        return getattr(self.policy, name)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        x = np.asarray(observation, dtype=np.float32)
        out, state = self.policy.predict(x, state, episode_start, deterministic=deterministic)
        rows = x.reshape(-1, x.shape[-1])
        combined = np.clip(rows[:, self.guide_index:self.guide_index + 1] + self.scale * np.reshape(out, (len(rows), -1)),
                           -1.0, 1.0)
        return combined.reshape(np.shape(out)).astype(np.float32), state


class ResidualDriver:
    """A residual model as a driver: the guide's suggestion + ``scale`` × the model's correction (degrees).

    ``model`` is the network with the guide added back (:class:`ResidualPolicy`), for probes of the whole
    driver; :meth:`act` computes the same steering from the model driver's own parts."""

    def __init__(self, inner, scale: float) -> None:
        self.inner = inner
        self.scale = float(scale)
        policy = getattr(inner, "model", None)
        layout = getattr(inner, "layout", None)
        if policy is not None and layout is not None:
            self.model = ResidualPolicy(policy, layout.base_size, self.scale)

    @classmethod
    def of(cls, inner, residual: dict, file) -> ResidualDriver:
        """From a model file's ``residual`` metadata (a scale in (0, 2]; anything else: one-line ModelFileError)."""
        scale = residual.get("scale")
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 < scale <= 2:
            raise ModelFileError(f"{file}: model metadata: residual.scale {str(scale)[:40]!r} is not a number in (0, 2]")
        return cls(inner, float(scale))

    def __getattr__(self, name):  # meta, layout, guides, name, seed ... are the model driver's
        return getattr(self.inner, name)

    def reset(self) -> None:
        self.inner.reset()

    def act(self, observation, info) -> float:
        correction = self.inner.act(observation, info)
        guide = self.inner.last_suggestions_deg[0]
        limit = self.inner.max_steer_deg
        return float(min(limit, max(-limit, guide + self.scale * correction)))
