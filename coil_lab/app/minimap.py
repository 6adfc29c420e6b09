"""The minimap: the whole track, small, with every car on it (and the main view's frame)."""

from __future__ import annotations

import numpy as np
import pygame

from coil_lab.ui import draw, text
from coil_lab.ui.camera import Camera
from coil_lab.ui.palette import COLOURS

SIZE = (220, 160)


def minimap_size() -> tuple[int, int]:
    return text.px(SIZE[0]), text.px(SIZE[1])


class Minimap:
    def __init__(self) -> None:
        self._key = None
        self._base = None
        self._cam = Camera(minimap_size())

    @property
    def size(self) -> tuple[int, int]:
        return minimap_size()

    def draw(self, surf, topleft, geometry, runs, focus: int, view_cam) -> pygame.Rect:
        key = (id(geometry), self.size)
        if key != self._key:
            self._cam = Camera(self.size)
            self._base = draw.fast(self._render(geometry))
            self._key = key
        rect = self._base.get_rect(topleft=topleft)
        surf.blit(self._base, rect)
        cam = self._cam
        w, h = view_cam.size
        corners = [view_cam.to_world(p) for p in ((0, 0), (w, 0), (w, h), (0, h))]
        frame = cam.to_screen(np.array(corners)) + rect.topleft
        clip = surf.get_clip()
        surf.set_clip(rect.inflate(-2, -2))
        pygame.draw.lines(surf, (120, 128, 146), True, frame.tolist(), 1)
        for i, run in enumerate(runs):
            x, y, _ = run.pose
            p = cam.to_screen([(x, y)])[0] + rect.topleft
            draw.disc(surf, run.colour, p, text.px(5 if i == focus else 3.5),
                      outline=(255, 255, 255) if i == focus else None)
        surf.set_clip(clip)
        return rect

    def _render(self, g) -> pygame.Surface:
        out = pygame.Surface(self.size, pygame.SRCALPHA)
        draw.panel(out, out.get_rect())
        self._cam.fit(g.outline, margin=0.08)
        cam = self._cam
        pygame.draw.polygon(out, (70, 76, 90), cam.to_screen(g.outer).tolist())
        pygame.draw.polygon(out, (*COLOURS["panel"], 230), cam.to_screen(g.inner).tolist())
        pygame.draw.aalines(out, COLOURS["left"], True, cam.to_screen(g.left_line).tolist())
        pygame.draw.aalines(out, COLOURS["right"], True, cam.to_screen(g.right_line).tolist())
        a, b = cam.to_screen(np.array(g.start))
        pygame.draw.line(out, COLOURS["start"], a, b, 2)
        return out
