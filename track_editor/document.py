"""The editor's model: an immutable track state, the edits on it, and the undo/redo history.

Pure logic — no pygame. The view (``track_editor.app``) turns mouse and
keyboard input into calls on :class:`Document`; every call that changes the
track pushes the previous :class:`EditorState` onto the undo stack, so undo
restores cone positions exactly (states are snapshots, not inverse deltas).

A state has two ways of holding cones:

* **centre line** — ``control_points`` of a closed spline; the cones are
  placed ``width/2`` either side, ``spacing`` metres apart, by
  :func:`coil_lab.tracks.track_from_centre_line`. Moving, adding or deleting
  a control point, or moving the width/spacing sliders, rebuilds the cones.
* **free cones** — the cones themselves, edited one by one (add, drag,
  delete, flip side). A track opened from a file starts like this.

Both can be combined: editing cones directly keeps the centre line, but the
next centre-line edit rebuilds every cone from it (undo brings them back).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from coil_lab.tracks import Problem, Track, inspect_track, track_from_centre_line
from coil_lab.tracks import geometry as geo
from coil_lab.tracks.generator import PAPER_KIND
from coil_lab.tracks.validate import MIN_CONES_PER_SIDE

LEFT, RIGHT = "left", "right"
SIDES = (LEFT, RIGHT)
DEFAULT_WIDTH = round(sum(PAPER_KIND.width) / 2, 2)  # a new centre line's width: the paper's tracks' middle (m)
DEFAULT_SPACING = PAPER_KIND.cone_spacing  # the paper's cone spacing (m)
MIN_WIDTH, MAX_WIDTH = 1.0, 8.0
MIN_SPACING, MAX_SPACING = 0.5, 5.0
EDITOR_META = "editor"  # key of the metadata entry that stores the centre line in saved files


def _frozen(a, shape=(-1, 2)) -> np.ndarray:
    out = np.array(a, dtype=float).reshape(shape)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class EditorState:
    """One snapshot of everything the user can edit. Never mutated: edits make new states."""

    name: str = "untitled"
    description: str = ""
    left: np.ndarray = field(default_factory=lambda: _frozen([]))
    right: np.ndarray = field(default_factory=lambda: _frozen([]))
    start_position: np.ndarray = field(default_factory=lambda: _frozen([0.0, 0.0], (2,)))
    start_heading: float = 0.0
    control_points: np.ndarray = field(default_factory=lambda: _frozen([]))
    width: float = DEFAULT_WIDTH
    spacing: float = DEFAULT_SPACING
    start_manual: bool = False  # the user placed the start line (else it follows the first control point)
    build_error: str = ""  # why the centre line could not be turned into cones, if it could not
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("left", "right", "control_points"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        object.__setattr__(self, "start_position", _frozen(self.start_position, (2,)))
        object.__setattr__(self, "start_heading", float(self.start_heading))

    def replace(self, **changes) -> EditorState:
        return dataclasses.replace(self, **changes)

    def side(self, side: str) -> np.ndarray:
        return self.left if side == LEFT else self.right

    @property
    def has_centre_line(self) -> bool:
        return len(self.control_points) > 0

    @property
    def cone_count(self) -> int:
        return len(self.left) + len(self.right)

    def same_geometry(self, other: EditorState) -> bool:
        """True when both states have exactly the same cones, start and centre line."""
        return (np.array_equal(self.left, other.left) and np.array_equal(self.right, other.right)
                and np.array_equal(self.start_position, other.start_position)
                and self.start_heading == other.start_heading
                and np.array_equal(self.control_points, other.control_points)
                and self.width == other.width and self.spacing == other.spacing)

    # ------------------------------------------------------------------ conversion
    def to_track(self, source: str = "") -> Track:
        """The :class:`Track` this state describes (what is saved and test-driven)."""
        metadata = {k: v for k, v in self.metadata.items() if k != EDITOR_META}
        if self.has_centre_line:
            metadata[EDITOR_META] = {
                "control_points": [[round(float(x), 6), round(float(y), 6)] for x, y in self.control_points],
                "width": round(self.width, 6),
                "spacing": round(self.spacing, 6),
            }
        return Track(
            name=self.name, left=np.array(self.left), right=np.array(self.right),
            start_position=np.array(self.start_position), start_heading=self.start_heading,
            description=self.description, source=source, metadata=metadata,
        )

    @classmethod
    def from_track(cls, track: Track) -> EditorState:
        """A state holding ``track``'s cones exactly; its saved centre line (if any) comes back editable."""
        ctrl = np.zeros((0, 2))
        width, spacing = DEFAULT_WIDTH, DEFAULT_SPACING
        editor = track.metadata.get(EDITOR_META)
        if isinstance(editor, dict):
            try:
                ctrl = np.array(editor.get("control_points", []), dtype=float).reshape(-1, 2)
                width = float(editor.get("width", width))
                spacing = float(editor.get("spacing", spacing))
                if not (np.isfinite(ctrl).all() and math.isfinite(width) and math.isfinite(spacing)):
                    raise ValueError
            except (TypeError, ValueError):
                ctrl, width, spacing = np.zeros((0, 2)), DEFAULT_WIDTH, DEFAULT_SPACING
        return cls(
            name=track.name, description=track.description, left=track.left, right=track.right,
            start_position=track.start_position, start_heading=track.start_heading,
            control_points=ctrl, width=width, spacing=spacing, start_manual=True,
            metadata=dict(track.metadata),
        )


# ---------------------------------------------------------------------------- geometry helpers
def insertion_index(points: np.ndarray, p) -> int:
    """Where to insert ``p`` into the closed polyline ``points`` so that it grows the least."""
    n = len(points)
    if n < 2:
        return n
    a = points
    b = np.roll(points, -1, axis=0)
    p = np.asarray(p, dtype=float)
    cost = np.hypot(*(a - p).T) + np.hypot(*(b - p).T) - np.hypot(*(b - a).T)
    return int(np.argmin(cost)) + 1


def nearest_on_polyline(points: np.ndarray, p) -> tuple[np.ndarray, np.ndarray, float]:
    """Nearest point of the closed polyline ``points`` to ``p``: (point, unit tangent, distance)."""
    pts = np.asarray(points, dtype=float)
    nxt = np.roll(pts, -1, axis=0)
    d = nxt - pts
    len2 = np.maximum((d * d).sum(axis=1), 1e-12)
    i, t, dist2 = geo.project_onto_polyline(np.asarray(p, dtype=float), pts, d, len2, np.arange(len(pts)))
    tangent = d[i] / math.sqrt(len2[i])
    return pts[i] + t * d[i], tangent, math.sqrt(dist2)


def _loop_too_small(state: EditorState, problem: Problem) -> Problem:
    """A drawn centre line whose loop gives too few cones: its length, and the length that would do."""
    length = float(np.hypot(*np.diff(geo.closed_spline(state.control_points, 0.1), axis=0).T).sum())
    shortest = min(len(state.left), len(state.right))
    found = re.search(r"at least (\d+)", problem.message)
    need = int(found.group(1)) if found else MIN_CONES_PER_SIDE
    # the inner edge of a loop is about π × width shorter than its centre line
    wanted = need * state.spacing + math.pi * state.width
    return Problem("loop_too_small", f"the centre line's loop is {length:.1f} m round: at {state.spacing:.2f} m "
                   f"spacing its shorter side gets {shortest} cones, and a track needs at least {need} a side; "
                   f"a loop of about {math.ceil(wanted)} m round or more gives them", "centre line", problem.point)


def build_from_centre_line(state: EditorState) -> EditorState:
    """Rebuild ``state``'s cones from its control points, width and spacing."""
    ctrl = state.control_points
    if len(ctrl) < 3:
        return state.replace(left=[], right=[], build_error=(
            f"the centre line has {len(ctrl)} control point{'s' if len(ctrl) != 1 else ''}; "
            "click at least 3 to close the loop") if len(ctrl) else "")
    try:
        track = track_from_centre_line(state.name, ctrl, width=state.width, spacing=state.spacing)
    except (ValueError, np.linalg.LinAlgError) as exc:
        return state.replace(left=[], right=[], build_error=f"the centre line cannot be drawn: {exc}")
    start, heading = track.start_position, track.start_heading
    if state.start_manual:
        dense = geo.closed_spline(ctrl, 0.1)
        start, tangent, _ = nearest_on_polyline(dense, state.start_position)
        heading = math.atan2(tangent[1], tangent[0])
    return state.replace(left=track.left, right=track.right, start_position=start, start_heading=heading,
                         build_error="")


# ---------------------------------------------------------------------------- the document
@dataclass
class _Entry:
    state: EditorState
    label: str
    merge_key: object = None


class Document:
    """The track being edited, its file, and its undo/redo history.

    Every editing method returns nothing and records one undo step (named by
    its label, shown in the status bar). ``merge`` lets a continuous gesture
    (a drag, a slider) collapse into a single undo step: consecutive edits
    with the same non-``None`` merge key replace each other.
    """

    def __init__(self, state: EditorState | None = None, path: str | None = None) -> None:
        self.state = state or EditorState()
        self.path = path
        self.undo_stack: list[_Entry] = []
        self.redo_stack: list[_Entry] = []
        self._merge_key: object = None
        self._saved_state: EditorState | None = self.state
        self._problems_for: EditorState | None = None
        self._problems: list[Problem] = []
        self._warnings: list[Problem] = []
        self.listeners: list[Callable[[str], None]] = []

    # ------------------------------------------------------------------ history
    @property
    def dirty(self) -> bool:
        return self.state is not self._saved_state

    def mark_saved(self, path: str | None = None) -> None:
        if path is not None:
            self.path = path
        self._saved_state = self.state
        self._merge_key = None

    def apply(self, state: EditorState, label: str, merge: object = None) -> None:
        """Make ``state`` current as one undoable edit."""
        if merge is not None and merge == self._merge_key and self.undo_stack:
            self.undo_stack[-1].label = label
        else:
            self.undo_stack.append(_Entry(self.state, label, merge))
        self._merge_key = merge
        self.redo_stack.clear()
        self.state = state
        self._notify(label)

    def end_gesture(self) -> None:
        """The current drag/slider gesture ended: the next edit starts a new undo step."""
        self._merge_key = None

    def undo(self) -> str | None:
        if not self.undo_stack:
            return None
        entry = self.undo_stack.pop()
        self.redo_stack.append(_Entry(self.state, entry.label))
        self.state = entry.state
        self._merge_key = None
        self._notify(f"undo {entry.label}")
        return entry.label

    def redo(self) -> str | None:
        if not self.redo_stack:
            return None
        entry = self.redo_stack.pop()
        self.undo_stack.append(_Entry(self.state, entry.label))
        self.state = entry.state
        self._merge_key = None
        self._notify(f"redo {entry.label}")
        return entry.label

    def _notify(self, what: str) -> None:
        for fn in self.listeners:
            fn(what)

    # ------------------------------------------------------------------ validation
    def problems(self) -> list[Problem]:
        """Every rule the current track breaks: its errors (cached per state). Only these block a test-drive."""
        self._inspect()
        return self._problems

    def warnings(self) -> list[Problem]:
        """What is drivable but worth fixing (a thin view, a centre line tighter than the car): empty while the
        track has errors; never blocks saving or test-driving. From the same cached pass as :meth:`problems`."""
        self._inspect()
        return self._warnings

    def _inspect(self) -> None:
        """Validate the current state once: its errors and warnings are cached until the state changes."""
        if self._problems_for is not self.state:
            self._problems, self._warnings = self._check(self.state)
            self._problems_for = self.state

    @staticmethod
    def _check(state: EditorState) -> tuple[list[Problem], list[Problem]]:
        """``(errors, warnings)`` of ``state``, from one pass of the validator."""
        if state.build_error:
            p = state.control_points[-1] if len(state.control_points) else state.start_position
            return [Problem("centre_line", state.build_error, "centre line", (float(p[0]), float(p[1])))], []
        try:
            errors, warnings = inspect_track(state.to_track())
        except (ValueError, IndexError, FloatingPointError) as exc:  # degenerate geometry, e.g. all cones in one spot
            return [Problem("degenerate", f"the cones cannot be checked: {exc}", "track",
                            tuple(float(v) for v in state.start_position))], []
        if state.has_centre_line:  # too few cones from a drawn centre line: the loop is too small, say so
            errors = [_loop_too_small(state, p) if p.code == "too_few_cones" else p for p in errors]
        return errors, warnings

    @property
    def valid(self) -> bool:
        return not self.problems()

    # ------------------------------------------------------------------ track-level edits
    def set_name(self, name: str) -> None:
        name = name.strip() or "untitled"
        if name != self.state.name:
            self.apply(self.state.replace(name=name), "rename", merge="name")

    def set_width(self, width: float, merge: object = "width") -> None:
        width = float(np.clip(width, MIN_WIDTH, MAX_WIDTH))
        if width == self.state.width:
            return
        state = self.state.replace(width=width)
        if state.has_centre_line:
            state = build_from_centre_line(state)
        self.apply(state, f"track width {width:.2f} m", merge)

    def set_spacing(self, spacing: float, merge: object = "spacing") -> None:
        spacing = float(np.clip(spacing, MIN_SPACING, MAX_SPACING))
        if spacing == self.state.spacing:
            return
        state = self.state.replace(spacing=spacing)
        if state.has_centre_line:
            state = build_from_centre_line(state)
        self.apply(state, f"cone spacing {spacing:.2f} m", merge)

    def reverse_direction(self) -> None:
        """Drive the other way round: sides swap, each side's order reverses, the heading turns round."""
        self.apply(reversed_state(self.state), "reverse driving direction")

    def set_start_direction(self, position, heading: float, merge: object = None) -> None:
        """Start line at ``position`` facing ``heading``; pointing against the track turns the track round."""
        position = np.asarray(position, dtype=float)
        _point, along = self._along_track(position)
        state = self.state
        label = "set start direction"
        if math.cos(heading - along) < 0 and (state.cone_count or state.has_centre_line):
            state = reversed_state(state)
            label = "reverse driving direction"
        if state.has_centre_line and not state.build_error:
            state = build_from_centre_line(state.replace(start_position=position, start_manual=True))
        else:
            state = state.replace(start_position=position, start_heading=_wrap(heading), start_manual=True)
        self.apply(state, label, merge)

    def set_start(self, position, heading: float | None = None, merge: object = None) -> None:
        """Put the start/finish line at ``position``; ``heading`` None = along the track there."""
        s = self.state
        position = np.asarray(position, dtype=float)
        if heading is None:
            position, heading = self._along_track(position)
        state = s.replace(start_position=position, start_heading=_wrap(heading), start_manual=True)
        self.apply(state, "move start line", merge)

    def _along_track(self, p: np.ndarray) -> tuple[np.ndarray, float]:
        """The nearest point of the track's centre line to ``p`` and the driving direction there."""
        s = self.state
        try:
            if s.has_centre_line and not s.build_error:
                line = geo.closed_spline(s.control_points, 0.1)
            elif len(s.left) >= 3 and len(s.right) >= 3:
                line = s.to_track().centre_line
            else:
                return p, s.start_heading
            point, tangent, _ = nearest_on_polyline(line, p)
        except (ValueError, IndexError):
            return p, s.start_heading
        # Both lines run in the driving direction (Track.centre_line follows start_heading).
        return point, math.atan2(tangent[1], tangent[0])

    def replace_all(self, state: EditorState, label: str) -> None:
        """Swap in a whole new track (generate, clear) as one undoable edit."""
        self.apply(state, label)

    # ------------------------------------------------------------------ centre line
    def _centre(self, ctrl: np.ndarray, label: str, merge: object = None) -> None:
        state = build_from_centre_line(self.state.replace(control_points=ctrl))
        self.apply(state, label, merge)

    def add_control_point(self, p, index: int | None = None, merge: object = None) -> int:
        """Insert a control point (default: at the end of the loop, i.e. between the last and the first)."""
        ctrl = self.state.control_points
        index = len(ctrl) if index is None else int(index)
        new = np.insert(ctrl, index, np.asarray(p, dtype=float), axis=0)
        self._centre(new, f"add control point {index}", merge)
        return index

    def insert_control_point(self, p) -> int:
        """Insert a control point into the segment of the loop nearest ``p``."""
        return self.add_control_point(p, insertion_index(self.state.control_points, p))

    def move_control_point(self, index: int, p, merge: object = None) -> None:
        ctrl = np.array(self.state.control_points)
        ctrl[index] = p
        self._centre(ctrl, f"move control point {index}", merge)

    def delete_control_point(self, index: int) -> None:
        ctrl = np.delete(self.state.control_points, index, axis=0)
        self._centre(ctrl, f"delete control point {index}")

    def clear_centre_line(self) -> None:
        """Forget the centre line, keeping its cones as free cones."""
        self.apply(self.state.replace(control_points=np.zeros((0, 2)), build_error=""), "detach cones from centre line")

    # ------------------------------------------------------------------ cones
    def add_cone(self, side: str, p, merge: object = None) -> int:
        """Add a cone to ``side``, inserted where that side's line grows least; returns its index."""
        cones = self.state.side(side)
        i = insertion_index(cones, p)
        new = np.insert(cones, i, np.asarray(p, dtype=float), axis=0)
        self.apply(self.state.replace(**{side: new}), f"add {side} cone {i}", merge)
        return i

    def move_cones(self, selection: dict[str, list[int]], delta, merge: object = None) -> None:
        """Move the selected cones (``{"left": [...], "right": [...]}``) by ``delta`` metres."""
        delta = np.asarray(delta, dtype=float)
        changes = {}
        for side in SIDES:
            idx = list(selection.get(side, []))
            if idx:
                arr = np.array(self.state.side(side))
                arr[idx] += delta
                changes[side] = arr
        if changes:
            n = sum(len(selection.get(s, [])) for s in SIDES)
            self.apply(self.state.replace(**changes), f"move {n} cone{'s' if n != 1 else ''}", merge)

    def set_cone_positions(self, positions: dict[str, dict[int, np.ndarray]], label: str, merge: object = None) -> None:
        """Put given cones at given positions (used by drags: positions relative to the drag's start)."""
        changes = {}
        for side, moves in positions.items():
            if moves:
                arr = np.array(self.state.side(side))
                for i, p in moves.items():
                    arr[i] = p
                changes[side] = arr
        if changes:
            self.apply(self.state.replace(**changes), label, merge)

    def delete_cones(self, selection: dict[str, list[int]]) -> None:
        changes = {side: np.delete(self.state.side(side), sorted(set(selection.get(side, []))), axis=0)
                   for side in SIDES if selection.get(side)}
        if changes:
            n = sum(len(set(selection.get(s, []))) for s in SIDES)
            self.apply(self.state.replace(**changes), f"delete {n} cone{'s' if n != 1 else ''}")

    def flip_cones(self, selection: dict[str, list[int]]) -> dict[str, list[int]]:
        """Move the selected cones to the other side; returns their new selection."""
        s = self.state
        moving = {side: sorted(set(selection.get(side, []))) for side in SIDES}
        if not any(moving.values()):
            return {LEFT: [], RIGHT: []}
        kept = {side: np.delete(s.side(side), moving[side], axis=0) for side in SIDES}
        points = {side: [s.side(side)[i] for i in moving[side]] for side in SIDES}
        result = {LEFT: kept[LEFT], RIGHT: kept[RIGHT]}
        for side, other in ((LEFT, RIGHT), (RIGHT, LEFT)):
            for p in points[side]:
                i = insertion_index(result[other], p)
                result[other] = np.insert(result[other], i, p, axis=0)
        n = sum(len(v) for v in moving.values())
        self.apply(s.replace(left=result[LEFT], right=result[RIGHT]), f"flip side of {n} cone{'s' if n != 1 else ''}")
        # Find the flipped cones again by position.
        new_sel = {LEFT: [], RIGHT: []}
        for side, other in ((LEFT, RIGHT), (RIGHT, LEFT)):
            arr = result[other]
            for p in points[side]:
                new_sel[other].append(int(np.argmin(np.hypot(*(arr - p).T))))
        return new_sel


def reversed_state(s: EditorState) -> EditorState:
    """``s`` driven the other way round: sides swapped, each side's order reversed, heading turned round."""
    if s.has_centre_line:
        ctrl = np.vstack([s.control_points[:1], s.control_points[1:][::-1]])
        return build_from_centre_line(s.replace(control_points=ctrl))
    left = np.vstack([s.right[:1], s.right[1:][::-1]]) if len(s.right) else s.right
    right = np.vstack([s.left[:1], s.left[1:][::-1]]) if len(s.left) else s.left
    return s.replace(left=left, right=right, start_heading=_wrap(s.start_heading + math.pi))


def _wrap(angle: float) -> float:
    return float((angle + math.pi) % (2 * math.pi) - math.pi)


def cones_in_rect(state: EditorState, lo, hi) -> dict[str, list[int]]:
    """Indices of the cones inside the axis-aligned box ``lo``..``hi`` (metres)."""
    lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
    out = {}
    for side in SIDES:
        pts = state.side(side)
        inside = np.all((pts >= lo) & (pts <= hi), axis=1) if len(pts) else np.zeros(0, bool)
        out[side] = [int(i) for i in np.nonzero(inside)[0]]
    return out


def nearest_cone(state: EditorState, p, radius: float) -> tuple[str, int] | None:
    """The cone nearest ``p`` within ``radius`` metres, as (side, index)."""
    best = None
    for side in SIDES:
        pts = state.side(side)
        if len(pts):
            d = np.hypot(*(pts - np.asarray(p)).T)
            i = int(np.argmin(d))
            if d[i] <= radius and (best is None or d[i] < best[0]):
                best = (float(d[i]), side, i)
    return None if best is None else (best[1], best[2])


def nearest_control_point(state: EditorState, p, radius: float) -> int | None:
    pts = state.control_points
    if not len(pts):
        return None
    d = np.hypot(*(pts - np.asarray(p)).T)
    i = int(np.argmin(d))
    return i if d[i] <= radius else None
