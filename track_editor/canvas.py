"""The canvas: the view of the track (camera, grid, snapping) and the drawing of what is being edited.

:class:`Canvas` owns the camera and the canvas rectangle, turns screen pixels
into world metres and back, and draws the grid, the asphalt, the cones, the
centre line with its control points, the start line, the scale bar and the
current tool's hint. The validation callouts (:mod:`track_editor.callouts`)
and the test-drive (:mod:`track_editor.drive_view`) draw on top of it.
"""

from __future__ import annotations

import math

import numpy as np
import pygame

from coil_lab.tracks import geometry as geo
from coil_lab.ui import draw, text
from coil_lab.ui import track as track_draw
from coil_lab.ui.camera import Camera, nice_length
from coil_lab.ui.car import draw_car
from coil_lab.ui.palette import COLOURS as PALETTE
from track_editor.document import LEFT, SIDES, EditorState

# The shared palette, plus the few colours only the editor draws (grid, control points, selection).
COLOURS = dict(PALETTE)
COLOURS.update({
    "grid_major": (48, 54, 65),
    "axis": (75, 82, 96),
    "control": (240, 240, 245),
    "control_fill": (120, 200, 255),
    "spline": (150, 158, 175),
    "select": (255, 255, 255),
    "box": PALETTE["left"],
})
DEFAULT_SCALE = 24.0  # pixels per metre of a new canvas: ~40 m across 1000 pixels, a paper-sized track (~100 m long)
MIN_SCALE, MAX_SCALE = 1.0, 400.0
SNAP_STEPS = ["0.05", "0.1", "0.25", "0.5", "1", "2"]
DEFAULT_SNAP = 0.25  # a quarter of a metre: a tenth of the paper's track width


def fmt_step(v: float) -> str:
    return f"{v:g}"


class Canvas:
    """The part of the window that shows the track: its rectangle, camera, grid and snapping."""

    def __init__(self, rect: pygame.Rect) -> None:
        self.rect = pygame.Rect(rect)
        self.camera = Camera(self.rect.size, scale=DEFAULT_SCALE)
        self.camera.follow = False
        self.grid = True
        self.snap = True
        self.snap_step = DEFAULT_SNAP
        self.grid_step = 1.0
        self._dense_key = None
        self._dense = None

    def set_rect(self, rect: pygame.Rect) -> None:
        self.rect = pygame.Rect(rect)
        self.camera.resize(self.rect.size)

    # ------------------------------------------------------------------ coordinates
    def to_screen(self, pts) -> np.ndarray:
        out = self.camera.to_screen(pts)
        out[:, 0] += self.rect.left
        out[:, 1] += self.rect.top
        return out

    def to_world(self, px) -> np.ndarray:
        return self.camera.to_world((px[0] - self.rect.left, px[1] - self.rect.top))

    def snapped(self, p) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        if not self.snap:
            return p
        return np.round(p / self.snap_step) * self.snap_step

    def fit(self, state: EditorState) -> None:
        pts = [a for a in (state.left, state.right, state.control_points) if len(a)]
        if not pts:
            self.camera.centre = np.zeros(2)
            self.camera.scale = DEFAULT_SCALE
            return
        allp = np.vstack(pts)
        if np.ptp(allp, axis=0).max() < 1.0:
            self.camera.centre = allp.mean(axis=0)
            return
        self.camera.fit(allp, margin=0.08)

    def zoom(self, factor: float, about_px=None) -> None:
        about_px = about_px or self.rect.center
        before = self.to_world(about_px)
        self.camera.scale = float(np.clip(self.camera.scale * factor, MIN_SCALE, MAX_SCALE))
        self.camera.centre = self.camera.centre + (before - self.to_world(about_px))  # keep the point under the mouse

    def look_at(self, point, min_scale: float = 20.0) -> None:
        self.camera.centre = np.asarray(point, dtype=float)
        self.camera.scale = max(self.camera.scale, min_scale)

    def dense_centre(self, state: EditorState) -> np.ndarray | None:
        """The centre-line spline, sampled every 0.2 m (cached per state)."""
        if len(state.control_points) < 3 or state.build_error:
            return None
        if self._dense_key is not state:
            try:
                self._dense = geo.closed_spline(state.control_points, 0.2)
            except ValueError:
                self._dense = None
            self._dense_key = state
        return self._dense

    # ------------------------------------------------------------------ drawing
    def surface(self, scr: pygame.Surface) -> pygame.Surface:
        """The canvas's part of the window, in the camera's own pixel coordinates."""
        return scr.subsurface(self.rect.clip(scr.get_rect()))

    def draw(self, surf: pygame.Surface, ed) -> None:
        """Grid and track on the canvas surface (see :meth:`surface`)."""
        if self.grid:
            self.draw_grid(surf)
        self.draw_track(surf, ed)

    def draw_grid(self, surf: pygame.Surface) -> None:
        """Minor lines about every 14+ px (a 1-2-5 step in metres), major lines every 5, and the axes."""
        cam = self.camera
        step = max(nice_length(28 / cam.scale), 0.1)
        while step * cam.scale < 14:
            step *= 2
        track_draw.draw_grid(surf, cam, spacing=step, colour=COLOURS["grid"])
        track_draw.draw_grid(surf, cam, spacing=step * 5, colour=COLOURS["grid_major"])
        ox, oy = cam.point(0.0, 0.0)
        w, h = surf.get_size()
        pygame.draw.line(surf, COLOURS["axis"], (ox, 0), (ox, h))
        pygame.draw.line(surf, COLOURS["axis"], (0, oy), (w, oy))
        self.grid_step = step

    def draw_track(self, surf: pygame.Surface, ed) -> None:
        cam, s = self.camera, ed.doc.state
        if len(s.left) >= 3 and len(s.right) >= 3:  # asphalt between the two boundaries
            pl, pr = cam.to_screen(s.left), cam.to_screen(s.right)
            outer, inner = (pl, pr) if abs(geo.signed_area(s.left)) >= abs(geo.signed_area(s.right)) else (pr, pl)
            layer = pygame.Surface(surf.get_size(), pygame.SRCALPHA)
            pygame.draw.polygon(layer, (*COLOURS["asphalt"], 200), outer.tolist())
            pygame.draw.polygon(layer, (0, 0, 0, 0), inner.tolist())
            surf.blit(layer, (0, 0))
        dense = self.dense_centre(s)
        if dense is not None:
            draw.dashed_polyline(surf, COLOURS["spline"], cam.to_screen(dense), dash=6, gap=6)
        elif len(s.control_points) >= 2:
            pygame.draw.aalines(surf, COLOURS["spline"], False, cam.to_screen(s.control_points).tolist())
        self._draw_cones(surf, ed)
        self._draw_control_points(surf, ed)
        if s.cone_count or s.has_centre_line:
            self.draw_start(surf, s)

    def cone_px(self, cone_radius: float) -> float:
        """A cone's drawn radius (the shared UI layer's rule: true size, never too small to see)."""
        return track_draw.cone_radius_px(self.camera, cone_radius)

    def _draw_cones(self, surf, ed) -> None:
        s, cam = ed.doc.state, self.camera
        r = self.cone_px(ed.cone_radius)
        for side in SIDES:
            pts = s.side(side)
            if not len(pts):
                continue
            sp = cam.to_screen(pts)
            if len(sp) >= 2:
                pygame.draw.aalines(surf, COLOURS[f"{side}_dim"], len(sp) >= 3, sp.tolist())
            rings = {i: (COLOURS["select"], 2) for i in ed.selection[side]}
            if ed.hover is not None and ed.hover[:2] == ("cone", side) and ed.hover[2] not in rings:
                rings[ed.hover[2]] = (COLOURS["select"], 1)
            track_draw.draw_cones(surf, sp, side == LEFT, r, rings=rings)
            if cam.scale > 9:  # ring each side's first cone: its driving order starts there
                draw.ring(surf, COLOURS["select"], sp[0], r + 1.5, 1)

    def _draw_control_points(self, surf, ed) -> None:
        s = ed.doc.state
        if not len(s.control_points):
            return
        for i, p in enumerate(self.camera.to_screen(s.control_points)):
            rect = pygame.Rect(0, 0, 11, 11)
            rect.center = (int(p[0]), int(p[1]))
            selected = i == ed.selected_control
            lit = selected or ed.hover == ("control", i)
            pygame.draw.rect(surf, COLOURS["control_fill"] if lit else COLOURS["background"], rect)
            pygame.draw.rect(surf, COLOURS["control"], rect, 2 if selected else 1)
            if ed.tool.name == "centre" or selected:
                text.blit(surf, str(i), (rect.right + 3, rect.top - 8), 12, COLOURS["muted"])

    def draw_start(self, surf, s: EditorState) -> None:
        """The chequered start/finish line across the track and an arrow in the driving direction."""
        cam = self.camera
        h = np.array([math.cos(s.start_heading), math.sin(s.start_heading)])
        n = np.array([-h[1], h[0]])
        half = s.width / 2
        if len(s.left) and len(s.right):
            half = max(float(np.hypot(*(s.left - s.start_position).T).min()),
                       float(np.hypot(*(s.right - s.start_position).T).min()), 0.2)
        half = min(half, 10.0)
        track_draw.draw_start_line(surf, cam, (s.start_position - n * half, s.start_position + n * half), h)
        length = max(0.8, 34 / cam.scale)
        start = cam.point(*(s.start_position + h * 0.1 * length))
        draw.arrow(surf, COLOURS["good"], start, -s.start_heading, length * cam.scale, width=3, head=10)

    def draw_box(self, scr, press_world, mouse_px) -> None:
        """The rectangle of a box-select in progress (window coordinates)."""
        a = self.to_screen([press_world])[0]
        r = pygame.Rect(min(a[0], mouse_px[0]), min(a[1], mouse_px[1]),
                        abs(mouse_px[0] - a[0]), abs(mouse_px[1] - a[1]))
        box = pygame.Surface(r.size, pygame.SRCALPHA)
        box.fill((*COLOURS["box"], 40))
        scr.blit(box, r.topleft)
        pygame.draw.rect(scr, COLOURS["box"], r, 1)

    def draw_scale_bar(self, surf, car) -> None:
        """The shared 1-2-5 scale bar, and the world's car drawn to scale beside it (canvas surface)."""
        cam = self.camera
        x0, y0 = text.px(18), surf.get_height() - text.px(14)
        back = pygame.Surface((max(text.px(150), int(car.length * cam.scale) + text.px(60)) + text.px(90),
                               text.px(34)), pygame.SRCALPHA)
        back.fill((20, 22, 28, 170))
        surf.blit(back, (x0 - text.px(8), y0 - text.px(28)))
        bar = track_draw.draw_scale_bar(surf, cam, (x0, y0), colour=COLOURS["text"])
        label = text.blit(surf, "car", (bar.right + text.px(14), y0 - text.px(4)), 12, COLOURS["muted"],
                          anchor="bottomleft")
        at = cam.to_world((label.right + text.px(6) + car.length * cam.scale / 2, label.centery))
        draw_car(surf, cam, (float(at[0]), float(at[1]), 0.0), car, 0.0, COLOURS["car"], min_length_px=0)


__all__ = ["COLOURS", "Canvas", "DEFAULT_SCALE", "SNAP_STEPS", "fmt_step"]
