"""The paper's guide, the "safety policy": estimate the centre path between the boundaries and follow it.

From the perception only: the two spline boundary estimates are paired
point by point (each point with the nearest point of the other side), the
midpoints form the centre path, and pure pursuit steers towards the point of
that path ``lookahead`` metres ahead. With one side unseen, the path is the
seen side shifted half a track width inwards; with neither, it steers straight.
"""

from __future__ import annotations

import math

import numpy as np

from coil_lab.perception import Perception


_CACHE: dict = {}
_CACHE_SIZE = 4096


def _centre_points(left: np.ndarray, right: np.ndarray, half_width: float) -> np.ndarray:
    """Midpoints between two boundary curves (any frame; the pairing is invariant under rigid motions)."""
    if len(left) and len(right):
        d = left[:, None, :] - right[None, :, :]
        d2 = (d * d).sum(axis=2)
        return np.vstack([(left + right[np.argmin(d2, axis=1)]) / 2, (right + left[np.argmin(d2, axis=0)]) / 2])
    if len(left) or len(right):
        side, sign = (left, -1.0) if len(left) else (right, 1.0)
        if len(side) == 1:
            return side + np.array([0.0, sign * half_width])
        t = np.gradient(side, axis=0)
        t /= np.maximum(np.hypot(t[:, 0], t[:, 1]), 1e-9)[:, None]
        normal = np.column_stack([-t[:, 1], t[:, 0]])  # left of the side's direction
        return side - sign * -normal * half_width
    return np.empty((0, 2))


def centre_path(perception: Perception, half_width: float = 1.25) -> np.ndarray:
    """The estimated centre path in the car's frame (x forward, y left), ordered by distance ahead.

    The midpoints are computed in world coordinates and cached by the pair of
    boundary estimates (perception reuses an estimate while its set of cones
    is unchanged, and on every later lap), so most steps only transform and
    sort them. A side seen as a single cone is shifted in the car's frame.
    """
    lc, rc = perception.left.curve, perception.right.curve
    if sorted((len(lc), len(rc))) == [0, 1]:
        # one side, one cone: "half a width to the side" depends on the car's heading, so no caching
        left = perception.car_frame(lc) if len(lc) else np.empty((0, 2))
        right = perception.car_frame(rc) if len(rc) else np.empty((0, 2))
        mids = _centre_points(left, right, half_width)
    else:
        key = (id(lc), id(rc), half_width)
        hit = _CACHE.get(key)
        if hit is None or hit[0] is not lc or hit[1] is not rc:
            if len(_CACHE) >= _CACHE_SIZE:
                _CACHE.clear()
            hit = (lc, rc, _centre_points(np.asarray(lc, float).reshape(-1, 2), np.asarray(rc, float).reshape(-1, 2),
                                          half_width))
            _CACHE[key] = hit
        if not len(hit[2]):
            return np.empty((0, 2))
        mids = perception.car_frame(hit[2])
    if not len(mids):
        return np.empty((0, 2))
    order = np.argsort(np.hypot(mids[:, 0], mids[:, 1]))
    return mids[order]


def pure_pursuit(target: np.ndarray, wheelbase: float, max_steer_deg: float) -> float:
    """Steering (degrees) that puts a bicycle's arc through ``target`` (car frame)."""
    x, y = float(target[0]), float(target[1])
    ld2 = x * x + y * y
    if ld2 < 1e-9:
        return 0.0
    delta = math.degrees(math.atan(2.0 * wheelbase * y / ld2))
    return max(-max_steer_deg, min(max_steer_deg, delta))


class CentreGuide:
    """Follow the estimated centre path (the paper's safety policy)."""

    def __init__(self, lookahead: float = 3.0, wheelbase: float = 1.4, max_steer_deg: float = 80.0,
                 half_width: float = 1.25, name: str = "centre") -> None:
        self.lookahead = lookahead
        self.wheelbase = wheelbase
        self.max_steer_deg = max_steer_deg
        self.half_width = half_width
        self.name = name

    def reset(self) -> None:
        pass

    def target(self, perception: Perception) -> np.ndarray | None:
        """The point of the centre path it steers to (car frame), or None when nothing is seen."""
        path = centre_path(perception, self.half_width)
        path = path[path[:, 0] > 0.2] if len(path) else path
        if not len(path):
            return None
        dist = np.hypot(path[:, 0], path[:, 1])
        beyond = np.nonzero(dist >= self.lookahead)[0]
        return path[beyond[0]] if len(beyond) else path[-1]

    def act(self, observation, info) -> float:
        target = self.target(info["perception"])
        if target is None:
            return 0.0
        return pure_pursuit(target, self.wheelbase, self.max_steer_deg)
