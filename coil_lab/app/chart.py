"""The steering strip chart: the guide's suggestion and the driver's steering over the last 20 simulated seconds.

Where the two lines part, the band between them is filled: that is where the
agent deviates from its guide (COIL's corner cutting, or a human's own
line). Stretches where the human drove are shaded violet. The picture is
rebuilt only when a new control step arrives.
"""

from __future__ import annotations

import numpy as np
import pygame

from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS, guide_colour

WINDOW_S = 20.0


class StripChart:
    def __init__(self, limit_deg: float | None = None) -> None:
        self.limit = limit_deg  # None: the steering limit of the run's car (its world's config)
        self._key = None
        self._surf: pygame.Surface | None = None
        self._calls = 0
        self._drawn_at = -10

    def draw(self, surf: pygame.Surface, rect: pygame.Rect, run, title_room: int | None = None,
             every: int = 2) -> None:
        """Blit the chart; it is redrawn when a step arrived, at most every ``every`` calls (30 Hz at 60 fps).
        ``title_room``: the pixels its title may take (the rest of the top row is someone else's)."""
        self._calls += 1
        self._title_room = rect.width if title_room is None else title_room
        key = (rect.size, id(run), run.total_steps, run.episodes, len(run.history), text.get_scale(),
               self._title_room)
        stale = key != self._key
        if self._surf is None or (stale and (self._calls - self._drawn_at >= every or key[:2] != self._key[:2])):
            self._surf = draw.fast(self._render(rect.size, run))
            self._key = key
            self._drawn_at = self._calls
        surf.blit(self._surf, rect.topleft)

    def _render(self, size, run) -> pygame.Surface:
        w, h = size
        px = text.px
        out = pygame.Surface(size, pygame.SRCALPHA)
        draw.panel(out, out.get_rect())
        left, right, top, bottom = px(40), w - px(10), px(22), h - px(16)
        room = getattr(self, "_title_room", w) - px(20)
        title = next((t for t in ("Steering (°): guide suggestion vs driver, last 20 s", "Steering (°), last 20 s",
                                  "Steering (°)") if text.width(t, 12, True) <= room), "")
        self.title = title
        text.blit(out, title, (px(10), px(4)), 12, COLOURS["muted"], bold=True)
        ph = bottom - top
        mid = top + ph / 2
        window = max(2, int(round(WINDOW_S / run.config.sim.control_dt)))
        recs = list(run.history)[-window:]
        # the scale zooms to the signal (±20°, ±40° or the full ±80°), so small deviations show
        peak = max([abs(v) for r in recs for v in ([r.applied] + [g for _, g in r.guides])] or [0.0])
        full = self.limit if self.limit is not None else run.config.sim.car.max_steer_deg
        limit = next((x for x in (20.0, 40.0) if peak <= x * 0.95 and x < full), full)

        def ypix(v):
            return mid - np.clip(v, -limit, limit) / limit * (ph / 2)

        for v in (-limit, -limit / 2, 0.0, limit / 2, limit):
            y = ypix(v)
            pygame.draw.line(out, (50, 56, 68) if v else (80, 88, 104), (left, y), (right, y))
            text.blit(out, f"{v:+.0f}" if v else "0", (left - px(5), y), 10, COLOURS["muted"], anchor="midright")
        if len(recs) >= 2:
            self._lines(out, size, recs, run, (left, right, top, ph), window, ypix)
        text.blit(out, "−20 s", (left, bottom + 1), 10, COLOURS["muted"])
        text.blit(out, "now", (right, bottom + 1), 10, COLOURS["muted"], anchor="topright")
        return out

    @staticmethod
    def _lines(out, size, recs, run, box, window, ypix) -> None:
        left, right, top, ph = box
        n = len(recs)
        xs = right - (n - 1 - np.arange(n)) * ((right - left) / (window - 1))
        applied = np.array([r.driver for r in recs], dtype=float)
        human = np.array([r.human is not None for r in recs])
        if human.any():  # shade the human's stretches
            for a, b in zip(*_runs(human), strict=False):
                x0, x1 = xs[a], xs[b]
                pygame.draw.rect(out, (*COLOURS["human"], 40), (x0, top, max(2, x1 - x0), ph))
                text.blit(out, "you", (x0 + 3, top + 1), 10, COLOURS["human"])
        guides = recs[-1].guides
        g0 = np.array([r.guides[0][1] if r.guides else 0.0 for r in recs], dtype=float)
        ya, yg = ypix(applied), ypix(g0)
        band = np.vstack([np.column_stack([xs, ya]), np.column_stack([xs, yg])[::-1]])
        layer = pygame.Surface(size, pygame.SRCALPHA)
        pygame.draw.polygon(layer, (*run.colour, 55), band.tolist())
        out.blit(layer, (0, 0))
        # the driver's line first (violet where the human drove), the guides' thinner lines on top,
        # so where they agree both stay visible
        pts = np.column_stack([xs, ya])
        draw.polyline(out, run.colour, pts, width=text.px(3))
        if human.any():
            for a, b in zip(*_runs(human), strict=False):
                draw.polyline(out, COLOURS["human"], pts[a:b + 1], width=text.px(3))
        for i in range(len(guides)):
            gi = np.array([r.guides[i][1] if len(r.guides) > i else 0.0 for r in recs], dtype=float)
            draw.polyline(out, guide_colour(i), np.column_stack([xs, ypix(gi)]), width=max(1, text.px(1.4)))


def _runs(mask: np.ndarray):
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return edges[0::2], edges[1::2] - 1
