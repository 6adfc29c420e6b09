"""A natural cubic spline through a handful of points, fast.

Mathematically the spline of ``scipy.interpolate.CubicSpline(t, y,
bc_type="natural")`` (the tests hold them equal to 1e-9), but solved with the
Thomas algorithm on the few unknowns a field of view holds and evaluated in
one vectorised pass: about ten times cheaper than building a CubicSpline for
every new set of detected cones, which the environment does on a good share
of its steps.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def second_derivatives(t: list[float], y: np.ndarray) -> np.ndarray:
    """Second derivatives (n, 2) of the natural cubic spline through knots ``t`` and points ``y`` (n, 2)."""
    n = len(t)
    m = np.zeros((n, 2))
    if n < 3:
        return m
    h = [t[i + 1] - t[i] for i in range(n - 1)]
    ys = y.tolist()
    # Tridiagonal system for M[1..n-2]: h[i-1] M[i-1] + 2 (h[i-1] + h[i]) M[i] + h[i] M[i+1] = d[i].
    sub, diag, sup, dx, dy = [], [], [], [], []
    for i in range(1, n - 1):
        sub.append(h[i - 1])
        diag.append(2.0 * (h[i - 1] + h[i]))
        sup.append(h[i])
        dx.append(6.0 * ((ys[i + 1][0] - ys[i][0]) / h[i] - (ys[i][0] - ys[i - 1][0]) / h[i - 1]))
        dy.append(6.0 * ((ys[i + 1][1] - ys[i][1]) / h[i] - (ys[i][1] - ys[i - 1][1]) / h[i - 1]))
    k = len(diag)
    for i in range(1, k):  # forward elimination
        w = sub[i] / diag[i - 1]
        diag[i] -= w * sup[i - 1]
        dx[i] -= w * dx[i - 1]
        dy[i] -= w * dy[i - 1]
    mx, my = [0.0] * k, [0.0] * k
    mx[-1], my[-1] = dx[-1] / diag[-1], dy[-1] / diag[-1]
    for i in range(k - 2, -1, -1):  # back substitution
        mx[i] = (dx[i] - sup[i] * mx[i + 1]) / diag[i]
        my[i] = (dy[i] - sup[i] * my[i + 1]) / diag[i]
    m[1:-1, 0] = mx
    m[1:-1, 1] = my
    return m


@lru_cache(maxsize=64)
def _pattern(segments: int, resolution: int):
    """Weights of a spline evaluated ``resolution`` times per segment (plus the last knot).

    Row j, in segment s at local parameter b (a = 1 - b), is
    ``a·y[s] + b·y[s+1] + h[s]² · ((a³ - a)/6 · M[s] + (b³ - b)/6 · M[s+1])``:
    returns the matrix of the y weights, the matrix of the M weights without
    the h² factor, and each row's segment.
    """
    rows = segments * resolution + 1
    seg = np.append(np.repeat(np.arange(segments), resolution), segments - 1)
    b = np.append(np.tile(np.arange(resolution) / resolution, segments), 1.0)
    a = 1.0 - b
    wy = np.zeros((rows, segments + 1))
    wm = np.zeros((rows, segments + 1))
    r = np.arange(rows)
    wy[r, seg] = a
    wy[r, seg + 1] = b
    wm[r, seg] = (a ** 3 - a) / 6.0
    wm[r, seg + 1] = (b ** 3 - b) / 6.0
    return wy, wm, seg


def natural_cubic_curve(t: list[float], y: np.ndarray, resolution: int) -> np.ndarray:
    """The spline through ``y`` (n >= 2 points, knots ``t``) evaluated ``resolution`` times per segment, ends included."""
    m = second_derivatives(t, y)
    wy, wm, seg = _pattern(len(t) - 1, resolution)
    h2 = np.array([(t[i + 1] - t[i]) ** 2 for i in range(len(t) - 1)])
    return wy @ y + (wm * h2[seg][:, None]) @ m
