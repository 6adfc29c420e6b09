"""The centre guide with Gaussian noise on its suggestion (lessons and ablations).

``sigma`` is in normalised action units, as the COIL observation sees a
suggestion: the noise is N(0, (sigma · max_steer)²) degrees, so ``noisy:0.2``
adds noise of standard deviation 16° to a guide limited to ±80°. The result is
clipped to ±max_steer. The noise comes from a seeded generator: ``seed(s)``
restarts it (the COIL wrapper and the evaluator call it at each seeded reset).
"""

from __future__ import annotations

import numpy as np

from coil_lab.guides.centre import CentreGuide


class NoisyGuide:
    """``CentreGuide`` + Gaussian noise of ``sigma`` (normalised units)."""

    def __init__(self, sigma: float = 0.1, seed: int | None = None, max_steer_deg: float = 80.0,
                 name: str | None = None) -> None:
        if not sigma >= 0:
            raise ValueError(f"noisy guide: sigma must be >= 0, got {sigma!r}")
        self.sigma = float(sigma)
        self.max_steer_deg = max_steer_deg
        self._centre = CentreGuide(max_steer_deg=max_steer_deg)
        self.name = name or f"noisy:{self.sigma:g}"
        self.seed(seed)

    def seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self) -> None:
        self._centre.reset()

    def act(self, observation, info) -> float:
        steer = self._centre.act(observation, info) + self._rng.normal(0.0, self.sigma * self.max_steer_deg)
        return float(np.clip(steer, -self.max_steer_deg, self.max_steer_deg))
