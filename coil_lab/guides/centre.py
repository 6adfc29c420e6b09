"""The paper's guide, the "safety policy": estimate the centre path between the boundaries and follow it.

From the perception only: the two spline boundary estimates are paired
point by point (each point with the nearest point of the other side), the
midpoints form the centre path, and pure pursuit steers towards the point of
that path ``lookahead`` metres ahead. With one side unseen, the path is the
seen side shifted half a track width inwards; with neither, it steers straight.

The steering angle that puts the car's arc through that point comes from the
world's own steering model (:mod:`coil_lab.sim.steering`) and the car the
environment reports in ``info["car"]``, so the guide drives whatever car it
is in; without ``info["car"]`` it assumes the paper world's car.
"""

from __future__ import annotations

import math

import numpy as np

from coil_lab.perception import Perception
from coil_lab.sim import CarSpec
from coil_lab.sim.steering import steering_for_curvature

DEFAULT_CAR = CarSpec()


class MidpointCache:
    """Centre-path midpoints per pair of boundary estimates, owned by whoever steers with them.

    Keyed by the estimates' identities and holding the estimates themselves, so
    a key can never be reused by another array while its entry lives.
    """

    def __init__(self, size: int = 4096) -> None:
        self.size = size
        self._entries: dict = {}

    def get(self, lc: np.ndarray, rc: np.ndarray, half_width: float) -> np.ndarray:
        key = (id(lc), id(rc), half_width)
        mids = self._lookup(key, lc, rc)
        if mids is None:
            mids = self._store(key, lc, rc, _centre_points(np.asarray(lc, float).reshape(-1, 2),
                                                           np.asarray(rc, float).reshape(-1, 2), half_width))
        return mids

    def columns(self, lc: np.ndarray, rc: np.ndarray, half_width: float) -> tuple[np.ndarray, np.ndarray]:
        """The midpoints' x and y as two contiguous arrays (cached with them): what a guide's target reads."""
        key = (id(lc), id(rc), half_width, "columns")
        cols = self._lookup(key, lc, rc)
        if cols is None:
            mids = self.get(lc, rc, half_width)
            cols = self._store(key, lc, rc, (np.ascontiguousarray(mids[:, 0]), np.ascontiguousarray(mids[:, 1])))
        return cols

    def _lookup(self, key, lc, rc):
        """The value cached under ``key`` for exactly these two estimates, or None."""
        hit = self._entries.get(key)
        return hit[2] if hit is not None and hit[0] is lc and hit[1] is rc else None

    def _store(self, key, lc, rc, value):
        if len(self._entries) >= self.size:
            self._entries.clear()
        self._entries[key] = (lc, rc, value)
        return value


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


def centre_path(perception: Perception, half_width: float = 1.2, cache: MidpointCache | None = None) -> np.ndarray:
    """The estimated centre path in the car's frame (x forward, y left), ordered by distance ahead.

    The midpoints are computed in world coordinates and cached by the pair of
    boundary estimates in ``cache`` (perception reuses an estimate while its
    set of cones is unchanged, and on every later lap), so most steps only
    transform and sort them. A side seen as a single cone is shifted in the
    car's frame.
    """
    lc, rc = perception.left.curve, perception.right.curve
    if sorted((len(lc), len(rc))) == [0, 1]:
        # one side, one cone: "half a width to the side" depends on the car's heading, so no caching
        left = perception.car_frame(lc) if len(lc) else np.empty((0, 2))
        right = perception.car_frame(rc) if len(rc) else np.empty((0, 2))
        mids = _centre_points(left, right, half_width)
    else:
        world_mids = (cache or MidpointCache(1)).get(lc, rc, half_width)
        if not len(world_mids):
            return np.empty((0, 2))
        mids = perception.car_frame(world_mids)
    if not len(mids):
        return np.empty((0, 2))
    order = np.argsort(np.hypot(mids[:, 0], mids[:, 1]))
    return mids[order]


def pure_pursuit(target: np.ndarray, car: CarSpec = DEFAULT_CAR) -> float:
    """Steering (degrees, within the car's limit) that puts the car's arc through ``target`` (car frame)."""
    x, y = float(target[0]), float(target[1])
    ld2 = x * x + y * y
    if ld2 < 1e-9:
        return 0.0
    return steering_for_curvature(2.0 * y / ld2, car)


def car_of(info) -> CarSpec:
    """The car the environment reports in ``info["car"]``, else the paper world's."""
    car = info.get("car") if isinstance(info, dict) else None
    return car if isinstance(car, CarSpec) else DEFAULT_CAR


class CentreGuide:
    """Follow the estimated centre path (the paper's safety policy)."""

    def __init__(self, lookahead: float = 2.0, half_width: float = 1.2, name: str = "centre") -> None:
        if not (lookahead > 0 and half_width > 0):
            raise ValueError("centre guide: lookahead and half_width must be positive")
        self.lookahead = lookahead
        self.half_width = half_width
        self.name = name
        self._cache = MidpointCache()

    def reset(self) -> None:
        pass

    def target(self, perception: Perception) -> np.ndarray | None:
        """The point of the centre path it steers to (car frame), or None when nothing is seen.

        That is the nearest path point at least ``lookahead`` ahead among those
        more than 0.2 m in front of the car (the farthest one when none is that
        far). Computed on the cached world-frame midpoints without sorting or
        masking: a guide call costs a dozen vector operations on the ~100
        midpoints, each as cheap as numpy makes one (contiguous, in place).
        """
        lc, rc = perception.left.curve, perception.right.curve
        if sorted((len(lc), len(rc))) == [0, 1]:
            path = centre_path(perception, self.half_width, self._cache)
            fwd, lat = (path[:, 0], path[:, 1]) if len(path) else (np.empty(0), np.empty(0))
        else:
            mx, my = self._cache.columns(lc, rc, self.half_width)
            if not len(mx):
                return None
            x, y, h = perception.pose
            c, s = math.cos(h), math.sin(h)
            dx = mx - x
            dy = my - y
            fwd = dx * c
            fwd += dy * s
            lat = dy * c
            lat -= dx * s
        ahead = fwd > 0.2
        d2 = fwd * fwd
        d2 += lat * lat
        reach = d2 >= self.lookahead * self.lookahead
        reach &= ahead
        k = int(np.where(reach, d2, np.inf).argmin())
        if not reach[k]:  # nothing ahead reaches the lookahead: the farthest point ahead, if any
            if not ahead.any():
                return None
            k = int(np.where(ahead, d2, -np.inf).argmax())
        return np.array([fwd[k], lat[k]])

    def act(self, observation, info) -> float:
        target = self.target(info["perception"])
        if target is None:
            return 0.0
        return pure_pursuit(target, car_of(info))
