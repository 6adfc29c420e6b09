"""The world as the class sees it: grass, the asphalt band, cones, the start line and the cars.

Static geometry (the asphalt polygons, the smooth boundary lines) is built
once per track; each frame only transforms it through the camera. Cones are
drawn where pymunk has them now, so knocked cones fly, and are dimmed when the
"detected cones" overlay is on and the car does not see them.
"""

from __future__ import annotations

import math

import numpy as np
import pygame

from coil_lab.app import draw
from coil_lab.app.theme import COLOURS
from coil_lab.sim import LEFT
from coil_lab.tracks import geometry as geo

EDGE = 0.35  # asphalt beyond the cone line, metres

# The car's outline, windscreen and rear wing in units of its half length / half width (nose at +1).
_BODY = np.array([(1.0, 0.55), (0.8, 0.9), (-0.85, 0.9), (-1.0, 0.75), (-1.0, -0.75), (-0.85, -0.9), (0.8, -0.9),
                  (1.0, -0.55)])
_GLASS = np.array([(0.55, 0.7), (0.18, 0.78), (0.18, -0.78), (0.55, -0.7)])
_REAR = np.array([(-0.7, 0.85), (-0.95, 0.85), (-0.95, -0.85), (-0.7, -0.85)])


class TrackGeometry:
    """Smooth boundaries and the asphalt band of one track, in world metres."""

    def __init__(self, track) -> None:
        self.track = track
        sides = []
        for side, sign in ((track.left, 1.0), (track.right, -1.0)):
            dense = geo.closed_spline(np.asarray(side, dtype=float), 0.4)
            normals = geo.left_normals(geo.tangents_closed(dense))
            sides.append((dense, dense + sign * EDGE * normals))
        (self.left_line, left_edge), (self.right_line, right_edge) = sides
        if abs(geo.signed_area(left_edge)) >= abs(geo.signed_area(right_edge)):
            self.outer, self.inner = left_edge, right_edge
        else:
            self.outer, self.inner = right_edge, left_edge
        pts = np.vstack([track.left, track.right])
        self.bounds = (pts.min(axis=0) - 2.0, pts.max(axis=0) + 2.0)
        width = float(np.median(track.widths)) if len(track.left) else 2.5
        h = track.start_heading
        normal = np.array([-math.sin(h), math.cos(h)])
        self.start = (track.start_position - normal * (width / 2 + EDGE), track.start_position + normal * (width / 2 + EDGE))
        self.start_dir = np.array([math.cos(h), math.sin(h)])


class SceneRenderer:
    """Draws the track, the cones and the cars through a :class:`~coil_lab.app.camera.ViewCamera`."""

    def __init__(self) -> None:
        self._geometry: dict[int, TrackGeometry] = {}
        self._ground_key = None
        self._ground_image = None

    def geometry(self, track) -> TrackGeometry:
        g = self._geometry.get(id(track))
        if g is None or g.track is not track:
            g = self._geometry[id(track)] = TrackGeometry(track)
        return g

    # ------------------------------------------------------------------ ground
    MAX_CACHE_PIXELS = 14_000_000  # ~56 MB: beyond this (deep zoom on a big track) draw the ground directly

    def draw_ground(self, surf: pygame.Surface, cam, track) -> None:
        """Grass, grid, asphalt, boundary lines and the start line.

        Filling the big asphalt polygons costs milliseconds, so the ground is
        drawn once per track and zoom onto an off-screen surface covering the
        whole track, and each frame blits the part in view.
        """
        g = self.geometry(track)
        cached = self._ground(g, cam.scale)
        if cached is None:
            surf.fill(COLOURS["grass"])
            self._grid(surf, cam)
            self._draw_ground_on(surf, cam, g)
            return
        image, origin = cached
        sx, sy = cam.point(origin[0], origin[1])
        rect = image.get_rect(topleft=(int(round(sx)), int(round(sy))))
        if not rect.contains(surf.get_rect()):
            surf.fill(COLOURS["grass"])
            self._grid(surf, cam)
        surf.blit(image, rect)

    def _ground(self, g: TrackGeometry, scale: float):
        key = (id(g), round(scale, 6))
        if self._ground_key == key:
            return self._ground_image
        lo, hi = g.bounds[0] - 6.0, g.bounds[1] + 6.0
        size = np.ceil((hi - lo) * scale).astype(int) + 2
        if size[0] * size[1] > self.MAX_CACHE_PIXELS:
            self._ground_key, self._ground_image = key, None
            return None
        from coil_lab.app.camera import ViewCamera

        cam = ViewCamera((int(size[0]), int(size[1])), scale)
        cam.centre = lo + (size / scale) / 2  # pixel (0, 0) is world (lo.x, lo.y + height)
        image = pygame.Surface((int(size[0]), int(size[1])))
        image.fill(COLOURS["grass"])
        self._grid(image, cam)
        self._draw_ground_on(image, cam, g)
        origin = cam.to_world((0, 0))
        self._ground_key, self._ground_image = key, (image, origin)
        return self._ground_image

    def _draw_ground_on(self, surf, cam, g: TrackGeometry) -> None:
        pygame.draw.polygon(surf, COLOURS["asphalt"], cam.to_screen(g.outer).tolist())
        pygame.draw.polygon(surf, COLOURS["grass"], cam.to_screen(g.inner).tolist())
        self._grid(surf, cam, inside=cam.to_screen(g.inner))
        pygame.draw.aalines(surf, COLOURS["left_dim"], True, cam.to_screen(g.left_line).tolist())
        pygame.draw.aalines(surf, COLOURS["right_dim"], True, cam.to_screen(g.right_line).tolist())
        self._start_line(surf, cam, g)

    def _grid(self, surf, cam, inside=None, spacing: float = 5.0) -> None:
        """Faint 5 m grid lines (a sense of motion when the camera follows); ``inside``: only within that polygon."""
        w, h = surf.get_size()
        if cam.scale * spacing < 12:
            return
        clip = surf.get_clip()
        if inside is not None:
            mask = pygame.Surface((w, h), pygame.SRCALPHA)
            self._grid(mask, cam, None, spacing)
            hole = pygame.Surface((w, h), pygame.SRCALPHA)
            pygame.draw.polygon(hole, (255, 255, 255, 255), inside.tolist())
            mask.blit(hole, (0, 0), special_flags=pygame.BLEND_RGBA_MIN)
            surf.blit(mask, (0, 0))
            return
        x0, y1 = cam.to_world((0, 0))
        x1, y0 = cam.to_world((w, h))
        colour = COLOURS["grid"]
        for gx in np.arange(math.floor(x0 / spacing) * spacing, x1 + spacing, spacing):
            sx = cam.point(gx, 0.0)[0]
            pygame.draw.line(surf, colour, (sx, 0), (sx, h))
        for gy in np.arange(math.floor(y0 / spacing) * spacing, y1 + spacing, spacing):
            sy = cam.point(0.0, gy)[1]
            pygame.draw.line(surf, colour, (0, sy), (w, sy))
        surf.set_clip(clip)

    def _start_line(self, surf, cam, g: TrackGeometry) -> None:
        a, b = g.start
        across = b - a
        length = float(np.hypot(*across))
        n = max(4, int(length / 0.35))
        unit = across / n
        depth = g.start_dir * (length / n)
        for row in range(2):
            for i in range(n):
                if (i + row) % 2:
                    continue
                p0 = a + unit * i + depth * (row - 1)
                quad = [p0, p0 + unit, p0 + unit + depth, p0 + depth]
                pygame.draw.polygon(surf, (235, 235, 235), cam.to_screen(quad).tolist())

    # ------------------------------------------------------------------ cones
    def draw_cones(self, surf, cam, world, detected=None, dim_undetected: bool = False) -> None:
        """Cones where pymunk has them; ``detected`` (indices) get a bright ring when ``dim_undetected``."""
        pts = cam.to_screen(world.cone_positions)
        w, h = surf.get_size()
        radius = max(2.6, world.config.cone_radius * cam.scale * 1.2)
        visible = (pts[:, 0] > -radius) & (pts[:, 0] < w + radius) & (pts[:, 1] > -radius) & (pts[:, 1] < h + radius)
        seen = np.zeros(len(pts), dtype=bool)
        if detected is not None and len(detected):
            seen[detected] = True
        left_c, right_c = COLOURS["left"], COLOURS["right"]
        left_d, right_d = COLOURS["left_dim"], COLOURS["right_dim"]
        tip = max(1.0, radius * 0.38)
        aacircle = pygame.draw.aacircle
        sides = world.cone_side
        for i in np.nonzero(visible)[0].tolist():
            p = (pts[i, 0], pts[i, 1])
            left = sides[i] == LEFT
            if dim_undetected and not seen[i]:
                aacircle(surf, left_d if left else right_d, p, radius)
                continue
            colour = left_c if left else right_c
            aacircle(surf, colour, p, radius)
            aacircle(surf, (255, 255, 255), p, tip)
            if dim_undetected:
                aacircle(surf, (255, 255, 255), p, radius + 2.5, 2)

    # ------------------------------------------------------------------ cars
    def draw_car(self, surf, cam, run, pose, steering_deg: float, colour, alpha: int = 255,
                 label: str | None = None, crashed: bool = False, taken: list | None = None) -> None:
        """A small race car: body, windscreen, rear wing and four wheels (the front ones steered)."""
        car = run.config.sim.car
        x, y, heading = pose
        hl, hw = car.length / 2, car.width / 2
        # every outline in the car's frame (metres), transformed to the screen in one go
        wl, ww = 0.5, 0.26
        wheel = np.array([(wl / 2, ww / 2), (-wl / 2, ww / 2), (-wl / 2, -ww / 2), (wl / 2, -ww / 2)])
        d = math.radians(steering_deg)
        cd, sd = math.cos(d), math.sin(d)
        front = wheel @ np.array([[cd, sd], [-sd, cd]])
        parts = []
        for ax, shape in ((-car.wheelbase / 2, wheel), (car.wheelbase / 2, front)):
            for side in (-1.0, 1.0):
                parts.append(shape + (ax, side * hw))
        parts += [_BODY * (hl, hw), _GLASS * (hl, hw), _REAR * (hl, hw)]
        local = np.vstack(parts)
        c, s = math.cos(heading), math.sin(heading)
        world = np.column_stack([x + local[:, 0] * c - local[:, 1] * s, y + local[:, 0] * s + local[:, 1] * c])
        pts = cam.to_screen(world)
        lo = pts.min(axis=0) - 3
        hi = pts.max(axis=0) + 3
        w, h = surf.get_size()
        if hi[0] < 0 or hi[1] < 0 or lo[0] > w or lo[1] > h:
            return
        target = surf
        if alpha < 255:
            target = pygame.Surface((int(hi[0] - lo[0]) + 1, int(hi[1] - lo[1]) + 1), pygame.SRCALPHA)
            pts = pts - lo
        n_body, n_glass = len(_BODY), len(_GLASS)
        for i in range(4):
            draw.polygon(target, (14, 14, 18), pts[4 * i:4 * i + 4].tolist())
        k = 16
        body = pts[k:k + n_body]
        edge = COLOURS["crash"] if crashed else tuple(min(255, v + 70) for v in colour)
        draw.polygon(target, colour, body.tolist(), outline=edge)
        draw.polygon(target, (28, 32, 42), pts[k + n_body:k + n_body + n_glass].tolist())
        draw.polygon(target, tuple(int(v * 0.75) for v in colour), pts[k + n_body + n_glass:].tolist())
        if crashed:
            pygame.draw.lines(target, COLOURS["crash"], True, body.tolist(), 3)
        if target is not surf:
            target.set_alpha(alpha)
            surf.blit(target, (int(lo[0]), int(lo[1])))
        if label:
            from coil_lab.app import text

            text.blit_free(surf, label, ((lo[0] + hi[0]) / 2, lo[1] - 2), [] if taken is None else taken, 12, colour,
                           bold=True, anchor="midbottom")
