"""Lesson 6 exercise, REFERENCE SOLUTION (for the teacher): a small COIL wrapper (the paper's equation 4).

COIL gives the agent one more input: the guide's suggested steering for the
state it is in. This Gymnasium wrapper asks the guide for its suggestion at
every reset and step and appends it to the observation, so a 20-number
observation becomes 21 numbers. The suggestion is in degrees (±80); the
agent's inputs are in [-1, 1], so divide by MAX_STEER_DEG and clip.

The guide is any driver: ``guide.act(observation, info)`` returns degrees and
needs the step's ``info`` (it looks at info["perception"]).

Only ``augment`` is yours to write; the rest of the wrapper is done. Edit
only between the EXERCISE markers, then run:

    python main.py lesson check 6
"""

import gymnasium as gym
import numpy as np
from gymnasium import spaces

MAX_STEER_DEG = 80.0


class CoilObservation(gym.Wrapper):
    """The wrapped environment's observation with one guide's suggestion appended (COIL)."""

    def __init__(self, env: gym.Env, guide) -> None:
        super().__init__(env)
        self.guide = guide
        base = env.observation_space
        self.observation_space = spaces.Box(np.append(base.low, -1.0).astype(np.float32),
                                            np.append(base.high, 1.0).astype(np.float32), dtype=np.float32)

    def reset(self, **kwargs):
        if hasattr(self.guide, "reset"):
            self.guide.reset()
        obs, info = self.env.reset(**kwargs)
        return self.augment(obs, info), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self.augment(obs, info), reward, terminated, truncated, info

    def augment(self, obs, info) -> np.ndarray:
        """The observation the agent sees: ``obs`` followed by the guide's suggestion / 80°, clipped, float32."""
        # ===== EXERCISE: write your code below this line =====
        suggestion = float(self.guide.act(obs, info))       # degrees, from what the car perceives
        extra = np.clip(suggestion / MAX_STEER_DEG, -1.0, 1.0)
        return np.append(np.asarray(obs, dtype=np.float32), np.float32(extra)).astype(np.float32)
        # ===== end of the exercise =====
