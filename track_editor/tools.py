"""The canvas tools: what a mouse press, drag and release do (one class per tool, one per gesture).

**Where the editor handles a drag:** a press on the canvas goes to the current
:class:`Tool`'s :meth:`~Tool.press`, which returns a :class:`Gesture`; every
mouse motion until the release goes to that gesture's :meth:`~Gesture.drag`,
and the release to its :meth:`~Gesture.release`. The right and middle buttons
start a :class:`Pan` (a right click that does not move deletes what is under
the mouse).

=================  ==========================================================
tool               press / drag / release
=================  ==========================================================
``select`` (V)     grab a cone or control point and move it (:class:`MoveCones`,
                   :class:`MoveControlPoint`); on empty ground box-select
                   (:class:`BoxSelect`); Shift-click toggles a cone
``centre`` (C)     add a control point (inserted when near the curve) and keep
                   dragging it; grab an existing one to move it
``left``/``right`` add a cone of that side and keep dragging it; grab a cone
(L / R)            to move it
``start`` (T)      put the start/finish line down; drag to aim the driving
                   direction (:class:`AimStart`)
=================  ==========================================================

Tools and gestures change the document only through
:class:`~track_editor.document.Document`'s methods, so every gesture is one
undo step (its merge key is the gesture's number).
"""

from __future__ import annotations

import math

import numpy as np

from track_editor.document import (
    LEFT,
    RIGHT,
    SIDES,
    cones_in_rect,
    insertion_index,
    nearest_cone,
    nearest_control_point,
)

PICK_PX = 9  # how close (pixels) a click must be to grab a cone or control point
MOVE_PX = 3  # a press that moves less than this is a click, not a drag


# ---------------------------------------------------------------------------- gestures
class Gesture:
    """One press, drag and release on the canvas. Subclasses override :meth:`drag` and :meth:`release`."""

    edits = False  # a drag of it changes the track: on release the status line says what it did and how the track is

    def __init__(self, ed, pos, world, number: int | None = None) -> None:
        self.ed = ed
        self.press_px = tuple(pos)
        self.press_world = np.asarray(world, dtype=float)
        self.number = ed.next_gesture() if number is None else number  # the merge key of its undo step
        self.moved = False

    def motion(self, pos, world) -> None:
        """A mouse motion while the button is held; small jitter right after the press is ignored."""
        if not self.moved and math.dist(pos, self.press_px) < MOVE_PX:
            return
        self.moved = True
        self.drag(pos, world)

    def drag(self, pos, world) -> None:
        pass

    def release(self, pos, world, button: int) -> None:
        if self.moved and self.edits:
            self.ed.after_edit()
        self.ed.doc.end_gesture()

    def draw(self, surface) -> None:
        """Anything the gesture shows while it lasts (the box of a box-select)."""


class Pan(Gesture):
    """Right or middle drag: move the view."""

    def __init__(self, ed, pos, world, button: int) -> None:
        super().__init__(ed, pos, world)
        self.button = button
        self.centre = ed.canvas.camera.centre.copy()

    def drag(self, pos, world) -> None:
        scale = self.ed.canvas.camera.scale
        offset = np.array([pos[0] - self.press_px[0], -(pos[1] - self.press_px[1])]) / scale
        self.ed.canvas.camera.centre = self.centre - offset

    def release(self, pos, world, button: int) -> None:
        if self.button == 3 and button == 3 and not self.moved:
            delete_at(self.ed, world)
        super().release(pos, world, button)


class MoveControlPoint(Gesture):
    edits = True

    def __init__(self, ed, pos, world, index: int, grab, number: int | None = None) -> None:
        super().__init__(ed, pos, world, number)
        self.index = index
        self.grab = np.array(grab, dtype=float)

    def drag(self, pos, world) -> None:
        p = self.ed.canvas.snapped(self.grab + (world - self.press_world))
        self.ed.doc.move_control_point(self.index, p, merge=("control", self.number))
        self.ed.set_status(f"moving control point {self.index}")


class MoveCones(Gesture):
    """Drag the selected cones together; with snap on, the grabbed cone lands on the grid."""

    edits = True

    def __init__(self, ed, pos, world, grab, number: int | None = None) -> None:
        super().__init__(ed, pos, world, number)
        s = ed.doc.state
        self.grab = np.array(grab, dtype=float)
        self.originals = {side: {i: np.array(s.side(side)[i]) for i in ed.selection[side]} for side in SIDES}

    def drag(self, pos, world) -> None:
        delta = self.ed.canvas.snapped(self.grab + (world - self.press_world)) - self.grab
        moves = {side: {i: p + delta for i, p in self.originals[side].items()} for side in SIDES}
        n = sum(len(v) for v in moves.values())
        self.ed.doc.set_cone_positions(moves, f"move {n} cone{'s' if n != 1 else ''}", merge=("cones", self.number))
        self.ed.set_status(f"moving {n} cone{'s' if n != 1 else ''}")


class BoxSelect(Gesture):
    """Drag on empty ground with the select tool: every cone in the box joins the selection."""

    def release(self, pos, world, button: int) -> None:
        ed = self.ed
        if button == 1:
            sel = cones_in_rect(ed.doc.state, self.press_world, world)
            for side in SIDES:
                ed.selection[side] |= set(sel[side])
            n = len(ed.selection[LEFT]) + len(ed.selection[RIGHT])
            ed.set_status(f"{n} cone{'s' if n != 1 else ''} selected: drag one to move them all, "
                          "F flips their side, Delete removes them")
        super().release(pos, world, button)

    def draw(self, surface) -> None:
        if self.moved:
            self.ed.canvas.draw_box(surface, self.press_world, self.ed.mouse_px)


class AimStart(Gesture):
    """Start-line tool: the press puts the line down, the drag aims the driving direction."""

    def __init__(self, ed, pos, world) -> None:
        super().__init__(ed, pos, world)
        ed.doc.set_start(world, None, merge=("start", self.number))
        self.grab = np.array(ed.doc.state.start_position)
        ed.set_status("start line placed; drag to set the driving direction")

    def drag(self, pos, world) -> None:
        v = world - self.grab
        if np.hypot(*v) * self.ed.canvas.camera.scale > 12:
            self.ed.doc.set_start_direction(self.grab, math.atan2(v[1], v[0]), merge=("start", self.number))
            self.ed.set_status(f"start line: driving {self.ed.direction()}")


# ---------------------------------------------------------------------------- tools
class Tool:
    """A canvas tool: its name, key, help text, and what a left press does."""

    name = ""
    label = ""
    short = ""  # the button's text
    key = ""
    tip = ""
    picks_controls = False  # presses grab control points
    picks_cones = True  # presses grab cones

    def hit(self, ed, world) -> tuple | None:
        """What this tool would grab at ``world``: ("control", i), ("cone", side, i) or None."""
        s = ed.doc.state
        radius = PICK_PX / ed.canvas.camera.scale
        if self.picks_controls:
            i = nearest_control_point(s, world, radius)
            if i is not None:
                return ("control", i)
        if self.picks_cones:
            c = nearest_cone(s, world, max(radius, ed.cone_radius * 1.5))
            if c is not None:
                return ("cone", *c)
        return None

    def press(self, ed, pos, world, shift: bool) -> Gesture | None:
        """A left press on the canvas: grab what is under the mouse, else :meth:`press_empty`."""
        hit = self.hit(ed, world)
        if hit is not None and hit[0] == "control":
            ed.selected_control = hit[1]
            ed.clear_cone_selection()
            return MoveControlPoint(ed, pos, world, hit[1], ed.doc.state.control_points[hit[1]])
        if hit is not None:
            _, side, i = hit
            ed.selected_control = None
            if shift and self.name == "select":
                ed.selection[side] ^= {i}
                return None
            if i not in ed.selection[side]:
                ed.clear_cone_selection()
                ed.selection[side].add(i)
            return MoveCones(ed, pos, world, ed.doc.state.side(side)[i])
        return self.press_empty(ed, pos, world, shift)

    def press_empty(self, ed, pos, world, shift: bool) -> Gesture | None:
        return None


class SelectTool(Tool):
    name, label, short, key = "select", "Select", "Select", "v"
    tip = ("click a cone or control point to select it; drag to move; drag on empty ground to box-select; "
           "Shift-click adds to the selection")
    picks_controls = True

    def press_empty(self, ed, pos, world, shift: bool) -> Gesture:
        if not shift:
            ed.clear_selection()
        return BoxSelect(ed, pos, world)


class CentreLineTool(Tool):
    name, label, short, key = "centre", "Centre line", "Centre line", "c"
    tip = "click to add a control point (near the curve: insert); drag a point to move it; right-click deletes it"
    picks_controls = True
    picks_cones = False

    def press_empty(self, ed, pos, world, shift: bool) -> Gesture:
        s = ed.doc.state
        p = ed.canvas.snapped(world)
        index = None
        dense = ed.canvas.dense_centre(s)
        if len(s.control_points) >= 3 and dense is not None:
            if np.hypot(*(dense - world).T).min() * ed.canvas.camera.scale < PICK_PX * 1.2:
                index = insertion_index(s.control_points, p)
        number = ed.next_gesture()  # the click and a drag right after it are one undo step
        i = ed.doc.add_control_point(p, index, merge=("control", number))
        ed.selected_control = i
        n = len(ed.doc.state.control_points)
        ed.set_status(f"control point {i} added ({n} in the loop)" + ("; add at least 3 to close the loop"
                                                                      if n < 3 else ""))
        return MoveControlPoint(ed, pos, world, i, p, number)


class ConeTool(Tool):
    def __init__(self, side: str) -> None:
        self.name = side
        self.key = "l" if side == LEFT else "r"
        colour = "blue" if side == LEFT else "amber"
        self.label = self.short = f"{side.capitalize()} cone"
        self.tip = f"click to add a {side} ({colour}) cone; drag a cone to move it; right-click deletes it"

    def press_empty(self, ed, pos, world, shift: bool) -> Gesture:
        p = ed.canvas.snapped(world)
        number = ed.next_gesture()  # the click and a drag right after it are one undo step
        i = ed.doc.add_cone(self.name, p, merge=("cones", number))
        ed.clear_selection()
        ed.selection[self.name].add(i)
        ed.set_status(f"{self.name} cone {i} added")
        return MoveCones(ed, pos, world, p, number)


class StartLineTool(Tool):
    name, label, short, key = "start", "Start line", "Start line", "t"
    tip = "click to put the start/finish line across the track; drag to set the driving direction"

    def press(self, ed, pos, world, shift: bool) -> Gesture:
        return AimStart(ed, pos, world)


def make_tools() -> dict[str, Tool]:
    tools = [SelectTool(), CentreLineTool(), ConeTool(LEFT), ConeTool(RIGHT), StartLineTool()]  # the buttons' order
    return {t.name: t for t in tools}


def delete_at(ed, world) -> None:
    """Right click: delete the control point or cone under the mouse."""
    if ed.driving:
        return
    s = ed.doc.state
    radius = PICK_PX / ed.canvas.camera.scale
    i = nearest_control_point(s, world, radius)
    if i is not None:
        ed.doc.delete_control_point(i)
        ed.selected_control = None
        ed.set_status(f"control point {i} deleted")
        return
    c = nearest_cone(s, world, max(radius, ed.cone_radius * 1.5))
    if c is not None:
        ed.doc.delete_cones({c[0]: [c[1]]})
        ed.clear_selection()
        ed.set_status(f"{c[0]} cone {c[1]} deleted")


# The mouse rows of the help screen (the keys come from the keymap).
MOUSE_HELP = [
    ("left click", "use the tool (add a point or cone, select)"),
    ("left drag", "move what is under the mouse"),
    ("drag on empty ground", "box-select (select tool)"),
    ("Shift + click", "add to / remove from the selection"),
    ("right click", "delete the control point or cone under the mouse"),
    ("right or middle drag", "pan"),
    ("wheel", "zoom about the mouse"),
    ("click a problem", "centre the view on it; click again for the details"),
]

__all__ = ["AimStart", "BoxSelect", "ConeTool", "Gesture", "MOUSE_HELP", "MoveCones", "MoveControlPoint", "Pan",
           "Tool", "delete_at", "make_tools"]
