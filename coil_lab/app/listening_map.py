"""The listening map: where the agent listens to its guide, drawn on the path it has driven.

Two colourings (Shift+L switches; L shows or hides the map):

* **influence** (the default for a model that sees guide inputs, a COIL
  model): how far the steering moves when the guide's advice moves, in
  degrees of steering per degree of advice, dA/dG (:mod:`coil_lab.agents.influence`)
  — slate = the advice changes nothing, through yellow to orange-red = the
  steering follows every change. Computed on the very input the network saw
  at each step, for the new points of each frame in one batched forward pass.
  The summary says the mean on straights and in corners so far.
* **agreement** (any driver): |A − G|, the gap in degrees between the
  driver's steering and the guide's suggestion for the same observation
  (white = right on the guide, through cyan and pink to red = its own way).
  With several guides the path takes the colour of the guide it follows most
  closely (dimmed where it is more than 2° from every guide). After each lap
  a summary says the share of control steps within 2° of the guide on
  straights and in corners (:mod:`coil_lab.agents.listening`).

A driver can disagree with its guide and still depend on it: the two
colourings answer different questions, the same two that ``eval --json``
reports as ``listening.influence`` and ``listening.agreement``. Where you
drove the path is your violet and is not counted.
"""

from __future__ import annotations

import numpy as np
import pygame

from coil_lab.agents.influence import InfluenceProbe
from coil_lab.agents.listening import TOLERANCE_DEG
from coil_lab.app.car_run import HUMAN_STEP
from coil_lab.app.hud import fitted
from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS, dimmed, guide_colour

# |A − G| (degrees) -> colour, interpolated between these stops.
STOPS = [(0.0, (240, 240, 250)), (2.0, (120, 215, 255)), (6.0, (250, 110, 210)), (15.0, (225, 40, 60))]
BINS = np.array([0.5, 1.0, 2.0, 3.0, 4.5, 6.0, 8.0, 10.5, 13.0, 15.0])
# |dA/dG| (degrees of steering per degree of advice) -> colour.
INFLUENCE_STOPS = [(0.0, (105, 115, 145)), (0.1, (150, 190, 120)), (0.4, (250, 215, 70)), (1.0, (255, 95, 40))]
INFLUENCE_BINS = np.array([0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.65, 0.8, 1.0])
NOT_MEASURED = (95, 95, 105)  # a point without an influence figure (before the map could measure it)
MODES = ("influence", "agreement")


def _interp(stops, v: float) -> tuple:
    for (a, ca), (b, cb) in zip(stops, stops[1:], strict=False):
        if v <= b:
            t = (v - a) / (b - a)
            return tuple(int(round(x + (y - x) * t)) for x, y in zip(ca, cb, strict=False))
    return stops[-1][1]


def diff_colour(deg: float) -> tuple:
    """The colour of a gap of ``deg`` degrees."""
    return _interp(STOPS, float(abs(deg)))


def influence_colour(deg_per_deg: float) -> tuple:
    """The colour of an influence of ``deg_per_deg`` (degrees of steering per degree of advice)."""
    return _interp(INFLUENCE_STOPS, float(abs(deg_per_deg)))


def _bin_colours(bins, colour, top):
    return [colour(v) for v in np.concatenate([[0.0], (bins[:-1] + bins[1:]) / 2, [top]])]


_BIN_COLOURS = _bin_colours(BINS, diff_colour, 15.0)
_INFLUENCE_COLOURS = _bin_colours(INFLUENCE_BINS, influence_colour, 1.0)


def switch_colouring(app) -> None:
    """Shift+L: the map's other colouring (influence ↔ agreement), said in a toast."""
    mode = app.painter.listening.toggle(app.run)
    if mode == "influence":
        app.toast("Listening map: influence — how much the guide's advice moves the steering")
    elif app.run.has_guide_input:
        app.toast("Listening map: agreement — how close the steering is to the guide's advice "
                  "(the % are the steps within 2° of it)")
    else:
        app.toast("Listening map: agreement (this driver never sees the advice, so influence does not apply)")


class ListeningMap:
    """Draws a car's path coloured by influence or by |A − G| (or nearest guide), its legend and summaries."""

    def __init__(self) -> None:
        self._key = None
        self._pts = np.zeros((0, 2))
        self._diff = np.zeros(0)
        self._near = np.zeros(0, dtype=int)
        self._infl = np.zeros(0)
        self._corner = np.zeros(0, dtype=bool)
        self._probe = None
        self._panel_key = None
        self._panel = None
        self.colouring = "auto"  # "auto": influence for a model with guide inputs, else agreement
        self.shown: dict = {}

    def mode(self, run) -> str:
        """The colouring drawn for ``run``: influence only where the driver has guide inputs."""
        if self.colouring == "agreement" or not getattr(run, "has_guide_input", False):
            return "agreement"
        return "influence"

    def toggle(self, run) -> str:
        """Switch to the other colouring; returns the one now drawn for ``run``."""
        self.colouring = "agreement" if self.mode(run) == "influence" else "influence"
        self._panel_key = None
        return self.mode(run)

    def _arrays(self, run):
        """The path as arrays, converted incrementally (only the steps added since the last frame)."""
        key = (id(run), run.episodes)
        n = len(run.path)
        if key != self._key or n < len(self._diff):
            self._key = key
            self._pts, self._diff, self._near = np.zeros((0, 2)), np.zeros(0), np.zeros(0, dtype=int)
            self._infl, self._corner = np.zeros(0), np.zeros(0, dtype=bool)
        have = len(self._diff)
        if n > have:
            new = np.asarray(run.path[have:], dtype=float)
            self._pts = np.vstack([self._pts, new[:, :2]])
            self._diff = np.concatenate([self._diff, new[:, 2]])
            self._near = np.concatenate([self._near, new[:, 3].astype(int)])
            corners = getattr(run, "corners", None)
            flags = [corners.is_corner(p) for p in new[:, :2]] if corners is not None else [False] * len(new)
            self._corner = np.concatenate([self._corner, np.asarray(flags, dtype=bool)])
        return self._pts, self._diff, self._near

    def _influence(self, run) -> np.ndarray:
        """|dA/dG| per path point (the largest over the guides; NaN where it was not measured), new points only."""
        have, n = len(self._infl), len(self._diff)
        if n <= have:
            return self._infl
        inputs = getattr(run, "inputs", [])[have:n]
        values = np.full(n - have, np.nan)
        idx = [i for i, x in enumerate(inputs) if x is not None]
        if idx and run.agent is not None:
            if self._probe is None or self._probe.driver is not run.agent:
                self._probe = InfluenceProbe(run.agent)
            _, sens, _ = self._probe.measure_many(np.stack([inputs[i] for i in idx]))
            values[idx] = np.abs(sens).max(axis=1)
        self._infl = np.concatenate([self._infl, values])
        return self._infl

    def draw_path(self, surf, cam, run) -> None:
        """The coloured path, under the cars."""
        pts, diff, near = self._arrays(run)
        mode = self.mode(run)
        infl = self._influence(run) if mode == "influence" else None
        self.shown = {"points": len(pts), "guides": len(run.guides), "mode": mode}
        if len(pts) < 2:
            return
        screen = cam.to_screen(pts)
        keep = _thin(screen, text.px(3))
        screen, diff, near = screen[keep], diff[keep], near[keep]
        if mode == "influence":
            values = infl[keep]
            codes = np.where(np.isnan(values), -98, np.searchsorted(INFLUENCE_BINS, np.nan_to_num(values)))
            colours = {c: _INFLUENCE_COLOURS[c] for c in np.unique(codes).tolist() if c >= 0}
            colours[-98] = NOT_MEASURED
        elif len(run.guides) > 1:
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

    def lines(self, run) -> list[str]:
        if self.mode(run) == "influence":
            return self._influence_lines(run)
        notes = []
        if self.colouring == "influence" and not getattr(run, "has_guide_input", False):
            notes = ["(this driver never sees the advice: influence does not apply)"]
        return notes + self._agreement_lines(run)

    def _influence_lines(self, run) -> list[str]:
        have = min(len(self._infl), len(self._corner))
        v, c = self._infl[:have], self._corner[:have]

        def mean(mask):
            x = v[mask & ~np.isnan(v)]
            return "–" if not len(x) else f"{x.mean():.2f}"

        if not have or np.all(np.isnan(v)):
            return ["(figures after the first steps)"]
        return [f"so far: straights {mean(~c)} · corners {mean(c)}", "(° the steering moves per ° of advice)"]

    @staticmethod
    def _agreement_lines(run) -> list[str]:
        laps = run.lap_listening[-3:]
        lines = [_lap_line(i + 1 + max(0, len(run.lap_listening) - 3), s) for i, s in enumerate(laps)]
        now = run.lap_meter.summary()
        if now["steps"]:
            lines.append(_lap_line(None, now))
        return lines or ["(figures after the first steps)"]

    def height(self, run) -> int:
        pad, row = text.px(10), text.line_height(12)
        return pad + row + self._legend_height(run) + row * len(self.lines(run)) + pad

    @staticmethod
    def _legend_height(run) -> int:
        """The scale bar with its labels (or the guides' key)."""
        return text.px(34)

    def draw_panel(self, surf, topleft, run, width: int) -> pygame.Rect:
        """The scale bar (or the guides' colours) and the lap summaries; returns the panel's rect."""
        lines = self.lines(run)
        key = (tuple(lines), width, tuple(n for n, _ in run.guides), text.get_scale(), self.mode(run))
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
        mode = self.mode(run)
        text.blit(surf, f"Listening: {mode} (Shift+L)", (x0 + pad, y0 + pad // 2), 12, COLOURS["title"], bold=True)
        y = y0 + pad // 2 + row + text.px(4)
        if mode == "influence":
            self._influence_bar(surf, pygame.Rect(x0 + pad, y, width - 2 * pad, text.px(10)))
        elif len(run.guides) > 1:
            self._guide_key(surf, (x0 + pad, y), run, width - 2 * pad)
        else:
            self._scale_bar(surf, pygame.Rect(x0 + pad, y, width - 2 * pad, text.px(10)))
        y += self._legend_height(run)

        for line in lines:  # a line longer than the panel closes up, then shrinks (never cut at its edge)
            shown, size = fitted(line, width - 2 * pad, 12, False)
            text.blit(surf, shown, (x0 + pad, y), size, COLOURS["text"])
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

    def _influence_bar(self, surf, rect) -> None:
        n = max(2, rect.width)
        for i in range(n):
            pygame.draw.line(surf, influence_colour(i / (n - 1)), (rect.left + i, rect.top),
                             (rect.left + i, rect.bottom))
        for v, label, anchor in ((0.0, "0: ignores it", "topleft"), (0.5, "0.5", "midtop"),
                                 (1.0, "1: follows it", "topright")):
            x = rect.left + int(v * (n - 1))
            pygame.draw.line(surf, COLOURS["muted"], (x, rect.bottom), (x, rect.bottom + text.px(3)))
            text.blit(surf, label, (x, rect.bottom + text.px(3)), 11, COLOURS["muted"], anchor=anchor)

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
    """A lap's agreement: the share of its steps within the tolerance (2°) of the advice, said as such (a bare
    "0 %" said nothing: issue 28)."""
    head = "this lap" if lap is None else f"lap {lap}"
    return (f"{head} within 2°: straights {_pct(s['straights']['within'])} · "
            f"corners {_pct(s['corners']['within'])}")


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
