"""The side panel, the toolbar and the status bar: the editor's widgets and the text drawn around the canvas.

Every button is named after a keymap action (:mod:`track_editor.keys`):
pressing it runs that action, and its tooltip shows the action's keys, so a
button and its key cannot do different things. :meth:`SidePanel.sync` makes
the widgets show the document and the editor's settings each frame.
The validation list at the bottom of the panel names each problem in plain
words (a valid track's warnings in amber, under its facts); clicking one
centres the view on it and opens its details.
"""

from __future__ import annotations

from pathlib import Path

import pygame
import pygame_gui
from pygame_gui.elements import UIButton, UIDropDownMenu, UIHorizontalSlider, UILabel, UITextEntryLine

from coil_lab.ui import text
from coil_lab.ui.palette import COLOURS
from track_editor import callouts, files
from track_editor.canvas import SNAP_STEPS, fmt_step
from track_editor.document import MAX_SPACING, MAX_WIDTH, MIN_SPACING, MIN_WIDTH

PANEL_W = 300
TOOLBAR_H = 44
STATUS_H = 26
HEADING = (120, 160, 230)
RED = callouts.RED
OK = (80, 210, 120)

TOOLBAR = [("new", "New", 54), ("open", "Open…", 64), ("save", "Save", 56), ("save_as", "Save as…", 76), (None, "", 8),
           ("import_original", "Import paper CSV…", 130), ("import_fs", "Import FS CSV…", 108),
           ("export_fs", "Export FS CSV…", 106), (None, "", 8), ("generate", "Generate", 76)]
HEADINGS = {"tools": "TOOLS", "centre": "CENTRE LINE TO CONES", "view": "VIEW & EDIT", "drive": "TEST-DRIVE",
            "validation": "VALIDATION"}


class SidePanel:
    """The widgets of the toolbar and the side panel, and the chrome drawn under them."""

    def __init__(self, manager: pygame_gui.UIManager, keymap) -> None:
        self.manager = manager
        self.keymap = keymap
        self.widgets: dict[str, object] = {}
        self.actions: dict[object, str] = {}  # button -> keymap action name
        self.heading_y: dict[str, int] = {}
        self.problem_rects: list[tuple[pygame.Rect, object]] = []
        self.validation_top = 0

    # ------------------------------------------------------------------ building
    def _button(self, action: str, rect, label: str, tip: str = "", object_id=None) -> UIButton:
        a = self.keymap.actions.get(action)
        keys = a.key_text if a is not None else ""
        tip = tip or (a.help if a is not None else "")
        b = UIButton(pygame.Rect(rect), label, self.manager, object_id=object_id,
                     tool_tip_text=f"{tip} ({keys})" if keys else tip)
        self.widgets[action] = b
        self.actions[b] = action
        return b

    def build(self, size: tuple[int, int], ed) -> None:
        """Create every widget for a window of ``size`` (after a resize the manager was cleared)."""
        self.widgets, self.actions = {}, {}
        m = self.manager
        w, _h = size
        x = 8
        for action, label, width in self.toolbar_fitting(w - PANEL_W - 48 - 100):
            if action is not None:
                self._button(action, (x, 7, width, 30), label)
            x += width + (6 if action else 0)
        UILabel(pygame.Rect(x, 7, 38, 30), "seed", m)
        self.widgets["seed"] = UITextEntryLine(pygame.Rect(x + 36, 7, 56, 30), m, initial_text=str(ed.seed))
        self.widgets["seed"].set_allowed_characters("numbers")
        self._button("help", (w - PANEL_W - 40, 7, 32, 30), "?", "every key and mouse action")
        px, pw = w - PANEL_W + 14, PANEL_W - 28
        y = 14 + 44
        UILabel(pygame.Rect(px, y, 48, 28), "Name", m)
        self.widgets["name"] = UITextEntryLine(pygame.Rect(px + 50, y, pw - 50, 28), m, initial_text=ed.doc.state.name)
        y += 40
        y = self._build_tools(px, pw, y, ed)
        y = self._build_sliders(px, pw, y, ed)
        y = self._build_view(px, pw, y, ed)
        y = self._build_drive(px, pw, y, ed)
        self.heading_y["validation"] = y
        self.validation_top = y + 24

    @staticmethod
    def toolbar_fitting(room: int) -> list:
        """The toolbar's buttons that fit in ``room`` pixels: the import/export ones go first (their keys stay)."""
        items = list(TOOLBAR)
        for drop in ("export_fs", "import_fs", "import_original", "save_as"):
            if sum(width + (6 if action else 0) for action, _, width in items) <= room:
                break
            items = [item for item in items if item[0] != drop]
        return items

    def _build_tools(self, px, pw, y, ed) -> int:
        self.heading_y["tools"] = y
        y += 22
        bw = (pw - 8) // 3
        for i, tool in enumerate(ed.tools.values()):
            r = (px + (i % 3) * (bw + 4), y + (i // 3) * 34, bw, 30)
            self._button(f"tool_{tool.name}", r, tool.short, f"{tool.label}: {tool.tip}")
        self._button("reverse", (px + 2 * (bw + 4), y + 34, bw, 30), "Reverse", "drive the other way round")
        return y + 74

    def _build_sliders(self, px, pw, y, ed) -> int:
        m, s = self.manager, ed.doc.state
        self.heading_y["centre"] = y
        y += 22
        for key, label, lo, hi, value in (("width", "Width", MIN_WIDTH, MAX_WIDTH, s.width),
                                          ("spacing", "Spacing", MIN_SPACING, MAX_SPACING, s.spacing)):
            UILabel(pygame.Rect(px, y, 62, 26), label, m)
            self.widgets[key] = UIHorizontalSlider(pygame.Rect(px + 62, y + 3, pw - 62 - 64, 22), value, (lo, hi), m,
                                                   click_increment=0.05)
            self.widgets[f"{key}_value"] = UILabel(pygame.Rect(px + pw - 62, y, 62, 26), f"{value:.2f} m", m,
                                                   object_id="#value")
            y += 32
        return y + 6

    def _build_view(self, px, pw, y, ed) -> int:
        m = self.manager
        self.heading_y["view"] = y
        y += 22
        self._button("grid", (px, y, 64, 30), "Grid", "show the grid")
        self._button("snap", (px + 68, y, 68, 30), "Snap", "snap points and cones to the grid")
        self.widgets["snap_step"] = UIDropDownMenu(SNAP_STEPS, fmt_step(ed.canvas.snap_step),
                                                   pygame.Rect(px + 140, y, 62, 30), m)
        UILabel(pygame.Rect(px + 204, y, 16, 30), "m", m)
        self._button("fit", (px + pw - 48, y, 48, 30), "Fit", "fit the track in the view")
        y += 36
        bw = (pw - 12) // 4
        for i, (action, label) in enumerate((("undo", "Undo"), ("redo", "Redo"), ("flip", "Flip"),
                                             ("delete", "Delete"))):
            self._button(action, (px + i * (bw + 4), y, bw, 30), label)
        return y + 44

    def _build_drive(self, px, pw, y, ed) -> int:
        m = self.manager
        self.heading_y["drive"] = y
        y += 22
        UILabel(pygame.Rect(px, y, 48, 28), "Driver", m)
        self.widgets["driver"] = UITextEntryLine(pygame.Rect(px + 50, y, pw - 50 - 76, 28), m,
                                                 initial_text=ed.driver_spec)
        b = UIButton(pygame.Rect(px + pw - 72, y, 72, 28), "Model…", m,
                     tool_tip_text="choose a trained model file to drive")
        self.widgets["choose_model"], self.actions[b] = b, "choose_model"
        y += 34
        laps = ed.drive_laps
        self.widgets["laps"] = UIDropDownMenu(["1 lap", "2 laps", "3 laps"], f"{laps} lap{'s' if laps > 1 else ''}",
                                              pygame.Rect(px, y, 80, 34), m)
        self._button("drive", (px + 86, y, pw - 86, 34), "Test-drive (Space)", "the driver laps the track as it is now",
                     object_id="#primary")
        y += 40
        half = (pw - 4) // 2
        self._button("watch", (px, y, half, 30), "Watch in app (W)")
        self._button("overlays", (px + half + 4, y, pw - half - 4, 30), "What it sees (O)")
        return y + 42

    # ------------------------------------------------------------------ every frame
    def sync(self, ed) -> None:
        """Make the widgets show the document and the editor settings."""
        w, s = self.widgets, ed.doc.state
        selected = {f"tool_{name}": tool is ed.tool for name, tool in ed.tools.items()}
        selected.update(grid=ed.canvas.grid, snap=ed.canvas.snap, overlays=ed.testdrive.overlays)
        for key, on in selected.items():
            (w[key].select if on else w[key].unselect)()
        for key, value in (("width", s.width), ("spacing", s.spacing)):
            if abs(w[key].get_current_value() - value) > 1e-9:
                w[key].set_current_value(value)
            w[f"{key}_value"].set_text(f"{value:.2f} m")
        if not w["name"].is_focused and w["name"].get_text() != s.name:
            w["name"].set_text(s.name)
        enabled = {"undo": bool(ed.doc.undo_stack), "redo": bool(ed.doc.redo_stack), "delete": ed.has_selection,
                   "flip": bool(ed.selection["left"] or ed.selection["right"])}
        for key, on in enabled.items():
            (w[key].enable if on else w[key].disable)()
        w["drive"].set_text("Skip to end (Space)" if ed.driving else "Test-drive (Space)")

    def focused_entry(self) -> UITextEntryLine | None:
        return next((e for e in self.widgets.values() if isinstance(e, UITextEntryLine) and e.is_focused), None)

    def problem_at(self, pos):
        """The problem of the validation list under ``pos``, else None."""
        return next((p for rect, p in self.problem_rects if rect.collidepoint(pos)), None)

    # ------------------------------------------------------------------ drawing
    def draw(self, scr: pygame.Surface, ed) -> None:
        w, h = scr.get_size()
        right = w - PANEL_W
        pygame.draw.rect(scr, COLOURS["panel_highlight"], (0, 0, right, TOOLBAR_H))
        pygame.draw.line(scr, COLOURS["panel_border"], (0, TOOLBAR_H - 1), (right, TOOLBAR_H - 1))
        self._draw_status(scr, ed, pygame.Rect(0, h - STATUS_H, right, STATUS_H))
        panel = pygame.Rect(right, 0, PANEL_W, h)
        pygame.draw.rect(scr, COLOURS["panel"], panel)
        pygame.draw.line(scr, COLOURS["panel_border"], panel.topleft, panel.bottomleft)
        x = panel.left + 14
        text.blit(scr, "Track editor", (x, 12), 17, COLOURS["title"], bold=True)
        text.blit(scr, self.provenance(ed), (x, 36), 12, COLOURS["muted"])
        for key, y in self.heading_y.items():
            r = text.blit(scr, HEADINGS[key], (x, y + 2), 12, HEADING)
            pygame.draw.line(scr, COLOURS["panel_border"], (r.right + 8, y + 10), (panel.right - 14, y + 10))
        self._draw_validation(scr, ed, pygame.Rect(x, self.validation_top, PANEL_W - 28, h - self.validation_top - 10))

    @staticmethod
    def provenance(ed) -> str:
        """Whose track this is and its file: "your track · student.json — modified"."""
        doc = ed.doc
        where = files.provenance(doc.path)
        name = f" · {Path(doc.path).name}" if doc.path else ""
        return where + name + (" — modified" if doc.dirty else "")

    def _draw_status(self, scr, ed, bar: pygame.Rect) -> None:
        pygame.draw.rect(scr, COLOURS["panel_highlight"], bar)
        pygame.draw.line(scr, COLOURS["panel_border"], bar.topleft, bar.topright)
        c = ed.canvas
        world = c.to_world(ed.mouse_px)
        right = (f"x {world[0]:7.2f} m  y {world[1]:7.2f} m   |   {c.camera.scale:.1f} px/m   |   "
                 f"snap {'on ' + fmt_step(c.snap_step) + ' m' if c.snap else 'off'}")
        rs = text.render(right, 12, COLOURS["muted"])
        scr.blit(rs, (bar.right - rs.get_width() - 10, bar.top + 5))
        status = ed.status
        while text.width(status, 12) > bar.width - rs.get_width() - 40 and len(status) > 10:
            status = status[:-4] + "…"
        text.blit(scr, status, (bar.left + 10, bar.top + 5), 12, RED if ed.status_error else COLOURS["text"])

    def _draw_validation(self, scr, ed, area: pygame.Rect) -> None:
        s = ed.doc.state
        y = area.top
        self.problem_rects = []
        line = text.line_height(12)
        if not s.cone_count and not s.has_centre_line:
            for part in text.wrap("No cones yet. Click on the canvas with the centre-line tool (C) to draw a loop, or "
                                  "Generate a random track to start from.", area.width, 12):
                text.blit(scr, part, (area.left, y), 12, COLOURS["muted"])
                y += line
            return
        problems = ed.doc.problems()
        if problems:
            self._draw_list(scr, ed, problems, area, y)
            return
        y = self._draw_valid(scr, ed, area)
        warnings = ed.doc.warnings()
        if warnings and y <= area.bottom - 60:
            self._draw_list(scr, ed, warnings, area, y + 10)

    def _draw_list(self, scr, ed, problems, area: pygame.Rect, y: int) -> None:
        """A clickable list of ``problems`` from ``y``: errors under a red cross, a valid track's warnings under
        an amber triangle with a line saying they block nothing; each its title, place and plain sentence."""
        line = text.line_height(12)
        n, warning = len(problems), problems[0].severity == "warning"
        colour = callouts.colour(problems[0])
        (_caution if warning else _cross)(scr, (area.left + 2, y + 4), colour)
        noun = "warning" if warning else "problem"
        text.blit(scr, f"{n} {noun}{'s' if n != 1 else ''}: click one to see it", (area.left + 20, y), 14, colour,
                  bold=True)
        y += 22
        if warning:
            text.blit(scr, "drivable: saving and test-driving still work", (area.left, y), 12, COLOURS["muted"])
            y += line + 4
        said: set[str] = set()  # a warning's sentence is said once a kind (the list is short of room under the facts)
        for k, p in enumerate(problems):
            title, sentence = callouts.plain(p)
            is_open = ed.callouts.is_open(p)
            body = [] if warning and p.code in said and not is_open else [(sentence, COLOURS["text"])]
            body += [(callouts.detail(p), callouts.style(p)[2])] if is_open else []
            said.add(p.code)
            pieces = [(piece, shade) for part, shade in body for piece in text.wrap(part, area.width - 8, 12)]
            room = (area.bottom - y) // line - 1 - (k < n - 1)  # lines under its title, "… and more" kept below
            if len(pieces) > room and not is_open:
                pieces = []  # short of room: its title alone (the callout on the canvas says the rest)
            elif len(pieces) > room and not k:  # the first, open: what fits, never past the panel (issue 28)
                pieces = pieces[:max(0, room - 1)] + [("… the rest is in the callout on the canvas", COLOURS["muted"])]
            if k and len(pieces) > room:
                text.blit(scr, f"… and {n - k} more", (area.left, y), 12, COLOURS["muted"])
                break
            top = y
            text.blit(scr, f"{title} — {p.location}", (area.left, y), 12, callouts.colour(p), bold=True)
            y += line
            for piece, shade in pieces:
                text.blit(scr, piece, (area.left + 8, y), 12, shade)
                y += line
            self.problem_rects.append((pygame.Rect(area.left, top, area.width, y - top), p))
            y += 6

    def _draw_valid(self, scr, ed, area) -> int:
        """The valid track's tick, its facts and the last test-drive's result; returns the y below them."""
        s, y = ed.doc.state, area.top
        _tick(scr, (area.left + 2, y + 4), OK)
        text.blit(scr, "Valid track", (area.left + 20, y), 14, OK, bold=True)
        y += 22
        try:
            summ = s.to_track().summary()
            facts = [("length", f"{summ['length_m']:.1f} m"),
                     ("cones", f"{summ['cones_left']} left, {summ['cones_right']} right"),
                     ("width", f"{summ['width_mean_m']:.2f} m (min {summ['width_min_m']:.2f})"),
                     ("tightest turn", f"radius {summ['min_turn_radius_m']:.1f} m"), ("direction", summ["direction"])]
        except (ValueError, IndexError):
            facts = []
        for k, v in facts:
            text.blit(scr, k, (area.left, y), 12, COLOURS["muted"])
            text.blit(scr, v, (area.left + 92, y), 12, COLOURS["text"])
            y += 17
        d = ed.testdrive.drive
        if d is not None and d.done:
            y += 6
            for part in text.wrap(d.result.summary(), area.width, 12):
                text.blit(scr, part, (area.left, y), 12, OK if d.result.finished else RED)
                y += 16
        return y


def _tick(surface, at, colour) -> None:
    x, y = at
    pygame.draw.lines(surface, colour, False, [(x, y + 6), (x + 5, y + 11), (x + 14, y + 1)], 3)


def _caution(surface, at, colour) -> None:
    """A warning's sign: a triangle with an exclamation mark, 14 pixels wide."""
    x, y = at
    pygame.draw.polygon(surface, colour, [(x + 7, y), (x + 14, y + 13), (x, y + 13)], 2)
    pygame.draw.line(surface, colour, (x + 7, y + 4), (x + 7, y + 8), 2)
    pygame.draw.line(surface, colour, (x + 7, y + 10), (x + 7, y + 11), 2)


def _cross(surface, at, colour) -> None:
    x, y = at
    pygame.draw.line(surface, colour, (x + 1, y + 1), (x + 12, y + 12), 3)
    pygame.draw.line(surface, colour, (x + 12, y + 1), (x + 1, y + 12), 3)


__all__ = ["PANEL_W", "STATUS_H", "SidePanel", "TOOLBAR_H"]
