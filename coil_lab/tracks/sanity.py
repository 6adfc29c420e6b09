"""Geometric sanity of a track, checked by every reader before any geometry is computed.

These are not the driving rules (:mod:`coil_lab.tracks.validate` holds those,
which follow the car and the sensor); they are the limits beyond which a
track file cannot be a track at all, and past which the arithmetic stops
being trustworthy:

* at most ``MAX_CONES_PER_SIDE`` cones a side (:data:`MAX_CONES_PER_SIDE`;
  validation compares every cone with every segment of the other side);
* every coordinate within ``COORDINATE_LIMIT`` metres of the origin (at 1e15 m
  a float's spacing is 0.125 m: the car would crash on rounding alone);
* no side collapsed to a point: each side spans at least ``MIN_EXTENT`` metres,
  and no two consecutive cones of a side coincide;
* the start inside the track: between the two boundaries, that is inside
  exactly one of the two closed cone polygons, with a finite heading;
* names and descriptions that are text one can print: no lone surrogates, no
  control characters (a description may hold line breaks and tabs).

:func:`check_sane` raises :class:`~coil_lab.tracks.model.TrackError` for
the first problem, naming the file and the field or cone.
"""

from __future__ import annotations

import math
import unicodedata

import numpy as np

from coil_lab.tracks.model import TrackError

MAX_CONES_PER_SIDE = 2000
COORDINATE_LIMIT = 1.0e5  # metres from the origin
MIN_EXTENT = 1.0  # metres: the smallest span of one side's cones
SAME_POINT = 1e-6  # metres: consecutive cones closer than this are the same cone
MAX_TEXT = 10_000  # characters of a name or description
MAX_FILE_BYTES = 64 * 2**20  # a track file larger than this is not read


def check_text(value, source: str, field: str, multiline: bool = False) -> str:
    """``value`` as printable text, or a :class:`TrackError` naming ``field``."""
    if not isinstance(value, str):
        raise TrackError(f"field '{field}' must be a string, got {type(value).__name__}", source, field)
    if len(value) > MAX_TEXT:
        raise TrackError(f"field '{field}' is {len(value)} characters long (at most {MAX_TEXT})", source, field)
    for i, ch in enumerate(value):
        if multiline and ch in "\n\t":
            continue
        cat = unicodedata.category(ch)
        if cat == "Cs":
            raise TrackError(f"field '{field}' holds a lone surrogate (U+{ord(ch):04X}) at character {i}: "
                             "not valid Unicode text", source, field)
        if cat in ("Cc", "Cf") and ch not in "\u200d":  # control characters; zero-width joiner is text
            raise TrackError(f"field '{field}' holds the control character U+{ord(ch):04X} at character {i}",
                             source, field)
    return value


def check_cone_count(n: int, source: str, side: str) -> None:
    if n > MAX_CONES_PER_SIDE:
        raise TrackError(f"the {side} side has {n} cones; COIL Lab reads at most {MAX_CONES_PER_SIDE} a side",
                         source, f"{side} side")


def check_coordinates(points, source: str, where: str) -> None:
    """Every coordinate finite and within :data:`COORDINATE_LIMIT` metres."""
    a = np.asarray(points, dtype=float).reshape(-1, 2)
    if not len(a):
        return
    bad = ~np.isfinite(a).all(axis=1) | (np.abs(a) > COORDINATE_LIMIT).any(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise TrackError(f"coordinate ({a[i, 0]:.6g}, {a[i, 1]:.6g}) is beyond ±{COORDINATE_LIMIT:g} m (tracks live "
                         "near the origin; far from it floating point loses the centimetres driving needs)",
                         source, f"{where} {i}" if len(a) > 1 else where)


def _inside(point: np.ndarray, polygon: np.ndarray) -> bool:
    """Even-odd rule: is ``point`` inside the closed ``polygon``?"""
    x, y = float(point[0]), float(point[1])
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    crosses = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return bool(np.count_nonzero(crosses & (x < xs)) % 2)


def check_sane(track, source: str | None = None) -> None:
    """Raise :class:`TrackError` unless ``track`` passes every check in the module docstring.

    Cheap (linear in the cones); the readers in :mod:`coil_lab.tracks.io` call
    it on every track they return, and :func:`validate_track` may call it first.
    """
    src = source if source is not None else (track.source or track.name)
    check_text(track.name, src, "name")
    check_text(track.description, src, "description", multiline=True)
    if not isinstance(track.metadata, dict):
        raise TrackError("field 'metadata' must be an object", src, "metadata")
    for side, cones in (("left", track.left), ("right", track.right)):
        check_cone_count(len(cones), src, side)
        check_coordinates(cones, src, f"{side} cone")
    check_coordinates(track.start_position, src, "start.position")
    if not math.isfinite(track.start_heading):
        raise TrackError("the start heading is not a finite angle", src, "start.heading_deg")
    for side, cones in (("left", track.left), ("right", track.right)):
        if len(cones) < 3:
            continue  # too few cones: validation says so, with the rule
        extent = float(np.ptp(cones, axis=0).max())
        if extent < MIN_EXTENT:
            raise TrackError(f"the {side} cones all lie within {extent:.3g} m of each other: not a track "
                             f"(each side must span at least {MIN_EXTENT:g} m)", src, f"{side} side")
        gaps = np.hypot(*(np.roll(cones, -1, axis=0) - cones).T)
        same = np.nonzero(gaps < SAME_POINT)[0]
        if len(same):
            i = int(same[0])
            raise TrackError(f"{side} cones {i} and {(i + 1) % len(cones)} are at the same point", src,
                             f"{side} cone {i}")
    if len(track.left) >= 3 and len(track.right) >= 3:
        inside = _inside(track.start_position, track.left) + _inside(track.start_position, track.right)
        if inside != 1:
            x, y = track.start_position
            raise TrackError(f"the start ({x:.2f}, {y:.2f}) is not between the two cone lines: the car would "
                             "start outside the track", src, "start.position")
