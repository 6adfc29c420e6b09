"""The one interface every driver implements: hand-written guides, a Random Forest, an SB3 model, a human.

A driver is given what the car perceives and returns a steering angle in
degrees. ``observation`` is the environment's 20-number observation;
``info`` is the step's info dict, whose ``"perception"`` entry (a
:class:`~coil_lab.perception.Perception`) holds the detected cones and the
boundary estimates. Guides use only ``info["perception"]`` — never the
track's ground truth — so the same guide drives the real robot from lidar cones.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Driver(Protocol):
    """Something that steers the car."""

    name: str

    def reset(self) -> None:
        """Forget any state from a previous episode."""

    def act(self, observation: np.ndarray, info: dict) -> float:
        """Steering angle in degrees (positive = left) for this step."""
