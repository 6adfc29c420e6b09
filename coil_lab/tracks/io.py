"""Track files: COIL Lab's JSON format, the paper's original CSV, and the Formula Student ``tag,x,y`` CSV.

JSON format, version 1 (metres, y up)::

    {
      "format": "coil-lab-track",
      "version": 1,
      "name": "kidney",
      "description": "free text",
      "start": {"position": [x, y], "heading_deg": 90.0},
      "left":  [[x, y], ...],     # driving order
      "right": [[x, y], ...]      # driving order
    }

Every reader raises :class:`~coil_lab.tracks.model.TrackError` naming the
file and the field or row at fault; none of them changes any file. Every
reader also applies :func:`~coil_lab.tracks.sanity.check_sane` (cone limit,
coordinate bound, no collapsed side, start between the boundaries, printable
names) before it returns, and bounds what it reads (file size, cones) before
any geometry is computed.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError, cKDTree

from coil_lab import fileio
from coil_lab.fileio import open_regular, read_limited
from coil_lab.tracks import geometry as geo
from coil_lab.tracks import sanity
from coil_lab.tracks.densify import DEFAULT_SPACING, check_spacing, densify
from coil_lab.tracks.model import Track, TrackError

FORMAT_NAME = "coil-lab-track"
FORMAT_VERSION = 1

# The paper's original simulator starts its car here (its units, y down), facing +x.
ORIGINAL_START = (7.0, 10.0)


# ---------------------------------------------------------------------------- JSON
def _short(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def _number(value, source: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TrackError(f"{_short(value)} is not a number", source, where)
    try:
        out = float(value)
    except OverflowError:  # an integer of hundreds of digits
        raise TrackError(f"{_short(value)} is far too large a number", source, where) from None
    if not math.isfinite(out):
        raise TrackError(f"{_short(value)} is not a finite number", source, where)
    return out


def _points(value, source: str, field: str) -> np.ndarray:
    if not isinstance(value, list):
        raise TrackError(f"field '{field}' must be a list of [x, y] pairs", source, field)
    sanity.check_cone_count(len(value), source, field)
    out = []
    for i, p in enumerate(value):
        where = f"{field} cone {i}"
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            raise TrackError(f"expected [x, y], got {_short(p)}", source, where)
        out.append((_number(p[0], source, where + " x"), _number(p[1], source, where + " y")))
    points = np.array(out, dtype=float).reshape(-1, 2)
    sanity.check_coordinates(points, source, f"{field} cone")
    return points


def track_from_dict(data: dict, source: str = "") -> Track:
    """Build a :class:`Track` from a parsed JSON document (no validation of the geometry)."""
    if not isinstance(data, dict):
        raise TrackError("a track file must hold a JSON object", source)
    if data.get("format") != FORMAT_NAME:
        raise TrackError(f"field 'format' must be {FORMAT_NAME!r}, got {data.get('format')!r}", source, "format")
    version = data.get("version")
    if version != FORMAT_VERSION:
        raise TrackError(
            f"file version {_short(version)} is not supported; this COIL Lab reads version {FORMAT_VERSION}",
            source, "version")
    for key in ("left", "right", "start"):
        if key not in data:
            raise TrackError(f"missing field '{key}'", source, key)
    start = data["start"]
    if not isinstance(start, dict) or "position" not in start or "heading_deg" not in start:
        raise TrackError("field 'start' must be {\"position\": [x, y], \"heading_deg\": h}", source, "start")
    pos = _points([start["position"]], source, "start.position")[0]
    heading_deg = _number(start["heading_deg"], source, "start.heading_deg")
    if abs(heading_deg) > 1e6:
        raise TrackError(f"heading {heading_deg:g} degrees is not a sensible angle", source, "start.heading_deg")
    name = data.get("name") or (Path(source).stem if source else "track")
    description = data.get("description", "")
    metadata = data.get("metadata", {})
    if metadata is None:
        metadata = {}
    if not isinstance(metadata, dict):
        raise TrackError(f"field 'metadata' must be an object, got {type(metadata).__name__}", source, "metadata")
    track = Track(
        name=sanity.check_text(name, source, "name"),
        left=_points(data["left"], source, "left"),
        right=_points(data["right"], source, "right"),
        start_position=pos,
        start_heading=math.radians(heading_deg),
        description=sanity.check_text("" if description is None else description, source, "description",
                                      multiline=True),
        source=source,
        metadata=dict(metadata),
    )
    sanity.check_sane(track, source)
    return track


def track_to_dict(track: Track) -> dict:
    def pts(a):
        return [[round(float(x), 6), round(float(y), 6)] for x, y in a]

    out = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "name": track.name,
        "description": track.description,
        "start": {
            "position": [round(float(v), 6) for v in track.start_position],
            "heading_deg": round(math.degrees(track.start_heading), 6),
        },
        "left": pts(track.left),
        "right": pts(track.right),
    }
    if track.metadata:
        out["metadata"] = track.metadata
    return out


def load_track_json(path: str | os.PathLike) -> Track:
    """Read a COIL Lab JSON track file (not validated; see :func:`load_track`)."""
    source = str(path)
    text = _decode(_read_bytes(path), source)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise TrackError(f"not valid JSON: {exc.msg}", source, f"line {exc.lineno} column {exc.colno}") from None
    except RecursionError:
        raise TrackError("JSON nested too deeply to be a track file", source) from None
    except ValueError as exc:  # an integer of thousands of digits
        raise TrackError(f"not a usable JSON document ({' '.join(str(exc).split())[:120]})", source) from None
    return track_from_dict(data, source)


def _read_bytes(path) -> bytes:
    """The file's bytes, at most :data:`~coil_lab.tracks.sanity.MAX_FILE_BYTES`; errors as :class:`TrackError`."""
    source = str(path)
    try:
        blob = read_limited(path, sanity.MAX_FILE_BYTES)  # regular files only: a FIFO or /dev/zero is refused
    except OSError as exc:
        raise TrackError(f"cannot read the file ({exc.strerror or exc})", source) from None
    if len(blob) > sanity.MAX_FILE_BYTES:
        raise TrackError(f"the file is larger than {sanity.MAX_FILE_BYTES // 2**20} MiB; a track file is far "
                         "smaller", source)
    return blob


def _decode(blob: bytes, source: str) -> str:
    try:
        text = blob.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TrackError(f"not UTF-8 text (byte 0x{blob[exc.start]:02x} at offset {exc.start})", source) from None
    return text[1:] if text.startswith("\ufeff") else text


def save_track_json(track: Track, path: str | os.PathLike) -> None:
    fileio.atomic_write_text(path, json.dumps(track_to_dict(track), indent=1) + "\n")


# ---------------------------------------------------------------------------- CSV helpers
def _read_csv(path: str | os.PathLike, expected: list[str], fmt: str, optional: tuple[str, ...] = (),
              headerless=None) -> list[tuple[int, dict]]:
    """The rows of a CSV as dicts keyed by ``expected`` (and those of ``optional`` the file has), with row numbers.

    The header is ``expected`` followed by the first few of ``optional``
    (any case); ``headerless(first_row)`` true means the file has no header
    and its first row is data (columns in the same order).
    """
    source = str(path)
    text = _decode(_read_bytes(path), source)
    limit = 2 * sanity.MAX_CONES_PER_SIDE + 100  # a header, both sides and a few start cones
    rows = []
    try:
        for row in csv.reader(io.StringIO(text, newline="")):
            rows.append(row)
            if len(rows) > limit + 1:
                raise TrackError(f"more than {limit} rows; COIL Lab reads at most {sanity.MAX_CONES_PER_SIDE} "
                                 "cones a side", source, f"row {len(rows)}")
    except csv.Error as exc:
        raise TrackError(f"not a readable CSV file ({exc})", source, f"row {len(rows) + 1}") from None
    if not rows:
        raise TrackError(f"empty file; a {fmt} CSV starts with the header {','.join(expected)}", source, "row 1")
    header = [h.strip() for h in rows[0]]
    low, want = [h.lower() for h in header], [h.lower() for h in expected]
    extra = len(header) - len(want)
    if low[:len(want)] == want and 0 <= extra <= len(optional) and low[len(want):] == [
            o.lower() for o in optional[:extra]]:
        columns, body, first = list(expected) + list(optional[:extra]), rows[1:], 2
    elif headerless is not None and headerless(header) and 0 <= extra <= len(optional):
        columns, body, first = list(expected) + list(optional[:extra]), rows, 1
    else:
        raise TrackError(
            f"header is {','.join(header)!r}; a {fmt} CSV starts with {','.join(expected)!r}", source, "row 1")
    out = []
    for n, row in enumerate(body, start=first):
        if not any(c.strip() for c in row):
            continue
        if len(row) != len(columns):
            raise TrackError(f"expected {len(columns)} columns, found {len(row)}", source, f"row {n}")
        out.append((n, {k: v.strip() for k, v in zip(columns, row, strict=True)}))
    return out


REPEAT_DISTANCE = 0.1  # metres: two cone centres closer than this are one cone (a cone is about 0.2 m across)


def drop_repeats(points, tolerance: float = REPEAT_DISTANCE) -> tuple[np.ndarray, list[int]]:
    """``points`` without the ones within ``tolerance`` metres of an earlier one, and the indices dropped.

    A drawn loop is often closed by repeating its first cone as its last
    (exactly, or a few centimetres off); the repeat is the same cone, not a
    second one: two cones closer than they are wide cannot both stand there.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return pts, []
    pairs = cKDTree(pts).query_pairs(tolerance, output_type="ndarray")
    dropped = sorted({int(max(i, j)) for i, j in pairs})
    return np.delete(pts, dropped, axis=0), dropped


def _csv_number(text: str, source: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise TrackError(f"{text!r} is not a number", source, where) from None
    if not math.isfinite(value):
        raise TrackError(f"{text!r} is not a finite number", source, where)
    return value


# ---------------------------------------------------------------------------- the paper's original CSV
ORIGINAL_SCALE = 1.0  # metres per original unit: the paper world *is* the original's units


def import_original_csv(path: str | os.PathLike, scale: float = ORIGINAL_SCALE, name: str | None = None) -> Track:
    """Read a track of the paper's original simulator (``,Cone_Type,Cone_X,Cone_Y``).

    ``scale`` is metres per original unit. The default, 1, reproduces the
    original: the paper world's car, speed and sensor are the original's in
    its own units (a 0.94 x 0.41 car, 1 unit/s, a 7.03 unit view). Use another
    scale only to drive the file in another world (0.5 puts it at half size).
    The original's y axis grows downwards; it is flipped here. The car starts
    where the original started it, at (7, 10) facing +x.
    """
    source = str(path)
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise TrackError(f"scale must be a positive number of metres per unit, got {scale!r}", source, "--scale")
    rows = _read_csv(path, ["", "Cone_Type", "Cone_X", "Cone_Y"], "original-simulator")
    left, right = [], []
    for n, row in rows:
        kind = row["Cone_Type"].upper()
        x = _csv_number(row["Cone_X"], source, f"row {n} Cone_X")
        y = _csv_number(row["Cone_Y"], source, f"row {n} Cone_Y")
        point = (x * scale, -y * scale)
        if kind == "LEFT":
            left.append(point)
        elif kind == "RIGHT":
            right.append(point)
        else:
            raise TrackError(f"unknown Cone_Type {row['Cone_Type']!r}; expected LEFT or RIGHT", source, f"row {n}")
    start = (ORIGINAL_START[0] * scale, -ORIGINAL_START[1] * scale)
    for side, points in (("left", left), ("right", right)):
        sanity.check_cone_count(len(points), source, side)
        sanity.check_coordinates(points, source, f"{side} cone")
    left, dropped_left = drop_repeats(left)
    right, dropped_right = drop_repeats(right)
    metadata = _dropped_metadata(dropped_left, dropped_right)
    track = Track(
        name=sanity.check_text(name or Path(source).stem, source, "name"),
        left=left,
        right=right,
        start_position=start,
        start_heading=0.0,
        description=f"imported from the original simulator's CSV {_printable(Path(source).name)} at {scale} m/unit",
        source=source,
        metadata=metadata,
    )
    sanity.check_sane(track, source)
    return track


def _dropped_metadata(dropped_left: list[int], dropped_right: list[int]) -> dict:
    """The track metadata that records repeated cones dropped on reading (empty when none were)."""
    if not (dropped_left or dropped_right):
        return {}
    return {"repeated_cones_dropped": {"left": dropped_left, "right": dropped_right}}


def _printable(text: str) -> str:
    """A file name as printable text (a name from the file system may hold anything)."""
    return "".join(ch if ch.isprintable() else "?" for ch in text)


# ---------------------------------------------------------------------------- Formula Student tag,x,y
FS_TAGS = {"blue": "left", "yellow": "right", "orange": "start_area", "big_orange": "start",
           "car_start": "car_start", "midpoint": None}
# The FSDS and EUFS simulators write three more columns (and FSDS no header); direction is radians.
FS_OPTIONAL = ("direction", "x_variance", "y_variance", "xy_covariance")


def _fs_headerless(first_row: list[str]) -> bool:
    """A Formula Student file without a header: its first row is a cone (``blue,1.0,2.0,...``)."""
    return bool(first_row) and first_row[0].strip().lower() in FS_TAGS


def clean_loop(points: np.ndarray, max_ratio: float = 4.0) -> bool:
    """Is the closed line through ``points``, in their order, a clean loop?

    Clean: it does not cross itself, goes round once, and no gap (the
    closing one included) is more than ``max_ratio`` times the median gap.
    A file's own order is kept when it is clean; only otherwise are the cones
    put in order by a nearest-neighbour walk (:func:`_chain`).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if not _plausible_order(pts, max_ratio):
        return False
    a0, a1 = geo.closed_segments(pts)
    i, j = geo.segment_intersections_near(a0, a1, a0, a1)
    if np.any(i < j):
        return False
    d = np.roll(pts, -1, axis=0) - pts
    angles = np.arctan2(d[:, 1], d[:, 0])
    turns = ((np.roll(angles, -1) - angles + math.pi) % (2 * math.pi) - math.pi).sum() / (2 * math.pi)
    return abs(round(float(turns))) == 1


def _plausible_order(pts: np.ndarray, max_ratio: float = 4.0) -> bool:
    """A cheap first test of an order: even gaps, and a line no longer than 10 times its convex hull's perimeter.

    Cones listed in no order zigzag across the track, their line many times
    the length of the loop they stand on; a drawn loop, hairpins and all, is
    a few times its hull at most. This spares the crossing count (quadratic
    for such a line) on a file of cones in no order.
    """
    if len(pts) < 4:
        return False
    gaps = np.hypot(*(np.roll(pts, -1, axis=0) - pts).T)
    if gaps.min() <= 0 or gaps.max() > max_ratio * float(np.median(gaps)):
        return False
    try:
        hull = pts[ConvexHull(pts).vertices]
    except QhullError:  # all on a line
        return False
    return float(gaps.sum()) <= 10.0 * geo.closed_length(hull)


MAX_UNTANGLE = 20  # crossings a side may have for untangling to be tried: more means cones in no order a walk fits


def untangle(points: np.ndarray) -> np.ndarray:
    """A closed line through ``points`` with its self-crossings removed by 2-opt moves.

    Where the segments after points ``i`` and ``j`` cross, the stretch
    between them is reversed: the line gets strictly shorter each time, and a
    nearest-neighbour walk's jumps (back across a hairpin, or home from its
    last cone) are undone. Tried only on a line with at most
    :data:`MAX_UNTANGLE` crossings, for at most four moves a crossing (each
    move counts the crossings again), so a file of cones in no order costs
    no more than a few counts; what is left crossing, validation reports.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2).copy()
    pairs = _crossing_pairs(pts)
    if len(pairs) > MAX_UNTANGLE:
        return pts
    for _ in range(4 * len(pairs)):
        if not pairs:
            break
        i, j = pairs[0]
        pts[i + 1:j + 1] = pts[i + 1:j + 1][::-1].copy()
        pairs = _crossing_pairs(pts)
    return pts


def _crossing_pairs(pts: np.ndarray) -> list[tuple[int, int]]:
    a0, a1 = geo.closed_segments(pts)
    ii, jj = geo.segment_intersections_near(a0, a1, a0, a1)
    return [(int(i), int(j)) for i, j in zip(ii, jj, strict=True) if i < j]


def _crossings(points: np.ndarray) -> int:
    """How many pairs of segments of the closed line through ``points`` cross."""
    return len(_crossing_pairs(np.asarray(points, dtype=float).reshape(-1, 2)))


def _insert_nearest(loop: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``loop`` with ``p`` inserted where it lengthens the closed line least (the loop's order kept)."""
    nxt = np.roll(loop, -1, axis=0)
    cost = np.hypot(*(loop - p).T) + np.hypot(*(nxt - p).T) - np.hypot(*(nxt - loop).T)
    k = int(np.argmin(cost))
    return np.vstack([loop[:k + 1], p, loop[k + 1:]])


def _chain(points: np.ndarray, first: int) -> np.ndarray:
    """Order points by a nearest-neighbour walk starting at index ``first``.

    Each step goes to the nearest cone not yet visited (ties: the lowest
    index). Neighbours come from a k-d tree (``scipy.spatial.cKDTree``),
    asking for more of them only when every one returned is already visited,
    so a track's walk costs O(N log N) rather than O(N²).
    """
    n = len(points)
    tree = cKDTree(points)
    visited = np.zeros(n, dtype=bool)
    order = [int(first)]
    visited[first] = True
    k = min(n, 8)
    while len(order) < n:
        last = points[order[-1]]
        while True:
            dist, idx = tree.query(last, k=k)
            dist, idx = np.atleast_1d(dist), np.atleast_1d(idx)
            free = ~visited[idx]
            if free.any() and (k >= n or dist[free].min() < dist[-1]):
                cand = idx[free]
                d = np.hypot(*(points[cand] - last).T)
                best = cand[d == d.min()].min()
                break
            k = min(n, 2 * k)  # all of these visited (or a tie at the edge): ask for more
        order.append(int(best))
        visited[best] = True
        k = max(min(n, 8), k // 2)
    return points[order]


def import_fs_csv(path: str | os.PathLike, scale: float = 1.0, name: str | None = None,
                  densify_to: float | None = None) -> Track:
    """Read a Formula Student ``tag,x,y`` CSV (metres; blue = left, yellow = right, orange/big_orange = start).

    Also read unchanged: the FSDS and EUFS simulators' seven columns
    (``tag,x,y,direction,x_variance,y_variance,xy_covariance``; FSDS writes no
    header), their ``car_start`` row (the car's start, ``direction`` its
    heading in radians) and EUFS's ``midpoint`` rows (planner aids, skipped).

    ``big_orange`` cones mark the ends of the start/finish line; small
    ``orange`` cones are boundary cones of the start area and join the nearer
    side. A cone repeated on a side (a loop closed by repeating its first cone
    as its last) is read once. Each side keeps the file's order when that
    order is a clean loop (:func:`clean_loop`); otherwise it is put in order
    by a nearest-neighbour walk from the start, whose crossings are then
    undone (:func:`untangle`). The driving direction is the one that keeps
    blue on the left.

    The mapping to COIL Lab (see :mod:`coil_lab.tracks.densify`): metres stay
    metres (``scale`` 1), and each side gets extra cones on a spline through
    its own so no gap exceeds ``densify_to`` metres (default 1.65, the
    original simulator's spacing; 0 keeps the file's cones only): FS files
    place cones 3–5 m apart, too sparse for the paper world's 7 m sensor.
    The cone limit is checked before any cone is added.
    """
    source = str(path)
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise TrackError(f"scale must be a positive number, got {scale!r}", source, "--scale")
    spacing = check_spacing(DEFAULT_SPACING if densify_to is None else densify_to, source)
    rows = _read_csv(path, ["tag", "x", "y"], "Formula Student", FS_OPTIONAL, _fs_headerless)
    groups, car_heading = _fs_groups(rows, scale, source)
    left, dropped_left = drop_repeats(groups["left"])
    right, dropped_right = drop_repeats(groups["right"])
    if len(left) < 2 or len(right) < 2:
        raise TrackError(
            f"needs blue and yellow cones on both sides (found {len(left)} blue, {len(right)} yellow)", source)
    markers = np.array(groups["start"], dtype=float).reshape(-1, 2)
    if groups["car_start"]:
        start = np.array(groups["car_start"][0], dtype=float)
    elif len(markers):
        start = markers.mean(axis=0)
    elif groups["start_area"]:
        start = np.array(groups["start_area"]).mean(axis=0)
    else:
        start = (left[0] + right[np.argmin(np.hypot(*(right - left[0]).T))]) / 2
    order = {}
    left, right = _fs_ordered(left, start, "left", order), _fs_ordered(right, start, "right", order)
    left, right, heading_vec = _fs_driving_order(left, right, groups["start_area"], start, markers, car_heading)
    metadata = _dropped_metadata(dropped_left, dropped_right)
    metadata["cone_order"] = order
    track = Track(
        name=sanity.check_text(name or Path(source).stem, source, "name"),
        left=left,
        right=right,
        start_position=start,
        start_heading=math.atan2(heading_vec[1], heading_vec[0]),
        description=f"imported from the Formula Student CSV {_printable(Path(source).name)}",
        source=source,
        metadata=metadata,
    )
    sanity.check_sane(track, source)
    if spacing > 0:
        track = densify(track, spacing, max_cones=sanity.MAX_CONES_PER_SIDE)
    return track


def _fs_groups(rows, scale: float, source: str) -> tuple[dict[str, list], float | None]:
    """A Formula Student file's cones by role (``left``, ``right``, ``start_area``, ``start``, ``car_start``), each
    checked, and the ``car_start`` row's heading in radians (``None`` when the file gives none)."""
    groups: dict[str, list] = {"left": [], "right": [], "start_area": [], "start": [], "car_start": []}
    car_heading = None
    for n, row in rows:
        tag = row["tag"].lower()
        if tag not in FS_TAGS:
            raise TrackError(
                f"unknown tag {row['tag']!r}; expected one of {', '.join(FS_TAGS)}", source, f"row {n}")
        if FS_TAGS[tag] is None:
            continue
        x = _csv_number(row["x"], source, f"row {n} x") * scale
        y = _csv_number(row["y"], source, f"row {n} y") * scale
        groups[FS_TAGS[tag]].append((x, y))
        if tag == "car_start" and "direction" in row:
            car_heading = _csv_number(row["direction"], source, f"row {n} direction")
            if abs(car_heading) > 1e6:
                raise TrackError(f"direction {car_heading:g} is not a sensible angle in radians", source,
                                 f"row {n} direction")
    for side, points in groups.items():
        sanity.check_cone_count(len(points), source, {"left": "left (blue)", "right": "right (yellow)"}.get(side, side))
        sanity.check_coordinates(points, source, f"{side} cone")
    if len(groups["car_start"]) > 1:
        raise TrackError(f"{len(groups['car_start'])} car_start rows; a track has one start", source)
    return groups, car_heading


def _fs_ordered(points, start, side: str, order: dict):
    """The side's cones in driving order (either way round); ``order[side]`` says how that order was found."""
    if clean_loop(points):
        order[side] = "file"
        return points
    if _plausible_order(points) and _crossings(points) <= 2:  # the file's order but for a crossing or two (a drawn zigzag at an apex)
        tidy = untangle(points)
        if clean_loop(tidy):
            order[side] = "file, untangled"
            return tidy
    order[side] = "nearest-neighbour walk, untangled"
    return untangle(_chain(points, int(np.argmin(np.hypot(*(points - start).T)))))


def _fs_driving_order(left, right, start_area, start, markers, car_heading):
    """Both sides from the start, the small orange cones joined to them, in the driving direction (blue on the
    driver's left), and that direction as a vector."""
    # Small orange cones belong to whichever side they are closer to, where they lengthen it least.
    for p in start_area:
        p = np.array(p)
        if np.hypot(*(left - p).T).min() <= np.hypot(*(right - p).T).min():
            left = _insert_nearest(left, p)
        else:
            right = _insert_nearest(right, p)
    left = np.roll(left, -int(np.argmin(np.hypot(*(left - start).T))), axis=0)
    right = np.roll(right, -int(np.argmin(np.hypot(*(right - start).T))), axis=0)
    if car_heading is not None:
        heading_vec = np.array([math.cos(car_heading), math.sin(car_heading)])
    elif len(markers) >= 2:
        across = _start_line(markers)
        heading_vec = np.array([-across[1], across[0]])
    else:
        heading_vec = left[1] - left[-1]
    # Each side may run either way round: make both follow the heading.
    if float((left[1] - left[-1]) @ heading_vec) < 0:
        left = np.vstack([left[:1], left[1:][::-1]])
    if float((right[1] - right[-1]) @ heading_vec) < 0:
        right = np.vstack([right[:1], right[1:][::-1]])
    # Blue must be on the driver's left; if not, drive the other way round.
    rel = left[0] - start
    if float(heading_vec[0] * rel[1] - heading_vec[1] * rel[0]) < 0:
        heading_vec = -heading_vec
        left = np.vstack([left[:1], left[1:][::-1]])
        right = np.vstack([right[:1], right[1:][::-1]])
    return left, right, heading_vec


def _start_line(markers: np.ndarray) -> np.ndarray:
    """The direction across the track of the start line through the ``big_orange`` cones.

    Two cones: the line between them. Four (a pair each side, as FSDS and
    EUFS place them): the principal axis of the four after each side's pair
    is merged, i.e. the line between the two pairs' midpoints.
    """
    if len(markers) == 4:
        # pair each cone with its nearest: the two pairs stand on the two sides of the track
        d = np.hypot(*(markers[:, None] - markers[None]).T)
        np.fill_diagonal(d, np.inf)
        partner = int(np.argmin(d[0]))
        others = [i for i in range(4) if i not in (0, partner)]
        return markers[others].mean(axis=0) - markers[[0, partner]].mean(axis=0)
    return markers[-1] - markers[0]


def export_fs_csv(track: Track, path: str | os.PathLike, marker_offset: float = 0.5) -> None:
    """Write ``track`` as a Formula Student ``tag,x,y`` CSV.

    Left cones are ``blue``, right cones ``yellow``, and two ``big_orange``
    cones mark the ends of the start/finish line, ``marker_offset`` metres
    outside the boundaries.
    """
    h = np.array([math.cos(track.start_heading), math.sin(track.start_heading)])
    n = np.array([-h[1], h[0]])
    half = float(np.hypot(*(track.left - track.start_position).T).min()) + marker_offset
    lines = ["tag,x,y"]
    lines += [f"blue,{x:.6f},{y:.6f}" for x, y in track.left]
    lines += [f"yellow,{x:.6f},{y:.6f}" for x, y in track.right]
    for p in (track.start_position + n * half, track.start_position - n * half):
        lines.append(f"big_orange,{p[0]:.6f},{p[1]:.6f}")
    fileio.atomic_write_text(path, "\n".join(lines) + "\n")


# ---------------------------------------------------------------------------- one entry point
def csv_header(path: str | os.PathLike) -> str:
    """The first line of a file, lower-cased and stripped (what tells the CSV formats apart)."""
    try:
        with open_regular(path) as fh:
            head = fh.read(256).decode("utf-8", errors="replace").lstrip("\ufeff").splitlines()
    except OSError as exc:
        raise TrackError(f"cannot read the file ({exc.strerror or exc})", str(path)) from None
    return head[0].strip().lower() if head else ""


def csv_format(header: str) -> str | None:
    """``"fs"`` (``tag,x,y``, or a first row that is a cone) or ``"original"`` (``,Cone_Type,Cone_X,Cone_Y``) from a
    :func:`csv_header`, else None."""
    if header.startswith("tag") or _fs_headerless(header.split(",")):  # FSDS writes no header
        return "fs"
    return "original" if "cone_type" in header else None


def track_file_kind(path) -> str | None:
    """``"json"``, ``"original"`` or ``"fs"`` for a track file (judged by its first bytes), else None.

    The file dialogs of the app and the editor list only what this
    recognises, so ``sets.json``, ``build_shipped.py`` and other files beside
    the tracks stay out of the way. Never raises.
    """
    p = Path(path)
    try:
        if not p.is_file() or p.stat().st_size > 20_000_000:
            return None
        with open_regular(p) as fh:
            head = fh.read(4096).decode("utf-8-sig", errors="replace")
    except OSError:
        return None
    suffix = p.suffix.lower()
    if suffix == ".json":
        return "json" if "coil-lab-track" in head or ('"left"' in head and '"start"' in head) else None
    if suffix == ".csv":
        first = head.splitlines()[0].strip().lower() if head.strip() else ""
        if first.replace(" ", "").startswith("tag,x,y") or _fs_headerless(first.split(",")):
            return "fs"
        if "cone_type" in first:
            return "original"
    return None


def read_track_file(path: str | os.PathLike, fmt: str | None = None, scale: float | None = None) -> Track:
    """Read a track from ``path``: ``fmt`` is ``json``, ``original`` or ``fs`` (default: from the extension/header)."""
    source = str(path)
    if fmt is None:
        if source.lower().endswith(".json"):
            fmt = "json"
        else:
            head = csv_header(path)
            fmt = csv_format(head)
            if fmt is None and source.lower().endswith(".csv"):
                raise TrackError(f"not a track CSV I know (header {head[:40]!r}); expected ',Cone_Type,Cone_X,Cone_Y' "
                                 "(original), 'tag,x,y' or an FSDS row such as 'blue,1.0,2.0' (fs)", source, "row 1")
            fmt = fmt or "json"
    if fmt == "json":
        return load_track_json(path)
    if fmt == "original":
        return import_original_csv(path, ORIGINAL_SCALE if scale is None else scale)
    if fmt == "fs":
        return import_fs_csv(path, 1.0 if scale is None else scale)
    raise TrackError(f"unknown format {fmt!r}; expected json, original or fs", source)
