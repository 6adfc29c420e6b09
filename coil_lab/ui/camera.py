"""The one camera of both programs: world metres (y up) to screen pixels (y down), pan, zoom, fit, follow.

The camera knows nothing of pygame: it is arithmetic on numpy arrays, so the
headless ``rgb_array`` renderer, the app and the editor share it.

``Camera(size, scale)``: ``scale`` pixels per metre and ``centre`` the world
point drawn at ``anchor`` (by default the middle of the view). Follow mode
eases the centre towards a target so the picture glides instead of jittering
with every control step; :meth:`pan_pixels` and :meth:`fit` leave it.
"""

from __future__ import annotations

import math

import numpy as np


class Camera:
    """``scale`` pixels per metre; the world point ``centre`` is drawn at screen pixel ``anchor``."""

    MIN_SCALE, MAX_SCALE = 1.0, 400.0

    def __init__(self, size=(1000, 720), scale: float = 28.0, centre=(0.0, 0.0)) -> None:
        self.size = (int(size[0]), int(size[1]))
        self.centre = np.asarray(centre, dtype=float).copy()
        self.scale = float(scale)
        self.anchor: tuple[float, float] | None = None  # None: the middle of the view
        self.follow = True
        self.follow_scale = float(scale)
        self._eased = False

    # ------------------------------------------------------------------ transforms
    def _anchor(self) -> tuple[float, float]:
        return self.anchor if self.anchor is not None else (self.size[0] * 0.5, self.size[1] * 0.5)

    def to_screen(self, pts) -> np.ndarray:
        """World points (n, 2) -> screen pixels (n, 2)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        ax, ay = self._anchor()
        out = np.empty_like(pts)
        out[:, 0] = (pts[:, 0] - self.centre[0]) * self.scale + ax
        out[:, 1] = ay - (pts[:, 1] - self.centre[1]) * self.scale
        return out

    def point(self, x: float, y: float) -> tuple[float, float]:
        """One world point -> a screen pixel (x, y)."""
        ax, ay = self._anchor()
        return (x - self.centre[0]) * self.scale + ax, ay - (y - self.centre[1]) * self.scale

    def to_world(self, px) -> np.ndarray:
        """A screen pixel -> the world point under it."""
        ax, ay = self._anchor()
        return np.array([(px[0] - ax) / self.scale + self.centre[0], (ay - px[1]) / self.scale + self.centre[1]])

    def visible_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The world box (lo, hi) the view shows."""
        a = self.to_world((0, self.size[1]))
        b = self.to_world((self.size[0], 0))
        return a, b

    # ------------------------------------------------------------------ control
    def resize(self, size) -> None:
        self.size = (max(1, int(size[0])), max(1, int(size[1])))

    def _clip_scale(self, scale: float) -> float:
        return float(np.clip(scale, self.MIN_SCALE, self.MAX_SCALE))

    def fit(self, points, margin: float = 0.06) -> None:
        """Show all ``points`` in the whole view (free mode)."""
        self.fit_in(points, (0, 0, self.size[0], self.size[1]), margin)

    def fit_in(self, points, rect, margin: float = 0.04) -> None:
        """Show all ``points`` inside the screen rectangle ``rect`` (x, y, w, h) of the view (free mode)."""
        x, y, w, h = rect
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        span = np.maximum(hi - lo, 1e-6)
        self.scale = self._clip_scale(min(w * (1 - 2 * margin) / span[0], h * (1 - 2 * margin) / span[1]))
        mid = (lo + hi) / 2
        ax, ay = self._anchor()
        # the world point at the anchor, so that ``mid`` lands at the rectangle's centre
        self.centre = mid - np.array([((x + w / 2) - ax) / self.scale, -((y + h / 2) - ay) / self.scale])
        self.follow = False

    def start_follow(self) -> None:
        self.follow = True
        self.scale = self.follow_scale
        self._eased = False

    def pan_pixels(self, dx: float, dy: float) -> None:
        """Move the picture by (dx, dy) pixels (free mode)."""
        self.follow = False
        self.centre = self.centre + np.array([-dx / self.scale, dy / self.scale])

    def zoom(self, factor: float, about=None) -> None:
        """Zoom by ``factor`` keeping the world point under screen pixel ``about`` fixed (free mode)."""
        new = self._clip_scale(self.scale * factor)
        if about is not None and not self.follow:
            before = self.to_world(about)
            self.scale = new
            self.centre = self.centre + (before - self.to_world(about))
        else:
            self.scale = new
        if self.follow:
            self.follow_scale = new

    def update(self, target, dt: float, lead=None, ease_s: float = 0.18) -> None:
        """Ease towards ``target`` (x, y) in follow mode; ``lead`` shifts the view ahead of the car."""
        if not self.follow or target is None:
            return
        goal = np.asarray(target, dtype=float)
        if lead is not None:
            goal = goal + np.asarray(lead, dtype=float)
        if not self._eased:
            self.centre = goal.copy()
            self._eased = True
            return
        k = 1.0 - math.exp(-dt / ease_s)
        self.centre = self.centre + (goal - self.centre) * k

    def snap(self) -> None:
        """Jump (no easing) to the next :meth:`update` target."""
        self._eased = False


def nice_length(target: float) -> float:
    """The 1-2-5 number nearest below ``target`` (scale bars, grid steps)."""
    if target <= 0:
        return 1.0
    exp = math.floor(math.log10(target))
    for m in (5, 2, 1):
        v = m * 10.0 ** exp
        if v <= target:
            return v
    return 10.0 ** exp
