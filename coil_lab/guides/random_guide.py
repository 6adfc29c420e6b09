"""Pure noise: a uniformly random steering suggestion, ignoring what the car sees.

The paper's authors' code had a random-guide ablation: COIL with a guide that
carries no information should do no better than PPO alone. Seeded like
:class:`~coil_lab.guides.noisy.NoisyGuide` (``seed(s)``).
"""

from __future__ import annotations

import numpy as np

from coil_lab.guides.centre import car_of


class RandomGuide:
    """Uniform in [-max_steer, max_steer] degrees (the car's, from ``info["car"]``), independent of the observation."""

    def __init__(self, seed: int | None = None, name: str = "random") -> None:
        self.name = name
        self.seed(seed)

    def seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self) -> None:
        pass

    def act(self, observation, info) -> float:
        limit = car_of(info).max_steer_deg
        return float(self._rng.uniform(-limit, limit))
