"""A top-down drawing of the world on a pygame ``Surface`` (no window, no display needed).

Used by the environment's ``render_mode="rgb_array"``. It draws with the
shared UI layer (:mod:`coil_lab.ui`): the same camera, palette, cones and car
as the desktop app, without the app's overlays and panels.
"""

from __future__ import annotations

import numpy as np
import pygame

from coil_lab.sim import LEFT
from coil_lab.ui.camera import Camera
from coil_lab.ui.car import draw_car
from coil_lab.ui.palette import COLOURS
from coil_lab.ui.track import cone_radius_px, draw_cones

__all__ = ["Camera", "TopDownRenderer"]


class TopDownRenderer:
    """Draws track, cones, the perception overlay and the car, the whole track in view."""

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
        surf.fill(COLOURS["background"])
        pygame.draw.aalines(surf, COLOURS["centre_line"], True, cam.to_screen(world.track.centre_line).tolist())
        seen = None
        if perception is not None:
            seen = np.zeros(len(world.cone_positions), dtype=bool)
            seen[list(perception.detected_set)] = True
        draw_cones(surf, cam.to_screen(world.cone_positions), world.cone_side == LEFT,
                   max(2.0, cone_radius_px(cam, world.config.cone_radius)), seen=seen, dim_unseen=seen is not None)
        if perception is not None:
            for est in (perception.left, perception.right):
                if len(est.curve) > 1:
                    pygame.draw.aalines(surf, COLOURS["spline"], False, cam.to_screen(est.curve).tolist())
            for p in cam.to_screen(perception.samples_world):
                pygame.draw.circle(surf, COLOURS["sample"], p, 3)
        colour = COLOURS["crash"] if world.crash else COLOURS["car"]
        draw_car(surf, cam, world.pose, world.config.car, world.steering_deg, colour, min_length_px=12)
        return surf

    def rgb_array(self, world, perception=None) -> np.ndarray:
        surf = self.draw(world, perception)
        return np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2)).copy()
