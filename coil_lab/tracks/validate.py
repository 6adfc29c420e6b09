"""Track validation: the rules a drivable cone track must satisfy.

``check_track`` returns every problem found (the editor shows them live, each
with the spot to highlight); ``validate_track`` raises the first as a
:class:`TrackError` naming the file and the cone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coil_lab.tracks import geometry as geo
from coil_lab.tracks.model import Track

MIN_CONES_PER_SIDE = 6


class TrackError(ValueError):
    """A track file or track that cannot be used; the message names the file and the spot."""

    def __init__(self, message: str, source: str = "", location: str = "") -> None:
        self.source = source
        self.location = location
        self.reason = message
        where = ": ".join(p for p in (source, location) if p)
        super().__init__(f"{where}: {message}" if where else message)


@dataclass(frozen=True)
class Problem:
    """One rule a track breaks."""

    code: str  # too_few_cones | not_closed | too_sparse | crossing | too_narrow | wrong_order | wrong_side
    message: str
    location: str  # e.g. "left cone 12"
    point: tuple[float, float]  # where to highlight, metres

    def as_error(self, source: str = "") -> TrackError:
        return TrackError(self.message, source=source, location=self.location)


@dataclass(frozen=True)
class TrackRules:
    """Limits a track is checked against; defaults follow the paper's proportions (car 2 m long, 1 m wide)."""

    car_width: float = 1.0
    max_cone_gap: float = 3.0  # metres between consecutive cones on one side (1.5 car lengths)
    min_cones: int = MIN_CONES_PER_SIDE


def _pt(a) -> tuple[float, float]:
    return (round(float(a[0]), 3), round(float(a[1]), 3))


def check_track(track: Track, rules: TrackRules = TrackRules()) -> list[Problem]:
    """All problems of ``track``; an empty list means the track is valid."""
    problems: list[Problem] = []
    sides = {"left": track.left, "right": track.right}
    for side, cones in sides.items():
        if len(cones) < rules.min_cones:
            where = cones[0] if len(cones) else track.start_position
            problems.append(Problem(
                "too_few_cones",
                f"the {side} side has {len(cones)} cones; a track needs at least {rules.min_cones} per side",
                f"{side} side", _pt(where)))
    if problems:
        return problems

    for side, cones in sides.items():
        gaps = np.hypot(*(np.roll(cones, -1, axis=0) - cones).T)
        closing = gaps[-1]
        typical = float(np.median(gaps[:-1]))
        if closing > rules.max_cone_gap and closing > 3.0 * typical:
            problems.append(Problem(
                "not_closed",
                f"the {side} side does not close: its last cone ({len(cones) - 1}) is {closing:.2f} m from its "
                f"first cone (cones are {typical:.2f} m apart elsewhere; at most {rules.max_cone_gap:.2f} m allowed)",
                f"{side} cone {len(cones) - 1}", _pt((cones[-1] + cones[0]) / 2)))
        for i in np.nonzero(gaps[:-1] > rules.max_cone_gap)[0]:
            problems.append(Problem(
                "too_sparse",
                f"cones too sparse for a spline: {side} cones {i} and {i + 1} are {gaps[i]:.2f} m apart "
                f"(at most {rules.max_cone_gap:.2f} m)",
                f"{side} cone {i}", _pt((cones[i] + cones[i + 1]) / 2)))

    l0, l1 = geo.closed_segments(track.left)
    r0, r1 = geo.closed_segments(track.right)
    ii, jj = geo.segment_intersections(l0, l1, r0, r1)
    for i, j in list(zip(ii, jj))[:5]:
        problems.append(Problem(
            "crossing",
            f"boundaries cross: the segment after left cone {i} crosses the segment after right cone {j}",
            f"left cone {i}", _pt((l0[i] + l1[i]) / 2)))
    for side, (a0, a1) in (("left", (l0, l1)), ("right", (r0, r1))):
        si, sj = geo.segment_intersections(a0, a1, a0, a1)
        for i, j in [(i, j) for i, j in zip(si, sj) if i < j][:5]:
            problems.append(Problem(
                "crossing",
                f"the {side} boundary crosses itself: the segment after {side} cone {i} crosses the one after cone {j}",
                f"{side} cone {i}", _pt((a0[i] + a1[i]) / 2)))

    dist_l = geo.point_segment_distances(track.left, r0, r1).min(axis=1)
    dist_r = geo.point_segment_distances(track.right, l0, l1).min(axis=1)
    for side, dist, cones in (("left", dist_l, track.left), ("right", dist_r, track.right)):
        bad = np.nonzero(dist < rules.car_width)[0]
        if len(bad):
            k = bad[np.argmin(dist[bad])]
            problems.append(Problem(
                "too_narrow",
                f"the track is narrower than the car at {side} cone {k}: {dist[k]:.2f} m to the other side, "
                f"the car is {rules.car_width:.2f} m wide",
                f"{side} cone {k}", _pt(cones[k])))

    if not any(p.code == "crossing" for p in problems):
        problems.extend(_check_orientation(track))
    return problems


def _check_orientation(track: Track) -> list[Problem]:
    """Left cones must be on the driver's left, and both sides listed in driving order."""
    problems = []
    h = np.array([math.cos(track.start_heading), math.sin(track.start_heading)])
    left_normal = np.array([-h[1], h[0]])
    for side, cones, sign in (("left", track.left, 1.0), ("right", track.right, -1.0)):
        rel = cones - track.start_position
        nearest = int(np.argmin(np.hypot(rel[:, 0], rel[:, 1])))
        if float(rel[nearest] @ left_normal) * sign <= 0:
            problems.append(Problem(
                "wrong_side",
                f"the {side} cones are on the driver's {'right' if sign > 0 else 'left'} at the start line "
                f"(heading {math.degrees(track.start_heading):.1f} deg): swap the sides or reverse the heading",
                f"{side} cone {nearest}", _pt(cones[nearest])))
            continue
        step = cones[(nearest + 1) % len(cones)] - cones[nearest - 1]
        if float(step @ h) < 0:
            problems.append(Problem(
                "wrong_order",
                f"the {side} cones are listed against the driving direction near {side} cone {nearest}",
                f"{side} cone {nearest}", _pt(cones[nearest])))
    return problems


def validate_track(track: Track, rules: TrackRules = TrackRules()) -> Track:
    """Return ``track`` if valid, else raise :class:`TrackError` for its first problem."""
    problems = check_track(track, rules)
    if problems:
        raise problems[0].as_error(track.source or track.name)
    return track

