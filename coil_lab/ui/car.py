"""Drawing a car: body, windscreen, rear wing and four wheels (the front ones steered), in the car's colour.

Every outline is in the car's own frame, in fractions of its half length and
half width, so a 2 m car and the paper's 0.94 m × 0.41 m car look alike. A car
smaller on screen than ``min_length_px`` is drawn at that length (and its
width in proportion), so it stays readable when the whole track is in view.
"""

from __future__ import annotations

import math

import numpy as np
import pygame

from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS

# The car's outline, windscreen and rear wing in units of its half length / half width (nose at +1).
_BODY = np.array([(1.0, 0.55), (0.8, 0.9), (-0.85, 0.9), (-1.0, 0.75), (-1.0, -0.75), (-0.85, -0.9), (0.8, -0.9),
                  (1.0, -0.55)])
_GLASS = np.array([(0.55, 0.7), (0.18, 0.78), (0.18, -0.78), (0.55, -0.7)])
_REAR = np.array([(-0.7, 0.85), (-0.95, 0.85), (-0.95, -0.85), (-0.7, -0.85)])
_WHEEL = np.array([(0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5), (0.5, -0.5)])


def car_outline(pose, length: float, width: float, wheelbase: float, steering_deg: float = 0.0) -> np.ndarray:
    """World points of the four wheels (4 × 4), then the body, windscreen and rear wing."""
    x, y, heading = pose
    hl, hw = length / 2, width / 2
    wheel = _WHEEL * (0.25 * length, 0.26 * width)
    d = math.radians(steering_deg)
    cd, sd = math.cos(d), math.sin(d)
    front = wheel @ np.array([[cd, sd], [-sd, cd]])
    axle = min(wheelbase, 0.72 * length) / 2
    parts = [shape + (ax, side * hw) for ax, shape in ((-axle, wheel), (axle, front)) for side in (-1.0, 1.0)]
    parts += [_BODY * (hl, hw), _GLASS * (hl, hw), _REAR * (hl, hw)]
    local = np.vstack(parts)
    c, s = math.cos(heading), math.sin(heading)
    return np.column_stack([x + local[:, 0] * c - local[:, 1] * s, y + local[:, 0] * s + local[:, 1] * c])


def drawn_size(cam, length: float, width: float, min_length_px: float) -> tuple[float, float]:
    """The car's length and width (m) as drawn: true size, or enlarged to ``min_length_px`` on screen."""
    if length * cam.scale >= min_length_px:
        return length, width
    k = min_length_px / (length * cam.scale)
    return length * k, width * k


def draw_car(surf, cam, pose, spec, steering_deg: float, colour, *, alpha: int = 255, crashed: bool = False,
             min_length_px: float | None = None) -> pygame.Rect | None:
    """Draw a car with ``spec`` (length, width, wheelbase) at ``pose``; returns its screen box (None off screen)."""
    min_px = text.px(30) if min_length_px is None else min_length_px
    length, width = drawn_size(cam, spec.length, spec.width, min_px)
    k = length / spec.length
    pts = cam.to_screen(car_outline(pose, length, width, spec.wheelbase * k, steering_deg))
    lo = pts.min(axis=0) - 3
    hi = pts.max(axis=0) + 3
    w, h = surf.get_size()
    if hi[0] < 0 or hi[1] < 0 or lo[0] > w or lo[1] > h:
        return None
    target = surf
    if alpha < 255:
        target = pygame.Surface((int(hi[0] - lo[0]) + 1, int(hi[1] - lo[1]) + 1), pygame.SRCALPHA)
        pts = pts - lo
    n_body, n_glass = len(_BODY), len(_GLASS)
    for i in range(4):
        draw.polygon(target, COLOURS["tyre"], pts[4 * i:4 * i + 4].tolist())
    k0 = 16
    body = pts[k0:k0 + n_body]
    edge = COLOURS["crash"] if crashed else tuple(min(255, v + 70) for v in colour)
    draw.polygon(target, colour, body.tolist(), outline=edge)
    draw.polygon(target, COLOURS["glass"], pts[k0 + n_body:k0 + n_body + n_glass].tolist())
    draw.polygon(target, tuple(int(v * 0.75) for v in colour), pts[k0 + n_body + n_glass:].tolist())
    if crashed:
        pygame.draw.lines(target, COLOURS["crash"], True, body.tolist(), 3)
    if target is not surf:
        target.set_alpha(alpha)
        surf.blit(target, (int(lo[0]), int(lo[1])))
    return pygame.Rect(int(lo[0]), int(lo[1]), int(hi[0] - lo[0]), int(hi[1] - lo[1]))


def front_axle(pose, spec, cam=None, min_length_px: float | None = None) -> tuple[float, float]:
    """The world point in the middle of the (drawn) front axle."""
    length = spec.length
    if cam is not None:
        length, _ = drawn_size(cam, spec.length, spec.width, text.px(30) if min_length_px is None else min_length_px)
    axle = min(spec.wheelbase * length / spec.length, 0.72 * length) / 2
    x, y, h = pose
    return x + math.cos(h) * axle, y + math.sin(h) * axle
