"""The track editor window: wiring, the frame loop and where each event goes.

Where things are:

=============================  =================================================
what                           where
=============================  =================================================
a mouse press, drag, release   :mod:`track_editor.tools` (one class per tool and
                               per gesture)
every key and what it does     :mod:`track_editor.keys` (the keymap; also the
                               help screen and docs/editor.md's table)
edit / view commands           :mod:`track_editor.edit`
file commands, Watch in app    :mod:`track_editor.fileops`
the canvas (camera, drawing)   :mod:`track_editor.canvas`
problem callouts, plain words  :mod:`track_editor.callouts`
the side panel and toolbar     :mod:`track_editor.panel`
dialogs                        :mod:`track_editor.dialogs`
the test-drive and overlays    :mod:`track_editor.drive_view`
the model (no pygame)          :mod:`track_editor.document`, ``files``, ``drive``
=============================  =================================================

:meth:`EditorApp.step` handles one frame (events, update, draw), so a test can
post events and step the editor under ``SDL_VIDEODRIVER=dummy``.
"""

from __future__ import annotations

import pygame
import pygame_gui

from coil_lab.app.app import UI_STEPS, auto_scale
from coil_lab.env import EnvConfig
from coil_lab.ui import editor_claims, settings, text
from coil_lab.ui.palette import COLOURS
from coil_lab.ui.theme import gui_theme
from track_editor.callouts import Callouts
from track_editor.canvas import Canvas
from track_editor.dialogs import Dialogs
from track_editor.document import LEFT, RIGHT, Document
from track_editor.drive import DEFAULT_DRIVER
from track_editor.drive_view import DriveView
from track_editor.edit import EditCommands
from track_editor.fileops import FileCommands
from track_editor.help import draw_help
from track_editor.keys import build_keymap, reaches_keymap_while_typing
from track_editor.panel import PANEL_W, STATUS_H, TOOLBAR_H, SidePanel
from track_editor.tools import Pan, make_tools

HELP_KEYS = (pygame.K_ESCAPE, pygame.K_F1, pygame.K_h, pygame.K_QUESTION, pygame.K_SLASH)


def editor_scale(size, factor: float | None = None) -> int:
    """The editor's UI scale for a window of ``size``: a whole number (each pixel shown n × n, crisp), from the
    app's automatic size times ``factor`` (None: the app's saved setting, so one Ctrl +/- serves both), and
    never so large that the editor would have less than 1024 × 640 pixels to draw in."""
    if factor is None:
        try:
            factor = float(settings.load("app").get("ui_scale", 1.0))
        except (TypeError, ValueError):
            factor = 1.0
    n = int(auto_scale(size) * factor + 1e-6)
    return max(1, min(n, size[0] // 1024, size[1] // 640))


def editor_theme() -> dict:
    """The shared widget theme in the editor's accent (the left-cone blue), with its two extra styles."""
    theme = gui_theme(text.get_scale(), accent=COLOURS["left"])
    theme["#value"] = {"colours": {"normal_text": "#ffffff"}, "misc": {"text_horiz_alignment": "right"}}
    theme["#primary"] = {"font": {"name": "noto_sans", "size": "14", "bold": "1"}}
    return theme


DEFAULT_SIZE = (1360, 860)  # the window where the screen's size is not known
SCREEN_SHARE = 0.85  # the window takes this much of the screen's width and height (room for its panels)
MIN_SIZE = (900, 600)  # the smallest window the editor lays out well (a smaller screen gets what it has)


def fitting_size(desktop=None) -> tuple[int, int]:
    """A window for the screen the editor opens on: 85 % of its width and height (1632×918 on a 1080p
    screen, 3264×1836 on a 4K one, drawn ×2), at least 900×600 where the screen has room for it (900×552 on
    a 1024×600 netbook)."""
    if desktop is None:
        sizes = pygame.display.get_desktop_sizes() if pygame.display.get_init() else []
        desktop = sizes[0] if sizes and min(sizes[0]) > 0 else DEFAULT_SIZE
    dw, dh = int(desktop[0]), int(desktop[1])
    w = max(min(MIN_SIZE[0], int(dw * 0.96)), int(dw * SCREEN_SHARE))  # a small screen: as much as it can hold
    h = max(min(MIN_SIZE[1], int(dh * 0.92)), int(dh * SCREEN_SHARE))
    return w, h


class EditorApp(EditCommands, FileCommands):
    """The editor: a window, a document, the tools, the canvas, the panel and the dialogs."""

    def __init__(self, path: str | None = None, size: tuple[int, int] | None = None,
                 document: Document | None = None, driver: str = DEFAULT_DRIVER, laps: int = 1,
                 ui_scale: float | None = None, fullscreen: bool = False) -> None:
        pygame.display.init()
        pygame.font.init()
        pygame.display.set_caption("COIL Lab — track editor")
        self.ui_factor = ui_scale  # None: the app's saved setting (one settings file for both)
        text.set_scale(1.0)  # the editor draws in its own pixels; the whole-number enlargement does the rest
        self.windowed_size = tuple(size) if size is not None else fitting_size()  # None: fit the screen
        self.fullscreen = False
        self._open_window(self.windowed_size)
        self.manager = pygame_gui.UIManager(self.size, editor_theme())
        self.manager.mouse_pos_scale_factor = [1.0 / self.ui, 1.0 / self.ui]
        self.world = EnvConfig()  # the default world: its car and cone sizes are what the editor draws
        self.doc = document or Document()
        self.tools = make_tools()
        self.tool = self.tools["centre"]
        self.canvas = Canvas(self.canvas_rect)
        self.testdrive = DriveView()
        self.callouts = Callouts()
        self.dialogs = Dialogs(self.manager, self.size)
        self.keymap = build_keymap(self)
        self.panel = SidePanel(self.manager, self.keymap)
        self.show_help = False
        self.running = True
        self.status, self.status_error = "Click on the canvas to draw a centre line, or open a track (Ctrl-O). F1: help.", False
        self.selection: dict[str, set[int]] = {LEFT: set(), RIGHT: set()}
        self.selected_control: int | None = None
        self.hover: tuple | None = None
        self.mouse_px = (0, 0)
        self.gesture = None  # the press-drag-release in progress (track_editor.tools)
        self._gestures = 0
        self.driver_spec = driver
        self.drive_laps = laps
        self.seed = 1
        self.import_scale = 1.0
        self._time = 0.0
        self.panel.build(self.size, self)
        if fullscreen:
            self.toggle_fullscreen()
        if path is not None:
            self.open_path(path)
        elif self.doc.state.cone_count:
            self.fit_view()

    # ------------------------------------------------------------------ layout
    @property
    def canvas_rect(self) -> pygame.Rect:
        w, h = self.size
        return pygame.Rect(0, TOOLBAR_H, w - PANEL_W, h - TOOLBAR_H - STATUS_H)

    @property
    def cone_radius(self) -> float:
        return float(self.world.sim.cone_radius)

    def _open_window(self, size, fullscreen: bool = False) -> None:
        """The window at ``size`` (full screen: the screen's size); the editor draws at ``size / ui`` and each
        pixel is shown ``ui`` × ``ui``."""
        self.window = pygame.display.set_mode((0, 0) if fullscreen else size,
                                              pygame.FULLSCREEN if fullscreen else pygame.RESIZABLE)
        size = self.window.get_size()
        self.ui = editor_scale(size, self.ui_factor)
        self.size = (size[0] // self.ui, size[1] // self.ui)
        self.screen = self.window if self.ui == 1 else pygame.Surface(self.size).convert()

    def ui_step(self, times: float) -> None:
        """Ctrl + / Ctrl −: the shared UI-scale setting times ``times`` (saved: the app uses it too), and the
        editor laid out again at the whole-number scale it now gives."""
        current = self.ui_factor if self.ui_factor is not None else float(settings.load("app").get("ui_scale", 1.0))
        factor = min(UI_STEPS, key=lambda s: abs(s - current * times))
        settings.save("app", {"ui_scale": factor})
        self.ui_factor = factor
        before = self.ui
        self.resize(self.window.get_size())
        note = "" if self.ui != before else " (this window keeps its size: a whole-number enlargement needs room)"
        self.set_status(f"text size ×{factor:g}, shown ×{self.ui} here{note}; the app uses it too")

    def toggle_fullscreen(self) -> None:
        """F11: full screen at the screen's size, or back to the window it was."""
        if not self.fullscreen:
            self.windowed_size = self.window.get_size()
        self.fullscreen = not self.fullscreen
        self._relayout(self.windowed_size, self.fullscreen)
        w, h = self.window.get_size()
        self.set_status(f"full screen {w}×{h}, shown ×{self.ui} (F11: back to the window)" if self.fullscreen
                        else f"window {w}×{h} (F11: full screen)")

    def resize(self, size: tuple[int, int]) -> None:
        if self.fullscreen:  # full screen keeps the screen's size
            return
        sizes = pygame.display.get_desktop_sizes() if pygame.display.get_init() else []
        screen = sizes[0] if sizes and min(sizes[0]) > 0 else MIN_SIZE
        floor = (min(MIN_SIZE[0], screen[0]), min(MIN_SIZE[1], screen[1]))
        self.windowed_size = (max(floor[0], size[0]), max(floor[1], size[1]))
        self._relayout(self.windowed_size)

    def _relayout(self, size, fullscreen: bool = False) -> None:
        self._open_window(size, fullscreen)
        size = self.size
        self.manager.set_window_resolution(size)
        self.manager.mouse_pos_scale_factor = [1.0 / self.ui, 1.0 / self.ui]
        self.manager.clear_and_reset()
        self.dialogs.forget()
        self.dialogs.size = size
        self.canvas.set_rect(self.canvas_rect)
        self.panel.build(size, self)

    # ------------------------------------------------------------------ small helpers
    def to_screen(self, pts):
        return self.canvas.to_screen(pts)

    def to_world(self, px):
        return self.canvas.to_world(px)

    def next_gesture(self) -> int:
        self._gestures += 1
        return self._gestures

    def set_status(self, message: str, error: bool = False) -> None:
        self.status, self.status_error = message, error

    # ------------------------------------------------------------------ one frame
    def step(self, dt: float = 1 / 60) -> None:
        """Handle queued events, advance a test-drive, draw: one frame."""
        self._time += dt
        for event in pygame.event.get():
            self.handle_event(event)
        if self.testdrive.advance(dt, self.doc.state):
            self.drive_finished()
        if self.app_process is not None and self.app_process.poll() is not None:
            self.app_process = None  # the app was closed: reap it
        self.prune_selection()
        self._claim_file()
        self.panel.sync(self)
        pygame.display.set_caption(f"COIL Lab — track editor — {self.doc.state.name}{' *' if self.doc.dirty else ''}")
        self.manager.update(dt)
        self.draw()
        self.present()

    def _claim_file(self) -> None:
        """Hold the claim on the file being edited (coil_lab.ui.editor_claims), and only on it."""
        path = self.doc.path
        if path != getattr(self, "_claimed", None):
            editor_claims.release(getattr(self, "_claimed", None))
            self._claimed = path if path is not None and editor_claims.claim(path) else None

    def release_claims(self) -> None:
        editor_claims.release(getattr(self, "_claimed", None))
        self._claimed = None

    def handle_event(self, event: pygame.event.Event) -> None:
        if event.type == pygame.QUIT:
            self.request_quit()
            return
        if event.type == pygame.VIDEORESIZE:
            self.resize(event.size)
            return
        window_event, event = event, self._logical(event)
        if event.type in (pygame.MOUSEMOTION, pygame.MOUSEBUTTONDOWN, pygame.MOUSEBUTTONUP):
            self.mouse_px = event.pos
        if self.show_help and event.type in (pygame.KEYDOWN, pygame.MOUSEBUTTONDOWN):
            if event.type == pygame.MOUSEBUTTONDOWN or event.key in HELP_KEYS:
                self.show_help = False
            return
        consumed = self.manager.process_events(window_event)  # the widgets scale window positions themselves
        if self.dialogs.handle(event) or self._widget_event(event):
            return
        if event.type == pygame.KEYDOWN:
            self._key(event)
        elif event.type in (pygame.MOUSEBUTTONDOWN, pygame.MOUSEBUTTONUP, pygame.MOUSEMOTION, pygame.MOUSEWHEEL):
            self._mouse(event, consumed)

    def _logical(self, event):
        """A mouse event in the editor's own pixels (the window's divided by the UI scale)."""
        if self.ui == 1 or not hasattr(event, "pos"):
            return event
        attrs = dict(event.dict)
        attrs["pos"] = (event.pos[0] // self.ui, event.pos[1] // self.ui)
        if "rel" in attrs:
            attrs["rel"] = (event.rel[0] / self.ui, event.rel[1] / self.ui)
        return pygame.event.Event(event.type, attrs)

    def present(self) -> None:
        """Show the drawn frame in the window (enlarged ``ui`` times, pixel for pixel, when the scale is above 1)."""
        if self.ui > 1:
            pygame.transform.scale(self.screen, self.window.get_size(), self.window)

    def _key(self, event) -> None:
        if self.dialogs.modal:
            return
        entry = self.panel.focused_entry()
        if entry is not None:  # typing: only shortcuts get through, and the field's text is committed first
            if not reaches_keymap_while_typing(event):
                return
            self._commit_entry(entry)
            if event.key == pygame.K_ESCAPE:
                entry.unfocus()
                return
        self.keymap.dispatch(event)

    def _commit_entry(self, entry) -> None:
        w = self.panel.widgets
        if entry is w["name"]:
            self.doc.set_name(entry.get_text())
            self.doc.end_gesture()
        elif entry is w["driver"]:
            self.driver_spec = entry.get_text().strip() or DEFAULT_DRIVER

    def _mouse(self, event, consumed: bool) -> None:
        canvas = self.canvas.rect
        if event.type == pygame.MOUSEWHEEL:
            if canvas.collidepoint(self.mouse_px) and not self.dialogs.modal and not consumed:
                self.zoom(1.15 ** event.y, self.mouse_px)
            return
        pos = event.pos
        world = self.canvas.to_world(pos)
        if self.gesture is not None:  # a drag in progress gets every motion and its release
            if event.type == pygame.MOUSEMOTION:
                self.gesture.motion(pos, world)
            elif event.type == pygame.MOUSEBUTTONUP:
                gesture, self.gesture = self.gesture, None
                gesture.release(pos, world, event.button)
            return
        if event.type == pygame.MOUSEBUTTONUP:
            self.doc.end_gesture()
        if consumed or self.dialogs.modal:
            return
        if event.type == pygame.MOUSEMOTION:
            self.hover = self.tool.hit(self, world) if canvas.collidepoint(pos) else None
        elif event.type == pygame.MOUSEBUTTONDOWN and event.button == 1 and self._click_problem(pos):
            return
        elif event.type == pygame.MOUSEBUTTONDOWN and canvas.collidepoint(pos) and event.button in (1, 2, 3):
            if event.button in (2, 3):
                self.gesture = Pan(self, pos, world, event.button)
            elif self.driving:
                self.set_status("a test-drive is running: Esc stops it, Space skips to the end")
            else:
                shift = bool(pygame.key.get_mods() & pygame.KMOD_SHIFT) or getattr(event, "shift", False)
                self.gesture = self.tool.press(self, pos, world, shift)

    def _click_problem(self, pos) -> bool:
        """A click on a callout opens or closes its details; on the panel's list it also centres the view."""
        if self.callouts.click(pos) is not None:
            return True
        problem = self.panel.problem_at(pos)
        if problem is None:
            return False
        self.canvas.look_at(problem.point)
        self.callouts.toggle(problem)
        return True

    def _widget_event(self, event) -> bool:
        """The panel's and toolbar's widgets: True when ``event`` was one of theirs."""
        t, w = event.type, self.panel.widgets
        el = getattr(event, "ui_element", None)
        if t == pygame_gui.UI_BUTTON_PRESSED and el in self.panel.actions:
            self.keymap.run(self.panel.actions[el])
            return True
        if t == pygame_gui.UI_HORIZONTAL_SLIDER_MOVED and el in (w["width"], w["spacing"]):
            value = round(float(event.value) / 0.05) * 0.05
            (self.doc.set_width if el is w["width"] else self.doc.set_spacing)(value)
            return True
        if t == pygame_gui.UI_DROP_DOWN_MENU_CHANGED and el is w["snap_step"]:
            self.set_snap_step(event.text)
            return True
        if t == pygame_gui.UI_DROP_DOWN_MENU_CHANGED and el is w["laps"]:
            self.drive_laps = int(event.text.split()[0])
            return True
        if t in (pygame_gui.UI_TEXT_ENTRY_CHANGED, pygame_gui.UI_TEXT_ENTRY_FINISHED):
            if el is w["name"] or el is w["driver"]:
                self._commit_entry(el)
                return True
            if el is w["seed"]:
                self.seed = int(event.text) if event.text.strip().isdigit() else self.seed
                if t == pygame_gui.UI_TEXT_ENTRY_FINISHED:
                    self.generate()
                return True
        return False

    # ------------------------------------------------------------------ drawing
    def draw(self) -> None:
        scr = self.screen
        scr.fill(COLOURS["background"])
        canvas = self.canvas
        surf = canvas.surface(scr)
        canvas.draw(surf, self)
        overlays = self.testdrive.draw(surf, canvas.camera)
        scr.set_clip(canvas.rect)
        s = self.doc.state
        if s.cone_count or s.has_centre_line:  # an empty canvas: nothing to point at
            shown = self.doc.problems() + self.doc.warnings()  # a valid track's warnings (amber) after no errors
            self.callouts.draw(scr, canvas.rect, shown, canvas.to_screen, self._time)
        else:
            self.callouts.boxes = []
        if self.gesture is not None:
            self.gesture.draw(scr)
        canvas.draw_scale_bar(surf, self.world.sim.car)
        self._draw_hint_and_banner(scr, overlays)
        scr.set_clip(None)
        self.panel.draw(scr, self)
        self.manager.draw_ui(scr)
        if self.show_help:
            draw_help(scr, self.keymap)

    def _draw_hint_and_banner(self, scr, overlays: bool) -> None:
        canvas = self.canvas.rect
        banner = self.testdrive.banner()
        y = canvas.top + 8
        if banner is not None:
            head, message, colour = banner
            hs = text.render(head, 20, (255, 255, 255), bold=True)
            ts = text.render(message, 14, (235, 235, 240))
            box = pygame.Rect(0, canvas.top + 10, min(hs.get_width() + ts.get_width() + 40, canvas.width - 20), 40)
            box.centerx = canvas.centerx
            pygame.draw.rect(scr, colour, box, border_radius=6)
            scr.blit(hs, (box.left + 14, box.centery - hs.get_height() // 2))
            scr.blit(ts, (box.left + 26 + hs.get_width(), box.centery - ts.get_height() // 2))
            y = box.bottom + 6
        hint = f"{self.tool.label} — {self.tool.tip}"
        if self.driving and overlays:
            hint = ("What the driver sees: the wedge is its field of view, bright cones are detected, dotted lines "
                    "its boundary estimates, the green cross the guide's target")
        while text.width(hint, 12) > canvas.width - 24 and len(hint) > 12:
            hint = hint[:-4] + "…"
        text.blit(scr, hint, (canvas.left + 12, y), 12, COLOURS["muted"])

    def screenshot(self, path: str) -> None:
        self.draw()
        self.present()
        pygame.image.save(self.window, path)


def run(path: str | None = None, size: tuple[int, int] | None = None, screenshot: str | None = None,
        driver: str = DEFAULT_DRIVER, ui_scale: float | None = None, fullscreen: bool = False) -> int:
    """Open the editor window (``size`` None: fitting the screen) and run it until the user quits."""
    if size is None and screenshot:
        size = DEFAULT_SIZE  # no screen to fit: a screenshot's size does not depend on the machine
    app = EditorApp(path, size=size, driver=driver, ui_scale=ui_scale, fullscreen=fullscreen)
    clock = pygame.time.Clock()
    if screenshot:
        for _ in range(3):
            app.step(1 / 60)
        app.screenshot(screenshot)
        pygame.display.quit()  # (fonts stay: the shared text layer caches them)
        return 0
    try:
        while app.running:
            app.step(clock.tick(60) / 1000.0)
            pygame.display.flip()
    finally:
        app.release_claims()
    pygame.display.quit()
    return 0


__all__ = ["EditorApp", "run"]
