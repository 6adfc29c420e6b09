"""Drawing a cone track: the asphalt band, grass and grid, boundary lines, the start line, cones, a scale bar.

* :class:`TrackGeometry` — one track's smooth boundaries and asphalt band in
  world metres (built once per track).
* :class:`GroundPainter` — grass, grid, asphalt, boundary lines and the start
  line, cached on an off-screen surface per track and zoom (filling the big
  polygons costs milliseconds; a blit costs little).
* :func:`draw_cones` — cones at screen points, blue left and amber right,
  optionally bright-and-ringed when seen and dimmed when not.
* :func:`draw_scale_bar` — a 1-2-5 metre bar for the current zoom.
"""

from __future__ import annotations

import math

import numpy as np
import pygame

from coil_lab.tracks import geometry as geo
from coil_lab.ui import text
from coil_lab.ui.camera import Camera, nice_length
from coil_lab.ui.palette import COLOURS

EDGE_FRACTION = 0.14  # asphalt beyond the cone line, as a fraction of the track's width


class TrackGeometry:
    """Smooth boundaries and the asphalt band of one track, in world metres."""

    def __init__(self, track) -> None:
        self.track = track
        width = float(np.median(track.widths)) if len(track.left) else 2.5
        self.width = width
        edge = EDGE_FRACTION * width
        spacing = max(0.05, min(0.4, width / 6))
        sides = []
        for side, sign in ((track.left, 1.0), (track.right, -1.0)):
            dense = geo.closed_spline(np.asarray(side, dtype=float), spacing)
            normals = geo.left_normals(geo.tangents_closed(dense))
            sides.append((dense, dense + sign * edge * normals))
        (self.left_line, left_edge), (self.right_line, right_edge) = sides
        if abs(geo.signed_area(left_edge)) >= abs(geo.signed_area(right_edge)):
            self.outer, self.inner = left_edge, right_edge
        else:
            self.outer, self.inner = right_edge, left_edge
        pts = np.vstack([track.left, track.right])
        margin = max(2.0, width)
        self.bounds = (pts.min(axis=0) - margin, pts.max(axis=0) + margin)
        h = track.start_heading
        normal = np.array([-math.sin(h), math.cos(h)])
        self.start = (track.start_position - normal * (width / 2 + edge),
                      track.start_position + normal * (width / 2 + edge))
        self.start_dir = np.array([math.cos(h), math.sin(h)])

    @property
    def outline(self) -> np.ndarray:
        """Every point of the asphalt band (to fit a camera to the track)."""
        return np.vstack([self.outer, self.inner])


class GroundPainter:
    """Draws the ground of a track through a :class:`~coil_lab.ui.camera.Camera`, cached per track and zoom."""

    MAX_CACHE_PIXELS = 14_000_000  # ~56 MB: beyond this (deep zoom on a big track) draw the ground directly

    def __init__(self) -> None:
        self._geometry: dict[int, TrackGeometry] = {}
        self._key = None
        self._image = None

    def geometry(self, track) -> TrackGeometry:
        g = self._geometry.get(id(track))
        if g is None or g.track is not track:
            g = self._geometry[id(track)] = TrackGeometry(track)
        return g

    def draw(self, surf: pygame.Surface, cam: Camera, track) -> None:
        """Grass, grid, asphalt, boundary lines and the start line of ``track``.

        The ground is drawn once per track and zoom on an off-screen surface
        covering the whole track, and each frame blits the part in view; when
        that surface would be too big (deep zoom on a big track), a surface
        twice the view's size around it is drawn instead, and drawn again only
        when the view leaves it.
        """
        g = self.geometry(track)
        cached = self._cached(g, cam.scale, surf.get_size())
        if cached is None:
            cached = self._window(g, cam, surf.get_size())
        image, origin = cached
        sx, sy = cam.point(origin[0], origin[1])
        rect = image.get_rect(topleft=(int(round(sx)), int(round(sy))))
        if not rect.contains(surf.get_rect()):
            surf.fill(COLOURS["grass"])
            draw_grid(surf, cam)
        surf.blit(image, rect)

    def _render(self, g: TrackGeometry, scale: float, size, centre):
        cam = Camera((int(size[0]), int(size[1])), scale)
        cam.centre = np.asarray(centre, dtype=float)
        image = pygame.Surface((int(size[0]), int(size[1])))
        image.fill(COLOURS["grass"])
        draw_grid(image, cam)
        _draw_ground_on(image, cam, g)
        return image, cam.to_world((0, 0))

    def _cached(self, g: TrackGeometry, scale: float, view_size=(0, 0)):
        key = (id(g), round(scale, 6))
        if self._key == key:
            return self._image
        margin = max(6.0, 0.6 * max(view_size) / scale)  # the view stays on the picture near the track's edge
        lo, hi = g.bounds[0] - margin, g.bounds[1] + margin
        size = np.ceil((hi - lo) * scale).astype(int) + 2
        if size[0] * size[1] > self.MAX_CACHE_PIXELS:
            self._key, self._image = key, None
            return None
        self._key, self._image = key, self._render(g, scale, size, lo + (size / scale) / 2)
        return self._image

    def _window(self, g: TrackGeometry, cam: Camera, view_size):
        """A cached surface twice the view's size around the view (redrawn when the view leaves it)."""
        key = (id(g), round(cam.scale, 6))
        win = getattr(self, "_win", None)
        if win is not None and win[0] == key:
            image, origin = win[1]
            x, y = cam.point(origin[0], origin[1])
            if x <= 0 and y <= 0 and x + image.get_width() >= view_size[0] and y + image.get_height() >= view_size[1]:
                return win[1]
        size = (2 * view_size[0], 2 * view_size[1])
        centre = cam.to_world((view_size[0] / 2, view_size[1] / 2))
        self._win = (key, self._render(g, cam.scale, size, centre))
        return self._win[1]

def _draw_ground_on(surf, cam: Camera, g: TrackGeometry) -> None:
    pygame.draw.polygon(surf, COLOURS["asphalt"], cam.to_screen(g.outer).tolist())
    inner = cam.to_screen(g.inner)
    pygame.draw.polygon(surf, COLOURS["grass"], inner.tolist())
    draw_grid(surf, cam, inside=inner)
    pygame.draw.aalines(surf, COLOURS["left_dim"], True, cam.to_screen(g.left_line).tolist())
    pygame.draw.aalines(surf, COLOURS["right_dim"], True, cam.to_screen(g.right_line).tolist())
    draw_start_line(surf, cam, g.start, g.start_dir)


def grid_spacing(cam: Camera) -> float:
    """A 1-2-5 grid step (m) that gives lines about 60-150 px apart."""
    return nice_length(150.0 / cam.scale)


def draw_grid(surf, cam: Camera, inside=None, spacing: float | None = None, colour=None) -> None:
    """Faint grid lines (a sense of motion when the camera follows); ``inside``: only within that screen polygon."""
    w, h = surf.get_size()
    spacing = spacing or grid_spacing(cam)
    if cam.scale * spacing < 12:
        return
    if inside is not None:  # the grid only within a polygon: masked, in the polygon's box only
        pts = np.asarray(inside, dtype=float)
        box = pygame.Rect(int(pts[:, 0].min()) - 1, int(pts[:, 1].min()) - 1,
                          int(np.ptp(pts[:, 0])) + 3, int(np.ptp(pts[:, 1])) + 3).clip(surf.get_rect())
        if box.width <= 0 or box.height <= 0:
            return
        local = Camera(box.size, cam.scale, cam.centre)  # the same transform, shifted to the box
        ax, ay = cam.point(*cam.centre)
        local.anchor = (ax - box.left, ay - box.top)
        mask = pygame.Surface(box.size, pygame.SRCALPHA)
        draw_grid(mask, local, None, spacing, colour)
        hole = pygame.Surface(box.size, pygame.SRCALPHA)
        pygame.draw.polygon(hole, (255, 255, 255, 255), (pts - box.topleft).tolist())
        mask.blit(hole, (0, 0), special_flags=pygame.BLEND_RGBA_MIN)
        surf.blit(mask, box.topleft)
        return
    (x0, y0), (x1, y1) = cam.visible_bounds()
    colour = colour or COLOURS["grid"]
    for gx in np.arange(math.floor(x0 / spacing) * spacing, x1 + spacing, spacing):
        sx = cam.point(gx, 0.0)[0]
        pygame.draw.line(surf, colour, (sx, 0), (sx, h))
    for gy in np.arange(math.floor(y0 / spacing) * spacing, y1 + spacing, spacing):
        sy = cam.point(0.0, gy)[1]
        pygame.draw.line(surf, colour, (0, sy), (w, sy))


def draw_start_line(surf, cam: Camera, ends, direction, colour=None) -> None:
    """A chequered start/finish line between world points ``ends`` (two rows, ``direction`` = driving)."""
    a, b = (np.asarray(p, dtype=float) for p in ends)
    across = b - a
    length = float(np.hypot(*across))
    if length <= 0:
        return
    n = max(4, int(length / 0.35))
    unit = across / n
    depth = np.asarray(direction, dtype=float) * (length / n)
    colour = colour or COLOURS["start"]
    for row in range(2):
        for i in range(n):
            if (i + row) % 2:
                continue
            p0 = a + unit * i + depth * (row - 1)
            quad = [p0, p0 + unit, p0 + unit + depth, p0 + depth]
            pygame.draw.polygon(surf, colour, cam.to_screen(quad).tolist())


def cone_radius_px(cam: Camera, cone_radius_m: float) -> float:
    """The drawn radius of a cone: its true size, but never smaller than a few (scaled) pixels."""
    return max(text.px(2.6), cone_radius_m * cam.scale * 1.2)


def draw_cones(surf, pts, left, radius: float, *, seen=None, dim_unseen: bool = False, rings=None) -> None:
    """Cones at screen points ``pts`` (n, 2); ``left`` a bool per cone (or one bool for all).

    With ``dim_unseen``, cones not in ``seen`` (a bool array) are drawn dim and
    the seen ones bright with a white ring. ``rings``: {index: (colour, width)}
    for extra rings (the editor's selection and hover).
    """
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    n = len(pts)
    if not n:
        return
    w, h = surf.get_size()
    left = np.broadcast_to(np.asarray(left, dtype=bool), (n,))
    visible = (pts[:, 0] > -radius) & (pts[:, 0] < w + radius) & (pts[:, 1] > -radius) & (pts[:, 1] < h + radius)
    seen = np.ones(n, dtype=bool) if seen is None else np.asarray(seen, dtype=bool)
    bright = (COLOURS["right"], COLOURS["left"])
    dim = (COLOURS["right_dim"], COLOURS["left_dim"])
    tip = max(1.0, radius * 0.38)
    aacircle = pygame.draw.aacircle
    white = (255, 255, 255)
    for i in np.nonzero(visible)[0].tolist():
        p = (pts[i, 0], pts[i, 1])
        side = int(left[i])
        if dim_unseen and not seen[i]:
            aacircle(surf, dim[side], p, radius)
        else:
            aacircle(surf, bright[side], p, radius)
            aacircle(surf, white, p, tip)
            if dim_unseen:
                aacircle(surf, white, p, radius + 2.5, 2)
        if rings and i in rings:
            colour, width = rings[i]
            aacircle(surf, colour, p, radius + 3 + width, width)


def draw_scale_bar(surf, cam: Camera, bottomleft, max_px: float = 140.0, colour=None) -> pygame.Rect:
    """A 1-2-5 metre scale bar with its label, its bottom-left corner at ``bottomleft``; returns its rect."""
    metres = nice_length(max_px / cam.scale)
    length = metres * cam.scale
    x, y = bottomleft
    colour = colour or COLOURS["muted"]
    t = text.px(2)
    pygame.draw.line(surf, colour, (x, y - t), (x + length, y - t), t)
    for xx in (x, x + length):
        pygame.draw.line(surf, colour, (xx, y - text.px(8)), (xx, y), max(1, t // 2 + 1))
    label = f"{metres:g} m"
    r = text.blit(surf, label, (x + length / 2, y - text.px(10)), 12, colour, anchor="midbottom")
    return pygame.Rect(x, r.top, int(length) + 1, y - r.top)
