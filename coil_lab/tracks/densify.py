"""Densify a cone line: add cones along each boundary where the gaps are too wide for the sensor.

Formula Student track files (as drawn by the common track-drawing tools) place
their blue and yellow cones 3–5 m apart for a car about 3 m long. COIL Lab's
paper-world sensor sees 7.03 m at ±60°, and a boundary estimate needs at least
two cones of a side in view, so such a file is kept in metres (scale 1: an FS
track is a real place, and the paper car, whose tightest circle is 2.03 m,
drives its ≥ 4.5 m corners) and each side gets extra cones on a periodic cubic
spline through its own cones, so no gap exceeds ``spacing`` (default 1.65 m,
the original simulator's spacing). The file's own cones are all kept, in
their order: added cones go only between two consecutive ones, so densifying
never reorders a side. Where the spline would make a side cross itself or the
other side (uneven gaps can make a cubic overshoot), that side's cones are
added on straight lines between its own instead. How many cones a spacing
would add is counted before any is made, so a file of far-apart cones cannot
make millions.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicSpline

from coil_lab.tracks import geometry as geo
from coil_lab.tracks.model import Track, TrackError

DEFAULT_SPACING = 1.65  # the original simulator's tracks: cones about 1.65 apart
MIN_SPACING = 0.25  # metres: closer than a car's width of cones is no longer a boundary line
MAX_SPACING = 10.0  # metres: wider than the sensor's view adds nothing it can use


def check_spacing(spacing, source: str = "") -> float:
    """``spacing`` if it is 0 (do not densify) or between :data:`MIN_SPACING` and :data:`MAX_SPACING` metres."""
    ok = (isinstance(spacing, (int, float)) and not isinstance(spacing, bool) and math.isfinite(spacing)
          and (spacing == 0 or MIN_SPACING <= spacing <= MAX_SPACING))
    if not ok:
        raise TrackError(f"densify spacing must be 0 (keep the file's cones) or {MIN_SPACING:g} to {MAX_SPACING:g} "
                         f"metres, got {spacing!r}", source, "--densify")
    return float(spacing)


def cones_to_add(cones: np.ndarray, spacing: float) -> int:
    """How many cones :func:`densify_line` would add to the closed line ``cones`` (counted, none made)."""
    pts = np.asarray(cones, dtype=float).reshape(-1, 2)
    if len(pts) < 3:
        return 0
    gaps = np.hypot(*(np.roll(pts, -1, axis=0) - pts).T)
    return int(np.maximum(np.ceil(gaps / spacing) - 1, 0).sum())


def _crosses(line: np.ndarray, other: np.ndarray | None = None) -> bool:
    a0, a1 = geo.closed_segments(line)
    i, j = geo.segment_intersections_near(a0, a1, a0, a1)
    if np.any(i < j):
        return True
    if other is not None and len(other) >= 3:
        b0, b1 = geo.closed_segments(other)
        return bool(len(geo.segment_intersections_near(a0, a1, b0, b1)[0]))
    return False


def densify_line(cones: np.ndarray, spacing: float = DEFAULT_SPACING,
                 straight: bool = False) -> tuple[np.ndarray, int]:
    """The closed cone line with cones added on a periodic spline wherever a gap exceeds ``spacing``.

    ``straight``: on the straight line between the two cones instead. Returns
    the new line and the number of cones added.
    """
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
    spline = None if straight else CubicSpline(knots, closed, bc_type="periodic")
    out = []
    for i in range(len(pts)):
        out.append(pts[i])
        if extra[i]:
            f = np.arange(1, extra[i] + 1) / (extra[i] + 1)
            if spline is None:
                out.extend(pts[i] + f[:, None] * (closed[i + 1] - pts[i]))
            else:
                out.extend(spline(knots[i] + gaps[i] * f))
    return np.array(out), int(extra.sum())


def densify(track: Track, spacing: float = DEFAULT_SPACING, max_cones: int | None = None) -> Track:
    """A copy of ``track`` whose sides have no gap wider than ``spacing`` (unchanged when none has).

    ``max_cones``: refuse (:class:`TrackError`, before any cone is made) when a
    side would get more cones than this.
    """
    source = track.source or track.name
    if check_spacing(spacing, source) == 0:
        return track
    if max_cones is not None:
        for side in ("left", "right"):
            cones = getattr(track, side)
            total = len(cones) + cones_to_add(cones, spacing)
            if total > max_cones:
                raise TrackError(f"densifying to {spacing:g} m would give the {side} side {total} cones; COIL Lab "
                                 f"reads at most {max_cones} a side — use a larger --densify", source,
                                 f"{side} side")
    left, added_left = densify_line(track.left, spacing)
    right, added_right = densify_line(track.right, spacing)
    if not (added_left or added_right):
        return track
    straight = []
    if added_left and _crosses(left, right):
        left, _ = densify_line(track.left, spacing, straight=True)
        straight.append("left")
    if added_right and _crosses(right, left):
        right, _ = densify_line(track.right, spacing, straight=True)
        straight.append("right")
    metadata = dict(track.metadata)
    metadata["densified"] = {"spacing_m": spacing, "added_left": added_left, "added_right": added_right,
                             "original_left": len(track.left), "original_right": len(track.right)}
    if straight:
        metadata["densified"]["straight"] = straight  # the spline crossed a boundary: straight lines instead
    note = f"{added_left + added_right} cones added so no gap exceeds {spacing:g} m"
    description = f"{track.description}; {note}" if track.description else note
    return track.copy(left=left, right=right, metadata=metadata, description=description)
