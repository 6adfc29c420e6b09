"""One 360° lidar scan → cone centres, left and right, in the car's frame (metres).

1. **Points**: each sample with a return (distance > 0, within ``max_range_m``)
   becomes a point in the car frame (x forward, y left). The lidar's angle is
   clockwise seen from above; ``LidarMount`` says where the lidar sits on the
   car (``x_m``, ``y_m``) and which way its 0° points (``yaw_deg``, CCW).
2. **Clusters**: points in angle order split where the gap between
   neighbours is larger than ``cluster_gap_m`` (wrapping round 360°).
3. **Cone size**: a cluster is kept when its extent is at most a cone's
   diameter (plus the scan's angular step and ``size_tolerance_m`` of noise);
   walls, legs and robots are larger and are dropped.
4. **Centre**: least-squares circle fit *with the known radius* (a few
   Gauss–Newton steps minimising Σ(|p − c| − r)², started from the
   cluster's mean pushed one radius away from the lidar); a lidar sees only the
   near side of a cone, so a free-radius fit would be badly conditioned.
5. **Left / right**: ``"side"`` — chains grown from the nearest cone on each
   side of the car, each taking the nearest unassigned cone within
   ``link_max_m`` of its last one (so a bend's far cones stay on their side;
   the neighbours within reach come from a k-d tree, so this is n log n);
   ``"size"`` — by apparent size, nearer ``left_radius_m`` or
   ``right_radius_m`` (two cone sizes, as the paper authors' robot told small
   from big cones).
6. **One stretch of road** (``"side"``): a side is the one chain along its
   boundary from the car, which stops at a gap larger than the track's cone
   spacing allows (``link_max_m``) or a turn sharper than a boundary makes.
   Where the track comes back within view (an S-bend's return leg, a
   hairpin's far leg) its cones are reached by neither chain: a cone ahead of
   the car that no chain reaches is another stretch of the track (or clutter)
   and is dropped, counted in ``Cones.other_stretch`` (the link's
   ``other_stretch``), so a spline never joins two stretches across the grass.
   Cones beside and behind the car (x ≤ 0, out of the perception's view) that
   no chain reaches go by the sign of y, as the chains never grow backwards.

**Bounded work.** Everything above is linear or n log n in the returns (the
angle sort, the k-d tree). A rotation holds at most ``MAX_RETURNS`` returns
(the nearest are kept, the rest counted in ``Cones.dropped_returns``) and at
most ``MAX_CONES`` cone candidates go to the left/right chains (the nearest;
the rest counted in ``Cones.dropped_cones``): a room full of chair legs or
line noise costs one bounded cycle, never a frozen link.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from coil_lab.robot.limits import check

MAX_RETURNS = 20000  # returns a rotation (the decoder's cap on samples a scan; an A1 gives 360-1,500)
MAX_CONES = 300  # cone candidates a rotation (a track in view has a few dozen)


@dataclass(frozen=True)
class LidarMount:
    """Where the lidar sits on the car: offset from the car's centre (m, x forward, y left), and its 0° (deg, CCW)."""

    x_m: float = 0.0
    y_m: float = 0.0
    yaw_deg: float = 0.0
    clockwise: bool = True  # RPLidar angles grow clockwise seen from above

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "yaw_deg"):  # a NaN mount would put every cone at NaN
            check(f"mount.{name}", getattr(self, name), f"lidar mount {name}")


@dataclass(frozen=True)
class ConeDetectorConfig:
    """Scan → cones settings, in metres on the real track."""

    cone_radius_m: float  # for the circle fit ("side" mode)
    cluster_gap_m: float = 0.0  # 0 = automatic: 1.5 cone diameters
    size_tolerance_m: float = 0.01
    max_range_m: float = 12.0  # the A1's range
    min_range_m: float = 0.02
    classify: str = "side"  # "side" | "size"
    left_radius_m: float = 0.0  # "size" mode: the two cone sizes
    right_radius_m: float = 0.0
    link_max_m: float = 0.0  # the chains' largest gap; 0 = automatic: 20 cone radii (see ``link_distance``)
    mount: LidarMount = LidarMount()

    def __post_init__(self) -> None:
        if self.classify not in ("side", "size"):
            raise ValueError(f"cone classification must be 'side' or 'size', got {self.classify!r}")
        if not self.cone_radius_m > 0:
            raise ValueError(f"cone radius must be > 0 m, got {self.cone_radius_m}")
        if self.classify == "size" and not (self.left_radius_m > 0 and self.right_radius_m > 0
                                            and self.left_radius_m != self.right_radius_m):
            raise ValueError("classify='size' needs two different cone radii (left_radius_m, right_radius_m)")

    @property
    def gap(self) -> float:
        return self.cluster_gap_m if self.cluster_gap_m > 0 else 3.0 * self.largest_radius

    @property
    def largest_radius(self) -> float:
        return max(self.cone_radius_m, self.left_radius_m, self.right_radius_m)


@dataclass
class Cones:
    """The cones found in one scan, car frame, metres."""

    left: np.ndarray  # (k, 2)
    right: np.ndarray  # (m, 2)
    points: int  # valid returns in the scan
    clusters: int  # clusters before the size test
    rejected: int  # clusters too large to be a cone
    dropped_returns: int = 0  # returns beyond MAX_RETURNS (the farthest), not looked at
    dropped_cones: int = 0  # cone candidates beyond MAX_CONES (the farthest), not classified
    other: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))  # ahead, reached by no chain: dropped

    @property
    def other_stretch(self) -> int:
        """Cones ahead of the car that neither left/right chain reaches (another stretch of road, clutter)."""
        return len(self.other)


def scan_to_points(scan, mount: LidarMount = LidarMount(), min_range_m: float = 0.02,
                   max_range_m: float = 12.0) -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 2) in the car frame, sample angles in radians in scan order) for returns in range."""
    arr = np.asarray(scan, dtype=float).reshape(-1, 3)
    if not len(arr):
        return np.empty((0, 2)), np.empty(0)
    dist = arr[:, 2] / 1000.0
    keep = (dist >= min_range_m) & (dist <= max_range_m)
    ang = np.radians(arr[keep, 1])
    dist = dist[keep]
    theta = math.radians(mount.yaw_deg) + (-ang if mount.clockwise else ang)
    order = np.argsort(np.mod(-theta if mount.clockwise else theta, 2 * math.pi), kind="stable")
    theta, dist = theta[order], dist[order]
    pts = np.column_stack([mount.x_m + dist * np.cos(theta), mount.y_m + dist * np.sin(theta)])
    return pts, theta


def split_clusters(points: np.ndarray, gap: float) -> list[np.ndarray]:
    """Index arrays of runs of neighbouring points closer than ``gap``; the run across the 360° seam is joined."""
    n = len(points)
    if n == 0:
        return []
    d = np.hypot(*(np.roll(points, -1, axis=0) - points).T)  # d[i] = |p[i+1] - p[i]|, last wraps to 0
    breaks = np.nonzero(d > gap)[0]
    if len(breaks) == 0:
        return [np.arange(n)]
    out = []
    # start after the first break so the run over the seam comes out whole
    starts = (breaks + 1) % n
    for k, s in enumerate(starts):
        e = breaks[(k + 1) % len(breaks)]
        idx = np.arange(s, e + 1) if e >= s else np.concatenate([np.arange(s, n), np.arange(0, e + 1)])
        out.append(idx)
    return out


def fit_circle_known_radius(points: np.ndarray, radius: float, origin=(0.0, 0.0), iterations: int = 6) -> np.ndarray:
    """Centre of a circle of known ``radius`` through ``points`` (seen from ``origin``): Gauss–Newton on Σ(|p−c|−r)²."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    o = np.asarray(origin, dtype=float)
    m = p.mean(axis=0)
    away = m - o
    norm = math.hypot(away[0], away[1])
    c = m + (away / norm * radius if norm > 1e-9 else 0.0)
    if len(p) < 3:
        return c  # one or two points: the mean pushed one radius further from the lidar
    for _ in range(iterations):
        diff = c - p
        dist = np.hypot(diff[:, 0], diff[:, 1])
        dist = np.maximum(dist, 1e-9)
        res = dist - radius
        jac = diff / dist[:, None]
        jtj = jac.T @ jac
        if abs(np.linalg.det(jtj)) < 1e-12:
            break
        step = np.linalg.solve(jtj, jac.T @ res)
        c = c - step
        if step @ step < 1e-14:
            break
    # a fit that ran to the near side of the points (behind them, seen from the lidar) is wrong: fall back
    if (c - o) @ (m - o) < (m - o) @ (m - o):
        c = m + (away / norm * radius if norm > 1e-9 else 0.0)
    return c


def _classify_by_side(centres: np.ndarray, link_max: float, max_turn_deg: float = 50.0,
                      drop_unreached: bool = True) -> np.ndarray:
    """0 = left, 1 = right, -1 = dropped: chains grown from the nearest cone on each side of the car's heading.

    Each chain repeatedly takes the free cone nearest its last one, within
    ``link_max`` and within ``max_turn_deg`` of the chain's direction (at first
    the car's heading): a boundary bends gently from cone to cone, while a jump
    across the track to the other side is a sharp turn. The shortest such step
    of either chain is taken first. Cones no chain reaches ahead of the car (x > 0, where the perception looks)
    are -1 with ``drop_unreached`` (another stretch of the track, or clutter: the link drops them); the others
    (all of them without ``drop_unreached``) go by the sign of y.
    """
    n = len(centres)
    sides = np.full(n, -1)
    if n == 0:
        return sides
    dist = np.hypot(centres[:, 0], centres[:, 1])
    cos_max = math.cos(math.radians(max_turn_deg))
    tree = cKDTree(centres)  # the neighbours within link_max of a chain's tip: n log n in all, not n^2
    xs, ys = centres[:, 0].tolist(), centres[:, 1].tolist()
    chains = []  # [side, tip index, direction x, direction y]
    for side, sel in ((0, centres[:, 1] > 0), (1, centres[:, 1] <= 0)):
        cand = np.nonzero(sel & (centres[:, 0] > -0.5 * link_max))[0]
        if len(cand):
            seed = int(cand[np.argmin(dist[cand])])
            sides[seed] = side
            chains.append([side, seed, 1.0, 0.0])
    free = np.ones(n, dtype=bool)
    free[sides >= 0] = False
    while True:
        best = None
        for chain in chains:
            i, ux, uy = chain[1], chain[2], chain[3]
            xi, yi = xs[i], ys[i]
            for j in sorted(tree.query_ball_point((xi, yi), link_max)):  # ascending: the first of equal steps
                if not free[j]:
                    continue
                dx, dy = xs[j] - xi, ys[j] - yi
                d = math.hypot(dx, dy)
                if d <= link_max and dx * ux + dy * uy >= cos_max * d and (best is None or d < best[0]):
                    best = (d, chain, j)
        if best is None:
            break
        d, chain, j = best
        sides[j] = chain[0]
        free[j] = False
        m = max(d, 1e-12)
        chain[1], chain[2], chain[3] = j, (xs[j] - xs[chain[1]]) / m, (ys[j] - ys[chain[1]]) / m
    rest = sides < 0
    if drop_unreached:  # ahead of the car, where the perception looks: another stretch, dropped
        rest &= centres[:, 0] <= 0
    sides[rest] = np.where(centres[rest, 1] > 0, 0, 1)
    return sides


def fit_circles_known_radius(points: np.ndarray, labels: np.ndarray, counts: np.ndarray, radii: np.ndarray,
                             origin=(0.0, 0.0), iterations: int = 6) -> np.ndarray:
    """:func:`fit_circle_known_radius` for many clusters at once (``labels`` 0..K-1, sorted), vectorised."""
    k = len(counts)
    o = np.asarray(origin, dtype=float)
    sx = np.bincount(labels, points[:, 0], k) / counts
    sy = np.bincount(labels, points[:, 1], k) / counts
    m = np.column_stack([sx, sy])
    away = m - o
    norm = np.maximum(np.hypot(away[:, 0], away[:, 1]), 1e-9)
    init = m + away / norm[:, None] * radii[:, None]
    c = init.copy()
    fit = counts >= 3
    if fit.any():
        rl = radii[labels]
        for _ in range(iterations):
            diff = c[labels] - points
            dist = np.maximum(np.hypot(diff[:, 0], diff[:, 1]), 1e-9)
            res = dist - rl
            jx, jy = diff[:, 0] / dist, diff[:, 1] / dist
            a = np.bincount(labels, jx * jx, k)
            b = np.bincount(labels, jx * jy, k)
            d = np.bincount(labels, jy * jy, k)
            gx = np.bincount(labels, jx * res, k)
            gy = np.bincount(labels, jy * res, k)
            det = a * d - b * b
            ok = fit & (np.abs(det) > 1e-12)
            safe = np.where(ok, det, 1.0)
            c[:, 0] -= np.where(ok, (d * gx - b * gy) / safe, 0.0)
            c[:, 1] -= np.where(ok, (a * gy - b * gx) / safe, 0.0)
        # a fit that ran to the near side of the points (seen from the lidar) is wrong: fall back
        behind = ((c - o) * away).sum(axis=1) < (away * away).sum(axis=1)
        c[behind] = init[behind]
    return c


class ConeDetector:
    """Scan → :class:`Cones`. One instance per link; keeps nothing between scans.

    ``max_range_m`` of the config limits the work to the returns that can matter
    (the link sets it to a little more than the perception's range).
    """

    def __init__(self, config: ConeDetectorConfig) -> None:
        self.config = config

    def link_distance(self) -> float:
        cfg = self.config
        return cfg.link_max_m if cfg.link_max_m > 0 else 20.0 * cfg.largest_radius

    def detect(self, scan) -> Cones:
        cfg = self.config
        pts, theta = scan_to_points(scan, cfg.mount, cfg.min_range_m, cfg.max_range_m)
        n = len(pts)
        empty = np.empty((0, 2))
        if n == 0:
            return Cones(empty, empty, 0, 0, 0)
        dropped_returns = 0
        if n > MAX_RETURNS:  # keep the nearest, in their angle order
            near = np.hypot(pts[:, 0] - cfg.mount.x_m, pts[:, 1] - cfg.mount.y_m)
            keep_idx = np.sort(np.argpartition(near, MAX_RETURNS - 1)[:MAX_RETURNS])
            pts, theta = pts[keep_idx], theta[keep_idx]
            dropped_returns, n = n - MAX_RETURNS, MAX_RETURNS
        d = np.hypot(*(np.roll(pts, -1, axis=0) - pts).T)  # d[i] = |p[i+1] - p[i]|, the last wraps round
        breaks = np.nonzero(d > cfg.gap)[0]
        if len(breaks):  # rotate so that index 0 starts a cluster: every cluster is then contiguous
            shift = (breaks[-1] + 1) % n
            pts = np.roll(pts, -shift, axis=0)
            breaks = np.sort((breaks - shift) % n)
            starts = np.concatenate([[0], breaks[:-1] + 1])
        else:
            starts = np.array([0])
        counts = np.diff(np.concatenate([starts, [n]]))
        labels = np.repeat(np.arange(len(starts)), counts)
        lo = np.minimum.reduceat(pts, starts, axis=0)
        hi = np.maximum.reduceat(pts, starts, axis=0)
        extent = np.hypot(*(hi - lo).T)
        origin = np.array([cfg.mount.x_m, cfg.mount.y_m])
        mean = np.column_stack([np.add.reduceat(pts[:, 0], starts), np.add.reduceat(pts[:, 1], starts)]) / counts[:, None]
        rng = np.hypot(*(mean - origin).T)
        step = 2 * math.pi / max(len(scan), 1)
        width = extent + rng * step  # one angular step: the beam between the edge samples and the cone's edge
        keep = extent <= 2 * cfg.largest_radius + rng * step + cfg.size_tolerance_m
        rejected = int((~keep).sum())
        dropped_cones = 0
        if int(keep.sum()) > MAX_CONES:  # the nearest candidates only
            cand = np.nonzero(keep)[0]
            far = cand[np.argsort(rng[cand], kind="stable")[MAX_CONES:]]
            keep[far] = False
            dropped_cones = len(far)
        if cfg.classify == "size":
            sides = np.where(np.abs(width / 2 - cfg.left_radius_m) <= np.abs(width / 2 - cfg.right_radius_m), 0, 1)
            radii = np.where(sides == 0, cfg.left_radius_m, cfg.right_radius_m)
        else:
            sides = None
            radii = np.full(len(starts), cfg.cone_radius_m)
        idx = np.nonzero(keep)[0]
        if not len(idx):
            return Cones(empty, empty, n, len(starts), rejected, dropped_returns, dropped_cones)
        sel = keep[labels]
        relabel = np.cumsum(keep) - 1
        centres = fit_circles_known_radius(pts[sel], relabel[labels[sel]], counts[idx].astype(float), radii[idx],
                                           origin)
        sides = sides[idx] if sides is not None else _classify_by_side(centres, self.link_distance())
        return Cones(centres[sides == 0], centres[sides == 1], n, len(starts), rejected, dropped_returns,
                     dropped_cones, centres[sides < 0])
