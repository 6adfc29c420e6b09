"""The editor's edit and view commands (undo, delete, flip, nudge, width, zoom ...): what keys and buttons run.

:class:`EditCommands` is a mixin of :class:`~track_editor.app.EditorApp`; each
method is one action of the keymap (:mod:`track_editor.keys`).
"""

from __future__ import annotations

import numpy as np

from track_editor.callouts import plain
from track_editor.canvas import fmt_step
from track_editor.document import LEFT, RIGHT, SIDES


class EditCommands:
    """Selection, editing and view commands (mixed into the editor)."""

    # ------------------------------------------------------------------ after an edit
    def after_edit(self, done: str | None = None) -> None:
        """The status line after a drag (or any edit): what was done, and what the track is like now."""
        if done is None:
            done = self.doc.undo_stack[-1].label if self.doc.undo_stack else "done"
        problems = self.doc.problems()
        if problems:
            title, _ = plain(problems[0])
            more = f" and {len(problems) - 1} more problem{'s' if len(problems) > 2 else ''}" if len(problems) > 1 else ""
            self.set_status(f"{done}: {title.lower()}{more} — see the red callout", error=True)
            return
        warnings = self.doc.warnings()
        note = f", {len(warnings)} warning{'s' if len(warnings) != 1 else ''} (amber)" if warnings else ""
        self.set_status(f"{done}: the track is valid{note}; Space test-drives it")

    # ------------------------------------------------------------------ selection
    def _sel_lists(self) -> dict[str, list[int]]:
        return {side: sorted(self.selection[side]) for side in SIDES}

    def clear_cone_selection(self) -> None:
        self.selection = {LEFT: set(), RIGHT: set()}

    def clear_selection(self) -> None:
        self.clear_cone_selection()
        self.selected_control = None

    def select_all(self) -> None:
        s = self.doc.state
        self.selection = {side: set(range(len(s.side(side)))) for side in SIDES}
        self.set_status(f"{s.cone_count} cones selected")

    def prune_selection(self) -> None:
        """Forget selected indices that no longer exist (after an edit removed cones)."""
        s = self.doc.state
        for side in SIDES:
            self.selection[side] = {i for i in self.selection[side] if i < len(s.side(side))}
        if self.selected_control is not None and self.selected_control >= len(s.control_points):
            self.selected_control = None

    @property
    def has_selection(self) -> bool:
        return bool(self.selection[LEFT] or self.selection[RIGHT] or self.selected_control is not None)

    # ------------------------------------------------------------------ edits
    def set_tool(self, name: str) -> None:
        self.tool = self.tools[name]
        self.set_status(f"{self.tool.label}: {self.tool.tip}")

    def undo(self) -> None:
        self._history(self.doc.undo, "undid", "nothing to undo")

    def redo(self) -> None:
        self._history(self.doc.redo, "redid", "nothing to redo")

    def _history(self, step, done: str, nothing: str) -> None:
        s = self.doc.state
        counts = (len(s.left), len(s.right), len(s.control_points))
        label = step()
        s = self.doc.state
        if counts != (len(s.left), len(s.right), len(s.control_points)):  # indices may name other cones now
            self.clear_selection()
        self.set_status(f"{done}: {label}" if label else nothing)

    def reverse(self) -> None:
        if self.doc.state.cone_count == 0 and not self.doc.state.has_centre_line:
            return
        self.doc.reverse_direction()
        self.clear_selection()
        self.set_status(f"driving direction reversed: now {self.direction()}")

    def direction(self) -> str:
        try:
            return self.doc.state.to_track().direction
        except (ValueError, IndexError):
            return "?"

    def flip_selection(self) -> None:
        if not (self.selection[LEFT] or self.selection[RIGHT]):
            self.set_status("select cones first (select tool, V), then F flips them to the other side")
            return
        new = self.doc.flip_cones(self._sel_lists())
        self.selection = {side: set(v) for side, v in new.items()}
        self.set_status(self.doc.undo_stack[-1].label)

    def delete_selection(self) -> None:
        if self.selection[LEFT] or self.selection[RIGHT]:
            self.doc.delete_cones(self._sel_lists())
            self.set_status(self.doc.undo_stack[-1].label)
        elif self.selected_control is not None:
            self.doc.delete_control_point(self.selected_control)
            self.set_status(f"control point {self.selected_control} deleted")
        self.clear_selection()

    def nudge(self, direction, metres: float) -> None:
        """Move the selection by ``metres`` (arrows); with nothing selected, pan the view."""
        d = np.asarray(direction, dtype=float)
        if self.selection[LEFT] or self.selection[RIGHT]:
            self.doc.move_cones(self._sel_lists(), d * metres)
        elif self.selected_control is not None:
            self.doc.move_control_point(self.selected_control,
                                        self.doc.state.control_points[self.selected_control] + d * metres)
        else:
            cam = self.canvas.camera
            cam.centre = cam.centre + d * (60 if metres < 1 else 240) / cam.scale  # pixels

    def change_width(self, delta: float) -> None:
        self.doc.set_width(round(self.doc.state.width + delta, 3), merge=None)

    def change_spacing(self, delta: float) -> None:
        self.doc.set_spacing(round(self.doc.state.spacing + delta, 3), merge=None)

    def cancel(self) -> None:
        """Esc: stop a test-drive, else clear the selection."""
        if self.testdrive.drive is not None:
            self.stop_drive()
        else:
            self.clear_selection()

    # ------------------------------------------------------------------ view
    def toggle_grid(self) -> None:
        self.canvas.grid = not self.canvas.grid

    def toggle_snap(self) -> None:
        c = self.canvas
        c.snap = not c.snap
        self.set_status(f"snap to grid {'on' if c.snap else 'off'} ({fmt_step(c.snap_step)} m)")

    def set_snap_step(self, text: str) -> None:
        self.canvas.snap_step = float(text)
        self.set_status(f"snap step {text} m")

    def zoom(self, factor: float, about_px=None) -> None:
        self.canvas.zoom(factor, about_px)

    def fit_view(self) -> None:
        self.canvas.fit(self.doc.state)

    def toggle_help(self) -> None:
        self.show_help = not self.show_help

    def toggle_overlays(self) -> None:
        self.testdrive.overlays = not self.testdrive.overlays
        self.set_status("test-drive shows what the driver sees" if self.testdrive.overlays
                        else "test-drive overlays hidden")

    # ------------------------------------------------------------------ test-drive
    @property
    def driving(self) -> bool:
        return self.testdrive.driving

    def toggle_drive(self) -> None:
        """Space: start a test-drive; while one runs, skip to its end."""
        if self.driving:
            self.finish_drive()
        else:
            self.start_drive()

    def start_drive(self) -> None:
        problems = self.doc.problems()
        if problems:
            self.set_status(f"fix the track first: {problems[0].message}", error=True)
            return
        self.clear_selection()
        drive = self.testdrive.start(self.doc.state, self.driver_spec, self.drive_laps)
        if drive.done:
            self.set_status(drive.result.summary(), error=True)
        else:
            self.set_status(f"test-drive: {drive.result.name}, {self.drive_laps} lap(s) — Space skips to the end, "
                            "Esc stops, O shows or hides what it sees")

    def finish_drive(self) -> None:
        if self.testdrive.drive is not None:
            self.testdrive.finish()
            self.drive_finished()

    def stop_drive(self) -> None:
        self.testdrive.stop()

    def drive_finished(self) -> None:
        r = self.testdrive.drive.result
        self.set_status(r.summary(), error=not r.finished)


__all__ = ["EditCommands"]
