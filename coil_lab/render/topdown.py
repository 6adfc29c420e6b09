"""A top-down drawing of the world on a pygame ``Surface`` (no window, no display needed).

Used by the environment's ``render_mode="rgb_array"``; the desktop app draws
richer frames with its own renderer.
"""

from __future__ import annotations

import math

import numpy as np
import pygame

from coil_lab.render.palette import PALETTE
from coil_lab.sim import LEFT


class Camera:
    """World metres -> screen pixels (y flipped)."""

    def __init__(self, size: tuple[int, int], centre=(0.0, 0.0), scale: float = 10.0) -> None:
        self.size = size
        self.centre = np.asarray(centre, dtype=float)
        self.scale = float(scale)

    def fit(self, points: np.ndarray, margin: float = 0.06) -> None:
        lo, hi = points.min(axis=0), points.max(axis=0)
        self.centre = (lo + hi) / 2
        span = np.maximum(hi - lo, 1e-6)
        w, h = self.size
        self.scale = min(w * (1 - 2 * margin) / span[0], h * (1 - 2 * margin) / span[1])

    def to_screen(self, pts) -> np.ndarray:
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        w, h = self.size
        out = np.empty_like(pts)
        out[:, 0] = (pts[:, 0] - self.centre[0]) * self.scale + w / 2
        out[:, 1] = h / 2 - (pts[:, 1] - self.centre[1]) * self.scale
        return out

    def to_world(self, px) -> np.ndarray:
        w, h = self.size
        return np.array([(px[0] - w / 2) / self.scale + self.centre[0], (h / 2 - px[1]) / self.scale + self.centre[1]])


class TopDownRenderer:
    """Draws track, cones, the perception overlay and the car."""

    def __init__(self, size: tuple[int, int] = (640, 480)) -> None:
        self.size = size
        self.surface = pygame.Surface(size)
        self.camera = Camera(size)
        self._fitted_to = None

    def draw(self, world, perception=None) -> pygame.Surface:
        surf = self.surface
        if self._fitted_to is not world.track:
            self.camera.fit(np.vstack([world.track.left, world.track.right]))
            self._fitted_to = world.track
        cam = self.camera
        surf.fill(PALETTE["background"])
        centre = cam.to_screen(world.track.centre_line)
        pygame.draw.aalines(surf, PALETTE["centre_line"], True, centre.tolist())
        radius = max(2, int(round(world.config.cone_radius * cam.scale)))
        detected = frozenset() if perception is None else perception.detected_set
        pts = cam.to_screen(world.cone_positions)
        for i, (p, side) in enumerate(zip(pts, world.cone_side)):
            colour = PALETTE["left"] if side == LEFT else PALETTE["right"]
            pygame.draw.circle(surf, colour, p, radius)
            if i in detected:
                pygame.draw.circle(surf, PALETTE["detected"], p, radius + 2, 1)
        if perception is not None:
            for est in (perception.left, perception.right):
                if len(est.curve) > 1:
                    pygame.draw.aalines(surf, PALETTE["spline"], False, cam.to_screen(est.curve).tolist())
            for p in cam.to_screen(perception.samples_world):
                pygame.draw.circle(surf, PALETTE["sample"], p, 3)
        x, y, h = world.pose
        corners = cam.to_screen(world.car_corners())
        colour = PALETTE["crash"] if world.crash else PALETTE["car"]
        pygame.draw.polygon(surf, colour, corners.tolist())
        nose = cam.to_screen([(x + math.cos(h) * world.config.car.length / 2,
                               y + math.sin(h) * world.config.car.length / 2)])[0]
        pygame.draw.line(surf, PALETTE["text"], cam.to_screen([(x, y)])[0], nose, 2)
        return surf

    def rgb_array(self, world, perception=None) -> np.ndarray:
        surf = self.draw(world, perception)
        return np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2)).copy()
