"""How much the app draws, chosen from what each frame really costs, so it keeps its promised rate on a
weak or busy machine: optional detail goes first, the simulation never.

Levels (:class:`Detail`):

0. everything, every frame;
1. the panels (HUD, observation, leaderboard, legend, minimap, listening)
   are drawn into opaque cached pictures refreshed every third frame, the
   strip chart every fourth, the sidebar's widgets every third;
2. as 1, and the field of view loses its translucent fill, the sample
   points their labels and rays, the panels refresh every sixth frame.

The level rises when the frame's own cost (events, simulation, drawing;
not the wait for the next frame) stays above 85 % of the frame budget,
and falls again once it stays under 45 % — with patience both ways, so it
does not flicker. Tests, recordings and benchmarks with a fixed frame time
keep level 0 unless asked (``AppOptions.adaptive``), so their pictures are
the same on every machine.
"""

from __future__ import annotations

PANEL_EVERY = {0: 1, 1: 3, 2: 6}
CHART_EVERY = {0: 2, 1: 4, 2: 6}
WIDGETS_EVERY = {0: 1, 1: 3, 2: 3}
UP_AFTER, DOWN_AFTER = 20, 180  # frames over (under) budget before the level changes


class Detail:
    def __init__(self, fps: float, adaptive: bool = True, level: int = 0) -> None:
        self.budget = 1.0 / max(1.0, float(fps))
        self.adaptive = adaptive
        self.level = int(level)
        self.cost = 0.0  # smoothed seconds of work per frame
        self._over = self._under = 0
        self.frame = 0
        self.changes: list[tuple[int, int]] = []  # (frame, new level)

    def record(self, seconds: float) -> None:
        """The work the last frame took (wall seconds); may change the level."""
        self.frame += 1
        self.cost = seconds if self.cost == 0.0 else 0.9 * self.cost + 0.1 * seconds
        if not self.adaptive:
            return
        self._over = self._over + 1 if self.cost > 0.85 * self.budget else 0
        self._under = self._under + 1 if self.cost < 0.45 * self.budget else 0
        if self._over >= UP_AFTER and self.level < 2:
            self._set(self.level + 1)
        elif self._under >= DOWN_AFTER and self.level > 0:
            self._set(self.level - 1)

    def _set(self, level: int) -> None:
        self.level = level
        self._over = self._under = 0
        self.changes.append((self.frame, level))

    def due(self, every: dict, offset: int = 0) -> bool:
        """Whether something refreshed every ``every[level]`` frames refreshes this frame."""
        n = every[self.level]
        return n <= 1 or (self.frame + offset) % n == 0

    @property
    def lite(self) -> bool:
        return self.level >= 2

    def label(self) -> str:
        return ("", "lighter drawing", "lightest drawing")[self.level]
