"""Jump-start RL (Uchendu et al. 2022, cited by the paper): the guide drives the first part of each episode.

:class:`JumpStart` wraps COIL Lab's environment (steering in degrees): at
every reset the guide drives ``horizon`` steps, then the learner takes over
from where the guide left the car. The horizon starts at ``start_steps`` and
shrinks by ``start_steps / stages`` each time the learner's own part of the
last ``window`` episodes ran without a crash in at least ``threshold`` of them
(the JSRL curriculum: hand over earlier as the agent improves), down to 0,
where the learner drives whole episodes.

The learner never sees the guide's suggestion (its observation is plain) and
its training steps do not include the guide's: those are counted apart, in
``info["jump_start_steps"]`` at the end of an episode and :attr:`guide_steps`.
An episode counts as a success (``info["is_success"]``) only when the learner
drove all of it: with a guide-driven start, completing the laps is not the
learner's alone. The curriculum's state (the horizon, the recent episodes, the
guide's steps) lives in the wrapper and goes into a training run's resume
state (:meth:`wrapper_state`, read by :class:`~coil_lab.agents.envs.Resumable`),
so a resumed run goes on exactly where it stopped.
"""

from __future__ import annotations

from collections import deque

import gymnasium as gym
import numpy as np

from coil_lab.env.wrappers import as_guide

START_STEPS = 600  # about half a lap of a training track in the paper world
STAGES = 6
WINDOW = 10
THRESHOLD = 0.6


class JumpStart(gym.Wrapper):
    """The guide drives the first ``horizon`` steps of each episode; the horizon shrinks as the learner improves."""

    def __init__(self, env: gym.Env, guide, start_steps: int = START_STEPS, stages: int = STAGES,
                 window: int = WINDOW, threshold: float = THRESHOLD) -> None:
        super().__init__(env)

        self.guide = as_guide(guide)
        self.start_steps = int(start_steps)
        self.horizon = int(start_steps)
        self.cut = max(1, int(np.ceil(start_steps / max(1, stages))))
        self.window, self.threshold = int(window), float(threshold)
        self._recent: deque = deque(maxlen=self.window)
        self.guide_steps = 0
        self._episode_guide_steps = 0

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.guide.reset()
        self._episode_guide_steps = 0
        for _ in range(self.horizon):
            obs, _r, terminated, truncated, info = self.env.step(np.array([self.guide.act(obs, info)], np.float32))
            self._episode_guide_steps += 1
            if terminated or truncated:  # the guide itself ended the episode: start a fresh one for the learner
                obs, info = self.env.reset(options=options)
                self._episode_guide_steps = 0
                break
        self.guide_steps += self._episode_guide_steps
        return obs, info

    def wrapper_state(self) -> dict:
        """The curriculum as it stands (JSON-friendly): taken as an episode starts, before the guide drives."""
        return {"horizon": self.horizon, "recent": [bool(x) for x in self._recent], "guide_steps": self.guide_steps}

    def load_wrapper_state(self, state: dict) -> None:
        """Continue a curriculum saved by :meth:`wrapper_state`."""
        self.horizon = int(state["horizon"])
        self._recent = deque((bool(x) for x in state["recent"]), maxlen=self.window)
        self.guide_steps = int(state["guide_steps"])

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            info["jump_start_steps"] = self._episode_guide_steps
            if self._episode_guide_steps:
                info["is_success"] = False  # the laps were not the learner's alone
            self._recent.append(info.get("crash") is None)
            if (self.horizon > 0 and len(self._recent) == self.window
                    and sum(self._recent) >= self.threshold * self.window):
                self.horizon = max(0, self.horizon - self.cut)
                self._recent.clear()
        return obs, reward, terminated, truncated, info


class JumpStartWrap:
    """The picklable ``wrap`` for training environments: :class:`JumpStart` with guide ``spec``."""

    def __init__(self, spec: str) -> None:
        self.spec = spec

    def __call__(self, env):
        return JumpStart(env, self.spec)
