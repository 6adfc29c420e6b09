"""A guide that is an expert only on straights: the centre guide there, no help in corners.

The paper's central claim is that COIL can use a guide that is good only on a
strict subset of states. This guide follows the centre path exactly like
:class:`~coil_lab.guides.centre.CentreGuide` while the path ahead is straight
— the centre guide's pursuit target lies within ``straight_deg`` of the car's
heading — and otherwise suggests ``corner_gain`` times the centre guide's
steering (default 0: straight ahead), which runs off the track in any real
corner. Its suggestion is right on straights and wrong in corners.
"""

from __future__ import annotations

import math

from coil_lab.guides.centre import CentreGuide, car_of, pure_pursuit


class StraightsGuide:
    """Centre-following on straights, ``corner_gain`` × that in corners."""

    def __init__(self, straight_deg: float = 8.0, corner_gain: float = 0.0, lookahead: float = 2.0,
                 name: str = "straights") -> None:
        self.straight_deg = straight_deg
        self.corner_gain = corner_gain
        self._centre = CentreGuide(lookahead=lookahead)
        self.name = name

    def reset(self) -> None:
        self._centre.reset()

    def in_corner(self, perception) -> bool:
        """Whether the path ahead bends more than ``straight_deg`` (what the guide is no expert on)."""
        target = self._centre.target(perception)
        if target is None:
            return False
        return abs(math.degrees(math.atan2(target[1], target[0]))) > self.straight_deg

    def act(self, observation, info) -> float:
        perception = info["perception"]
        target = self._centre.target(perception)
        if target is None:
            return 0.0
        steer = pure_pursuit(target, car_of(info))
        if abs(math.degrees(math.atan2(target[1], target[0]))) > self.straight_deg:
            return self.corner_gain * steer
        return steer
