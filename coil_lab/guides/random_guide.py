"""Pure noise: a uniformly random steering suggestion, ignoring what the car sees.

The paper's authors' code had a random-guide ablation: COIL with a guide that
carries no information should do no better than PPO alone. Seeded like
:class:`~coil_lab.guides.noisy.NoisyGuide` (``seed(s)``).
"""

from __future__ import annotations

import numpy as np


class RandomGuide:
    """Uniform in [-max_steer, max_steer] degrees, independent of the observation."""

    def __init__(self, seed: int | None = None, max_steer_deg: float = 80.0, name: str = "random") -> None:
        self.max_steer_deg = max_steer_deg
        self.name = name
        self.seed(seed)

    def seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self) -> None:
        pass

    def act(self, observation, info) -> float:
        return float(self._rng.uniform(-self.max_steer_deg, self.max_steer_deg))
