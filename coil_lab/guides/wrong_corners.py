"""A guide that is wrong on purpose in one kind of place: the centre guide on straights, the mirror of it in corners.

Where the path ahead bends (the centre guide's pursuit target more than
``straight_deg`` off the car's heading, as for
:class:`~coil_lab.guides.straights.StraightsGuide`) it suggests the centre
guide's steering with the sign flipped: turn right in a left-hand bend. On
straights it is the centre guide. It tests whether COIL learns to stop
listening exactly where its guide misleads it (the ``guide-quality`` study).
"""

from __future__ import annotations

from coil_lab.guides.straights import StraightsGuide


class WrongCornersGuide(StraightsGuide):
    """Centre-following on straights, the opposite steering in corners."""

    def __init__(self, straight_deg: float = 8.0, lookahead: float = 2.0, name: str = "wrong-corners") -> None:
        super().__init__(straight_deg=straight_deg, corner_gain=-1.0, lookahead=lookahead, name=name)
