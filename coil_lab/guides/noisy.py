"""The centre guide with Gaussian noise on its suggestion (lessons and ablations).

``sigma`` is in normalised action units, as the COIL observation sees a
suggestion: the noise is N(0, (sigma · max_steer)²) degrees, max_steer being
the car's (``info["car"]``), so ``noisy:0.2`` adds noise of standard deviation
16° for a car limited to ±80°. The result is clipped to ±max_steer. The noise comes from a seeded generator: ``seed(s)``
restarts it (the COIL wrapper and the evaluator call it at each seeded reset).
"""

from __future__ import annotations

import math

import numpy as np

from coil_lab.guides.centre import CentreGuide, car_of


class NoisyGuide:
    """``CentreGuide`` + Gaussian noise of ``sigma`` (normalised units)."""

    def __init__(self, sigma: float = 0.1, seed: int | None = None, name: str | None = None) -> None:
        if not (math.isfinite(sigma) and sigma >= 0):
            raise ValueError(f"noisy guide: sigma must be a finite number >= 0, got {sigma!r}")
        self.sigma = float(sigma)
        self._centre = CentreGuide()
        self.name = name or f"noisy:{self.sigma:g}"
        self.seed(seed)

    def seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self) -> None:
        self._centre.reset()

    def act(self, observation, info) -> float:
        limit = car_of(info).max_steer_deg
        steer = self._centre.act(observation, info) + self._rng.normal(0.0, self.sigma * limit)
        return float(np.clip(steer, -limit, limit))
