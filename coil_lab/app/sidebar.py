"""The sidebar: pygame_gui widgets for mode, driver, track, simulation, overlays, camera and recording.

Widgets only report what the user asked for, as ``(action, value)`` pairs
the :class:`~coil_lab.app.app.App` carries out (the same actions as the keys,
:mod:`coil_lab.app.commands`); the app's state is the truth and
:meth:`Sidebar.sync` makes the widgets show it. The sidebar is rebuilt from
that state when the window or the UI scale changes; its width and rows
follow the UI scale, and when they are taller than the window the mouse
wheel over the sidebar scrolls them (a bar at its right edge shows where).
"""

from __future__ import annotations

import pygame
import pygame_gui
from pygame_gui.elements import UIButton, UICheckBox, UIDropDownMenu, UILabel, UITextBox

from coil_lab.app.clock import TIME_WARPS, warp_label
from coil_lab.app.driver_choices import MENU, menu_label
from coil_lab.app.overlays import LAYERS
from coil_lab.tracks import track_names, track_sets, tracks_dir
from coil_lab.tracks.library import PROJECT_ROOT
from coil_lab.ui import text
from coil_lab.ui.dialogs import open_file_dialog

WIDTH = 286
MODES = [("Watch", "watch"), ("Drive", "drive"), ("Compare", "compare")]
MODE_TIPS = {"watch": "watch a driver; steer to take over", "drive": "drive the track yourself",
             "compare": "several drivers at once, as ghost cars"}


def track_menu() -> list[tuple[str, str]]:
    """Shipped tracks by set, then the user's own tracks (labelled so), then a random one and a file."""
    sets = track_sets()
    shipped = {n: k for k, names in sets.items() for n in names}
    out = []
    for name in track_names():
        out.append((f"{name}  ({shipped[name]})" if name in shipped else f"{name}  (your track)", f"track:{name}"))
    return out + [("Random new track", "track:@random"), ("Open file…", "track:@file")]


class Sidebar:
    def __init__(self, manager: pygame_gui.UIManager) -> None:
        self.manager = manager
        self.rect = pygame.Rect(0, 0, self.width, 720)
        self.visible = True
        self.elements: list = []
        self._by_id: dict = {}
        self.log_box: UITextBox | None = None
        self._log_text = None
        self.file_dialog = None
        self._file_purpose = None
        self.scroll = 0  # pixels the widgets are scrolled up (the mouse wheel over the sidebar)
        self.content_h = 0
        self.max_scroll = 0

    @property
    def width(self) -> int:
        return text.px(WIDTH)

    # ------------------------------------------------------------------ building
    def build(self, screen_size, state: dict) -> None:
        """(Re)create every widget for a window of ``screen_size``, showing ``state``."""
        self.clear()
        if not self.visible:
            return
        w, h = screen_size
        self.rect = pygame.Rect(w - self.width, 0, self.width, h)
        self._x0, self._inner = self.rect.left + text.px(12), self.width - 2 * text.px(12)
        self._y = text.px(8) - self.scroll
        self._rowh = text.px(28)
        self._add(UILabel(self._r(0, text.px(34)), "COIL Lab", self.manager, object_id="@title"))
        self._y += text.px(32)
        self._mode_row(state)
        self._driver_row(state)
        self._track_row(state)
        self._sim_rows()
        self._layer_rows(state)
        self._record_rows()
        log_h = max(h - self._y - text.px(8), text.px(140))  # what does not fit scrolls (the wheel)
        self.log_box = self._add(UITextBox("", pygame.Rect(self._x0, self._y, self._inner, log_h), self.manager),
                                 "log")
        self._log_text = None
        self.content_h = self._y + self.scroll + log_h + text.px(8)
        self.max_scroll = max(0, self.content_h - h)
        if self.scroll > self.max_scroll:  # a bigger window or a smaller scale: less to scroll
            self.scroll = self.max_scroll
            self.build(screen_size, state)
            return
        self.sync(state)

    def scroll_by(self, pixels: int) -> bool:
        """Scroll the widgets by ``pixels`` (positive: down the list); True when the position changed."""
        new = max(0, min(self.max_scroll, self.scroll + int(pixels)))
        changed, self.scroll = new != self.scroll, new
        return changed

    def draw_scrollbar(self, surf: pygame.Surface) -> None:
        """A thin bar at the sidebar's right edge when its widgets are taller than the window."""
        if self.max_scroll <= 0:
            return
        h = self.rect.height
        bar_h = max(text.px(30), h * h // self.content_h)
        y = (h - bar_h) * self.scroll // self.max_scroll
        pygame.draw.rect(surf, (110, 118, 136), (self.rect.right - text.px(6), y, text.px(4), bar_h),
                         border_radius=text.px(2))

    def _r(self, x, h, w=None) -> pygame.Rect:
        return pygame.Rect(self._x0 + x, self._y, self._inner - x if w is None else w, h)

    def _add(self, el, key=None):
        self.elements.append(el)
        if key is not None:
            self._by_id[key] = el
        return el

    def _heading(self, label: str) -> None:
        self._add(UILabel(self._r(-4, text.px(20)), label.upper(), self.manager, object_id="@heading"))
        self._y += text.px(20)

    def _buttons(self, items, h=None) -> None:
        """A row of equal buttons: (label, key, tooltip)."""
        h = h or self._rowh
        gap = text.px(4)
        bw = (self._inner - gap * (len(items) - 1)) // len(items)
        for i, (label, key, tip) in enumerate(items):
            self._add(UIButton(self._r(i * (bw + gap), h, bw), label, self.manager, tool_tip_text=tip), key)
        self._y += h + text.px(5)

    def _mode_row(self, state) -> None:
        self._heading("Mode")
        self._buttons([(label, f"mode:{mode}", MODE_TIPS[mode]) for label, mode in MODES])

    def _driver_row(self, state) -> None:
        m = self.manager
        if state["mode"] == "compare":
            self._heading("Cars")
            options = [("Add a car…", "add:@none")] + [(menu_label(s), f"add:{s}") for s in MENU if s != "human"]
            bw = text.px(86)
            self._add(UIDropDownMenu(options, options[0], self._r(0, self._rowh, self._inner - bw - text.px(4)), m,
                                     expansion_height_limit=text.px(260)), "add")
            self._add(UIButton(self._r(self._inner - bw, self._rowh, bw), "Remove", m,
                               tool_tip_text="remove the focused car (Tab picks it)"), "remove")
        else:
            self._heading("Driver")
            options = [(menu_label(s), f"driver:{s}") for s in MENU] + [("Model file…", "driver:@file")]
            current = next(((t, i) for t, i in options if i == f"driver:{state['driver']}"), None)
            if current is None:
                options.insert(0, (state["driver_label"], f"driver:{state['driver']}"))
                current = options[0]
            self._add(UIDropDownMenu(options, current, self._r(0, self._rowh), m,
                                     expansion_height_limit=text.px(300)), "driver")
        self._y += self._rowh + text.px(5)

    def _track_row(self, state) -> None:
        self._heading("Track")
        options = track_menu()
        current = next(((t, i) for t, i in options if i == f"track:{state['track']}"), None)
        if current is None:
            options.insert(0, (f"{state['track']}  (this track)", f"track:{state['track']}"))
            current = options[0]
        self._add(UIDropDownMenu(options, current, self._r(0, self._rowh), self.manager,
                                 expansion_height_limit=text.px(330)), "track")
        self._y += self._rowh + text.px(5)
        self._buttons([("Edit this track", "edit_track", "E: open the track editor on this track")])

    def _sim_rows(self) -> None:
        self._heading("Simulation")
        self._buttons([("Reset", "reset", "R: car to the start, cones back"), ("Pause", "pause", "Space"),
                       ("Step", "step", "N: one control step")])
        gap = text.px(2)
        sw = (self._inner - gap * (len(TIME_WARPS) - 1)) // len(TIME_WARPS)
        h = text.px(26)
        for i, s in enumerate(TIME_WARPS):
            self._add(UIButton(self._r(i * (sw + gap), h, sw), warp_label(s), self.manager,
                               tool_tip_text="simulated seconds per second (+ / −; Backspace: the paper's rate)"),
                      f"speed:{s}")
        self._y += h + text.px(5)
        self._buttons([("Take the wheel", "wheel", "H, or just steer"),
                       ("Follow camera", "follow", "C: follow / free;  F: fit track")])

    def _layer_rows(self, state) -> None:
        self._heading("What the agent sees")
        cw = self._inner // 2
        row = text.px(22)
        box = text.px(18)
        for i, layer in enumerate(LAYERS):
            col, r = i % 2, i // 2
            rect = pygame.Rect(self._x0 + col * cw, self._y + r * row, box, box)
            self._add(UICheckBox(rect, f"{layer.hotkey}  {layer.label}", self.manager,
                                 initial_state=state["layers"][layer.key]), f"layer:{layer.key}")
        self._y += row * ((len(LAYERS) + 1) // 2) + text.px(6)

    def _record_rows(self) -> None:
        self._heading("Record")
        self._buttons([("PNG", "shot", "P: save a screenshot (PNG)"), ("Video", "video", "V: start / stop an MP4"),
                       ("GIF", "gif", "Shift+V: start / stop a GIF")])
        self._buttons([("My laps", "record_laps", "K: record the laps you drive as demonstrations"),
                       ("Clone me", "clone_me", "B: Behavioral Cloning on your laps (about 5 s)"),
                       ("Learn live", "learn", "F4: watch COIL and RL train live, side by side")], h=text.px(26))
        self._buttons([("Help (F1)", "help", "keys, and what is on screen"),
                       ("Lessons (F3)", "lessons", "the lessons: goals, steps, your exercise's check")],
                      h=text.px(26))

    def clear(self) -> None:
        for el in self.elements:
            el.kill()
        self.elements = []
        self._by_id = {}
        self.log_box = None

    # ------------------------------------------------------------------ state -> widgets
    def sync(self, state: dict) -> None:
        for _, mode in MODES:
            self._select(f"mode:{mode}", state["mode"] == mode)
        for s in TIME_WARPS:
            self._select(f"speed:{s}", abs(state["time_warp"] - s) < 1e-9)
        self._text("pause", "Resume" if state["paused"] else "Pause")
        self._text("wheel", "Hand back" if state["human_driving"] else "Take the wheel")
        b = self._by_id.get("wheel")
        if b is not None:
            (b.disable if state["mode"] == "drive" or state.get("human_only") else b.enable)()
        self._text("follow", "Free camera" if state["follow"] else "Follow camera")
        for key, kind, label in (("video", "mp4", "Video"), ("gif", "gif", "GIF")):
            self._text(key, "Stop" if state["recording"] == kind else label)
        for layer in LAYERS:
            box = self._by_id.get(f"layer:{layer.key}")
            if box is not None and bool(box.get_state()) != state["layers"][layer.key]:
                box.set_state(state["layers"][layer.key])
        self.set_log(state["log"])

    def _select(self, key, on) -> None:
        b = self._by_id.get(key)
        if b is not None:
            (b.select if on else b.unselect)()

    def _text(self, key, label) -> None:
        b = self._by_id.get(key)
        if b is not None and b.text != label:
            b.set_text(label)

    def set_log(self, lines: list[str]) -> None:
        if self.log_box is None:
            return
        html = "<br>".join(lines[-40:][::-1]) if lines else "<font color='#6c7280'>events appear here</font>"
        if html != self._log_text:
            self.log_box.set_text(html)
            self._log_text = html

    # ------------------------------------------------------------------ widgets -> actions
    def handle(self, event) -> tuple | None:
        """An action ``(name, value)`` for a pygame_gui event, or None."""
        if event.type == pygame_gui.UI_BUTTON_PRESSED:
            key = self._key_of(event.ui_element)
            if key is None:
                return None
            if key.startswith("mode:"):
                return ("mode", key[5:])
            if key.startswith("speed:"):
                return ("time_warp", float(key[6:]))
            return ({"help": "help", "shot": "shot"}.get(key, key), None)
        if event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            return self._menu(getattr(event, "selected_option_id", None) or "")
        if event.type in (pygame_gui.UI_CHECK_BOX_CHECKED, pygame_gui.UI_CHECK_BOX_UNCHECKED):
            key = self._key_of(event.ui_element)
            if key and key.startswith("layer:"):
                return ("layer", (key[6:], event.type == pygame_gui.UI_CHECK_BOX_CHECKED))
        if event.type == pygame_gui.UI_FILE_DIALOG_PATH_PICKED and event.ui_element is self.file_dialog:
            purpose, self.file_dialog = self._file_purpose, None
            return ("driver" if purpose == "model" else "track_file", str(event.text))
        if event.type == pygame_gui.UI_WINDOW_CLOSE and event.ui_element is self.file_dialog:
            self.file_dialog = None
            return ("menus", None)
        return None

    def _menu(self, option: str) -> tuple | None:
        kind, _, value = option.partition(":")
        if kind == "driver":
            if value == "@file":
                self.open_file("model")
                return None
            return ("driver", value)
        if kind == "track":
            if value == "@file":
                self.open_file("track")
                return None
            return ("random_track", None) if value == "@random" else ("track", value)
        if kind == "add" and value != "@none":
            return ("add_car", value)
        return None

    def close_open(self) -> bool:
        """Close an open list or file dialog (Esc); True when there was one."""
        if self.file_dialog is not None:
            self.file_dialog.kill()
            self.file_dialog = None
            return True
        for el in self.elements:
            states = getattr(el, "menu_states", None)
            if states and el.current_state is states.get("expanded"):
                el.current_state.should_transition = True  # closes at the next update
                return True
        return False

    def _key_of(self, element):
        for k, el in self._by_id.items():
            if el is element:
                return k
        return None

    def open_file(self, purpose: str) -> None:
        """A file dialog listing only model files or only track files (the app waits while it is open)."""
        if self.file_dialog is not None:
            self.file_dialog.kill()
        start = PROJECT_ROOT / "models" if purpose == "model" else tracks_dir()
        self._file_purpose = purpose
        self.file_dialog = open_file_dialog(self.manager, purpose, start if start.exists() else PROJECT_ROOT,
                                            "Open a model" if purpose == "model" else "Open a track",
                                            size=(text.px(560), text.px(480)))
