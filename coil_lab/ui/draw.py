"""Anti-aliased drawing primitives on pygame surfaces: thick lines, dashes, arrows, discs, panels (no display)."""

from __future__ import annotations

import math

import numpy as np
import pygame
import pygame.gfxdraw as gfx


def thick_line(surf, colour, a, b, width: float = 2.0) -> None:
    """An anti-aliased line of any width (a filled quad with aa edges, or aaline when thin)."""
    if width <= 1.5:
        pygame.draw.aaline(surf, colour, a, b)
        return
    pygame.draw.aaline(surf, colour, a, b, int(round(width)))


def polyline(surf, colour, points, width: float = 1.0, closed: bool = False) -> None:
    """An anti-aliased polyline; ``points`` an (n, 2) array or list of screen points."""
    pts = points.tolist() if isinstance(points, np.ndarray) else list(points)
    if len(pts) < 2:
        return
    if width <= 1.5:
        pygame.draw.aalines(surf, colour, closed, pts)
    else:
        w = int(round(width))
        pygame.draw.lines(surf, colour, closed, pts, w)
        pygame.draw.aalines(surf, colour, closed, pts)


def dashed_polyline(surf, colour, points, dash: float = 8.0, gap: float = 6.0, width: float = 1.0) -> None:
    """A dashed anti-aliased polyline; dash and gap lengths in pixels, measured along the line."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return
    seg = np.diff(pts, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    total = cum[-1]
    if total <= 0:
        return
    period = dash + gap
    starts = np.arange(0.0, total, period)
    ends = np.minimum(starts + dash, total)
    xs = np.interp(np.concatenate([starts, ends]), cum, pts[:, 0])
    ys = np.interp(np.concatenate([starts, ends]), cum, pts[:, 1])
    n = len(starts)
    w = int(round(width))
    for i in range(n):
        pygame.draw.aaline(surf, colour, (xs[i], ys[i]), (xs[n + i], ys[n + i]), max(1, w))


def dotted_polyline(surf, colour, points, spacing: float = 7.0, radius: float = 1.6) -> None:
    """Dots every ``spacing`` pixels along a polyline (the paper draws its spline estimates dotted)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return
    seg = np.diff(pts, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    at = np.arange(0.0, cum[-1], spacing)
    xs, ys = np.interp(at, cum, pts[:, 0]), np.interp(at, cum, pts[:, 1])
    for x, y in zip(xs.tolist(), ys.tolist(), strict=False):
        pygame.draw.aacircle(surf, colour, (x, y), radius)


def disc(surf, colour, centre, radius: float, outline=None, outline_width: int = 1) -> None:
    """A filled anti-aliased circle, optionally with an outline ring."""
    pygame.draw.aacircle(surf, colour, centre, max(1.0, radius))
    if outline is not None:
        pygame.draw.aacircle(surf, outline, centre, max(1.0, radius), outline_width)


def ring(surf, colour, centre, radius: float, width: int = 1) -> None:
    pygame.draw.aacircle(surf, colour, centre, max(1.0, radius), width)


def polygon(surf, colour, points, outline=None) -> None:
    """A filled polygon with anti-aliased edges."""
    pts = [(float(x), float(y)) for x, y in points]
    if len(pts) < 3:
        return
    pygame.draw.polygon(surf, colour, pts)
    pygame.draw.aalines(surf, outline or colour, True, pts)


def arrow(surf, colour, start, angle: float, length: float, width: float = 3.0, head: float = 9.0,
          hollow: bool = False) -> tuple[float, float]:
    """An arrow from ``start`` pointing at screen ``angle`` (radians, y down); returns its tip."""
    c, s = math.cos(angle), math.sin(angle)
    tip = (start[0] + c * length, start[1] + s * length)
    base = (tip[0] - c * head, tip[1] - s * head)
    thick_line(surf, colour, start, base, width)
    left = (base[0] - s * head * 0.55, base[1] + c * head * 0.55)
    right = (base[0] + s * head * 0.55, base[1] - c * head * 0.55)
    if hollow:
        pygame.draw.aalines(surf, colour, True, [tip, left, right], )
        pygame.draw.lines(surf, colour, True, [tip, left, right], 2)
    else:
        polygon(surf, colour, [tip, left, right])
    return tip


def panel(surf, rect, colour=(16, 18, 23), alpha: int = 215, border=(70, 78, 94), radius: int = 8) -> None:
    """A translucent rounded panel (the HUD cards)."""
    rect = pygame.Rect(rect)
    box = _panel_cache(rect.size, colour, alpha, border, radius)
    surf.blit(box, rect.topleft)


_PANELS: dict = {}


def _panel_cache(size, colour, alpha, border, radius) -> pygame.Surface:
    key = (size, colour, alpha, border, radius)
    box = _PANELS.get(key)
    if box is None:
        if len(_PANELS) > 64:
            _PANELS.clear()
        box = pygame.Surface(size, pygame.SRCALPHA)
        pygame.draw.rect(box, (*colour, alpha), box.get_rect(), border_radius=radius)
        if border is not None:
            pygame.draw.rect(box, (*border, 200), box.get_rect(), width=1, border_radius=radius)
        _PANELS[key] = box = fast(box)
    return box


def fast(surface: pygame.Surface) -> pygame.Surface:
    """``surface`` in the display's pixel format when a display is open (alpha blits get several times faster)."""
    if pygame.display.get_init() and pygame.display.get_surface() is not None:
        return surface.convert_alpha()
    return surface


def translucent_polygon(surf, colour, alpha: int, points) -> None:
    """A polygon filled with a translucent colour: drawn on a small alpha surface around its bounds."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 3:
        return
    lo = np.floor(pts.min(axis=0)).astype(int) - 1
    hi = np.ceil(pts.max(axis=0)).astype(int) + 1
    clip = surf.get_clip() if surf.get_clip().width else surf.get_rect()
    lo = np.maximum(lo, (clip.left, clip.top))
    hi = np.minimum(hi, (clip.right, clip.bottom))
    size = hi - lo
    if size[0] <= 0 or size[1] <= 0:
        return
    layer = pygame.Surface((int(size[0]), int(size[1])), pygame.SRCALPHA)
    local = (pts - lo).tolist()
    gfx.filled_polygon(layer, local, (*colour, alpha))
    surf.blit(layer, (int(lo[0]), int(lo[1])))
