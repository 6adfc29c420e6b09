"""Track validation: the rules a drivable cone track must satisfy.

``check_track`` returns every problem found (the editor shows them live, each
with the spot to highlight); ``validate_track`` raises the first as a
:class:`TrackError` naming the file and the cone.

The limits follow from the car and the sensor of a world
(:meth:`TrackRules.for_config`), not from fixed metres: the track must be
wide enough for the car's body to pass between the cones with its centre off
the boundary margins, every corner must be one the car's tightest circle can
take using the track's width, and from every point of the centre line the
sensor must see at least ``min_visible`` cones on each side (a spline needs
two). Neighbour queries use KD-trees, so a track of thousands of cones
validates in well under a second.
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

    code: str  # not_sane | too_few_cones | not_closed | too_sparse | crossing | too_narrow | too_tight | unseen |
    # wrong_order | wrong_side
    message: str
    location: str  # e.g. "left cone 12"
    point: tuple[float, float]  # where to highlight, metres

    def as_error(self, source: str = "") -> TrackError:
        return TrackError(self.message, source=source, location=self.location)


@dataclass(frozen=True)
class TrackRules:
    """Limits a track is checked against; defaults are the paper world's (see :meth:`for_config`)."""

    min_width: float = 0.8  # metres between a cone and the other boundary: the car's body and its margins
    car_width: float = 0.41
    max_cone_gap: float = 225.0 / 64.0  # metres between consecutive cones on one side (half the sensor's range)
    min_cones: int = MIN_CONES_PER_SIDE
    min_turn_radius: float = 2.0 / math.sin(math.radians(80.0))  # the car's tightest circle (2.03)
    side_clearance: float = 0.3  # the car's centre keeps this far from a boundary (half its width + a cone)
    sensor_range: float = 225.0 / 32.0
    fov_deg: float = 60.0
    min_visible: int = 2  # cones each side the sensor must see from every point of the centre line

    @classmethod
    def for_config(cls, config=None) -> TrackRules:
        """The rules for a world's car and sensor (an :class:`~coil_lab.env.EnvConfig`; default the paper's)."""
        from coil_lab.env.config import EnvConfig
        from coil_lab.sim.steering import min_turn_radius

        config = config or EnvConfig()
        sim, car = config.sim, config.sim.car
        clearance = max(car.width / 2 + sim.cone_radius, sim.boundary_margin)
        return cls(
            min_width=round(2 * clearance + 0.2, 6),
            car_width=car.width,
            max_cone_gap=config.sensor.range / 2,
            min_turn_radius=min_turn_radius(car),
            side_clearance=clearance,
            sensor_range=config.sensor.range,
            fov_deg=config.sensor.fov_deg,
        )


DEFAULT_RULES = TrackRules()


def _pt(a) -> tuple[float, float]:
    return (round(float(a[0]), 3), round(float(a[1]), 3))


def check_track(track: Track, rules: TrackRules | None = None) -> list[Problem]:
    """All problems of ``track`` under ``rules`` (default: the paper world's); empty means valid."""
    from coil_lab.tracks.sanity import check_sane

    rules = rules or DEFAULT_RULES
    try:  # names, coordinate bound, cone limit, collapsed sides, a start between the boundaries
        check_sane(track)
    except TrackError as exc:
        return [Problem("not_sane", exc.reason, exc.location or "track", _pt(track.start_position)
                        if np.all(np.isfinite(track.start_position)) else (0.0, 0.0))]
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
                f"cones too far apart: {side} cones {i} and {i + 1} are {gaps[i]:.2f} m apart, and the "
                f"boundary estimate needs them at most {rules.max_cone_gap:.2f} m apart (half the sensor's range)",
                f"{side} cone {i}", _pt((cones[i] + cones[i + 1]) / 2)))

    l0, l1 = geo.closed_segments(track.left)
    r0, r1 = geo.closed_segments(track.right)
    ii, jj = geo.segment_intersections_near(l0, l1, r0, r1)
    for i, j in list(zip(ii, jj, strict=False))[:5]:
        problems.append(Problem(
            "crossing",
            f"boundaries cross: the segment after left cone {i} crosses the segment after right cone {j}",
            f"left cone {i}", _pt((l0[i] + l1[i]) / 2)))
    for side, (a0, a1) in (("left", (l0, l1)), ("right", (r0, r1))):
        si, sj = geo.segment_intersections_near(a0, a1, a0, a1)
        for i, j in [(i, j) for i, j in zip(si, sj, strict=False) if i < j][:5]:
            problems.append(Problem(
                "crossing",
                f"the {side} boundary crosses itself: the segment after {side} cone {i} crosses the one after cone {j}",
                f"{side} cone {i}", _pt((a0[i] + a1[i]) / 2)))

    dist_l = geo.distance_to_closed_polyline(track.left, track.right)
    dist_r = geo.distance_to_closed_polyline(track.right, track.left)
    for side, dist, cones in (("left", dist_l, track.left), ("right", dist_r, track.right)):
        bad = np.nonzero(dist < rules.min_width)[0]
        if len(bad):
            k = bad[np.argmin(dist[bad])]
            problems.append(Problem(
                "too_narrow",
                f"too narrow for the car at {side} cone {k}: {dist[k]:.2f} m to the other side; the car "
                f"({rules.car_width:.2f} m wide) needs at least {rules.min_width:.2f} m",
                f"{side} cone {k}", _pt(cones[k])))

    crossing = any(p.code == "crossing" for p in problems)
    if not crossing:
        problems.extend(_check_orientation(track))
    if not problems:
        centre = geo.resample_closed(track.centre_line, CENTRE_SAMPLE)
        problems.extend(_check_corners(track, rules, centre))
        problems.extend(_check_visibility(track, rules, centre))
    return problems


CENTRE_SAMPLE = 0.5  # metres between the centre-line points the corner and view rules are checked at


def _check_corners(track: Track, rules: TrackRules, centre: np.ndarray) -> list[Problem]:
    """Corners the car cannot take: its tightest circle does not fit between the boundaries."""
    # curvature over ~2 m (points 1 m either side), the scale of the car's turn
    radius = 1.0 / np.maximum(np.abs(geo.curvature_closed(centre, step=2)), 1e-9)
    half = 0.5 * (geo.distance_to_closed_polyline(centre, track.left)
                  + geo.distance_to_closed_polyline(centre, track.right))
    room = radius + np.maximum(half - rules.side_clearance, 0.0)  # widest circle the car can drive there
    bad = np.nonzero(room < rules.min_turn_radius)[0]
    if not len(bad):
        return []
    k = int(bad[np.argmin(room[bad])])
    return [Problem(
        "too_tight",
        f"a corner too tight for the car: near ({centre[k][0]:.1f}, {centre[k][1]:.1f}) the centre line turns "
        f"with a radius of {radius[k]:.2f} m and the track is {2 * half[k]:.2f} m wide; the car's tightest "
        f"circle has a radius of {rules.min_turn_radius:.2f} m — open the corner or widen the track",
        f"centre line at {k * CENTRE_SAMPLE:.1f} m", _pt(centre[k]))]


def _check_visibility(track: Track, rules: TrackRules, centre: np.ndarray) -> list[Problem]:
    """Places where the sensor sees too few cones on a side to estimate that boundary."""
    from scipy.spatial import cKDTree

    tangent = geo.tangents_closed(centre)
    cos_fov = math.cos(math.radians(rules.fov_deg))
    for side, cones in (("left", track.left), ("right", track.right)):
        tree = cKDTree(cones)
        near = tree.query_ball_point(centre, rules.sensor_range)
        for k, idx in enumerate(near):
            if len(idx) < rules.min_visible:
                seen = len(idx)
            else:
                rel = cones[idx] - centre[k]
                dist = np.maximum(np.hypot(*rel.T), 1e-9)
                seen = int(((rel @ tangent[k]) / dist >= cos_fov - 1e-12).sum())
            if seen < rules.min_visible:
                return [Problem(
                    "unseen",
                    f"too few {side} cones in view near ({centre[k][0]:.1f}, {centre[k][1]:.1f}): the sensor "
                    f"({rules.sensor_range:.2f} m, ±{rules.fov_deg:g}°) sees {seen}, and a boundary estimate needs "
                    f"{rules.min_visible} — add {side} cones there",
                    f"centre line at {k * CENTRE_SAMPLE:.1f} m", _pt(centre[k]))]
    return []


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


def validate_track(track: Track, rules: TrackRules | None = None) -> Track:
    """Return ``track`` if valid, else raise :class:`TrackError` for its first problem."""
    problems = check_track(track, rules)
    if problems:
        raise problems[0].as_error(track.source or track.name)
    return track

