"""The view's camera: world metres to screen pixels, following a car or free (pan, zoom, fit).

Follow mode eases the camera towards the car so the picture glides instead of
jittering with every control step; dragging or the wheel switches to free mode.
"""

from __future__ import annotations

import math

import numpy as np


class ViewCamera:
    """``scale`` pixels per metre, ``centre`` the world point at the view's centre (y up in the world)."""

    MIN_SCALE, MAX_SCALE = 2.0, 200.0

    def __init__(self, size=(1000, 720), scale: float = 28.0) -> None:
        self.size = (int(size[0]), int(size[1]))
        self.centre = np.zeros(2)
        self.scale = float(scale)
        self.follow = True
        self.follow_scale = float(scale)
        self._eased = False

    # ------------------------------------------------------------------ transforms
    def to_screen(self, pts) -> np.ndarray:
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        out = np.empty_like(pts)
        out[:, 0] = (pts[:, 0] - self.centre[0]) * self.scale + self.size[0] * 0.5
        out[:, 1] = self.size[1] * 0.5 - (pts[:, 1] - self.centre[1]) * self.scale
        return out

    def point(self, x: float, y: float) -> tuple[float, float]:
        return ((x - self.centre[0]) * self.scale + self.size[0] * 0.5,
                self.size[1] * 0.5 - (y - self.centre[1]) * self.scale)

    def to_world(self, px) -> np.ndarray:
        return np.array([(px[0] - self.size[0] * 0.5) / self.scale + self.centre[0],
                         (self.size[1] * 0.5 - px[1]) / self.scale + self.centre[1]])

    @staticmethod
    def screen_angle(heading: float) -> float:
        """A world heading (radians, counter-clockwise, y up) as a screen angle (y down)."""
        return -heading

    # ------------------------------------------------------------------ control
    def resize(self, size) -> None:
        self.size = (max(1, int(size[0])), max(1, int(size[1])))

    def fit(self, points, margin: float = 0.06) -> None:
        """Show all ``points`` (free mode)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        self.centre = (lo + hi) / 2
        span = np.maximum(hi - lo, 1e-6)
        w, h = self.size
        self.scale = float(np.clip(min(w * (1 - 2 * margin) / span[0], h * (1 - 2 * margin) / span[1]),
                                   self.MIN_SCALE, self.MAX_SCALE))
        self.follow = False

    def fit_in(self, points, rect, margin: float = 0.04) -> None:
        """Show all ``points`` inside the screen rectangle ``rect`` (x, y, w, h) of the view (free mode)."""
        x, y, w, h = rect
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        span = np.maximum(hi - lo, 1e-6)
        self.scale = float(np.clip(min(w * (1 - 2 * margin) / span[0], h * (1 - 2 * margin) / span[1]),
                                   self.MIN_SCALE, self.MAX_SCALE))
        mid = (lo + hi) / 2
        # the world point at the view's centre, so that ``mid`` lands at the rectangle's centre
        dx = (x + w / 2) - self.size[0] / 2
        dy = (y + h / 2) - self.size[1] / 2
        self.centre = mid - np.array([dx / self.scale, -dy / self.scale])
        self.follow = False

    def start_follow(self) -> None:
        self.follow = True
        self.scale = self.follow_scale
        self._eased = False

    def pan_pixels(self, dx: float, dy: float) -> None:
        self.follow = False
        self.centre = self.centre + np.array([-dx / self.scale, dy / self.scale])

    def zoom(self, factor: float, about=None) -> None:
        """Zoom by ``factor`` keeping the world point under screen pixel ``about`` fixed."""
        new = float(np.clip(self.scale * factor, self.MIN_SCALE, self.MAX_SCALE))
        if about is not None and not self.follow:
            before = self.to_world(about)
            self.scale = new
            after = self.to_world(about)
            self.centre = self.centre + (before - after)
        else:
            self.scale = new
        if self.follow:
            self.follow_scale = new

    def update(self, target, dt: float, lead=None) -> None:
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
        k = 1.0 - math.exp(-dt / 0.18)
        self.centre = self.centre + (goal - self.centre) * k
