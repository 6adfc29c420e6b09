"""The steering strip chart: the guide's suggestion and the driver's steering over the last seconds.

Where the two lines part, the band between them is filled: that is where
the agent deviates from its guide (COIL's corner cutting, or a human's own
line). Stretches where the human drove are shaded violet. The picture is
rebuilt only when a new control step arrives.
"""

from __future__ import annotations

import numpy as np
import pygame

from coil_lab.app import draw, text
from coil_lab.app.overlays import guide_colour
from coil_lab.app.theme import COLOURS


class StripChart:
    def __init__(self, window_steps: int = 200, limit_deg: float = 80.0) -> None:
        self.window_steps = window_steps
        self.limit = limit_deg
        self._key = None
        self._surf: pygame.Surface | None = None

    def draw(self, surf: pygame.Surface, rect: pygame.Rect, run) -> None:
        key = (rect.size, id(run), run.total_steps, run.episodes, len(run.history))
        if key != self._key or self._surf is None:
            self._surf = self._render(rect.size, run)
            self._key = key
        surf.blit(self._surf, rect.topleft)

    def _render(self, size, run) -> pygame.Surface:
        w, h = size
        out = pygame.Surface(size, pygame.SRCALPHA)
        pygame.draw.rect(out, (*COLOURS["panel"], 215), out.get_rect(), border_radius=8)
        pygame.draw.rect(out, (*COLOURS["panel_border"], 200), out.get_rect(), 1, border_radius=8)
        left, right, top, bottom = 40, w - 10, 22, h - 16
        title = "Steering (°) — guide suggestion vs driver, last 20 s" if w >= 720 else "Steering (°), last 20 s"
        text.blit(out, title, (10, 4), 12, COLOURS["muted"], bold=True)
        pw, ph = right - left, bottom - top
        mid = top + ph / 2

        recs = list(run.history)[-self.window_steps:]
        # the scale zooms to the signal (±20°, ±40° or the full ±80°), so small deviations show
        peak = max([abs(v) for r in recs for v in ([r.applied] + [g for _, g in r.guides])] or [0.0])
        limit = next((x for x in (20.0, 40.0) if peak <= x * 0.95), self.limit)

        def ypix(v):
            return mid - np.clip(v, -limit, limit) / limit * (ph / 2)

        for v in (-limit, -limit / 2, 0.0, limit / 2, limit):
            y = ypix(v)
            pygame.draw.line(out, (50, 56, 68) if v else (80, 88, 104), (left, y), (right, y))
            text.blit(out, f"{v:+.0f}" if v else "0", (left - 5, y), 10, COLOURS["muted"], anchor="midright")
        if len(recs) >= 2:
            n = len(recs)
            xs = right - (n - 1 - np.arange(n)) * (pw / (self.window_steps - 1))
            applied = np.array([r.agent if r.agent is not None else r.human for r in recs], dtype=float)
            human = np.array([r.human is not None for r in recs])
            # shade the human's stretches
            if human.any():
                edges = np.flatnonzero(np.diff(np.concatenate([[0], human.astype(int), [0]])))
                for a, b in zip(edges[0::2], edges[1::2]):
                    x0, x1 = xs[a], xs[b - 1]
                    pygame.draw.rect(out, (*COLOURS["human"], 40), (x0, top, max(2, x1 - x0), ph))
                    text.blit(out, "you", (x0 + 3, top + 1), 10, COLOURS["human"])
            guides = recs[-1].guides
            g0 = np.array([r.guides[0][1] if r.guides else 0.0 for r in recs], dtype=float)
            ya, yg = ypix(applied), ypix(g0)
            band = np.vstack([np.column_stack([xs, ya]), np.column_stack([xs, yg])[::-1]])
            layer = pygame.Surface(size, pygame.SRCALPHA)
            pygame.draw.polygon(layer, (*COLOURS["agent"], 55), band.tolist())
            out.blit(layer, (0, 0))
            # the driver's line first (violet where the human drove), the guides' thinner lines on top,
            # so where they agree both stay visible
            pts = np.column_stack([xs, ya])
            draw.polyline(out, COLOURS["agent"], pts, width=3)
            if human.any():
                for a, b in zip(*_runs(human)):
                    draw.polyline(out, COLOURS["human"], pts[a:b + 1], width=3)
            for i in range(len(guides)):
                gi = np.array([r.guides[i][1] if len(r.guides) > i else 0.0 for r in recs], dtype=float)
                draw.polyline(out, guide_colour(i), np.column_stack([xs, ypix(gi)]), width=1)
        text.blit(out, "−20 s", (left, bottom + 1), 10, COLOURS["muted"])
        text.blit(out, "now", (right, bottom + 1), 10, COLOURS["muted"], anchor="topright")
        return out


def _runs(mask: np.ndarray):
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return edges[0::2], edges[1::2] - 1
