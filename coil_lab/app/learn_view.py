"""Drawing Learn mode's panels: the live Figure 6, the learners' figures, the practising view, the controls.

Each function draws into a rectangle of a surface from what the learners'
handles (:class:`~coil_lab.agents.learner.LearnerHandle`) and display cars
(:class:`~coil_lab.app.live_car.LiveCar`) hold; nothing here changes them.
"""

from __future__ import annotations

import math

import numpy as np
import pygame

from coil_lab.ui import draw, text
from coil_lab.ui.camera import Camera
from coil_lab.ui.car import draw_car
from coil_lab.ui.palette import COLOURS
from coil_lab.ui.track import GroundPainter, draw_cones

CONTROLS = [("Space", "pause / resume training"), ("S", "save the models now"), ("X", "stop training"),
            ("R", "restart with another seed"), ("[ / ]", "display cars slower / faster"),
            ("Tab", "whose practice to show"), ("F1", "help"), ("Esc", "quit")]
TEXT = (235, 235, 240)
DIM = (150, 156, 170)


def fit(line: str, width_px: int, size: float = 12) -> str:
    """``line`` cut (with an ellipsis) to ``width_px`` pixels at ``size``."""
    if text.width(line, size) <= width_px:
        return line
    while line and text.width(line + "…", size) > width_px:
        line = line[:-1]
    return line + "…"


def nice_ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    """About ``n`` round tick values covering [lo, hi]."""
    span = max(hi - lo, 1e-9)
    raw = span / max(1, n)
    mag = 10 ** math.floor(math.log10(raw))
    step = min((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw), default=10 * mag)
    start = math.ceil(lo / step) * step
    return [start + i * step for i in range(int((hi - start) / step) + 1)]


def steps_label(v: float) -> str:
    return f"{v / 1e6:g}M" if v >= 1e6 else f"{v / 1e3:g}k" if v >= 1e3 else f"{v:g}"


class ChartCache:
    """The chart drawn again only when its data or size changed (a frame then costs one blit)."""

    def __init__(self) -> None:
        self._key = None
        self._image: pygame.Surface | None = None

    def draw(self, surf, rect: pygame.Rect, series: list[dict], x_max: int) -> None:
        key = (rect.size, x_max, tuple((s["name"], len(s["t"]), s.get("first")) for s in series))
        if key != self._key or self._image is None:
            self._image = pygame.Surface(rect.size, pygame.SRCALPHA)
            draw_chart(self._image, self._image.get_rect(), series, x_max)
            self._key = key
        surf.blit(self._image, rect.topleft)


def draw_chart(surf, rect: pygame.Rect, series: list[dict], x_max: int) -> None:
    """The live Figure 6: mean training-episode reward per update against steps, one line per learner; each
    learner's first 3-lap episode marked with its step count. ``series``: dicts of name, colour, t, r, first."""
    draw.panel(surf, rect)
    pad_l, pad_r, pad_t, pad_b = text.px(46), text.px(10), text.px(26), text.px(30)
    text.blit(surf, "Figure 6, live: average episode reward per update", (rect.x + text.px(10), rect.y + text.px(6)),
              13, TEXT, bold=True)
    plot = pygame.Rect(rect.x + pad_l, rect.y + pad_t, max(10, rect.w - pad_l - pad_r), max(10, rect.h - pad_t - pad_b))
    values = [v for s in series for v in s["r"]]
    lo, hi = (min(values), max(values)) if values else (-100.0, 100.0)
    if hi - lo < 1e-6:
        lo, hi = lo - 1, hi + 1
    margin = 0.06 * (hi - lo)
    lo, hi = lo - margin, hi + margin
    x_max = max(1, int(x_max))

    def px(t, r):
        return (plot.x + plot.w * min(1.0, t / x_max), plot.bottom - plot.h * (r - lo) / (hi - lo))

    pygame.draw.rect(surf, (24, 27, 34), plot)
    for v in nice_ticks(lo, hi, 4):
        y = px(0, v)[1]
        pygame.draw.line(surf, (48, 53, 64), (plot.x, y), (plot.right, y))
        text.blit(surf, f"{v:g}", (rect.x + text.px(4), y - text.px(7)), 11, DIM)
    for v in nice_ticks(0, x_max, 5):
        x = px(v, lo)[0]
        pygame.draw.line(surf, (48, 53, 64), (x, plot.y), (x, plot.bottom))
        label = steps_label(v)
        lx = min(x - text.width(label, 11) / 2, rect.right - text.width(label, 11) - text.px(4))
        text.blit(surf, label, (lx, plot.bottom + text.px(3)), 11, DIM)
    text.blit(surf, "timesteps", (plot.right - text.width("timesteps", 11), plot.bottom + text.px(15)), 11, DIM)
    taken: list = []
    for s in series:
        pts = [px(t, r) for t, r in zip(s["t"], s["r"], strict=True)]
        if len(pts) >= 2:
            draw.polyline(surf, s["colour"], pts, width=2)
        elif pts:
            draw.disc(surf, s["colour"], pts[0], 3)
        if s.get("first") is not None:
            x = px(s["first"], lo)[0]
            pygame.draw.line(surf, s["colour"], (x, plot.y), (x, plot.bottom), 1)
            label = f"{s['name']} laps 3: {s['first']:,} steps"
            y = plot.y + text.px(4) + len(taken) * text.line_height(11)
            lx = min(x + text.px(4), plot.right - text.width(label, 11) - text.px(2))
            text.blit(surf, label, (lx, y), 11, s["colour"], bold=True)
            taken.append(label)


def fmt_time(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "–"
    seconds = max(0, int(seconds))
    return f"{seconds // 60}:{seconds % 60:02d}"


def learner_lines(h, car) -> list[tuple[str, tuple]]:
    """Lines of figures for one learner: state, steps, steps/s, time left, σ, listening; its error."""
    left = (h.target_steps - h.steps) / h.steps_per_s if h.steps_per_s > 0 and not h.finished else None
    sigma = f"σ {h.sigma_deg:.1f}°" if h.sigma_deg is not None else "σ –"
    state = {"starting": "starting (loading torch)…", "training": "training", "paused": "paused",
             "done": "done", "stopped": "stopped", "failed": "failed"}[h.state]
    lines = [(f"{h.name.upper()}: {state}", car.colour),
             (f"{h.steps:,} / {h.target_steps:,} steps · {h.steps_per_s:,.0f} steps/s · {fmt_time(left)} left · "
              f"{sigma}", TEXT)]
    if car is not None and car._probe is not None:
        now = car.listening_now
        lines.append((f"listening: the guide's influence {now:.2f}°/° on the display drive" if now is not None
                      else "listening: measured once the car drives", TEXT))
    if h.error:
        lines.append((h.error, COLOURS["bad"]))
    elif car is not None and car.error:
        lines.append((car.error, COLOURS["bad"]))
    if h.saved:
        lines.append((f"saved {h.saved[-1]}", DIM))
    return lines


def draw_influence(surf, rect: pygame.Rect, car) -> None:
    """A small line of the guide's influence (°/°) over training for a COIL car."""
    pts = car.influence
    if len(pts) < 2:
        return
    hi = max(1e-6, max(v for _, v in pts)) * 1.1
    t_max = max(1, pts[-1][0])
    xy = [(rect.x + rect.w * t / t_max, rect.bottom - rect.h * v / hi) for t, v in pts]
    pygame.draw.rect(surf, (24, 27, 34), rect)
    draw.polyline(surf, car.colour, xy, width=2)


class TrackPanel:
    """A track drawn to fit a rectangle (its own ground cache), with cars or a path on it."""

    def __init__(self) -> None:
        self.ground = GroundPainter()
        self.camera = Camera((10, 10), 10.0)
        self._fit = None
        self._image: pygame.Surface | None = None  # ground and cones, drawn once per track and size

    def draw_track(self, surf, rect: pygame.Rect, track) -> pygame.Surface:
        view = surf.subsurface(rect)
        key = (id(track), rect.size)
        if self._fit != key:
            self.camera = Camera(rect.size, 10.0)
            self.camera.fit(self.ground.geometry(track).outline, margin=0.03)
            self._fit = key
            image = pygame.Surface(rect.size).convert() if pygame.display.get_surface() else pygame.Surface(rect.size)
            self.ground.draw(image, self.camera, track)
            cam = self.camera
            for side, left in ((track.left, True), (track.right, False)):
                if len(side):
                    draw_cones(image, cam.to_screen(np.asarray(side)), left, max(2.0, 0.12 * cam.scale))
            self._image = image
        view.blit(self._image, (0, 0))
        return view

    def draw_car(self, view, pose, spec, steering_deg: float, colour, crashed: bool = False):
        return draw_car(view, self.camera, pose, spec, steering_deg, colour, crashed=crashed,
                        min_length_px=text.px(22))

    def draw_path(self, view, path, colour) -> None:
        if len(path) >= 2:
            pts = self.camera.to_screen(np.asarray([(p[0], p[1]) for p in path]))
            draw.polyline(view, colour, pts.tolist(), width=2)


def draw_help(surf) -> None:
    w, h = surf.get_size()
    rect = pygame.Rect(w // 2 - text.px(260), h // 2 - text.px(170), text.px(520), text.px(340))
    draw.panel(surf, rect, alpha=240)
    y = rect.y + text.px(12)
    text.blit(surf, "Learn: RL and COIL training, live", (rect.x + text.px(16), y), 16, TEXT, bold=True)
    y += text.px(30)
    lines = ["Each learner trains in its own process, exactly as `train` would. After every PPO update the",
             "display car drives its newest policy (no noise) on a track it never trains on.",
             "Practising: one of its own training episodes, with the noisy steering it samples.", ""]
    for line in lines:
        text.blit(surf, line, (rect.x + text.px(16), y), 12, DIM)
        y += text.line_height(12)
    for key, what in CONTROLS:
        text.blit(surf, key, (rect.x + text.px(16), y), 13, TEXT, bold=True)
        text.blit(surf, what, (rect.x + text.px(110), y), 13, TEXT)
        y += text.line_height(13) + text.px(2)
    text.blit(surf, "F1 or Esc closes this help", (rect.x + text.px(16), rect.bottom - text.px(24)), 12, DIM)


def draw_question(surf, lines: list[str]) -> None:
    w, h = surf.get_size()
    width = max(text.width(line, 14) for line in lines) + text.px(40)
    rect = pygame.Rect(w // 2 - width // 2, h // 2 - text.px(60), width, text.px(40) + len(lines) * text.line_height(14))
    draw.panel(surf, rect, alpha=245, border=COLOURS["bad"])
    for i, line in enumerate(lines):
        text.blit(surf, line, (rect.x + text.px(20), rect.y + text.px(20) + i * text.line_height(14)), 14, TEXT,
                  bold=i == 0)
