"""Boundary perception: detected cones -> cubic-spline boundary estimates -> the 20-number observation.

This is the paper's observation (§3.1), shared by the simulator and the robot
link (which calls :meth:`BoundaryPerception.perceive` with cones from a lidar):

1. A cone is *detected* when it is within ``range`` metres of the car and
   within ``±fov_deg`` of the car's heading.
2. Per side, the detected cones are put in order along the boundary (by their
   index along the track when known, else by a nearest-neighbour walk from
   the rearmost cone) and a natural cubic spline (scipy), parameterised by
   chord length, is fitted through them: the boundary estimate.
3. ``samples`` (n = 5) points equidistant in arc length along each estimate,
   from its first to its last cone.
4. Each sample as (r, θ) relative to the car: r the distance (m), θ the angle
   from the car's heading (radians, positive to the left).

Observation layout (20 float32, left side first, as in the paper)::

    [r1, θ1, r2, θ2, ..., r5, θ5,   r6, θ6, ..., r10, θ10]
      left boundary, near to far     right boundary, near to far

normalised to [-1, 1] with ``r_n = 2 r / range - 1`` and ``θ_n = θ / theta_scale``
(``theta_scale`` = 90°), both clipped.

Few cones on a side:

* **1 detected cone**: all five samples are that cone.
* **2 detected cones**: the spline is the straight segment between them.
* **0 detected cones**: the side is "not seen": all five samples are at the
  edge of the field of view — r = range (r_n = 1) and θ = +fov on the left,
  −fov on the right (θ_n = ±fov/90°) — the nearest place a boundary could be
  and still be unseen.

**One stretch of road.** Where the track comes back within view (an S-bend,
a hairpin's far leg), a side's detected cones can come from two stretches, and
a spline through both cuts across the grass. Per side, only the cones of the
car's own stretch are used: with track indices (the simulator), the detected
cones in index order are split where the boundary between two of them runs
longer than ``OTHER_STRETCH_ARC`` sensor ranges (a stretch that left the view
and came back), and the run holding the cone nearest the car is kept; the
others are dropped and counted (``BoundaryPerception.other_stretch``). Where
no other stretch is in view nothing changes, bit for bit (tested over a guide
lap of every shipped and imported track). Unlabelled cones (a lidar) are
chained by the robot link's cone detector, which drops the cones its chains
cannot reach.

Spline fits are cached by the exact set of detected cones, so a step where the
set did not change (most steps) costs only the transform into the car frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from coil_lab.configs import check_ranges, ranged
from coil_lab.perception.spline import natural_cubic_curve

OBS_SIZE = 20  # the paper's layout (5 samples a side); a sensor config's own size is observation_size
OTHER_STRETCH_ARC = 2.0  # sensor ranges of boundary between two detected cones: beyond it, another stretch


@dataclass(frozen=True)
class SensorConfig:
    """Field of view and sampling; defaults are the original simulator's (225 px at 32 px/unit, ±60°, n = 5)."""

    range: float = ranged(225.0 / 32.0, 0, 100, lo_open=True)  # 7.03
    fov_deg: float = ranged(60.0, 0, 180, lo_open=True)
    samples_per_side: int = ranged(5, 1, 64, integer=True)
    theta_scale_deg: float = ranged(90.0, 0, 360, lo_open=True)
    spline_resolution: int = ranged(8, 1, 256, integer=True)  # spline evaluations per gap between cones

    def __post_init__(self) -> None:
        check_ranges(self, "sensor")  # the ranges beside the fields (coil_lab.configs)

    @property
    def observation_size(self) -> int:
        """Numbers in the observation: (r, θ) for each sample of each side."""
        return 4 * self.samples_per_side


@dataclass(eq=False)
class SideEstimate:
    """One side's boundary estimate in world coordinates."""

    cones: np.ndarray  # (k, 2) detected cones in boundary order
    keys: tuple  # their indices along the side (empty when unknown)
    curve: np.ndarray  # (m, 2) the spline, densely evaluated (empty when k == 0)
    samples: np.ndarray  # (n, 2) the equidistant samples (empty when k == 0)
    dropped: int = 0  # detected cones of this side left out: another stretch of the track

    def __eq__(self, other) -> bool:
        if not isinstance(other, SideEstimate):
            return NotImplemented
        return self.keys == other.keys and all(
            np.array_equal(a, b) for a, b in ((self.cones, other.cones), (self.curve, other.curve),
                                               (self.samples, other.samples)))


class Perception:
    """What the car perceives at one step. Arrays are world coordinates unless said otherwise."""

    __slots__ = ("observation", "r", "theta", "left", "right", "pose", "detected", "detected_set")

    def __init__(self, observation, r, theta, left, right, pose, detected, detected_set=None):
        self.observation: np.ndarray = observation  # (20,) float32 in [-1, 1]
        self.r: np.ndarray = r  # (10,) metres to each sample, left first
        self.theta: np.ndarray = theta  # (10,) radians from the heading, positive to the left
        self.left: SideEstimate = left
        self.right: SideEstimate = right
        self.pose: tuple = pose  # (x, y, heading) the perception was taken from
        self.detected: np.ndarray = detected  # indices into the cone array that were detected
        # The same indices as a frozenset (shared between steps that detect the same cones).
        self.detected_set: frozenset = frozenset(detected.tolist()) if detected_set is None else detected_set

    @property
    def polar(self) -> np.ndarray:
        """(10, 2): (r metres, θ radians) per sample, left side first."""
        return np.column_stack([self.r, self.theta])

    def __eq__(self, other) -> bool:
        if not isinstance(other, Perception):
            return NotImplemented
        return (self.pose == other.pose and np.array_equal(self.observation, other.observation)
                and np.array_equal(self.r, other.r) and np.array_equal(self.theta, other.theta)
                and np.array_equal(self.detected, other.detected)
                and self.left == other.left and self.right == other.right)

    __hash__ = None

    @property
    def samples_world(self) -> np.ndarray:
        """The 10 sample points in world coordinates (unseen sides at the edge of the view)."""
        x, y, h = self.pose
        c, s = math.cos(h), math.sin(h)
        r, th = self.r, self.theta
        lx, ly = r * np.cos(th), r * np.sin(th)
        return np.column_stack([x + c * lx - s * ly, y + s * lx + c * ly])

    def car_frame(self, points: np.ndarray) -> np.ndarray:
        """World points -> car frame (x forward, y left)."""
        x, y, h = self.pose
        c, s = math.cos(h), math.sin(h)
        rel = np.asarray(points, dtype=float).reshape(-1, 2) - (x, y)
        return np.column_stack([rel[:, 0] * c + rel[:, 1] * s, -rel[:, 0] * s + rel[:, 1] * c])


def _order_by_keys(keys: np.ndarray, side_len: int) -> np.ndarray:
    """Order indices along a closed side so a run that wraps past index 0 stays contiguous."""
    order = np.argsort(keys, kind="stable")
    k = keys[order]
    if len(k) > 1 and side_len > 0:
        gaps = np.diff(np.concatenate([k, [k[0] + side_len]]))
        # The run starts after the largest gap between detected indices; when the gap
        # across the end of the list is (one of) the largest, it is already in order.
        if gaps[-1] < gaps.max():
            order = np.roll(order, -(int(np.argmax(gaps)) + 1))
    return order


def _order_by_walk(points: np.ndarray, heading_vec: np.ndarray) -> np.ndarray:
    """Order unlabelled cones: start at the rearmost, then repeatedly the nearest remaining."""
    remaining = list(range(len(points)))
    first = int(np.argmin(points @ heading_vec))
    order = [remaining.pop(remaining.index(first))]
    while remaining:
        d = np.hypot(*(points[remaining] - points[order[-1]]).T)
        order.append(remaining.pop(int(np.argmin(d))))
    return np.array(order, dtype=int)


def fit_side(cones: np.ndarray, n: int, resolution: int) -> tuple[np.ndarray, np.ndarray]:
    """Spline through ordered cones; returns (dense curve, n equidistant samples). ``cones`` has k >= 1 rows.

    The spline is the natural cubic spline parameterised by chord length (see
    :mod:`coil_lab.perception.spline`; equal to scipy's ``CubicSpline`` with
    ``bc_type="natural"``); two cones give the straight segment between them.
    """
    pts = np.asarray(cones, dtype=float)
    if len(pts) > 1:
        d = pts[1:] - pts[:-1]
        chords = np.hypot(d[:, 0], d[:, 1])
        if (chords <= 1e-6).any():  # coincident cones: keep one of each
            pts = pts[np.concatenate([[True], chords > 1e-6])]
            d = pts[1:] - pts[:-1]
            chords = np.hypot(d[:, 0], d[:, 1])
    if len(pts) == 1:
        return pts.copy(), np.repeat(pts, n, axis=0)
    if len(pts) == 2:
        curve = pts
    else:
        t = [0.0]
        for c in chords.tolist():
            t.append(t[-1] + c)
        curve = natural_cubic_curve(t, pts, resolution)
    d = curve[1:] - curve[:-1]
    arc = np.empty(len(curve))
    arc[0] = 0.0
    np.cumsum(np.hypot(d[:, 0], d[:, 1]), out=arc[1:])
    targets = arc[-1] * _fractions(n)
    samples = np.empty((n, 2))
    samples[:, 0] = np.interp(targets, arc, curve[:, 0])
    samples[:, 1] = np.interp(targets, arc, curve[:, 1])
    return curve, samples


@lru_cache(maxsize=16)
def _fractions(n: int) -> np.ndarray:
    return np.linspace(0.0, 1.0, n)


class BoundaryPerception:
    """Turns cones and a car pose into a :class:`Perception`. Keeps a cache of spline fits."""

    def __init__(self, config: SensorConfig = SensorConfig(), cache_size: int = 8192) -> None:
        self.config = config
        self.cache_size = cache_size
        self._cache: dict = {}
        self._cos_fov = math.cos(math.radians(config.fov_deg))
        self._fov = math.radians(config.fov_deg)
        self._theta_scale = math.radians(config.theta_scale_deg)
        self._last_key = None
        self._last_entry = None
        self._masks: dict = {}
        self._cones_key = None
        self._cell = config.range
        n = config.samples_per_side
        self._scale = np.tile(np.array([2.0 / config.range, 1.0 / self._theta_scale]), 2 * n)
        self._offset = np.tile(np.array([-1.0, 0.0]), 2 * n)
        # A side with no detected cone: every sample at (r = range, θ = ±fov), the edge of the view.
        self._unseen = {
            True: np.tile(np.array([config.range, self._fov]), n),
            False: np.tile(np.array([config.range, -self._fov]), n),
        }
        self.fits = 0  # spline fits done (for benchmarks)
        self.other_stretch = 0  # detected cones dropped: they belong to another stretch of the track
        self._arcs: dict = {}  # (id(positions), version, side) -> cumulative arc length along the side by index
        self._sides_of = None  # the sides array of the cones being perceived

    def _inside(self, z: np.ndarray, dist: np.ndarray) -> np.ndarray:
        """Field-of-view test on car-frame complex positions ``z`` with magnitudes ``dist``."""
        if self._cos_fov >= 0:
            inside = dist <= self.config.range
            inside &= z.real >= dist * self._cos_fov
            return inside
        return (dist <= self.config.range) & (np.abs(np.angle(z)) <= self._fov)

    def detect(self, pose, positions: np.ndarray) -> np.ndarray:
        """Boolean mask of the cones (N, 2) in the field of view from ``pose``."""
        x, y, h = pose
        z = (positions[:, 0] + 1j * positions[:, 1]) - complex(x, y)
        z *= complex(math.cos(h), -math.sin(h))
        return self._inside(z, np.abs(z))

    def perceive(
        self,
        pose,
        positions: np.ndarray,
        sides: np.ndarray,
        keys: np.ndarray | None = None,
        side_lengths: tuple[int, int] = (0, 0),
        version: int = 0,
    ) -> Perception:
        """Perceive cones from ``pose`` = (x, y, heading).

        ``positions`` (N, 2) world coordinates; ``sides`` (N,) 0 = left, 1 = right;
        ``keys`` (N,) each cone's index along its side in driving order, or None
        for unlabelled cones (a lidar), ordered by a nearest-neighbour walk;
        ``side_lengths`` the number of cones per side (for wrap-around);
        ``version`` changes whenever cone positions change: with the array's
        identity it keys the caches, so pass a new one (or ``keys=None``) after moving cones.

        Cones are complex numbers (x + iy): one subtraction and one rotation put
        them in the car's frame. With ``keys`` (the simulator), cones are
        bucketed in a grid of cells one sensor range wide, so only the 3x3 cells
        around the car are tested, and results are cached per set of detected cones.
        """
        x, y, h = pose
        cones_key = (id(positions), version) if keys is not None else None
        if cones_key is None or cones_key != self._cones_key:
            self._index_cones(positions, cones_key)
        rot = complex(math.cos(h), -math.sin(h))
        here = complex(x, y)
        if cones_key is None:
            cell = None
            idx, pz = self._all_cones
        else:
            cell = (math.floor(x / self._cell), math.floor(y / self._cell))
            found = self._cells.get(cell)
            if found is None:
                found = self._cells[cell] = self._candidates(cell)
            idx, pz = found
        z = pz - here
        z *= rot
        mask = self._inside(z, np.abs(z))
        key = (cell, mask.tobytes())
        if key == self._last_key:
            entry = self._last_entry
        else:
            detected = idx[mask]
            # Keyed by the detected cones themselves, so a set seen from another cell is reused.
            set_key = detected.tobytes()
            entry = self._masks.get(set_key) if cones_key is not None else None
            if entry is None:
                entry = self._build_entry(detected, positions, sides, keys, side_lengths, pose, version)
                if cones_key is not None:
                    if len(self._masks) >= self.cache_size:
                        self._masks.clear()
                    self._masks[set_key] = entry
            self._last_key = key
            self._last_entry = entry
        left, right, detected, samples, detected_set = entry
        if left.dropped or right.dropped:  # which stretch is the car's depends on the pose: never reuse it
            self._last_key = None
            self._masks.pop(detected.tobytes(), None)
        zs = samples - here
        zs *= rot
        raw = np.empty(len(self._scale))  # r1, θ1, r2, θ2, ... in metres and radians
        np.abs(zs, out=raw[0::2])
        np.arctan2(zs.imag, zs.real, out=raw[1::2])
        n = self.config.samples_per_side
        if not len(left.samples):
            raw[0:2 * n] = self._unseen[True]
        if not len(right.samples):
            raw[2 * n:] = self._unseen[False]
        obs = raw * self._scale
        obs += self._offset
        np.minimum(obs, 1.0, out=obs)
        np.maximum(obs, -1.0, out=obs)
        obs = obs.astype(np.float32)
        ds, theta = raw[0::2], raw[1::2]
        return Perception(obs, ds, theta, left, right, (x, y, h), detected, detected_set)

    def perceive_points(self, pose, left_xy, right_xy) -> Perception:
        """Perceive unlabelled cones given per side (e.g. from a lidar), in world or car coordinates."""
        left_xy = np.asarray(left_xy, dtype=float).reshape(-1, 2)
        right_xy = np.asarray(right_xy, dtype=float).reshape(-1, 2)
        positions = np.vstack([left_xy, right_xy])
        sides = np.concatenate([np.zeros(len(left_xy), int), np.ones(len(right_xy), int)])
        return self.perceive(pose, positions, sides, keys=None)

    # ------------------------------------------------------------------ internals
    def _index_cones(self, positions: np.ndarray, cones_key) -> None:
        pz = positions[:, 0] + 1j * positions[:, 1]
        self._all_cones = (np.arange(len(positions)), pz)
        self._cones_key = cones_key
        self._last_key = None
        self._masks = {}
        self._cells = {}
        self._cell_members: dict = {}
        if cones_key is not None and len(positions):
            cells = np.floor(positions / self._cell).astype(np.int64)
            for i, (cx, cy) in enumerate(cells.tolist()):
                self._cell_members.setdefault((cx, cy), []).append(i)

    def _candidates(self, cell) -> tuple[np.ndarray, np.ndarray]:
        """Cones in the 3x3 cells around ``cell``: every cone within range of a car in ``cell``."""
        cx, cy = cell
        members = [i for dx in (-1, 0, 1) for dy in (-1, 0, 1) for i in self._cell_members.get((cx + dx, cy + dy), ())]
        idx = np.array(sorted(members), dtype=np.int64)
        return idx, self._all_cones[1][idx]

    def _build_entry(self, detected, positions, sides, keys, side_lengths, pose, version):
        """Boundary estimates for one set of detected cones: (left, right, detected, samples as complex, set)."""
        self._sides_of = sides
        left = self._side(detected[sides[detected] == 0], positions, keys, side_lengths[0], pose, version, 0)
        right = self._side(detected[sides[detected] == 1], positions, keys, side_lengths[1], pose, version, 1)
        n = self.config.samples_per_side
        samples = np.zeros(2 * n, dtype=complex)
        if len(left.samples):
            samples[:n] = left.samples[:, 0] + 1j * left.samples[:, 1]
        if len(right.samples):
            samples[n:] = right.samples[:, 0] + 1j * right.samples[:, 1]
        return left, right, detected, samples, frozenset(detected.tolist())

    def _side_arc(self, positions, keys, side_len, version, side, idx):
        """Cumulative boundary length along one side by index (its last entry the whole side), or None."""
        akey = (id(positions), version, side)
        arc = self._arcs.get(akey)
        if arc is None:
            if len(self._arcs) > 64:
                self._arcs.clear()
            sides = self._sides_of
            members = np.nonzero(sides == side)[0] if sides is not None else np.empty(0, int)
            k = keys[members]
            if len(members) != side_len or side_len < 2 or sorted(k.tolist()) != list(range(side_len)):
                arc = self._arcs[akey] = np.empty(0)
            else:
                pts = positions[members[np.argsort(k)]]
                steps = np.hypot(*(np.roll(pts, -1, axis=0) - pts).T)  # i -> i + 1, the last back to 0
                arc = self._arcs[akey] = np.concatenate([[0.0], np.cumsum(steps)])
        return arc if len(arc) else None

    def _own_stretch(self, ordered, positions, keys, side_len, pose, version, side):
        """``ordered`` (detected cones of a side in index order) less the cones of other stretches."""
        if len(ordered) < 2 or side_len < 2:
            return ordered
        k = keys[ordered]
        gaps = (k[1:] - k[:-1]) % side_len
        if not (gaps > 1).any():
            return ordered  # consecutive cones: one stretch
        arc = self._side_arc(positions, keys, side_len, version, side, ordered)
        if arc is None:
            return ordered
        total = arc[-1]
        along = (arc[k[1:]] - arc[k[:-1]]) % total
        cut = np.nonzero((gaps > 1) & (along > OTHER_STRETCH_ARC * self.config.range))[0]
        if not len(cut):
            return ordered
        bounds = np.concatenate([[0], cut + 1, [len(ordered)]])
        p = positions[ordered]
        near = int(np.argmin(np.hypot(p[:, 0] - pose[0], p[:, 1] - pose[1])))
        run = int(np.searchsorted(bounds, near, side="right")) - 1
        return ordered[bounds[run]:bounds[run + 1]]

    def _side(self, idx, positions, keys, side_len, pose, version, side) -> SideEstimate:
        n = self.config.samples_per_side
        if len(idx) == 0:
            empty = np.empty((0, 2))
            return SideEstimate(empty, (), empty, empty)
        dropped = 0
        if keys is not None:
            cache_key = (version, side, idx.tobytes())
            hit = self._cache.get(cache_key)
            if hit is not None:
                return hit
            ordered = idx[_order_by_keys(keys[idx], side_len)]
            own = self._own_stretch(ordered, positions, keys, side_len, pose, version, side)
            if len(own) < len(ordered):
                dropped = len(ordered) - len(own)
                self.other_stretch += dropped
                ordered, cache_key = own, None  # the car's own stretch depends on the pose: not cached
            okeys = tuple(int(k) for k in keys[ordered])
        else:
            cache_key = None
            h = pose[2]
            ordered = idx[_order_by_walk(positions[idx], np.array([math.cos(h), math.sin(h)]))]
            okeys = ()
        cones = positions[ordered]
        curve, samples = fit_side(cones, n, self.config.spline_resolution)
        self.fits += 1
        est = SideEstimate(cones, okeys, curve, samples, dropped)
        if cache_key is not None:
            if len(self._cache) >= self.cache_size:
                self._cache.clear()
            self._cache[cache_key] = est
        return est

def observation_labels(samples_per_side: int = 5) -> list[str]:
    """Names of the observation's entries: ``left_r1, left_theta1, ..., right_theta5``."""
    out = []
    for side in ("left", "right"):
        for i in range(1, samples_per_side + 1):
            out += [f"{side}_r{i}", f"{side}_theta{i}"]
    return out
