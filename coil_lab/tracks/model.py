"""The track model: left and right cone lines, a start/finish line and a driving direction.

Coordinates are metres in a y-up world frame. Each side's cones are listed in
driving order. The start/finish line crosses the track through
``start_position``, perpendicular to ``start_heading`` (radians, 0 = +x,
counter-clockwise positive); the car starts there facing ``start_heading``,
which is also the driving direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from coil_lab.tracks import geometry as geo


class TrackError(ValueError):
    """A track file or track that cannot be used; the message names the file and the spot."""

    def __init__(self, message: str, source: str = "", location: str = "") -> None:
        self.source = source
        self.location = location
        self.reason = message
        where = ": ".join(p for p in (source, location) if p)
        super().__init__(f"{where}: {message}" if where else message)


MAX_NAME = 100  # characters of a track name
_FORMULA_STARTS = "=+-@"  # a spreadsheet reads a cell starting with these as a formula


def safe_name(name, what: str = "track name") -> str:
    """``name`` unchanged if it is safe to use as data anywhere, including inside a file name; else :class:`TrackError`.

    A track (or run) name is data, never a path: refused are empty names, names
    longer than :data:`MAX_NAME`, names holding a path separator (``/``, ``\\``),
    a NUL or another control character, the names ``.`` and ``..`` and any
    name starting with ``.`` (a hidden file, or a way up), and names starting
    with ``=``, ``+``, ``-`` or ``@`` (a spreadsheet would run them as a formula;
    ``-`` also reads as an option). Spaces inside a name are fine.
    """
    if not isinstance(name, str):
        raise TrackError(f"the {what} must be text, got {type(name).__name__}")
    shown = repr(name) if len(name) <= 60 else repr(name[:60]) + "..."
    if not name.strip():
        raise TrackError(f"the {what} {shown} is empty")
    if len(name) > MAX_NAME:
        raise TrackError(f"the {what} {shown} is {len(name)} characters long (at most {MAX_NAME})")
    if "/" in name or "\\" in name or ":" in name:
        raise TrackError(f"the {what} {shown} holds a path separator; a name is data, never a path")
    if any(not ch.isprintable() for ch in name):
        raise TrackError(f"the {what} {shown} holds a control character")
    if name.startswith("."):
        raise TrackError(f"the {what} {shown} starts with '.'; a name is data, never a path")
    if name[0] in _FORMULA_STARTS:
        raise TrackError(f"the {what} {shown} starts with {name[0]!r}, which a spreadsheet reads as a formula")
    if name != name.strip():
        raise TrackError(f"the {what} {shown} starts or ends with white space")
    return name


@dataclass(eq=False)
class Track:
    """A closed cone track. Arrays are ``(N, 2)`` float arrays in metres."""

    name: str
    left: np.ndarray
    right: np.ndarray
    start_position: np.ndarray
    start_heading: float
    description: str = ""
    source: str = ""  # the file it was read from, when there is one
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.left = np.asarray(self.left, dtype=float).reshape(-1, 2)
        self.right = np.asarray(self.right, dtype=float).reshape(-1, 2)
        self.start_position = np.asarray(self.start_position, dtype=float).reshape(2)
        self.start_heading = float(self.start_heading)

    # ------------------------------------------------------------------ derived geometry
    @cached_property
    def centre_line(self) -> np.ndarray:
        """The estimated centre line, ~0.25 m spacing, starting at the start line, in driving order."""
        centre = geo.centre_line_between(self.left, self.right, spacing=0.25)
        start = np.argmin(np.hypot(*(centre - self.start_position).T))
        centre = np.roll(centre, -start, axis=0)
        tangent = centre[1] - centre[0]
        heading = np.array([math.cos(self.start_heading), math.sin(self.start_heading)])
        if float(tangent @ heading) < 0:
            centre = np.roll(centre[::-1], 1, axis=0)
        return centre

    @cached_property
    def length(self) -> float:
        """Length of the centre line (one lap), metres."""
        return geo.closed_length(self.centre_line)

    @cached_property
    def widths(self) -> np.ndarray:
        """Track width at each left cone: distance to the nearest right boundary segment."""
        s0, s1 = geo.closed_segments(self.right)
        return geo.point_segment_distances(self.left, s0, s1).min(axis=1)

    @cached_property
    def curvature(self) -> np.ndarray:
        """Signed curvature of the centre line (1/m), smoothed over ~2 m."""
        pts = geo.resample_closed(self.centre_line, 1.0)
        return geo.curvature_closed(pts)

    @property
    def cone_count(self) -> int:
        return len(self.left) + len(self.right)

    @property
    def direction(self) -> str:
        """``counter-clockwise`` or ``clockwise``: the way the car drives round the loop."""
        return "counter-clockwise" if geo.signed_area(self.centre_line) > 0 else "clockwise"

    def cone_spacing(self) -> np.ndarray:
        """Gaps between consecutive cones (including the closing gap), left then right."""
        gaps = []
        for side in (self.left, self.right):
            d = np.roll(side, -1, axis=0) - side
            gaps.append(np.hypot(d[:, 0], d[:, 1]))
        return np.concatenate(gaps)

    def summary(self) -> dict:
        """Figures for ``tracks show``: length, width, cones, curvature."""
        curv = np.abs(self.curvature)
        min_radius = 1.0 / curv.max() if curv.max() > 0 else math.inf
        return {
            "name": self.name,
            "length_m": round(self.length, 2),
            "width_mean_m": round(float(self.widths.mean()), 3),
            "width_min_m": round(float(self.widths.min()), 3),
            "cones_left": len(self.left),
            "cones_right": len(self.right),
            "cone_spacing_mean_m": round(float(self.cone_spacing().mean()), 3),
            "min_turn_radius_m": round(float(min_radius), 2),
            "mean_abs_curvature_per_m": round(float(curv.mean()), 4),
            "total_turning_deg": round(float(np.degrees(np.abs(self.curvature).sum())), 1),
            "direction": self.direction,
            "start": [round(float(v), 3) for v in self.start_position],
            "start_heading_deg": round(math.degrees(self.start_heading), 2),
        }

    def copy(self, **changes) -> Track:
        values = dict(
            name=self.name,
            left=self.left.copy(),
            right=self.right.copy(),
            start_position=self.start_position.copy(),
            start_heading=self.start_heading,
            description=self.description,
            source=self.source,
            metadata=dict(self.metadata),
        )
        values.update(changes)
        return Track(**values)


def track_from_centre_line(
    name: str,
    centre: np.ndarray,
    width=2.5,
    spacing: float = 1.6,
    description: str = "",
) -> Track:
    """Build a track by placing cones either side of a closed centre line.

    ``centre`` are control points of a closed loop in driving order; a periodic
    cubic spline goes through them. Left and right cones are placed half the
    width to each side, about ``spacing`` metres apart along each boundary (the
    inside of a corner gets fewer cones, as on a real track). ``width`` is a
    number, or a function of the fraction of the lap (an array in [0, 1))
    giving the width there: tracks of the paper's kind narrow and widen. The
    start line is at the first control point.
    """
    dense = geo.closed_spline(np.asarray(centre, dtype=float), 0.05)
    tangents = geo.tangents_closed(dense)
    normals = geo.left_normals(tangents)
    if callable(width):
        seg = np.hypot(*(np.roll(dense, -1, axis=0) - dense).T)
        frac = np.concatenate([[0.0], np.cumsum(seg)[:-1]]) / seg.sum()
        half = (np.asarray(width(frac), dtype=float) / 2.0)[:, None]
    else:
        half = width / 2.0
    left_line = dense + normals * half
    right_line = dense - normals * half
    left = geo.resample_closed(left_line, spacing)
    right = geo.resample_closed(right_line, spacing)
    heading = math.atan2(tangents[0, 1], tangents[0, 0])
    return Track(
        name=name,
        left=left,
        right=right,
        start_position=dense[0],
        start_heading=heading,
        description=description,
    )
