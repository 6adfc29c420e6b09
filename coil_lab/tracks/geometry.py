"""Plane geometry for closed cone lines: splines, offsets, intersections, projections.

Everything here works on ``numpy`` arrays of shape ``(N, 2)`` in metres.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial import cKDTree


def closed_spline(points: np.ndarray, spacing: float) -> np.ndarray:
    """Sample a periodic cubic spline through ``points`` (a closed loop) every ``spacing`` metres.

    The spline is parameterised by cumulative chord length, so the samples are
    close to equidistant along the curve. The returned array does not repeat
    its first point at the end.
    """
    pts = np.asarray(points, dtype=float)
    closed = np.vstack([pts, pts[:1]])
    seg = np.hypot(*np.diff(closed, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-9])
    closed = closed[keep]
    if len(closed) < 4:
        raise ValueError("a closed spline needs at least 3 distinct points")
    if np.hypot(*(closed[-1] - closed[0])) > 1e-9:
        closed = np.vstack([closed, closed[:1]])
    t = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(closed, axis=0).T))])
    spline = CubicSpline(t, closed, bc_type="periodic")
    # Oversample, then resample by true arc length.
    dense_t = np.linspace(0.0, t[-1], max(64, int(t[-1] / max(spacing, 1e-3) * 4)), endpoint=False)
    dense = spline(dense_t)
    return resample_closed(dense, spacing)


def closed_length(points: np.ndarray) -> float:
    """Length of the closed polyline through ``points``."""
    d = np.diff(np.vstack([points, points[:1]]), axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


def resample_closed(points: np.ndarray, spacing: float, count: int | None = None) -> np.ndarray:
    """Resample a closed polyline to ``count`` points (default: length / spacing), equidistant by arc length."""
    closed = np.vstack([points, points[:1]])
    seg = np.hypot(*np.diff(closed, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    n = count if count is not None else max(3, int(round(total / spacing)))
    targets = np.linspace(0.0, total, n, endpoint=False)
    x = np.interp(targets, s, closed[:, 0])
    y = np.interp(targets, s, closed[:, 1])
    return np.column_stack([x, y])


def tangents_closed(points: np.ndarray) -> np.ndarray:
    """Unit tangents of a closed polyline (central differences)."""
    d = np.roll(points, -1, axis=0) - np.roll(points, 1, axis=0)
    return d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]


def left_normals(tangents: np.ndarray) -> np.ndarray:
    """Rotate unit tangents by +90 degrees (the driver's left in a y-up frame)."""
    return np.column_stack([-tangents[:, 1], tangents[:, 0]])


def curvature_closed(points: np.ndarray, step: int = 1) -> np.ndarray:
    """Signed curvature (1/m, positive = turning left) at each point of a closed polyline.

    From the circle through each point and the points ``step`` before and after it.
    """
    prev = np.roll(points, step, axis=0)
    nxt = np.roll(points, -step, axis=0)
    a = points - prev
    b = nxt - points
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    la = np.hypot(a[:, 0], a[:, 1])
    lb = np.hypot(b[:, 0], b[:, 1])
    lc = np.hypot(*(nxt - prev).T)
    denom = np.maximum(la * lb * lc, 1e-12)
    return 2.0 * cross / denom


def signed_area(points: np.ndarray) -> float:
    """Shoelace area; positive when the loop runs counter-clockwise."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def closed_segments(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points of the segments of a closed polyline."""
    return points, np.roll(points, -1, axis=0)


def segment_intersections(a0, a1, b0, b1) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, j) where segment a_i properly intersects segment b_j.

    ``a0, a1`` have shape (N, 2), ``b0, b1`` shape (M, 2). Touching at an end
    point does not count, so consecutive segments of one polyline never report.
    """
    p = a0[:, None, :]
    r = (a1 - a0)[:, None, :]
    q = b0[None, :, :]
    s = (b1 - b0)[None, :, :]
    rxs = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
    qp = q - p
    qpxr = qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]
    qpxs = qp[..., 0] * s[..., 1] - qp[..., 1] * s[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = qpxs / rxs
        u = qpxr / rxs
    eps = 1e-9
    hit = (np.abs(rxs) > 1e-12) & (t > eps) & (t < 1 - eps) & (u > eps) & (u < 1 - eps)
    return np.nonzero(hit)


def point_segment_distances(points: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> np.ndarray:
    """Distance from each point (N, 2) to each segment (M, 2)-(M, 2): shape (N, M)."""
    d = s1 - s0
    dd = np.maximum((d * d).sum(axis=1), 1e-12)
    rel = points[:, None, :] - s0[None, :, :]
    t = np.clip((rel * d[None]).sum(axis=2) / dd[None], 0.0, 1.0)
    closest = s0[None] + t[..., None] * d[None]
    diff = points[:, None, :] - closest
    return np.hypot(diff[..., 0], diff[..., 1])


def centre_line_between(left: np.ndarray, right: np.ndarray, spacing: float = 0.25) -> np.ndarray:
    """Estimate the centre line of a closed track from its two cone lines.

    Both sides are resampled densely; each left sample is paired with its
    nearest right sample, and the midpoints are smoothed and resampled by arc length.
    The result runs in the same order as the left cones.
    """
    k = 400
    l_dense = resample_closed(left, 0.0, count=k)
    r_dense = resample_closed(right, 0.0, count=k)
    diff = l_dense[:, None, :] - r_dense[None, :, :]
    nearest = np.argmin((diff * diff).sum(axis=2), axis=1)
    smooth = 0.5 * (l_dense + r_dense[nearest])
    for _ in range(3):
        smooth = (np.roll(smooth, 1, axis=0) + 2 * smooth + np.roll(smooth, -1, axis=0)) / 4.0
    return resample_closed(smooth, spacing)


def project_onto_polyline(point, pts: np.ndarray, seg_d: np.ndarray, seg_len2: np.ndarray, idx) -> tuple[int, float, float]:
    """Project ``point`` onto segments ``idx`` of a closed polyline.

    Returns (segment index, fraction along it, squared distance) of the nearest.
    """
    rel = point - pts[idx]
    d = seg_d[idx]
    t = np.clip((rel * d).sum(axis=1) / seg_len2[idx], 0.0, 1.0)
    diff = rel - t[:, None] * d
    dist2 = (diff * diff).sum(axis=1)
    k = int(np.argmin(dist2))
    return int(idx[k]), float(t[k]), float(dist2[k])


def _pair_intersections(a0, a1, b0, b1, i, j) -> np.ndarray:
    """Which of the candidate pairs (a_i, b_j) properly intersect (same test as segment_intersections)."""
    r = a1[i] - a0[i]
    s = b1[j] - b0[j]
    qp = b0[j] - a0[i]
    rxs = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    qpxr = qp[:, 0] * r[:, 1] - qp[:, 1] * r[:, 0]
    qpxs = qp[:, 0] * s[:, 1] - qp[:, 1] * s[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = qpxs / rxs
        u = qpxr / rxs
    eps = 1e-9
    return (np.abs(rxs) > 1e-12) & (t > eps) & (t < 1 - eps) & (u > eps) & (u < 1 - eps)


def segment_intersections_near(a0, a1, b0, b1) -> tuple[np.ndarray, np.ndarray]:
    """:func:`segment_intersections` for long polylines: only segments near each other are compared.

    Two segments can cross only if their midpoints are within the sum of their
    half lengths, so a KD-tree of midpoints gives the candidate pairs among the
    segments of ordinary length (O(N log N) for tracks whose cones are about
    evenly spaced). The few long ones (over twice the median length: a jump
    across the track) are compared with every segment whose bounding box
    meets theirs, so one long segment does not widen every query.
    """
    if not len(a0) or not len(b0):
        return np.empty(0, int), np.empty(0, int)
    ha = np.hypot(*(a1 - a0).T) / 2
    hb = np.hypot(*(b1 - b0).T) / 2
    cut = 2.0 * float(np.median(np.concatenate([ha, hb])))
    long_a, long_b = ha > cut, hb > cut
    ia, ib = np.nonzero(~long_a)[0], np.nonzero(~long_b)[0]
    parts_i, parts_j = [], []
    if len(ia) and len(ib):
        ma, mb = (a0[ia] + a1[ia]) / 2, (b0[ib] + b1[ib]) / 2
        reach = float(hb[ib].max())
        lists = cKDTree(mb).query_ball_point(ma, ha[ia] + reach + 1e-9)
        counts = np.fromiter((len(x) for x in lists), dtype=int, count=len(lists))
        if counts.sum():
            parts_i.append(np.repeat(ia, counts))
            parts_j.append(ib[np.concatenate([np.asarray(x, dtype=int) for x in lists if x])])
    lo_a, hi_a = np.minimum(a0, a1), np.maximum(a0, a1)
    lo_b, hi_b = np.minimum(b0, b1), np.maximum(b0, b1)
    for rows, lo, hi, other_lo, other_hi, swap in ((np.nonzero(long_a)[0], lo_a, hi_a, lo_b, hi_b, False),
                                                   (np.nonzero(long_b)[0], lo_b, hi_b, lo_a, hi_a, True)):
        for k in rows:  # a long segment against every segment whose box meets its box
            meet = np.all((other_lo <= hi[k]) & (other_hi >= lo[k]), axis=1)
            others = np.nonzero(meet)[0]
            if swap:
                others = others[long_a[others] == False]  # noqa: E712  (long-long pairs came in the first pass)
                parts_i.append(others)
                parts_j.append(np.full(len(others), k))
            else:
                parts_i.append(np.full(len(others), k))
                parts_j.append(others)
    if not parts_i:
        return np.empty(0, int), np.empty(0, int)
    i, j = np.concatenate(parts_i).astype(int), np.concatenate(parts_j).astype(int)
    if not len(i):
        return i, j
    hit = _pair_intersections(a0, a1, b0, b1, i, j)
    order = np.lexsort((j[hit], i[hit]))
    return i[hit][order], j[hit][order]


def distance_to_closed_polyline(points: np.ndarray, line: np.ndarray, neighbours: int = 4) -> np.ndarray:
    """Distance from each point to a closed polyline through ``line``, via its nearest vertices.

    For each point the segments touching its ``neighbours`` nearest vertices are
    measured; that is the exact distance whenever the nearest segment has one
    of those vertices as an end (always, for cone lines of even spacing).
    """
    points = np.asarray(points, float).reshape(-1, 2)
    n = len(line)
    if not len(points) or not n:
        return np.full(len(points), np.inf)
    k = min(neighbours, n)
    _, idx = cKDTree(line).query(points, k=k)
    idx = np.asarray(idx).reshape(len(points), k)
    seg = np.concatenate([idx, (idx - 1) % n], axis=1)  # segments starting at the vertex or ending at it
    s0 = line[seg]
    s1 = line[(seg + 1) % n]
    d = s1 - s0
    dd = np.maximum((d * d).sum(axis=2), 1e-12)
    rel = points[:, None, :] - s0
    t = np.clip((rel * d).sum(axis=2) / dd, 0.0, 1.0)
    diff = rel - t[..., None] * d
    return np.hypot(diff[..., 0], diff[..., 1]).min(axis=1)
