"""The centre guide with its two parameters exposed: ``tuned:LOOKAHEAD:GAIN`` (the ``trainable-guide`` study).

``lookahead`` (metres) is how far along the estimated centre path the pure
pursuit aims; ``gain`` scales its steering (clipped to the car's limit).
``tuned:2:1`` is the centre guide itself. The spec names both numbers, so a
COIL model trained on a tuned guide reloads it from its metadata.
"""

from __future__ import annotations

import math

from coil_lab.guides.centre import CentreGuide, car_of


class TunedCentreGuide(CentreGuide):
    """``gain`` × the centre guide's steering with lookahead ``lookahead``."""

    def __init__(self, lookahead: float = 2.0, gain: float = 1.0, name: str | None = None) -> None:
        if not (math.isfinite(gain) and 0 < gain <= 10):
            raise ValueError(f"tuned guide: gain must be in (0, 10], got {gain!r}")
        if not (math.isfinite(lookahead) and 0.2 <= lookahead <= 20):
            raise ValueError(f"tuned guide: lookahead must be in [0.2, 20] metres, got {lookahead!r}")
        super().__init__(lookahead=lookahead, name=name or spec(lookahead, gain))
        self.gain = float(gain)

    def act(self, observation, info) -> float:
        limit = car_of(info).max_steer_deg
        return max(-limit, min(limit, self.gain * super().act(observation, info)))


def spec(lookahead: float, gain: float) -> str:
    return f"tuned:{lookahead:.4g}:{gain:.4g}"


def from_spec(rest: str) -> TunedCentreGuide:
    """``LOOKAHEAD:GAIN`` (the part of a ``tuned:`` spec after the prefix)."""
    parts = rest.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        lookahead, gain = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"guide spec 'tuned:{rest}': expected tuned:LOOKAHEAD:GAIN with numbers") from None
    try:
        return TunedCentreGuide(lookahead, gain, name=f"tuned:{rest}")
    except ValueError as exc:
        raise ValueError(f"guide spec 'tuned:{rest}': {exc}") from None
