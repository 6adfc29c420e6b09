"""The track editor window: a Pygame canvas and pygame_gui widgets on top of :class:`~track_editor.document.Document`.

The view draws the document (grid, cones, centre line, start line, problems,
test-drive); the controller turns mouse and keyboard events into document
edits. :meth:`EditorApp.step` handles one frame (events, update, draw), so a
test can post events and step the editor under ``SDL_VIDEODRIVER=dummy``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Callable

import numpy as np
import pygame
import pygame_gui
from pygame_gui.elements import (
    UIButton,
    UIDropDownMenu,
    UIHorizontalSlider,
    UILabel,
    UITextEntryLine,
    UIWindow,
)
from pygame_gui.windows import UIConfirmationDialog, UIFileDialog

from coil_lab.render.palette import PALETTE
from coil_lab.render.text import wrap_text
from coil_lab.render.topdown import Camera
from coil_lab.tracks import TrackError, tracks_dir
from coil_lab.tracks import geometry as geo
from track_editor import files
from track_editor.document import (
    LEFT,
    MAX_SPACING,
    MAX_WIDTH,
    MIN_SPACING,
    MIN_WIDTH,
    RIGHT,
    SIDES,
    Document,
    EditorState,
    cones_in_rect,
    insertion_index,
    nearest_cone,
    nearest_control_point,
)
from track_editor.drive import DEFAULT_DRIVER, TestDrive
from track_editor.theme import THEME

PANEL_W = 300
TOOLBAR_H = 44
STATUS_H = 26
PICK_PX = 9  # how close (pixels) a click must be to grab a cone or control point
CONE_RADIUS = 0.15  # metres, as in the simulation
SNAP_STEPS = ["0.1", "0.25", "0.5", "1", "2"]

TOOLS = {
    "select": ("Select", "v", "click a cone or control point to select it; drag to move; drag on empty ground to "
               "box-select; Shift-click adds to the selection"),
    "centre": ("Centre line", "c", "click to add a control point (near the curve: insert); drag a point to move it; "
               "right-click deletes it"),
    "left": ("Left cone", "l", "click to add a left (blue) cone; drag a cone to move it; right-click deletes it"),
    "right": ("Right cone", "r", "click to add a right (amber) cone; drag a cone to move it; right-click deletes it"),
    "start": ("Start line", "t", "click to put the start/finish line across the track; drag to set the driving "
              "direction"),
}

COLOURS = {
    "panel": (27, 30, 37),
    "panel_line": (52, 58, 70),
    "toolbar": (30, 34, 41),
    "asphalt": (58, 63, 74),
    "grid_major": (55, 61, 72),
    "axis": (75, 82, 96),
    "control": (240, 240, 245),
    "control_fill": (120, 200, 255),
    "spline": (150, 158, 175),
    "select": (255, 255, 255),
    "box": (66, 135, 245),
    "problem": (255, 70, 70),
    "ok": (80, 210, 120),
    "muted": (150, 156, 170),
    "trail": PALETTE["guide"],
    "banner_ok": (32, 92, 58),
    "banner_bad": (110, 36, 36),
}

HELP = [
    ("Tools", [
        ("V", "select / move tool"), ("C", "centre-line tool"), ("L / R", "add left (blue) / right (amber) cones"),
        ("T", "start/finish line tool"), ("D", "reverse the driving direction"),
    ]),
    ("Mouse", [
        ("left click", "use the tool (add a point or cone, select)"), ("left drag", "move what is under the mouse"),
        ("drag on empty ground", "box-select (select tool)"), ("Shift + click", "add to / remove from the selection"),
        ("right click", "delete the control point or cone under the mouse"),
        ("right / middle drag", "pan"), ("wheel", "zoom about the mouse"),
        ("click a problem", "(in the panel) centre the view on it"),
    ]),
    ("Edit", [
        ("Ctrl-Z / Ctrl-Y", "undo / redo (also Ctrl-Shift-Z)"), ("Delete / Backspace", "delete the selection"),
        ("F", "flip the selected cones to the other side"), ("Ctrl-A", "select every cone"),
        ("arrows", "nudge the selection 0.1 m (Shift: 1 m); nothing selected: pan"),
        ("[ / ]", "track width -/+ 0.1 m"), ("Shift-[ / Shift-]", "cone spacing -/+ 0.1 m"),
        ("Esc", "clear the selection, stop a test-drive, close this help"),
    ]),
    ("View", [
        ("G", "grid on/off"), ("S", "snap to the grid on/off"), ("+ / -", "zoom in / out"),
        ("Home or 0", "fit the track in the view"),
    ]),
    ("Test-drive", [
        ("Space or F5", "test-drive with the chosen driver (centre guide by default)"),
        ("Space (while driving)", "skip to the end"), ("Esc", "stop"),
    ]),
    ("Files", [
        ("Ctrl-N / Ctrl-O", "new / open JSON"), ("Ctrl-S / Ctrl-Shift-S", "save / save as JSON"),
        ("Ctrl-I / Ctrl-Shift-I", "import Formula Student CSV / the paper's original CSV"),
        ("Ctrl-E", "export Formula Student CSV"), ("Ctrl-G", "generate a random track from the seed"),
        ("F1 or H", "this help"), ("Ctrl-Q or close", "quit (asks about unsaved changes)"),
    ]),
]


def _font_path(bold: bool = False) -> str | None:
    try:
        name = "NotoSans-Bold.ttf" if bold else "NotoSans-Regular.ttf"
        return str(resources.files("pygame_gui.data") / name)
    except (ModuleNotFoundError, FileNotFoundError):
        return None


def _nice_length(target: float) -> float:
    """The 1-2-5 number nearest below ``target`` (for grid steps and the scale bar)."""
    if target <= 0:
        return 1.0
    exp = math.floor(math.log10(target))
    for m in (5, 2, 1):
        if m * 10 ** exp <= target:
            return m * 10 ** exp
    return 10 ** exp


@dataclass
class _Drag:
    kind: str  # "cones" | "control" | "box" | "pan" | "start" | "right"
    press_px: tuple[int, int]
    press_world: np.ndarray
    gesture: int
    moved: bool = False
    grab: np.ndarray | None = None  # the grabbed item's original position
    originals: dict | None = None  # side -> {index: position}
    index: int = -1
    camera_centre: np.ndarray | None = None


class EditorApp:
    """The editor: a window, a document, and the widgets to edit it."""

    def __init__(self, path: str | None = None, size: tuple[int, int] = (1360, 860),
                 document: Document | None = None, driver: str = DEFAULT_DRIVER, laps: int = 1) -> None:
        pygame.display.init()
        pygame.font.init()
        pygame.display.set_caption("COIL Lab — track editor")
        self.size = size
        self.screen = pygame.display.set_mode(size, pygame.RESIZABLE)
        self.manager = pygame_gui.UIManager(size, THEME)
        self.fonts = {
            "small": pygame.font.Font(_font_path(), 12),
            "normal": pygame.font.Font(_font_path(), 14),
            "bold": pygame.font.Font(_font_path(True), 14),
            "title": pygame.font.Font(_font_path(True), 17),
            "big": pygame.font.Font(_font_path(True), 20),
        }
        self.doc = document or Document()
        self.tool = "centre"
        self.grid = True
        self.snap = True
        self.snap_step = 0.5
        self.show_help = False
        self.running = True
        self.status = "Click on the canvas to draw a centre line, or open a track (Ctrl-O). F1: help."
        self.status_error = False
        self.selection: dict[str, set[int]] = {LEFT: set(), RIGHT: set()}
        self.selected_control: int | None = None
        self.hover: tuple | None = None
        self.mouse_px = (0, 0)
        self.drag: _Drag | None = None
        self._gesture = 0
        self.driver_spec = driver
        self.drive_laps = laps
        self.drive: TestDrive | None = None
        self.drive_for: EditorState | None = None
        self.drive_speed = 2.0  # times real time
        self._drive_acc = 0.0
        self.seed = 1
        self.import_scale = 1.0
        self._dialog = None
        self._dialog_action: Callable[[str], None] | None = None
        self._prompt: UIWindow | None = None
        self._prompt_buttons: dict = {}
        self._problem_rects: list[tuple[pygame.Rect, tuple[float, float]]] = []
        self._time = 0.0
        self.camera = Camera(self.canvas_rect.size, centre=(0.0, 0.0), scale=14.0)
        self._build_ui()
        if path is not None:
            self.open_path(path)
        elif self.doc.state.cone_count:
            self.fit_view()

    # ================================================================== layout and widgets
    @property
    def canvas_rect(self) -> pygame.Rect:
        w, h = self.size
        return pygame.Rect(0, TOOLBAR_H, w - PANEL_W, h - TOOLBAR_H - STATUS_H)

    def _build_ui(self) -> None:
        m = self.manager
        w, h = self.size
        self.widgets: dict[str, object] = {}
        # Toolbar across the top of the canvas.
        x = 8
        for key, text, width in (("new", "New", 54), ("open", "Open…", 64), ("save", "Save", 56),
                                 ("save_as", "Save as…", 80), (None, None, 10),
                                 ("import_original", "Import original CSV…", 150), ("import_fs", "Import FS CSV…", 116),
                                 ("export_fs", "Export FS CSV…", 112), (None, None, 10),
                                 ("generate", "Generate", 80)):
            if key is None:
                x += width
                continue
            self.widgets[key] = UIButton(pygame.Rect(x, 7, width, 30), text, m, tool_tip_text=self._tip(key))
            x += width + 6
        UILabel(pygame.Rect(x, 7, 40, 30), "seed", m)
        self.widgets["seed"] = UITextEntryLine(pygame.Rect(x + 38, 7, 64, 30), m, initial_text=str(self.seed))
        self.widgets["seed"].set_allowed_characters("numbers")
        x += 110
        self.widgets["help"] = UIButton(pygame.Rect(w - PANEL_W - 70, 7, 62, 30), "Help", m,
                                        tool_tip_text="every key and mouse action (F1)")

        # Side panel.
        px, pw = w - PANEL_W + 14, PANEL_W - 28
        y = 14
        self._panel_title_y = y
        y += 30
        UILabel(pygame.Rect(px, y, 48, 28), "Name", m)
        self.widgets["name"] = UITextEntryLine(pygame.Rect(px + 50, y, pw - 50, 28), m,
                                               initial_text=self.doc.state.name)
        y += 40
        self._heading_y = {"tools": y}
        y += 22
        bw = (pw - 8) // 3
        for i, tool in enumerate(TOOLS):
            label, key, tip = TOOLS[tool]
            r = pygame.Rect(px + (i % 3) * (bw + 4), y + (i // 3) * 34, bw, 30)
            short = {"select": "Select", "centre": "Centre line", "left": "Left cone", "right": "Right cone",
                     "start": "Start line"}[tool]
            self.widgets[f"tool_{tool}"] = UIButton(r, short, m, tool_tip_text=f"{label} ({key.upper()}): {tip}")
        r = pygame.Rect(px + 2 * (bw + 4), y + 34, bw, 30)
        self.widgets["reverse"] = UIButton(r, "Reverse (D)", m, tool_tip_text="drive the other way round")
        y += 74
        self._heading_y["centre"] = y
        y += 22
        s = self.doc.state
        for key, label, lo, hi, value in (("width", "Width", MIN_WIDTH, MAX_WIDTH, s.width),
                                          ("spacing", "Spacing", MIN_SPACING, MAX_SPACING, s.spacing)):
            UILabel(pygame.Rect(px, y, 62, 26), label, m)
            self.widgets[key] = UIHorizontalSlider(pygame.Rect(px + 62, y + 3, pw - 62 - 64, 22), value, (lo, hi), m,
                                                   click_increment=0.05)
            self.widgets[f"{key}_value"] = UILabel(pygame.Rect(px + pw - 62, y, 62, 26), f"{value:.2f} m", m,
                                                   object_id="#value")
            y += 32
        y += 6
        self._heading_y["view"] = y
        y += 22
        self.widgets["grid"] = UIButton(pygame.Rect(px, y, 64, 30), "Grid (G)", m, tool_tip_text="show the grid")
        self.widgets["snap"] = UIButton(pygame.Rect(px + 68, y, 68, 30), "Snap (S)", m,
                                        tool_tip_text="snap points and cones to the grid")
        self.widgets["snap_step"] = UIDropDownMenu(SNAP_STEPS, _fmt_step(self.snap_step),
                                                   pygame.Rect(px + 140, y, 62, 30), m)
        UILabel(pygame.Rect(px + 204, y, 16, 30), "m", m)
        self.widgets["fit"] = UIButton(pygame.Rect(px + pw - 48, y, 48, 30), "Fit", m,
                                       tool_tip_text="fit the track in the view (Home)")
        y += 36
        bw2 = (pw - 12) // 4
        for i, (key, text, tip) in enumerate((("undo", "Undo", "Ctrl-Z"), ("redo", "Redo", "Ctrl-Y"),
                                              ("flip", "Flip (F)", "move the selected cones to the other side"),
                                              ("delete", "Delete", "delete the selection (Del)"))):
            self.widgets[key] = UIButton(pygame.Rect(px + i * (bw2 + 4), y, bw2, 30), text, m, tool_tip_text=tip)
        y += 44
        self._heading_y["drive"] = y
        y += 22
        UILabel(pygame.Rect(px, y, 48, 28), "Driver", m)
        self.widgets["driver"] = UITextEntryLine(pygame.Rect(px + 50, y, pw - 50 - 76, 28), m,
                                                 initial_text=self.driver_spec)
        self.widgets["choose_model"] = UIButton(pygame.Rect(px + pw - 72, y, 72, 28), "Model…", m,
                                                tool_tip_text="choose a trained model file to drive")
        y += 34
        self.widgets["laps"] = UIDropDownMenu(["1 lap", "2 laps", "3 laps"],
                                              f"{self.drive_laps} lap{'s' if self.drive_laps > 1 else ''}",
                                              pygame.Rect(px, y, 80, 34), m)
        self.widgets["drive"] = UIButton(pygame.Rect(px + 86, y, pw - 86, 34), "Test-drive (Space)", m,
                                         object_id="#primary",
                                         tool_tip_text="the driver laps the track as it is now")
        y += 48
        self._heading_y["validation"] = y
        self._validation_top = y + 24
        self._sync_widgets()

    @staticmethod
    def _tip(key: str) -> str:
        return {
            "new": "a new empty track (Ctrl-N)", "open": "open a COIL Lab JSON track (Ctrl-O)",
            "save": "save as JSON (Ctrl-S); new tracks go to the tracks folder and appear in the app's track list",
            "save_as": "save under another file name (Ctrl-Shift-S)",
            "import_original": "a track of the paper's original simulator (,Cone_Type,Cone_X,Cone_Y), with a scale",
            "import_fs": "a Formula Student tag,x,y CSV (Ctrl-I)",
            "export_fs": "write a Formula Student tag,x,y CSV (Ctrl-E)",
            "generate": "a random valid track from the seed (Ctrl-G)",
        }.get(key, "")

    def _sync_widgets(self) -> None:
        """Make the widgets show the document and the editor settings."""
        s = self.doc.state
        for tool in TOOLS:
            b = self.widgets[f"tool_{tool}"]
            (b.select if tool == self.tool else b.unselect)()
        for key, on in (("grid", self.grid), ("snap", self.snap)):
            (self.widgets[key].select if on else self.widgets[key].unselect)()
        for key, value in (("width", s.width), ("spacing", s.spacing)):
            slider = self.widgets[key]
            if abs(slider.get_current_value() - value) > 1e-9:
                slider.set_current_value(value)
            self.widgets[f"{key}_value"].set_text(f"{value:.2f} m")
        name = self.widgets["name"]
        if not name.is_focused and name.get_text() != s.name:
            name.set_text(s.name)
        (self.widgets["undo"].enable if self.doc.undo_stack else self.widgets["undo"].disable)()
        (self.widgets["redo"].enable if self.doc.redo_stack else self.widgets["redo"].disable)()
        has_sel = bool(self.selection[LEFT] or self.selection[RIGHT] or self.selected_control is not None)
        (self.widgets["delete"].enable if has_sel else self.widgets["delete"].disable)()
        (self.widgets["flip"].enable if self.selection[LEFT] or self.selection[RIGHT]
         else self.widgets["flip"].disable)()
        self.widgets["drive"].set_text("Stop (Esc)" if self.driving else "Test-drive (Space)")
        title = f"COIL Lab — track editor — {s.name}{' *' if self.doc.dirty else ''}"
        pygame.display.set_caption(title)

    def resize(self, size: tuple[int, int]) -> None:
        size = (max(900, size[0]), max(640, size[1]))
        self.size = size
        self.screen = pygame.display.set_mode(size, pygame.RESIZABLE)
        self.manager.set_window_resolution(size)
        self.manager.clear_and_reset()
        self._dialog = self._prompt = None
        self.camera.size = self.canvas_rect.size
        self._build_ui()

    # ================================================================== coordinates
    def to_screen(self, pts) -> np.ndarray:
        out = self.camera.to_screen(pts)
        out[:, 1] += TOOLBAR_H
        return out

    def to_world(self, px) -> np.ndarray:
        return self.camera.to_world((px[0], px[1] - TOOLBAR_H))

    def snapped(self, p) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        if not self.snap:
            return p
        return np.round(p / self.snap_step) * self.snap_step

    def fit_view(self) -> None:
        s = self.doc.state
        pts = [a for a in (s.left, s.right, s.control_points) if len(a)]
        if not pts:
            self.camera.centre = np.zeros(2)
            self.camera.scale = 14.0
            return
        allp = np.vstack(pts)
        if np.ptp(allp, axis=0).max() < 1.0:
            self.camera.centre = allp.mean(axis=0)
            return
        self.camera.fit(allp, margin=0.08)

    def zoom(self, factor: float, about_px=None) -> None:
        about_px = about_px or self.canvas_rect.center
        before = self.to_world(about_px)
        self.camera.scale = float(np.clip(self.camera.scale * factor, 1.0, 400.0))
        after = self.to_world(about_px)
        self.camera.centre = self.camera.centre + (before - after)

    # ================================================================== one frame
    def step(self, dt: float = 1 / 60) -> None:
        """Handle queued events, advance a test-drive, draw: one frame."""
        self._time += dt
        for event in pygame.event.get():
            self.handle_event(event)
        self._advance_drive(dt)
        self._prune_selection()
        self._sync_widgets()
        self.manager.update(dt)
        self.draw()

    def handle_event(self, event: pygame.event.Event) -> None:
        if event.type == pygame.QUIT:
            self.request_quit()
            return
        if event.type == pygame.VIDEORESIZE:
            self.resize(event.size)
            return
        if event.type in (pygame.MOUSEMOTION, pygame.MOUSEBUTTONDOWN, pygame.MOUSEBUTTONUP):
            self.mouse_px = event.pos
        if self.show_help and event.type in (pygame.KEYDOWN, pygame.MOUSEBUTTONDOWN):
            if event.type == pygame.MOUSEBUTTONDOWN or event.key in (pygame.K_ESCAPE, pygame.K_F1, pygame.K_h,
                                                                     pygame.K_QUESTION, pygame.K_SLASH):
                self.show_help = False
                return
        consumed = self.manager.process_events(event)
        if self._handle_ui_event(event):
            return
        if event.type == pygame.MOUSEBUTTONDOWN and event.button == 1 and not consumed:
            for rect, point in self._problem_rects:
                if rect.collidepoint(event.pos):
                    self.camera.centre = np.asarray(point, dtype=float)
                    self.camera.scale = max(self.camera.scale, 20.0)
                    return
        if event.type == pygame.MOUSEBUTTONUP:
            self.doc.end_gesture()
        modal = self._dialog is not None or self._prompt is not None
        if event.type == pygame.KEYDOWN and not modal and not self._typing():
            self._on_key(event)
        elif event.type in (pygame.MOUSEBUTTONDOWN, pygame.MOUSEBUTTONUP, pygame.MOUSEMOTION, pygame.MOUSEWHEEL):
            if self.drag is not None and event.type != pygame.MOUSEWHEEL:
                self._on_mouse(event)
            elif not consumed and not modal:
                self._on_mouse(event)

    def _typing(self) -> bool:
        return any(isinstance(w, UITextEntryLine) and w.is_focused for w in self.widgets.values())

    # ================================================================== pygame_gui events
    def _handle_ui_event(self, event) -> bool:
        t = event.type
        w = self.widgets
        if t == pygame_gui.UI_BUTTON_PRESSED:
            el = event.ui_element
            for key, fn in (("new", self.new), ("open", self.open_dialog), ("save", self.save),
                            ("save_as", self.save_as_dialog), ("import_original", self.import_original_dialog),
                            ("import_fs", self.import_fs_dialog), ("export_fs", self.export_fs_dialog),
                            ("generate", self.generate), ("help", self.toggle_help), ("reverse", self.reverse),
                            ("grid", self.toggle_grid), ("snap", self.toggle_snap), ("fit", self.fit_view),
                            ("undo", self.undo), ("redo", self.redo), ("flip", self.flip_selection),
                            ("delete", self.delete_selection), ("choose_model", self.choose_model_dialog),
                            ("drive", self.toggle_drive)):
                if el is w.get(key):
                    fn()
                    return True
            for tool in TOOLS:
                if el is w.get(f"tool_{tool}"):
                    self.set_tool(tool)
                    return True
            for key, (button, action) in list(self._prompt_buttons.items()):
                if el is button:
                    self._close_prompt()
                    action()
                    return True
            return False
        if t == pygame_gui.UI_HORIZONTAL_SLIDER_MOVED:
            value = round(float(event.value) / 0.05) * 0.05
            if event.ui_element is w["width"]:
                self.doc.set_width(value)
                return True
            if event.ui_element is w["spacing"]:
                self.doc.set_spacing(value)
                return True
        if t == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            if event.ui_element is w["snap_step"]:
                self.snap_step = float(event.text)
                self.set_status(f"snap step {event.text} m")
                return True
            if event.ui_element is w["laps"]:
                self.drive_laps = int(event.text.split()[0])
                return True
        if t == pygame_gui.UI_TEXT_ENTRY_FINISHED:
            if event.ui_element is w["name"]:
                self.doc.set_name(event.text)
                self.doc.end_gesture()
                return True
            if event.ui_element is w["seed"]:
                self.generate()
                return True
            if event.ui_element is w["driver"]:
                self.driver_spec = event.text.strip() or DEFAULT_DRIVER
                return True
            if self._prompt is not None and event.ui_element is self._prompt_buttons.get("entry", (None,))[0]:
                self._prompt_buttons["ok"][1]()
                self._close_prompt()
                return True
        if t == pygame_gui.UI_TEXT_ENTRY_CHANGED:
            if event.ui_element is w["driver"]:
                self.driver_spec = event.text.strip() or DEFAULT_DRIVER
                return True
            if event.ui_element is w["seed"]:
                self.seed = int(event.text) if event.text.strip().isdigit() else self.seed
                return True
        if t == pygame_gui.UI_FILE_DIALOG_PATH_PICKED and event.ui_element is self._dialog:
            action, self._dialog, self._dialog_action = self._dialog_action, None, None
            if action is not None:
                action(event.text)
            return True
        if t == pygame_gui.UI_CONFIRMATION_DIALOG_CONFIRMED and event.ui_element is self._dialog:
            action, self._dialog, self._dialog_action = self._dialog_action, None, None
            if action is not None:
                action("")
            return True
        if t == pygame_gui.UI_WINDOW_CLOSE:
            if event.ui_element is self._dialog:
                self._dialog = self._dialog_action = None
            elif event.ui_element is self._prompt:
                self._prompt = None
                self._prompt_buttons = {}
            return False
        return False

    # ================================================================== keyboard
    def _on_key(self, event) -> None:
        k, mods = event.key, event.mod
        ctrl = bool(mods & (pygame.KMOD_CTRL | pygame.KMOD_META))
        shift = bool(mods & pygame.KMOD_SHIFT)
        if ctrl:
            actions = {
                pygame.K_z: self.redo if shift else self.undo, pygame.K_y: self.redo,
                pygame.K_n: self.new, pygame.K_o: self.open_dialog,
                pygame.K_s: self.save_as_dialog if shift else self.save,
                pygame.K_i: self.import_original_dialog if shift else self.import_fs_dialog,
                pygame.K_e: self.export_fs_dialog, pygame.K_g: self.generate, pygame.K_a: self.select_all,
                pygame.K_q: self.request_quit,
            }
            if k in actions:
                actions[k]()
            return
        if k == pygame.K_ESCAPE:
            if self.drive is not None:
                self.stop_drive()
            else:
                self.clear_selection()
            return
        if k in (pygame.K_SPACE, pygame.K_F5):
            if self.driving:
                self.finish_drive()
            else:
                self.start_drive()
            return
        if k in (pygame.K_F1, pygame.K_h, pygame.K_QUESTION) or (k == pygame.K_SLASH and shift):
            self.toggle_help()
            return
        if self.driving:
            return
        tool_keys = {getattr(pygame, f"K_{v[1]}"): t for t, v in TOOLS.items()}
        simple = {
            pygame.K_d: self.reverse, pygame.K_f: self.flip_selection, pygame.K_DELETE: self.delete_selection,
            pygame.K_BACKSPACE: self.delete_selection, pygame.K_g: self.toggle_grid, pygame.K_s: self.toggle_snap,
            pygame.K_HOME: self.fit_view, pygame.K_0: self.fit_view,
        }
        if k in tool_keys:
            self.set_tool(tool_keys[k])
        elif k in simple:
            simple[k]()
        elif k in (pygame.K_PLUS, pygame.K_EQUALS, pygame.K_KP_PLUS):
            self.zoom(1.25)
        elif k in (pygame.K_MINUS, pygame.K_KP_MINUS):
            self.zoom(0.8)
        elif k in (pygame.K_LEFTBRACKET, pygame.K_RIGHTBRACKET):
            step = 0.1 if k == pygame.K_RIGHTBRACKET else -0.1
            if shift:
                self.doc.set_spacing(round(self.doc.state.spacing + step, 3), merge=None)
            else:
                self.doc.set_width(round(self.doc.state.width + step, 3), merge=None)
        elif k in (pygame.K_LEFT, pygame.K_RIGHT, pygame.K_UP, pygame.K_DOWN):
            d = {pygame.K_LEFT: (-1, 0), pygame.K_RIGHT: (1, 0), pygame.K_UP: (0, 1), pygame.K_DOWN: (0, -1)}[k]
            if self.selection[LEFT] or self.selection[RIGHT]:
                self.doc.move_cones(self._sel_lists(), np.array(d) * (1.0 if shift else 0.1))
            elif self.selected_control is not None:
                p = self.doc.state.control_points[self.selected_control] + np.array(d) * (1.0 if shift else 0.1)
                self.doc.move_control_point(self.selected_control, p)
            else:
                self.camera.centre = self.camera.centre + np.array(d) * 60 / self.camera.scale

    # ================================================================== mouse
    def _on_mouse(self, event) -> None:
        canvas = self.canvas_rect
        if event.type == pygame.MOUSEWHEEL:
            if canvas.collidepoint(self.mouse_px):
                self.zoom(1.15 ** event.y, self.mouse_px)
            return
        pos = event.pos
        world = self.to_world(pos)
        if event.type == pygame.MOUSEMOTION:
            if self.drag is None:
                self.hover = self._hit(world) if canvas.collidepoint(pos) else None
            else:
                self._drag_to(pos, world)
            return
        if event.type == pygame.MOUSEBUTTONDOWN:
            if not canvas.collidepoint(pos) or event.button not in (1, 2, 3):
                return
            self._gesture += 1
            if event.button in (2, 3):
                self.drag = _Drag("right" if event.button == 3 else "pan", pos, world, self._gesture,
                                  camera_centre=self.camera.centre.copy())
                return
            if self.driving:
                self.set_status("a test-drive is running: Esc stops it, Space skips to the end")
                return
            self._press(pos, world, pygame.key.get_mods() & pygame.KMOD_SHIFT or getattr(event, "shift", False))
            return
        if event.type == pygame.MOUSEBUTTONUP and self.drag is not None:
            drag, self.drag = self.drag, None
            if drag.kind == "right" and not drag.moved and event.button == 3:
                self._delete_at(world)
            elif drag.kind == "box" and event.button == 1:
                sel = cones_in_rect(self.doc.state, drag.press_world, world)
                for side in SIDES:
                    self.selection[side] |= set(sel[side])
                n = len(self.selection[LEFT]) + len(self.selection[RIGHT])
                self.set_status(f"{n} cone{'s' if n != 1 else ''} selected: drag one to move them all, "
                                "F flips their side, Delete removes them")
            self.doc.end_gesture()

    def _hit(self, world) -> tuple | None:
        """What is under the mouse: ("control", i) or ("cone", side, i)."""
        radius = PICK_PX / self.camera.scale
        s = self.doc.state
        i = nearest_control_point(s, world, radius)
        if i is not None and self.tool in ("centre", "select"):
            return ("control", i)
        c = nearest_cone(s, world, max(radius, CONE_RADIUS * 1.5))
        if c is not None and self.tool != "centre":
            return ("cone", *c)
        return None

    def _press(self, pos, world, shift) -> None:
        s = self.doc.state
        g = self._gesture
        hit = self._hit(world)
        if self.tool == "start":
            p = world
            self.doc.set_start(p, None, merge=("start", g))
            self.drag = _Drag("start", pos, world, g, grab=np.array(self.doc.state.start_position))
            self.set_status("start line placed; drag to set the driving direction")
            return
        if hit is not None and hit[0] == "control":
            self.selected_control = hit[1]
            self.clear_cone_selection()
            self.drag = _Drag("control", pos, world, g, grab=np.array(s.control_points[hit[1]]), index=hit[1])
            return
        if hit is not None and hit[0] == "cone":
            _, side, i = hit
            self.selected_control = None
            if shift and self.tool == "select":
                self.selection[side] ^= {i}
                return
            if i not in self.selection[side]:
                self.clear_cone_selection()
                self.selection[side].add(i)
            self._start_cone_drag(pos, world, g, np.array(s.side(side)[i]))
            return
        if self.tool == "centre":
            p = self.snapped(world)
            index = None
            if len(s.control_points) >= 3:
                dense = self._dense_centre()
                if dense is not None:
                    d = np.hypot(*(dense - world).T).min() * self.camera.scale
                    if d < PICK_PX * 1.2:
                        index = insertion_index(s.control_points, p)
            # A drag right after the click belongs to the same undo step.
            i = self.doc.add_control_point(p, index, merge=("control", g))
            self.selected_control = i
            self.drag = _Drag("control", pos, world, g, grab=p, index=i)
            n = len(self.doc.state.control_points)
            self.set_status(f"control point {i} added ({n} in the loop)" + (
                "; add at least 3 to close the loop" if n < 3 else ""))
            return
        if self.tool in (LEFT, RIGHT):
            p = self.snapped(world)
            i = self.doc.add_cone(self.tool, p, merge=("cones", g))
            self.clear_selection()
            self.selection[self.tool].add(i)
            self._start_cone_drag(pos, world, g, p)
            self.set_status(f"{self.tool} cone {i} added")
            return
        # select tool on empty ground: box select
        if not shift:
            self.clear_selection()
        self.drag = _Drag("box", pos, world, g)

    def _start_cone_drag(self, pos, world, g, grab) -> None:
        s = self.doc.state
        originals = {side: {i: np.array(s.side(side)[i]) for i in self.selection[side]} for side in SIDES}
        self.drag = _Drag("cones", pos, world, g, grab=np.asarray(grab, dtype=float), originals=originals)

    def _drag_to(self, pos, world) -> None:
        d = self.drag
        if not d.moved and math.dist(pos, d.press_px) < 3:
            return
        d.moved = True
        if d.kind in ("pan", "right"):
            offset = np.array([pos[0] - d.press_px[0], -(pos[1] - d.press_px[1])]) / self.camera.scale
            self.camera.centre = d.camera_centre - offset
        elif d.kind == "control":
            p = self.snapped(d.grab + (world - d.press_world))
            self.doc.move_control_point(d.index, p, merge=("control", d.gesture))
        elif d.kind == "cones":
            delta = self.snapped(d.grab + (world - d.press_world)) - d.grab
            moves = {side: {i: p + delta for i, p in d.originals[side].items()} for side in SIDES}
            n = sum(len(v) for v in moves.values())
            self.doc.set_cone_positions(moves, f"move {n} cone{'s' if n != 1 else ''}", merge=("cones", d.gesture))
        elif d.kind == "start":
            v = world - d.grab
            if np.hypot(*v) * self.camera.scale > 12:
                self.doc.set_start_direction(d.grab, math.atan2(v[1], v[0]), merge=("start", d.gesture))
                self.set_status(f"start line: driving {self._direction()}")

    def _delete_at(self, world) -> None:
        if self.driving:
            return
        radius = PICK_PX / self.camera.scale
        s = self.doc.state
        i = nearest_control_point(s, world, radius)
        if i is not None:
            self.doc.delete_control_point(i)
            self.selected_control = None
            self.set_status(f"control point {i} deleted")
            return
        c = nearest_cone(s, world, max(radius, CONE_RADIUS * 1.5))
        if c is not None:
            self.doc.delete_cones({c[0]: [c[1]]})
            self.clear_selection()
            self.set_status(f"{c[0]} cone {c[1]} deleted")

    # ================================================================== actions
    @property
    def driving(self) -> bool:
        return self.drive is not None and not self.drive.done

    def set_status(self, text: str, error: bool = False) -> None:
        self.status, self.status_error = text, error

    def set_tool(self, tool: str) -> None:
        self.tool = tool
        self.set_status(f"{TOOLS[tool][0]}: {TOOLS[tool][2]}")

    def toggle_grid(self) -> None:
        self.grid = not self.grid

    def toggle_snap(self) -> None:
        self.snap = not self.snap
        self.set_status(f"snap to grid {'on' if self.snap else 'off'} ({_fmt_step(self.snap_step)} m)")

    def toggle_help(self) -> None:
        self.show_help = not self.show_help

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

    def _prune_selection(self) -> None:
        s = self.doc.state
        for side in SIDES:
            self.selection[side] = {i for i in self.selection[side] if i < len(s.side(side))}
        if self.selected_control is not None and self.selected_control >= len(s.control_points):
            self.selected_control = None

    def undo(self) -> None:
        counts = (len(self.doc.state.left), len(self.doc.state.right), len(self.doc.state.control_points))
        label = self.doc.undo()
        self._keep_selection_if_same_shape(counts)
        self.set_status(f"undid: {label}" if label else "nothing to undo")

    def redo(self) -> None:
        counts = (len(self.doc.state.left), len(self.doc.state.right), len(self.doc.state.control_points))
        label = self.doc.redo()
        self._keep_selection_if_same_shape(counts)
        self.set_status(f"redid: {label}" if label else "nothing to redo")

    def _keep_selection_if_same_shape(self, counts) -> None:
        """After undo/redo the selection stays when every index still names the same cone."""
        s = self.doc.state
        if counts != (len(s.left), len(s.right), len(s.control_points)):
            self.clear_selection()

    def reverse(self) -> None:
        if self.doc.state.cone_count == 0 and not self.doc.state.has_centre_line:
            return
        self.doc.reverse_direction()
        self.clear_selection()
        self.set_status(f"driving direction reversed: now {self._direction()}")

    def _direction(self) -> str:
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

    # ------------------------------------------------------------------ files
    def _replace_document(self, doc: Document, message: str) -> None:
        self.stop_drive()
        self.doc = doc
        self.clear_selection()
        self.fit_view()
        self.widgets["name"].set_text(doc.state.name)
        self.set_status(message)

    def _guard_unsaved(self, then: Callable[[], None]) -> None:
        """Run ``then`` now, or after asking what to do with unsaved changes."""
        if not self.doc.dirty:
            then()
            return
        self._ask_unsaved(then)

    def new(self) -> None:
        self._guard_unsaved(lambda: self._replace_document(
            Document(), "new track: click on the canvas to draw its centre line (C), or add cones (L, R)"))

    def open_path(self, path: str) -> bool:
        try:
            doc = files.open_json(path)
        except (TrackError, OSError) as exc:
            self.set_status(files.describe_error(exc), error=True)
            return False
        self._replace_document(doc, f"opened {path}")
        return True

    def open_dialog(self) -> None:
        self._guard_unsaved(lambda: self._file_dialog("Open a track (JSON)", self.open_path, {".json"},
                                                      str(tracks_dir()), existing=True))

    def save(self) -> None:
        if self.doc.path is None:
            self.save_as_dialog()
            return
        self.save_to(self.doc.path)

    def save_to(self, path: str, confirmed: bool = False) -> bool:
        """Save as JSON to ``path``; a shipped track is only overwritten after a confirmation."""
        path = str(path)
        if not path.lower().endswith(".json"):
            path += ".json"
        if files.is_shipped(path) and not confirmed:
            self._confirm(f"'{Path(path).stem}' is one of the 10 shipped tracks (the paper's training and test "
                          "sets). Overwrite it?", "Overwrite", lambda _: self.save_to(path, confirmed=True))
            return False
        if self.doc.state.name in ("", "untitled"):
            self.doc.set_name(Path(path).stem)
        try:
            target = files.save_json(self.doc, path)
        except (OSError, TrackError) as exc:
            self.set_status(f"could not save: {files.describe_error(exc)}", error=True)
            return False
        problems = self.doc.problems()
        self.set_status(f"saved {target}" + (f" — note: {len(problems)} problem(s), see the panel" if problems else ""))
        if self._after_save is not None:
            then, self._after_save = self._after_save, None
            then()
        return True

    _after_save: Callable[[], None] | None = None

    def save_as_dialog(self) -> None:
        initial = self.doc.path or str(files.default_save_path(self.doc.state.name))
        self._file_dialog("Save track as (JSON)", self.save_to, {".json"}, initial)

    def import_original_dialog(self) -> None:
        self._guard_unsaved(lambda: self._file_dialog(
            "Import the paper's original CSV", self._ask_scale, {".csv"}, str(tracks_dir()), existing=True))

    def import_original_path(self, path: str, scale: float) -> bool:
        try:
            doc = files.import_original(path, scale)
        except (TrackError, OSError) as exc:
            self.set_status(files.describe_error(exc), error=True)
            return False
        self._replace_document(doc, f"imported {path} at {scale:g} m/unit (unsaved: Ctrl-S saves it as JSON)")
        return True

    def import_fs_dialog(self) -> None:
        self._guard_unsaved(lambda: self._file_dialog(
            "Import a Formula Student CSV (tag,x,y)", self.import_fs_path, {".csv"}, str(tracks_dir()),
            existing=True))

    def import_fs_path(self, path: str) -> bool:
        try:
            doc = files.import_fs(path)
        except (TrackError, OSError) as exc:
            self.set_status(files.describe_error(exc), error=True)
            return False
        self._replace_document(doc, f"imported {path} (unsaved: Ctrl-S saves it as JSON)")
        return True

    def export_fs_dialog(self) -> None:
        base = Path(self.doc.path).with_suffix(".csv") if self.doc.path else Path.cwd() / f"{self.doc.state.name}.csv"
        self._file_dialog("Export a Formula Student CSV", self.export_fs_path, {".csv"}, str(base))

    def export_fs_path(self, path: str) -> bool:
        if not self.doc.state.cone_count:
            self.set_status("nothing to export: the track has no cones", error=True)
            return False
        try:
            target = files.export_fs(self.doc, path)
        except (OSError, TrackError, ValueError) as exc:
            self.set_status(f"could not export: {files.describe_error(exc)}", error=True)
            return False
        self.set_status(f"exported {target}")
        return True

    def generate(self, seed: int | None = None) -> None:
        text = self.widgets["seed"].get_text().strip()
        seed = int(seed if seed is not None else (text if text.isdigit() else self.seed))
        self.seed = seed

        def go() -> None:
            try:
                state = files.generated_state(seed)
            except RuntimeError as exc:
                self.set_status(str(exc), error=True)
                return
            self._replace_document(Document(state), f"generated a track from seed {seed} "
                                   f"({state.to_track().summary()['length_m']} m): edit it, then save")
            self.widgets["seed"].set_text(str(seed + 1))
            self.seed = seed + 1

        self._guard_unsaved(go)

    def choose_model_dialog(self) -> None:
        def chosen(path: str) -> None:
            self.driver_spec = path
            self.widgets["driver"].set_text(path)
            self.set_status(f"test-drives will use {path}")
        self._file_dialog("Choose a model to test-drive", chosen, None, str(Path.cwd()), existing=True)

    def request_quit(self) -> None:
        def quit_now() -> None:
            self.running = False
        self._guard_unsaved(quit_now)

    # ------------------------------------------------------------------ dialogs
    def _dialog_rect(self, w: int, h: int) -> pygame.Rect:
        r = pygame.Rect(0, 0, w, h)
        r.center = (self.size[0] // 2, self.size[1] // 2)
        return r

    def _file_dialog(self, title: str, action, suffixes, initial: str, existing: bool = False) -> None:
        if self._dialog is not None:
            self._dialog.kill()
        self._dialog = UIFileDialog(self._dialog_rect(560, 460), self.manager, window_title=title,
                                    allowed_suffixes=suffixes, initial_file_path=initial,
                                    allow_existing_files_only=existing)
        self._dialog_action = action

    def _confirm(self, text: str, ok: str, action) -> None:
        if self._dialog is not None:
            self._dialog.kill()
        self._dialog = UIConfirmationDialog(self._dialog_rect(420, 220), text, self.manager,
                                            window_title="Please confirm", action_short_name=ok)
        self._dialog_action = action

    def _close_prompt(self) -> None:
        if self._prompt is not None:
            self._prompt.kill()
        self._prompt = None
        self._prompt_buttons = {}

    def _ask_unsaved(self, then: Callable[[], None]) -> None:
        self._close_prompt()
        win = UIWindow(self._dialog_rect(440, 180), self.manager, window_display_title="Unsaved changes")
        name = self.doc.state.name
        UILabel(pygame.Rect(16, 14, 400, 24), f"'{name}' has unsaved changes.", self.manager, container=win)
        UILabel(pygame.Rect(16, 38, 400, 24), "Save them first?", self.manager, container=win)
        m = self.manager

        def save_then() -> None:
            self._after_save = then
            self.save()

        def discard() -> None:
            self.doc.mark_saved()  # forget the changes
            then()

        self._prompt_buttons = {
            "save": (UIButton(pygame.Rect(16, 80, 120, 34), "Save", m, container=win, object_id="#primary"),
                     save_then),
            "discard": (UIButton(pygame.Rect(146, 80, 130, 34), "Don't save", m, container=win), discard),
            "cancel": (UIButton(pygame.Rect(286, 80, 120, 34), "Cancel", m, container=win), lambda: None),
        }
        self._prompt = win

    def _ask_scale(self, path: str) -> None:
        self._close_prompt()
        m = self.manager
        win = UIWindow(self._dialog_rect(440, 200), m, window_display_title="Import the paper's original CSV")
        UILabel(pygame.Rect(16, 10, 400, 24), Path(path).name, m, container=win)
        UILabel(pygame.Rect(16, 40, 250, 28), "scale (metres per original unit):", m, container=win)
        entry = UITextEntryLine(pygame.Rect(270, 40, 140, 28), m, container=win,
                                initial_text=f"{self.import_scale:g}")
        UILabel(pygame.Rect(16, 68, 400, 22), "1 keeps the paper's proportions (its car is 2 units long)", m,
                container=win)

        def ok() -> None:
            try:
                scale = float(entry.get_text())
            except ValueError:
                self.set_status(f"scale {entry.get_text()!r} is not a number", error=True)
                return
            self.import_scale = scale
            self.import_original_path(path, scale)

        self._prompt_buttons = {
            "entry": (entry, None),
            "ok": (UIButton(pygame.Rect(16, 100, 120, 34), "Import", m, container=win, object_id="#primary"), ok),
            "cancel": (UIButton(pygame.Rect(146, 100, 120, 34), "Cancel", m, container=win), lambda: None),
        }
        self._prompt = win

    # ------------------------------------------------------------------ test-drive
    def toggle_drive(self) -> None:
        if self.driving:
            self.stop_drive()
        else:
            self.start_drive()

    def start_drive(self) -> None:
        problems = self.doc.problems()
        if problems:
            self.set_status(f"fix the track first: {problems[0].message}", error=True)
            return
        self.stop_drive()
        self.clear_selection()
        self.drive_for = self.doc.state
        self.drive = TestDrive(self.doc.state.to_track(), self.driver_spec, self.drive_laps)
        self._drive_acc = 0.0
        if self.drive.done:
            self.set_status(self.drive.result.summary(), error=True)
        else:
            self.set_status(f"test-drive: {self.driver_spec}, {self.drive_laps} lap(s) — Space skips to the end, "
                            "Esc stops")

    def finish_drive(self) -> None:
        if self.drive is not None:
            while not self.drive.done:
                self.drive.step(200)
            self._drive_finished()

    def stop_drive(self) -> None:
        if self.drive is not None:
            self.drive.close()
        self.drive = None
        self.drive_for = None

    def _advance_drive(self, dt: float) -> None:
        if self.drive is None:
            return
        if self.drive_for is not self.doc.state:  # the track changed: the drive is stale
            self.stop_drive()
            return
        if self.drive.done:
            return
        self._drive_acc += dt * self.drive_speed
        n = int(self._drive_acc / 0.1)
        if n:
            self._drive_acc -= n * 0.1
            if self.drive.step(n):
                self._drive_finished()

    def _drive_finished(self) -> None:
        r = self.drive.result
        self.set_status(r.summary(), error=not r.finished)

    # ================================================================== drawing
    def _dense_centre(self) -> np.ndarray | None:
        s = self.doc.state
        if len(s.control_points) < 3 or s.build_error:
            return None
        key = id(s)
        if getattr(self, "_dense_key", None) != key:
            try:
                self._dense = geo.closed_spline(s.control_points, 0.2)
            except ValueError:
                self._dense = None
            self._dense_key = key
        return self._dense

    def draw(self) -> None:
        scr = self.screen
        scr.fill(PALETTE["background"])
        canvas = self.canvas_rect
        scr.set_clip(canvas)
        if self.grid:
            self._draw_grid(canvas)
        self._draw_track()
        self._draw_problems()
        self._draw_drive()
        if self.drag is not None and self.drag.kind == "box" and self.drag.moved:
            a = self.to_screen([self.drag.press_world])[0]
            r = pygame.Rect(min(a[0], self.mouse_px[0]), min(a[1], self.mouse_px[1]),
                            abs(self.mouse_px[0] - a[0]), abs(self.mouse_px[1] - a[1]))
            box = pygame.Surface(r.size, pygame.SRCALPHA)
            box.fill((*COLOURS["box"], 40))
            scr.blit(box, r.topleft)
            pygame.draw.rect(scr, COLOURS["box"], r, 1)
        self._draw_scale_bar(canvas)
        self._draw_hint(canvas)
        scr.set_clip(None)
        self._draw_chrome()
        self.manager.draw_ui(scr)
        if self.show_help:
            self._draw_help()

    def _draw_grid(self, canvas: pygame.Rect) -> None:
        scale = self.camera.scale
        step = max(_nice_length(14 / scale * 2), 0.1)
        while step * scale < 14:
            step *= 2
        major = step * 5
        lo = self.to_world((canvas.left, canvas.bottom))
        hi = self.to_world((canvas.right, canvas.top))
        for s, colour in ((step, PALETTE["grid"]), (major, COLOURS["grid_major"])):
            for x in np.arange(math.floor(lo[0] / s) * s, hi[0] + s, s):
                px = self.to_screen([(x, 0)])[0][0]
                pygame.draw.line(self.screen, colour, (px, canvas.top), (px, canvas.bottom))
            for y in np.arange(math.floor(lo[1] / s) * s, hi[1] + s, s):
                py = self.to_screen([(0, y)])[0][1]
                pygame.draw.line(self.screen, colour, (canvas.left, py), (canvas.right, py))
        o = self.to_screen([(0, 0)])[0]
        pygame.draw.line(self.screen, COLOURS["axis"], (o[0], canvas.top), (o[0], canvas.bottom))
        pygame.draw.line(self.screen, COLOURS["axis"], (canvas.left, o[1]), (canvas.right, o[1]))
        self._grid_step = step

    def _draw_track(self) -> None:
        scr = self.screen
        s = self.doc.state
        scale = self.camera.scale
        # Asphalt between the two boundaries (when both form loops).
        if len(s.left) >= 3 and len(s.right) >= 3:
            pl, pr = self.to_screen(s.left), self.to_screen(s.right)
            al, ar = abs(geo.signed_area(s.left)), abs(geo.signed_area(s.right))
            outer, inner = (pl, pr) if al >= ar else (pr, pl)
            surf = pygame.Surface(scr.get_size(), pygame.SRCALPHA)
            pygame.draw.polygon(surf, (*COLOURS["asphalt"], 170), outer.tolist())
            pygame.draw.polygon(surf, (0, 0, 0, 0), inner.tolist())
            scr.blit(surf, (0, 0))
        # Centre line.
        dense = self._dense_centre()
        if dense is not None:
            _dashed(scr, COLOURS["spline"], self.to_screen(dense), closed=True)
        elif len(s.control_points) >= 2:
            pygame.draw.aalines(scr, COLOURS["spline"], False, self.to_screen(s.control_points).tolist())
        # Boundaries and cones.
        r = max(3.0, CONE_RADIUS * scale)
        hover = self.hover
        for side in SIDES:
            pts = s.side(side)
            if not len(pts):
                continue
            colour = PALETTE[side]
            sp = self.to_screen(pts)
            if len(sp) >= 2:
                line = tuple(int(c * 0.55 + b * 0.45) for c, b in zip(colour, PALETTE["background"]))
                pygame.draw.aalines(scr, line, len(sp) >= 3, sp.tolist())
            dark = tuple(int(c * 0.45) for c in colour)
            for i, p in enumerate(sp):
                pygame.draw.circle(scr, dark, p, r + 1.5)
                pygame.draw.circle(scr, colour, p, r)
                if i in self.selection[side]:
                    pygame.draw.circle(scr, COLOURS["select"], p, r + 4, 2)
                elif hover == ("cone", side, i):
                    pygame.draw.circle(scr, COLOURS["select"], p, r + 3, 1)
            if len(sp) and scale > 9:  # mark each side's first cone and its driving order
                p0 = sp[0]
                pygame.draw.circle(scr, COLOURS["select"], p0, r + 1.5, 1)
        # Control points.
        font = self.fonts["small"]
        for i, p in enumerate(self.to_screen(s.control_points) if len(s.control_points) else []):
            rect = pygame.Rect(0, 0, 11, 11)
            rect.center = (int(p[0]), int(p[1]))
            selected = i == self.selected_control
            hovered = hover == ("control", i)
            fill = COLOURS["control_fill"] if (selected or hovered) else PALETTE["background"]
            pygame.draw.rect(scr, fill, rect)
            pygame.draw.rect(scr, COLOURS["control"], rect, 2 if selected else 1)
            if self.tool == "centre" or selected:
                label = font.render(str(i), True, COLOURS["muted"])
                scr.blit(label, (rect.right + 3, rect.top - 8))
        # Start line and direction.
        if s.cone_count or s.has_centre_line:
            self._draw_start(s)

    def _draw_start(self, s: EditorState) -> None:
        scr = self.screen
        h = np.array([math.cos(s.start_heading), math.sin(s.start_heading)])
        n = np.array([-h[1], h[0]])
        half = s.width / 2
        if len(s.left) and len(s.right):
            half = max(float(np.hypot(*(s.left - s.start_position).T).min()),
                       float(np.hypot(*(s.right - s.start_position).T).min()), 0.5)
        half = min(half, 10.0)
        a = s.start_position + n * half
        b = s.start_position - n * half
        pa, pb = self.to_screen([a, b])
        segments = 8
        for k in range(segments):
            p0 = pa + (pb - pa) * k / segments
            p1 = pa + (pb - pa) * (k + 1) / segments
            pygame.draw.line(scr, PALETTE["start"] if k % 2 == 0 else (20, 20, 24), p0, p1, 4)
        # Direction arrow.
        length = max(1.6, 34 / self.camera.scale)
        tip = s.start_position + h * length
        base, tipp = self.to_screen([s.start_position + h * 0.2, tip])
        pygame.draw.line(scr, COLOURS["ok"], base, tipp, 3)
        wing = 0.35 * length
        w1, w2 = self.to_screen([tip - h * wing + n * wing * 0.6, tip - h * wing - n * wing * 0.6])
        pygame.draw.polygon(scr, COLOURS["ok"], [tipp.tolist(), w1.tolist(), w2.tolist()])

    def _draw_problems(self) -> None:
        problems = self.doc.problems()
        s = self.doc.state
        if not problems or (not s.cone_count and not s.has_centre_line):  # an empty canvas: nothing to point at
            return
        scr = self.screen
        font, bold = self.fonts["small"], self.fonts["bold"]
        pulse = 0.5 + 0.5 * math.sin(self._time * 5)
        placed: list[pygame.Rect] = []
        canvas = self.canvas_rect
        for k, p in enumerate(problems):
            c = self.to_screen([p.point])[0]
            radius = 13 + 4 * pulse
            pygame.draw.circle(scr, COLOURS["problem"], c, radius, 3)
            pygame.draw.circle(scr, COLOURS["problem"], c, 3)
            if k >= 4:
                continue
            lines = wrap_text(p.message, font, 250)
            title = bold.render(_code_title(p.code), True, COLOURS["problem"])
            w = max([title.get_width()] + [font.size(t)[0] for t in lines]) + 16
            hgt = 8 + title.get_height() + len(lines) * 15 + 6
            box = pygame.Rect(int(c[0] + 22), int(c[1] - hgt / 2), w, hgt)
            if box.right > canvas.right - 4:
                box.right = int(c[0] - 22)
            box.clamp_ip(canvas.inflate(-8, -8))
            for other in placed:
                if box.colliderect(other):
                    box.top = other.bottom + 6
            placed.append(box)
            panel = pygame.Surface(box.size, pygame.SRCALPHA)
            panel.fill((25, 18, 20, 225))
            scr.blit(panel, box.topleft)
            pygame.draw.rect(scr, COLOURS["problem"], box, 1, border_radius=4)
            anchor = (box.left if box.left > c[0] else box.right, box.centery)
            pygame.draw.line(scr, COLOURS["problem"], (c[0], c[1]), anchor, 1)
            scr.blit(title, (box.left + 8, box.top + 5))
            for j, t in enumerate(lines):
                scr.blit(font.render(t, True, PALETTE["text"]), (box.left + 8, box.top + 8 + title.get_height() + j * 15))

    def _draw_drive(self) -> None:
        d = self.drive
        if d is None:
            return
        scr = self.screen
        if len(d.path) >= 2:
            pygame.draw.aalines(scr, COLOURS["trail"], False, self.to_screen(d.path).tolist())
        corners = d.car_corners()
        crashed = d.result.crash is not None
        if len(corners):
            pygame.draw.polygon(scr, PALETTE["crash"] if crashed else PALETTE["car"], self.to_screen(corners).tolist())
            x, y, h = d.pose
            a, b = self.to_screen([(x, y), (x + math.cos(h), y + math.sin(h))])
            pygame.draw.line(scr, PALETTE["text"], a, b, 2)
        if d.result.crash_point is not None:
            c = self.to_screen([d.result.crash_point])[0]
            for s in (-1, 1):
                pygame.draw.line(scr, PALETTE["crash"], (c[0] - 10, c[1] - 10 * s), (c[0] + 10, c[1] + 10 * s), 4)
            pygame.draw.circle(scr, PALETTE["crash"], c, 18, 2)
        # Banner.
        r = d.result
        if d.done:
            text = r.summary()
            colour = COLOURS["banner_ok"] if r.finished else COLOURS["banner_bad"]
            head = "LAPPED" if r.finished else ("CRASHED" if r.crash else ("TIMED OUT" if r.timed_out else "FAILED"))
        else:
            text = (f"{r.driver}: lap {min(r.laps + 1, r.laps_wanted)}/{r.laps_wanted}  "
                    f"{r.time:5.1f} s  {(r.progress % 1) * 100:3.0f}% of the lap   (Space: skip to the end, Esc: stop)")
            colour = (40, 48, 62)
            head = "DRIVING"
        canvas = self.canvas_rect
        big, font = self.fonts["big"], self.fonts["normal"]
        hs = big.render(head, True, (255, 255, 255))
        ts = font.render(text, True, (235, 235, 240))
        w = hs.get_width() + ts.get_width() + 40
        box = pygame.Rect(0, canvas.top + 10, min(w, canvas.width - 20), 40)
        box.centerx = canvas.centerx
        pygame.draw.rect(scr, colour, box, border_radius=6)
        scr.blit(hs, (box.left + 14, box.centery - hs.get_height() // 2))
        scr.blit(ts, (box.left + 26 + hs.get_width(), box.centery - ts.get_height() // 2))

    def _draw_scale_bar(self, canvas: pygame.Rect) -> None:
        scr = self.screen
        metres = _nice_length(140 / self.camera.scale)
        px = metres * self.camera.scale
        x0, y0 = canvas.left + 18, canvas.bottom - 22
        back = pygame.Surface((int(max(px, 2.0 * self.camera.scale + 30)) + 64, 34), pygame.SRCALPHA)
        back.fill((20, 22, 28, 170))
        scr.blit(back, (x0 - 8, y0 - 24))
        pygame.draw.line(scr, PALETTE["text"], (x0, y0), (x0 + px, y0), 3)
        for k in range(0, 6):
            x = x0 + px * k / 5
            pygame.draw.line(scr, PALETTE["text"], (x, y0 - (6 if k in (0, 5) else 3)), (x, y0), 1)
        label = self.fonts["small"].render(f"{_fmt_step(metres)} m", True, PALETTE["text"])
        scr.blit(label, (x0 + px + 8, y0 - 9))
        car = self.fonts["small"].render("car", True, COLOURS["muted"])
        scr.blit(car, (x0, y0 - 19))
        cw, ch = max(2, int(2.0 * self.camera.scale)), max(1, int(1.0 * self.camera.scale))
        pygame.draw.rect(scr, PALETTE["car"], (x0 + car.get_width() + 6, y0 - 12 - ch // 2, cw, ch))

    def _draw_hint(self, canvas: pygame.Rect) -> None:
        label, _key, tip = TOOLS[self.tool]
        font = self.fonts["small"]
        text = f"{label} — {tip}"
        surf = font.render(text, True, COLOURS["muted"])
        self.screen.blit(surf, (canvas.left + 12, canvas.top + 8 if self.drive is None else canvas.top + 56))

    def _draw_chrome(self) -> None:
        scr = self.screen
        w, h = self.size
        pygame.draw.rect(scr, COLOURS["toolbar"], (0, 0, w - PANEL_W, TOOLBAR_H))
        pygame.draw.line(scr, COLOURS["panel_line"], (0, TOOLBAR_H - 1), (w - PANEL_W, TOOLBAR_H - 1))
        # Status bar.
        bar = pygame.Rect(0, h - STATUS_H, w - PANEL_W, STATUS_H)
        pygame.draw.rect(scr, COLOURS["toolbar"], bar)
        pygame.draw.line(scr, COLOURS["panel_line"], bar.topleft, bar.topright)
        font = self.fonts["small"]
        world = self.to_world(self.mouse_px)
        right = (f"x {world[0]:7.2f} m  y {world[1]:7.2f} m   |   {self.camera.scale:.1f} px/m   |   "
                 f"snap {'on ' + _fmt_step(self.snap_step) + ' m' if self.snap else 'off'}")
        rs = font.render(right, True, COLOURS["muted"])
        scr.blit(rs, (bar.right - rs.get_width() - 10, bar.top + 5))
        status = self.status
        while font.size(status)[0] > bar.width - rs.get_width() - 40 and len(status) > 10:
            status = status[:-4] + "…"
        colour = COLOURS["problem"] if self.status_error else PALETTE["text"]
        scr.blit(font.render(status, True, colour), (bar.left + 10, bar.top + 5))
        # Panel.
        panel = pygame.Rect(w - PANEL_W, 0, PANEL_W, h)
        pygame.draw.rect(scr, COLOURS["panel"], panel)
        pygame.draw.line(scr, COLOURS["panel_line"], panel.topleft, panel.bottomleft)
        px = panel.left + 14
        title = self.fonts["title"].render("Track editor", True, PALETTE["text"])
        scr.blit(title, (px, self._panel_title_y))
        where = Path(self.doc.path).name if self.doc.path else "not saved yet"
        sub = font.render(where + (" — modified" if self.doc.dirty else ""), True, COLOURS["muted"])
        scr.blit(sub, (panel.right - 14 - sub.get_width(), self._panel_title_y + 4))
        headings = {"tools": "TOOLS", "centre": "CENTRE LINE TO CONES", "view": "VIEW & EDIT",
                    "drive": "TEST-DRIVE", "validation": "VALIDATION"}
        for key, y in self._heading_y.items():
            hs = font.render(headings[key], True, (120, 160, 230))
            scr.blit(hs, (px, y + 2))
            pygame.draw.line(scr, COLOURS["panel_line"], (px + hs.get_width() + 8, y + 10), (panel.right - 14, y + 10))
        self._draw_validation(pygame.Rect(px, self._validation_top, PANEL_W - 28, h - self._validation_top - 10))

    def _draw_validation(self, area: pygame.Rect) -> None:
        scr = self.screen
        font, bold = self.fonts["small"], self.fonts["bold"]
        s = self.doc.state
        problems = self.doc.problems()
        y = area.top
        self._problem_rects = []
        if not s.cone_count and not s.has_centre_line:
            for line in wrap_text("No cones yet. Click on the canvas with the centre-line tool (C) to draw a loop, "
                              "or Generate a random track to start from.", font, area.width):
                scr.blit(font.render(line, True, COLOURS["muted"]), (area.left, y))
                y += 16
            return
        if not problems:
            _tick(scr, (area.left + 2, y + 4), COLOURS["ok"])
            scr.blit(bold.render("Valid track", True, COLOURS["ok"]), (area.left + 20, y))
            y += 22
            try:
                summ = s.to_track().summary()
                facts = [("length", f"{summ['length_m']:.1f} m"),
                         ("cones", f"{summ['cones_left']} left, {summ['cones_right']} right"),
                         ("width", f"{summ['width_mean_m']:.2f} m (min {summ['width_min_m']:.2f})"),
                         ("tightest turn", f"radius {summ['min_turn_radius_m']:.1f} m"),
                         ("direction", summ["direction"])]
            except (ValueError, IndexError):
                facts = []
            for k, v in facts:
                scr.blit(font.render(k, True, COLOURS["muted"]), (area.left, y))
                scr.blit(font.render(v, True, PALETTE["text"]), (area.left + 92, y))
                y += 17
            if self.drive is not None and self.drive.done:
                y += 6
                for line in wrap_text(self.drive.result.summary(), font, area.width):
                    colour = COLOURS["ok"] if self.drive.result.finished else COLOURS["problem"]
                    scr.blit(font.render(line, True, colour), (area.left, y))
                    y += 16
            return
        n = len(problems)
        _cross(scr, (area.left + 2, y + 4), COLOURS["problem"])
        scr.blit(bold.render(f"{n} problem{'s' if n != 1 else ''}: click one to see it", True, COLOURS["problem"]),
                 (area.left + 20, y))
        y += 22
        for p in problems:
            if y > area.bottom - 30:
                scr.blit(font.render("… and more", True, COLOURS["muted"]), (area.left, y))
                break
            top = y
            scr.blit(font.render(f"{_code_title(p.code)} — {p.location}", True, COLOURS["problem"]), (area.left, y))
            y += 16
            for line in wrap_text(p.message, font, area.width - 8):
                scr.blit(font.render(line, True, PALETTE["text"]), (area.left + 8, y))
                y += 15
            self._problem_rects.append((pygame.Rect(area.left, top, area.width, y - top), p.point))
            y += 6

    def _draw_help(self) -> None:
        scr = self.screen
        w, h = self.size
        shade = pygame.Surface((w, h), pygame.SRCALPHA)
        shade.fill((10, 12, 16, 238))
        scr.blit(shade, (0, 0))
        big, bold, font = self.fonts["big"], self.fonts["bold"], self.fonts["normal"]
        scr.blit(big.render("Track editor — keys and mouse", True, (255, 255, 255)), (40, 26))
        scr.blit(font.render("F1, H or Esc closes this help", True, COLOURS["muted"]), (40, 54))
        col_w = (w - 80) // 3
        x, y = 40, 90
        columns = [HELP[0:2], HELP[2:4], HELP[4:6]]
        for c, groups in enumerate(columns):
            x, y = 40 + c * col_w, 90
            for title, rows in groups:
                scr.blit(bold.render(title, True, (120, 160, 230)), (x, y))
                y += 24
                for key, what in rows:
                    scr.blit(bold.render(key, True, PALETTE["right"]), (x, y))
                    lines = wrap_text(what, font, col_w - 200)
                    for j, line in enumerate(lines):
                        scr.blit(font.render(line, True, PALETTE["text"]), (x + 182, y + j * 18))
                    y += 18 * max(1, len(lines)) + 4
                y += 14
        foot = ("Cones follow the centre line: moving a control point or a slider rebuilds them. Validation is live: "
                "each problem is ringed in red on the canvas with its reason beside it.")
        for j, line in enumerate(wrap_text(foot, font, w - 80)):
            scr.blit(font.render(line, True, COLOURS["muted"]), (40, h - 60 + j * 18))

    # ================================================================== screenshot
    def screenshot(self, path: str) -> None:
        self.draw()
        pygame.image.save(self.screen, path)


def _fmt_step(v: float) -> str:
    return f"{v:g}"


def _code_title(code: str) -> str:
    return {
        "too_few_cones": "Too few cones", "not_closed": "Side not closed", "too_sparse": "Gap too large",
        "crossing": "Boundaries cross", "too_narrow": "Too narrow", "wrong_order": "Wrong cone order",
        "wrong_side": "Sides swapped", "centre_line": "Centre line", "degenerate": "Cannot check",
    }.get(code, code.replace("_", " ").capitalize())


def _tick(surface, at, colour) -> None:
    x, y = at
    pygame.draw.lines(surface, colour, False, [(x, y + 6), (x + 5, y + 11), (x + 14, y + 1)], 3)


def _cross(surface, at, colour) -> None:
    x, y = at
    pygame.draw.line(surface, colour, (x + 1, y + 1), (x + 12, y + 12), 3)
    pygame.draw.line(surface, colour, (x + 12, y + 1), (x + 1, y + 12), 3)


def _dashed(surface, colour, pts: np.ndarray, closed: bool = True, dash: int = 2) -> None:
    """A dashed polyline: every other ``dash`` segments drawn."""
    n = len(pts)
    count = n if closed else n - 1
    for i in range(count):
        if (i // dash) % 2 == 0:
            pygame.draw.aaline(surface, colour, pts[i], pts[(i + 1) % n])


def run(path: str | None = None, size: tuple[int, int] = (1360, 860), screenshot: str | None = None,
        driver: str = DEFAULT_DRIVER) -> int:
    """Open the editor window and run it until the user quits."""
    app = EditorApp(path, size=size, driver=driver)
    clock = pygame.time.Clock()
    if screenshot:
        for _ in range(3):
            app.step(1 / 60)
        app.screenshot(screenshot)
        pygame.quit()
        return 0
    while app.running:
        app.step(clock.tick(60) / 1000.0)
        pygame.display.flip()
    pygame.quit()
    return 0


__all__ = ["EditorApp", "run"]
