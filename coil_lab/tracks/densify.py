"""Densify a cone line: add cones along each boundary where the gaps are too wide for the sensor.

Formula Student track files (as drawn by the common track-drawing tools) place
their blue and yellow cones 3–5 m apart for a car about 3 m long. COIL Lab's
paper-world sensor sees 7.03 m at ±60°, and a boundary estimate needs at least
two cones of a side in view, so such a file is kept in metres (scale 1: an FS
track is a real place, and the paper car, whose tightest circle is 2.03 m,
drives its ≥ 4.5 m corners) and each side gets extra cones on a periodic cubic
spline through its own cones, so no gap exceeds ``spacing`` (default 1.65 m,
the original simulator's spacing). The file's own cones are all kept, in
order; the added ones are listed in the track's metadata.
"""

from __future__ import annotations

import math

import numpy as np

from coil_lab.tracks.model import Track

DEFAULT_SPACING = 1.65  # the original simulator's tracks: cones about 1.65 apart


def densify_line(cones: np.ndarray, spacing: float = DEFAULT_SPACING) -> tuple[np.ndarray, int]:
    """The closed cone line with cones added on a periodic spline wherever a gap exceeds ``spacing``.

    Returns the new line and the number of cones added.
    """
    from scipy.interpolate import CubicSpline

    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be a positive number of metres, got {spacing!r}")
    pts = np.asarray(cones, dtype=float).reshape(-1, 2)
    if len(pts) < 3:
        return pts.copy(), 0
    gaps = np.hypot(*(np.roll(pts, -1, axis=0) - pts).T)
    extra = np.maximum(np.ceil(gaps / spacing).astype(int) - 1, 0)
    if not extra.any() or np.any(gaps <= 1e-9):
        return pts.copy(), 0
    knots = np.concatenate([[0.0], np.cumsum(gaps)])
    closed = np.vstack([pts, pts[:1]])
    spline = CubicSpline(knots, closed, bc_type="periodic")
    out = []
    for i in range(len(pts)):
        out.append(pts[i])
        if extra[i]:
            t = knots[i] + gaps[i] * np.arange(1, extra[i] + 1) / (extra[i] + 1)
            out.extend(spline(t))
    return np.array(out), int(extra.sum())


def densify(track: Track, spacing: float = DEFAULT_SPACING) -> Track:
    """A copy of ``track`` whose sides have no gap wider than ``spacing`` (unchanged when none has)."""
    left, added_left = densify_line(track.left, spacing)
    right, added_right = densify_line(track.right, spacing)
    if not (added_left or added_right):
        return track
    metadata = dict(track.metadata)
    metadata["densified"] = {"spacing_m": spacing, "added_left": added_left, "added_right": added_right,
                             "original_left": len(track.left), "original_right": len(track.right)}
    note = f"{added_left + added_right} cones added so no gap exceeds {spacing:g} m"
    description = f"{track.description}; {note}" if track.description else note
    return track.copy(left=left, right=right, metadata=metadata, description=description)
