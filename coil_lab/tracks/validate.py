"""Track validation: the rules a drivable cone track must satisfy, and the warnings of thin stretches.

``check_track`` returns every problem found (the editor shows them live, each
with the spot to highlight); ``validate_track`` raises the first as a
:class:`TrackError` naming the file and the cone; ``track_warnings`` lists the
stretches that are drivable but thin (the sensor sees only one cone of a side
there), each naming the cone and the distance along the lap.

The limits follow from the car and the sensor of a world, passed in as a
:class:`TrackRules` (:meth:`TrackRules.for_car` from the figures;
:func:`coil_lab.env.track_rules` makes one from an environment config), not
from fixed metres: the track must be wide enough for the car's body to pass
between the cones with its centre off the boundary margins, every corner must
be one the car's tightest circle can take using the track's width, the sensor
must see at least one cone of each side from every point of the centre line
(two give a good estimate; one is a warning), and the car must be able to
start: the start inside both boundaries with the car's clearance, its heading
within :attr:`TrackRules.max_start_heading_deg` of the track's direction, and
each boundary going round exactly once. Neighbour queries use KD-trees, so a
track of thousands of cones validates in well under a second.

This module is the ground floor: it imports nothing from the floors above
(the environment, the simulator); callers pass the figures it needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from coil_lab.tracks import geometry as geo
from coil_lab.tracks.model import Track, TrackError
from coil_lab.tracks.sanity import check_sane

MIN_CONES_PER_SIDE = 6


@dataclass(frozen=True)
class Problem:
    """One rule a track breaks."""

    code: str  # not_sane | too_few_cones | not_closed | too_sparse | crossing | too_narrow | too_tight | unseen |
    # wrong_order | wrong_side | wound | start_off_track | start_heading | thin_view, tight_centre,
    # other_stretch (warnings)
    message: str
    location: str  # e.g. "left cone 12"
    point: tuple[float, float]  # where to highlight, metres
    severity: str = "error"  # "error": the track is refused; "warning": drivable, said so

    def as_error(self, source: str = "") -> TrackError:
        return TrackError(self.message, source=source, location=self.location)


@dataclass(frozen=True)
class TrackRules:
    """Limits a track is checked against; defaults are the paper world's (see :meth:`for_car`)."""

    min_width: float = 0.8  # metres between a cone and the other boundary: the car's body and its margins
    car_width: float = 0.41
    max_cone_gap: float = 225.0 / 64.0  # metres between consecutive cones on one side (half the sensor's range)
    min_cones: int = MIN_CONES_PER_SIDE
    min_turn_radius: float = 2.0 / math.sin(math.radians(80.0))  # the car's tightest circle (2.03)
    side_clearance: float = 0.3  # the car's centre keeps this far from a boundary (half its width + a cone)
    sensor_range: float = 225.0 / 32.0
    fov_deg: float = 60.0
    min_visible: int = 2  # cones each side the sensor must see from every point of the centre line
    # sensor ranges of boundary between two cones in view beyond which they are two stretches of the track
    # (coil_lab.perception.boundary.OTHER_STRETCH_ARC: the perception keeps the car's own, a warning says where)
    other_stretch_arc: float = 2.0

    max_start_heading_deg: float = 45.0  # the start heading within this of the track's direction there

    @classmethod
    def for_car(cls, *, car_width: float, cone_radius: float, boundary_margin: float, min_turn_radius: float,
                sensor_range: float, fov_deg: float) -> TrackRules:
        """The rules for a car and a sensor, from their figures (metres, degrees).

        The car's centre keeps ``max(car_width / 2 + cone_radius, boundary_margin)``
        from a boundary; the track must be twice that plus 0.2 m wide; no gap
        between consecutive cones may exceed half the sensor's range.
        """
        clearance = max(car_width / 2 + cone_radius, boundary_margin)
        return cls(
            min_width=round(2 * clearance + 0.2, 6),
            car_width=car_width,
            max_cone_gap=sensor_range / 2,
            min_turn_radius=min_turn_radius,
            side_clearance=clearance,
            sensor_range=sensor_range,
            fov_deg=fov_deg,
        )


DEFAULT_RULES = TrackRules()


def _pt(a) -> tuple[float, float]:
    return (round(float(a[0]), 3), round(float(a[1]), 3))


def check_track(track: Track, rules: TrackRules | None = None) -> list[Problem]:
    """All problems of ``track`` under ``rules`` (default: the paper world's); empty means valid.

    Errors only; the warnings of a valid track come from :func:`track_warnings`.
    """
    return [p for p in _inspect(track, rules) if p.severity == "error"]


def track_warnings(track: Track, rules: TrackRules | None = None) -> list[Problem]:
    """Stretches a car can drive but the sensor sees thinly (one cone of a side), or whose centre line turns
    tighter than the car can (a wider line is needed), each naming its place.

    Empty for a track with errors (those come first: :func:`check_track`).
    """
    problems = _inspect(track, rules)
    if any(p.severity == "error" for p in problems):
        return []
    return [p for p in problems if p.severity == "warning"]


def inspect_track(track: Track, rules: TrackRules | None = None) -> tuple[list[Problem], list[Problem]]:
    """``(errors, warnings)`` of ``track`` from one pass of the rules (warnings only when there are no errors)."""
    problems = _inspect(track, rules)
    errors = [p for p in problems if p.severity == "error"]
    return errors, ([] if errors else [p for p in problems if p.severity == "warning"])


def _inspect(track: Track, rules: TrackRules | None) -> list[Problem]:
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
        pairs = [(i, j) for i, j in zip(si, sj, strict=False) if i < j]
        for i, j in pairs[:5]:
            problems.append(Problem(
                "crossing",
                f"the {side} boundary crosses itself: the segment after {side} cone {i} crosses the one after cone {j}",
                f"{side} cone {i}", _pt((a0[i] + a1[i]) / 2)))
        if not pairs:  # a side that does not cross itself can still go round several times over its own line
            problems.extend(_check_winding(side, a0))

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

    crossing = any(p.code in ("crossing", "wound") for p in problems)
    if not crossing:
        problems.extend(_check_orientation(track))
        if not any(p.code in ("wrong_side", "wrong_order") for p in problems):
            problems.extend(_check_start(track, rules))
    if not problems:
        centre = geo.resample_closed(track.centre_line, CENTRE_SAMPLE)
        problems.extend(_check_corners(track, rules, centre))
        problems.extend(_check_visibility(track, rules, centre))
        if not any(p.severity == "error" for p in problems):
            problems.extend(_check_other_stretch(track, rules, centre))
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
        return _tight_centre_line(centre, radius, rules)
    k = int(bad[np.argmin(room[bad])])
    return [Problem(
        "too_tight",
        f"a corner too tight for the car: near ({centre[k][0]:.1f}, {centre[k][1]:.1f}) the centre line turns "
        f"with a radius of {radius[k]:.2f} m and the track is {2 * half[k]:.2f} m wide; the car's tightest "
        f"circle has a radius of {rules.min_turn_radius:.2f} m — open the corner or widen the track",
        f"centre line at {k * CENTRE_SAMPLE:.1f} m", _pt(centre[k]))]


# A stretch at least this long where the centre line turns tighter than the car can is a warning: pure pursuit
# 2 m ahead (the centre guide's lookahead) cuts a shorter one, a longer one it follows off the track.
TIGHT_STRETCH_M = 2.0


def _tight_centre_line(centre: np.ndarray, radius: np.ndarray, rules: TrackRules) -> list[Problem]:
    """Drivable corners whose centre line the car cannot follow: a driver must take a wider line (a warning)."""
    out = []
    runs = _merged(_runs(radius < rules.min_turn_radius), len(centre))
    for first, last in runs:
        if (last - first) % len(centre) * CENTRE_SAMPLE < TIGHT_STRETCH_M:
            continue
        k = _lowest_in_run(radius, first, last)
        out.append(Problem(
            "tight_centre",
            f"a corner tighter than the car along its centre line from {first * CENTRE_SAMPLE:.1f} to "
            f"{last * CENTRE_SAMPLE:.1f} m along the lap, near ({centre[k][0]:.1f}, {centre[k][1]:.1f}): the centre "
            f"line turns with a radius down to {radius[k]:.2f} m, the car's tightest circle is "
            f"{rules.min_turn_radius:.2f} m; drivable on a wider line, but a driver that follows the centre line "
            "(the centre guide) leaves the track there",
            f"centre line at {k * CENTRE_SAMPLE:.1f} m", _pt(centre[k]), severity="warning"))
    return out[:MAX_WARNINGS]


def _check_visibility(track: Track, rules: TrackRules, centre: np.ndarray) -> list[Problem]:
    """Where the sensor sees no cone at all (an error), or fewer than ``min_visible`` of a side (a warning a stretch).

    A stretch where one side is seen thinly (one cone, or none for a moment at
    a kink) is drivable: the original simulator's guide and ours drive it,
    holding the boundary they saw last. Nothing in view is not.
    """
    tangent = geo.tangents_closed(centre)
    cos_fov = math.cos(math.radians(rules.fov_deg))
    trees, seen = {}, {}
    for side, cones in (("left", track.left), ("right", track.right)):
        trees[side] = tree = cKDTree(cones)
        near = tree.query_ball_point(centre, rules.sensor_range)
        count = np.zeros(len(centre), dtype=int)
        for k, idx in enumerate(near):
            if idx:
                rel = cones[idx] - centre[k]
                dist = np.maximum(np.hypot(*rel.T), 1e-9)
                count[k] = int(((rel @ tangent[k]) / dist >= cos_fov - 1e-12).sum())
        seen[side] = count
    blind = np.nonzero((seen["left"] == 0) & (seen["right"] == 0))[0]
    if len(blind):
        k = int(blind[0])
        return [Problem(
            "unseen",
            f"no cone in view near ({centre[k][0]:.1f}, {centre[k][1]:.1f}), {k * CENTRE_SAMPLE:.1f} m along the "
            f"lap: the sensor ({rules.sensor_range:.2f} m, ±{rules.fov_deg:g}°) sees neither boundary there — add "
            "cones there",
            f"centre line at {k * CENTRE_SAMPLE:.1f} m", _pt(centre[k]))]
    out: list[Problem] = []
    for side in ("left", "right"):
        count = seen[side]
        for first, last in _merged(_runs(count < rules.min_visible), len(centre))[:MAX_WARNINGS]:
            k = _lowest_in_run(count, first, last)
            cone = int(trees[side].query(centre[k])[1])
            start_m, end_m = first * CENTRE_SAMPLE, last * CENTRE_SAMPLE
            stretch = (f"{start_m:.1f} m along the lap" if first == last
                       else f"from {start_m:.1f} to {end_m:.1f} m along the lap")
            n = int(count[k])
            out.append(Problem(
                "thin_view",
                f"thin view {stretch}, near ({centre[k][0]:.1f}, {centre[k][1]:.1f}): the sensor "
                f"({rules.sensor_range:.2f} m, ±{rules.fov_deg:g}°) sees {'no' if n == 0 else 'only ' + str(n)} "
                f"{side} cone{'' if n == 1 else 's'} there, and a boundary estimate is best from "
                f"{rules.min_visible}; drivable, but add {side} cones there to be safe",
                f"{side} cone {cone}", _pt(centre[k]), severity="warning"))
    return out


MAX_WARNINGS = 10  # thin stretches reported a side


def _check_other_stretch(track: Track, rules: TrackRules, centre: np.ndarray) -> list[Problem]:
    """Where another stretch of the track is in the sensor's view from the centre line (an S-bend's return leg, a
    hairpin's far leg): a warning a stretch, naming the place and the other stretch's cones.

    The perception's rule, from each centre-line point facing along the track: a side's cones in view, in index
    order, are two stretches where the boundary between two of them (not neighbours) runs longer than
    ``other_stretch_arc`` sensor ranges; the car keeps the run with the cone nearest it and leaves the other out,
    so there the observation differs from one of every cone in view. Where this never happens (every shipped
    track) the observation is that of every cone in view, bit for bit.
    """
    tangent = geo.tangents_closed(centre)
    cos_fov = math.cos(math.radians(rules.fov_deg))
    limit = rules.other_stretch_arc * rules.sensor_range
    out: list[Problem] = []
    for side, cones in (("left", track.left), ("right", track.right)):
        n = len(cones)
        steps = np.hypot(*(np.roll(cones, -1, axis=0) - cones).T)
        arc = np.concatenate([[0.0], np.cumsum(steps)])  # boundary length from cone 0 to cone i (arc[n]: the lap)
        tree = cKDTree(cones)
        other = np.full(len(centre), np.inf)  # metres to the nearest cone of another stretch in view
        which: dict[int, tuple[int, int, float]] = {}  # centre point -> (own nearest cone, other's nearest, along)
        for k, idx in enumerate(tree.query_ball_point(centre, rules.sensor_range)):
            if len(idx) < 2:
                continue
            idx = np.asarray(idx)
            rel = cones[idx] - centre[k]
            dist = np.maximum(np.hypot(*rel.T), 1e-9)
            seen = (rel @ tangent[k]) / dist >= cos_fov - 1e-12
            if seen.sum() < 2:
                continue
            idx, dist = idx[seen], dist[seen]
            order = np.argsort(idx)
            idx, dist = idx[order], dist[order]
            gaps = np.diff(np.concatenate([idx, [idx[0] + n]]))  # the last: round the end of the list to the first
            along = (arc[np.roll(idx, -1)] - arc[idx]) % arc[n]
            cut = np.nonzero((gaps > 1) & (along > limit))[0]
            if len(cut) < 2:  # one gap is the rest of the loop: one stretch in view
                continue
            # the runs between cuts; the car's own holds the nearest cone, every other is another stretch
            run_of = np.searchsorted(cut, np.arange(len(idx)), side="left") % len(cut)
            own = run_of[np.argmin(dist)]
            others = np.nonzero(run_of != own)[0]
            j = others[np.argmin(dist[others])]
            near = int(idx[np.argmin(dist)])
            other[k] = dist[j]
            which[k] = (near, int(idx[j]), float((arc[idx[j]] - arc[near]) % arc[n]))
        for first, last in _merged(_runs(np.isfinite(other)), len(centre))[:MAX_WARNINGS]:
            k = _lowest_in_run(other, first, last)
            near, far, along = which[k]
            along = min(along, arc[n] - along)
            start_m, end_m = first * CENTRE_SAMPLE, last * CENTRE_SAMPLE
            stretch = (f"{start_m:.1f} m along the lap" if first == last
                       else f"from {start_m:.1f} to {end_m:.1f} m along the lap")
            out.append(Problem(
                "other_stretch",
                f"another stretch of the track in view {stretch}, near ({centre[k][0]:.1f}, {centre[k][1]:.1f}): "
                f"{side} cone {far} ({cones[far][0]:.1f}, {cones[far][1]:.1f}) is {other[k]:.1f} m away, within the "
                f"sensor's {rules.sensor_range:.2f} m (±{rules.fov_deg:g}°), but {along:.1f} m along the {side} "
                f"boundary from the car's own {side} cone {near}; the perception keeps to the car's own stretch and "
                "leaves it out, so the observation there is not that of every cone in view",
                f"{side} cone {near}", _pt(centre[k]), severity="warning"))
    return out


def _lowest_in_run(values: np.ndarray, first: int, last: int) -> int:
    """The index of the smallest of ``values`` over the run first..last of a closed sequence (it may wrap)."""
    n = len(values)
    idx = (first + np.arange((last - first) % n + 1)) % n
    return int(idx[np.argmin(values[idx])])


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of True in a closed (wrapping) boolean sequence."""
    n = len(mask)
    if not mask.any():
        return []
    if mask.all():
        return [(0, n - 1)]
    shift = int(np.argmin(mask))  # start the scan at a False, so no run wraps past the end
    rolled = np.roll(mask, -shift)
    runs, k = [], 0
    while k < n:
        if rolled[k]:
            j = k
            while j + 1 < n and rolled[j + 1]:
                j += 1
            runs.append(((k + shift) % n, (j + shift) % n))
            k = j + 1
        else:
            k += 1
    return sorted(runs)


def _merged(runs: list[tuple[int, int]], n: int, gap: int = 4) -> list[tuple[int, int]]:
    """``runs`` (sorted, on a loop of ``n`` samples) with runs fewer than ``gap`` samples apart joined: one stretch."""
    out: list[list[int]] = []
    for first, last in runs:
        if out and (first - out[-1][1]) % n <= gap:
            out[-1][1] = last
        else:
            out.append([first, last])
    if len(out) > 1 and (out[0][0] - out[-1][1]) % n <= gap:  # the last run wraps round to the first
        out[0][0] = out.pop()[0]
    return [(a, b) for a, b in out]


def turning_number(points: np.ndarray) -> float:
    """How many times a closed polyline turns round: the sum of its turning angles over 2π (±1 for a simple loop)."""
    d = np.roll(points, -1, axis=0) - points
    angles = np.arctan2(d[:, 1], d[:, 0])
    turn = (np.roll(angles, -1) - angles + math.pi) % (2 * math.pi) - math.pi
    return float(turn.sum() / (2 * math.pi))


def _check_winding(side: str, cones: np.ndarray) -> list[Problem]:
    """A boundary must go round exactly once: one traced two or three times makes one 'lap' several."""
    turns = turning_number(cones)
    if abs(round(turns)) == 1:
        return []
    return [Problem(
        "wound",
        f"the {side} boundary winds round {abs(turns):.0f} times (it turns {abs(turns) * 360:.0f}°): "
        "a boundary must go round the track exactly once — remove the repeated loops",
        f"{side} side", _pt(cones[0]))]


def _driving_direction(track: Track) -> np.ndarray:
    """The track's direction at the start: the mean of both sides' unit directions at their cones nearest it."""
    total = np.zeros(2)
    for cones in (track.left, track.right):
        k = int(np.argmin(np.hypot(*(cones - track.start_position).T)))
        step = cones[(k + 1) % len(cones)] - cones[k - 1]
        total += step / max(float(np.hypot(*step)), 1e-12)
    return total / max(float(np.hypot(*total)), 1e-12)


def _check_start(track: Track, rules: TrackRules) -> list[Problem]:
    """The car can start: inside both boundaries with its clearance, facing along the track."""
    out = []
    x, y = track.start_position
    for side, cones in (("left", track.left), ("right", track.right)):
        gap = float(geo.distance_to_closed_polyline(track.start_position[None, :], cones)[0])
        if gap < rules.side_clearance:
            out.append(Problem(
                "start_off_track",
                f"the start ({x:.2f}, {y:.2f}) is {gap:.2f} m from the {side} boundary; the car "
                f"({rules.car_width:.2f} m wide) needs its centre at least {rules.side_clearance:.2f} m from each "
                "boundary — move the start towards the middle of the track",
                "start.position", _pt(track.start_position)))
    direction = _driving_direction(track)
    heading = np.array([math.cos(track.start_heading), math.sin(track.start_heading)])
    off = math.degrees(math.atan2(float(direction[0] * heading[1] - direction[1] * heading[0]),
                                  float(direction @ heading)))
    if abs(off) > rules.max_start_heading_deg:
        along = math.degrees(math.atan2(direction[1], direction[0]))
        out.append(Problem(
            "start_heading",
            f"the start heading {math.degrees(track.start_heading):.1f}° is {abs(off):.0f}° off the track's direction "
            f"there ({along:.1f}°); the car would leave the track at once — it must be within "
            f"{rules.max_start_heading_deg:g}°",
            "start.heading_deg", _pt(track.start_position)))
    return out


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

