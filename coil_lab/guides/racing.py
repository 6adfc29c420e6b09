"""A corner-cutting guide: faster through corners than the centre guide, and riskier.

From the perception only, like :class:`~coil_lab.guides.centre.CentreGuide`:
it takes the estimated centre path, picks the point ``lookahead`` metres ahead
and moves that pursuit target towards the inside of the bend — by ``cut``
times the room between the centre and the boundary (half the track width less
``margin``), scaled by how sharply the path ahead bends. Pure pursuit towards
that point drives a shorter line round corners (a shorter lap at constant
speed) and passes closer to the inside cones. On straights it is the centre
guide.

With the defaults (from a sweep over lookahead, cut and margin on the 10
shipped paper-world tracks: ``lookahead`` 1.6/2.0, ``cut`` 0.5/0.8,
``margin`` 0.45/0.6) it laps all ten about 0.8 % faster than the centre
guide (93,280 against 94,042 steps for 3 laps of each). The car's tightest
circle (2.03 m) is close to the tracks' corner radii, so there is little line
to gain at a constant speed — a riskier second opinion, as it should be.
"""

from __future__ import annotations

import math

import numpy as np

from coil_lab.guides.centre import CentreGuide
from coil_lab.perception import Perception


class RacingGuide(CentreGuide):
    """Pure pursuit on a corner-cutting line (a second, different guide for multi-guide COIL)."""

    def __init__(self, lookahead: float = 2.0, cut: float = 0.8, margin: float = 0.45, half_width: float = 1.2,
                 full_cut_deg: float = 30.0, name: str = "racing") -> None:
        super().__init__(lookahead=lookahead, half_width=half_width, name=name)
        self.cut = cut
        self.margin = margin
        self.full_cut_deg = full_cut_deg

    def target(self, perception: Perception) -> np.ndarray | None:
        """The centre guide's pursuit point moved towards the inside of the bend (car frame), or None."""
        centre_target = super().target(perception)
        if centre_target is None:
            return None
        point = np.array(centre_target, dtype=float)
        bend = math.atan2(point[1], point[0])  # how far the path ahead turns away from the heading
        amount = min(1.0, abs(math.degrees(bend)) / self.full_cut_deg)
        room = max(0.0, self.half_width - self.margin)
        # Shift the target perpendicular to the line of sight, towards the inside of the bend.
        sight = point / max(float(np.hypot(*point)), 1e-9)
        inside = np.array([-sight[1], sight[0]]) * math.copysign(1.0, bend)
        return point + inside * self.cut * room * amount
