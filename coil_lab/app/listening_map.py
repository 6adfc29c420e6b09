"""The listening map: where the agent follows its guide, drawn on the path it has driven.

In watch mode the path driven so far this episode is coloured by |A − G|,
the gap in degrees between the driver's steering and the guide's suggestion
for the same observation (white = right on the guide, through cyan and pink
to red = its own way), with a scale bar. With several guides the path takes
the colour of the guide it follows most closely (dimmed where it is more
than 2° from every guide). Where you drove the path is your violet and
is not counted. After each lap a summary says the share of
control steps within 2° of the guide on straights and in corners — the
measure of :mod:`coil_lab.agents.listening`, the same that ``eval --json``
reports.
"""

from __future__ import annotations

import numpy as np
import pygame

from coil_lab.agents.listening import TOLERANCE_DEG
from coil_lab.app.car_run import HUMAN_STEP
from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS, dimmed, guide_colour

# |A − G| (degrees) -> colour, interpolated between these stops.
STOPS = [(0.0, (240, 240, 250)), (2.0, (120, 215, 255)), (6.0, (250, 110, 210)), (15.0, (225, 40, 60))]
BINS = np.array([0.5, 1.0, 2.0, 3.0, 4.5, 6.0, 8.0, 10.5, 13.0, 15.0])


def diff_colour(deg: float) -> tuple:
    """The colour of a gap of ``deg`` degrees."""
    d = float(abs(deg))
    for (a, ca), (b, cb) in zip(STOPS, STOPS[1:], strict=False):
        if d <= b:
            t = (d - a) / (b - a)
            return tuple(int(round(x + (y - x) * t)) for x, y in zip(ca, cb, strict=False))
    return STOPS[-1][1]


_BIN_COLOURS = [diff_colour(v) for v in np.concatenate([[0.0], (BINS[:-1] + BINS[1:]) / 2, [15.0]])]


class ListeningMap:
    """Draws a car's path coloured by |A − G| (or by nearest guide), its scale bar and the lap summaries."""

    def __init__(self) -> None:
        self._key = None
        self._pts = np.zeros((0, 2))
        self._diff = np.zeros(0)
        self._near = np.zeros(0, dtype=int)
        self._panel_key = None
        self._panel = None
        self.shown: dict = {}

    def _arrays(self, run):
        """The path as arrays, converted incrementally (only the steps added since the last frame)."""
        key = (id(run), run.episodes)
        n = len(run.path)
        if key != self._key or n < len(self._diff):
            self._key = key
            self._pts, self._diff, self._near = np.zeros((0, 2)), np.zeros(0), np.zeros(0, dtype=int)
        have = len(self._diff)
        if n > have:
            new = np.asarray(run.path[have:], dtype=float)
            self._pts = np.vstack([self._pts, new[:, :2]])
            self._diff = np.concatenate([self._diff, new[:, 2]])
            self._near = np.concatenate([self._near, new[:, 3].astype(int)])
        return self._pts, self._diff, self._near

    def draw_path(self, surf, cam, run) -> None:
        """The coloured path, under the cars."""
        pts, diff, near = self._arrays(run)
        self.shown = {"points": len(pts), "guides": len(run.guides)}
        if len(pts) < 2:
            return
        screen = cam.to_screen(pts)
        keep = _thin(screen, text.px(3))
        screen, diff, near = screen[keep], diff[keep], near[keep]
        if len(run.guides) > 1:
            far = diff > TOLERANCE_DEG
            codes = near * 2 + far
            colours = {c: (dimmed(guide_colour(c // 2), 0.55) if c % 2 else guide_colour(c // 2))
                       for c in np.unique(codes).tolist() if c >= 0}
        else:
            codes = np.searchsorted(BINS, diff)
            colours = {c: _BIN_COLOURS[c] for c in np.unique(codes).tolist()}
        human = near == HUMAN_STEP
        codes = np.where(human, -99, codes)  # where you drove: your violet, not a listening colour
        colours[-99] = COLOURS["human"]
        width = max(2, text.px(4))
        for a, b in _runs(codes):
            seg = screen[a:b + 2].tolist()
            if len(seg) >= 2:
                pygame.draw.lines(surf, colours[int(codes[a])], False, seg, width)

    @staticmethod
    def lines(run) -> list[str]:
        laps = run.lap_listening[-3:]
        lines = [_lap_line(i + 1 + max(0, len(run.lap_listening) - 3), s) for i, s in enumerate(laps)]
        now = run.lap_meter.summary()
        if now["steps"]:
            lines.append(_lap_line(None, now))
        return lines or ["(figures after the first steps)"]

    def height(self, run) -> int:
        pad, row = text.px(10), text.line_height(12)
        return pad + row + text.px(34) + row * len(self.lines(run)) + pad

    def draw_panel(self, surf, topleft, run, width: int) -> pygame.Rect:
        """The scale bar (or the guides' colours) and the lap summaries; returns the panel's rect."""
        lines = self.lines(run)
        key = (tuple(lines), width, tuple(n for n, _ in run.guides), text.get_scale())
        if key != self._panel_key:
            self._panel = draw.fast(self._render_panel(run, lines, width))
            self._panel_key = key
        self.shown["lines"] = lines
        rect = self._panel.get_rect(topleft=topleft)
        surf.blit(self._panel, rect)
        return rect

    def _render_panel(self, run, lines, width: int) -> pygame.Surface:
        x0 = y0 = 0
        pad, row = text.px(10), text.line_height(12)
        surf = pygame.Surface((width, self.height(run)), pygame.SRCALPHA)
        rect = surf.get_rect()
        draw.panel(surf, rect)
        text.blit(surf, f"Listening: within {TOLERANCE_DEG:g}° of the guide (L)", (x0 + pad, y0 + pad // 2), 12,
                  COLOURS["title"], bold=True)
        y = y0 + pad // 2 + row + text.px(4)
        if len(run.guides) > 1:
            self._guide_key(surf, (x0 + pad, y), run, width - 2 * pad)
        else:
            self._scale_bar(surf, pygame.Rect(x0 + pad, y, width - 2 * pad, text.px(10)))
        y += text.px(34)
        for line in lines:
            text.blit(surf, line, (x0 + pad, y), 12, COLOURS["text"])
            y += row
        return surf

    def _scale_bar(self, surf, rect) -> None:
        n = max(2, rect.width)
        top = 15.0
        for i in range(n):
            pygame.draw.line(surf, diff_colour(top * i / (n - 1)), (rect.left + i, rect.top),
                             (rect.left + i, rect.bottom))
        for v in (0, 2, 5, 10, 15):
            x = rect.left + int(v / top * (n - 1))
            pygame.draw.line(surf, COLOURS["muted"], (x, rect.bottom), (x, rect.bottom + text.px(3)))
            label = f"{v}°" if v < 15 else "15°+"
            anchor = "midtop" if 0 < v < 15 else ("topleft" if v == 0 else "topright")
            text.blit(surf, label, (x, rect.bottom + text.px(3)), 11, COLOURS["muted"], anchor=anchor)
        text.blit(surf, "|A − G|", (rect.centerx, rect.bottom + text.px(3)), 11, COLOURS["muted"],
                  anchor="midtop")

    @staticmethod
    def _guide_key(surf, pos, run, width) -> None:
        x, y = pos
        for i, (name, _) in enumerate(run.guides):
            c = guide_colour(i)
            pygame.draw.line(surf, c, (x, y + text.px(7)), (x + text.px(18), y + text.px(7)), text.px(4))
            r = text.blit(surf, f"G{i + 1} {name}", (x + text.px(22), y), 12, c, bold=True)
            x = r.right + text.px(12)
            if x > pos[0] + width - text.px(60):
                x, y = pos[0], y + text.px(16)


def _pct(v) -> str:
    return "–" if v is None else f"{100 * v:.0f} %"


def _lap_line(lap, s) -> str:
    head = "this lap" if lap is None else f"lap {lap}"
    return f"{head}: straights {_pct(s['straights']['within'])} · corners {_pct(s['corners']['within'])}"


def _thin(screen: np.ndarray, min_px: float) -> np.ndarray:
    """Indices of points at least ``min_px`` apart along the path (always the first and the last)."""
    if len(screen) <= 2:
        return np.arange(len(screen))
    step = np.hypot(*np.diff(screen, axis=0).T)
    travelled = np.concatenate([[0.0], np.cumsum(step)])
    marks = np.floor(travelled / max(min_px, 1e-6))
    keep = np.flatnonzero(np.diff(marks, prepend=-1) > 0)
    if keep[-1] != len(screen) - 1:
        keep = np.append(keep, len(screen) - 1)
    return keep


def _runs(codes: np.ndarray):
    """(start, end) index pairs of runs of equal codes."""
    edges = np.flatnonzero(np.diff(codes)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges - 1, [len(codes) - 1]])
    return zip(starts.tolist(), ends.tolist(), strict=False)
