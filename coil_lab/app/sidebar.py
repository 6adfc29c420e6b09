"""The sidebar: pygame_gui widgets for mode, driver, track, simulation, overlays, camera and recording.

Widgets only report what the user asked for, as ``(action, value)`` pairs the
:class:`~coil_lab.app.app.App` carries out; the app's state is the truth, and
:meth:`Sidebar.sync` makes the widgets show it. The sidebar is rebuilt from
that state when the window is resized.
"""

from __future__ import annotations

import pygame
import pygame_gui
from pygame_gui.elements import UIButton, UICheckBox, UIDropDownMenu, UILabel, UITextBox

from coil_lab.app.clock import SPEEDS, speed_label
from coil_lab.app.drivers import MENU
from coil_lab.app.overlays import LAYERS

WIDTH = 286
MODES = [("Watch", "watch"), ("Drive", "drive"), ("Compare", "compare")]


def track_menu(names: list[str]) -> list[tuple[str, str]]:
    return [(n, f"track:{n}") for n in names] + [("Random new track", "track:@random"),
                                                 ("Open file…", "track:@file")]


class Sidebar:
    def __init__(self, manager: pygame_gui.UIManager, track_names: list[str]) -> None:
        self.manager = manager
        self.track_names = list(track_names)
        self.rect = pygame.Rect(0, 0, WIDTH, 720)
        self.visible = True
        self.elements: list = []
        self._by_id: dict = {}
        self.log_box: UITextBox | None = None
        self._log_text = None
        self.file_dialog = None
        self._file_purpose = None
        self.note_label: UILabel | None = None

    # ------------------------------------------------------------------ building
    def build(self, screen_size, state: dict) -> None:
        """(Re)create every widget for a window of ``screen_size``, showing ``state``."""
        self.clear()
        if not self.visible:
            return
        w, h = screen_size
        self.rect = pygame.Rect(w - WIDTH, 0, WIDTH, h)
        x0, pad = self.rect.left + 12, 12
        inner = WIDTH - 2 * pad
        y = 10
        m = self.manager

        def add(el, key=None):
            self.elements.append(el)
            if key is not None:
                self._by_id[key] = el
            return el

        def heading(label):
            nonlocal y
            add(UILabel(pygame.Rect(x0 - 4, y, inner, 18), label.upper(), m, object_id="@heading"))
            y += 19

        add(UILabel(pygame.Rect(x0 - 4, y, inner, 30), "COIL Lab", m, object_id="@title"))
        y += 32

        heading("Mode")
        bw = (inner - 8) // 3
        for i, (label, mode) in enumerate(MODES):
            add(UIButton(pygame.Rect(x0 + i * (bw + 4), y, bw, 28), label, m,
                         tool_tip_text={"watch": "watch a driver; steer to take over",
                                        "drive": "drive the track yourself",
                                        "compare": "several drivers at once, as ghost cars"}[mode]),
                f"mode:{mode}")
        y += 34

        mode = state["mode"]
        if mode == "compare":
            heading("Cars")
            add(UIDropDownMenu([("Add a car…", "add:@none")] + [(t, f"add:{s}") for t, s in MENU if s != "human"],
                               ("Add a car…", "add:@none"), pygame.Rect(x0, y, inner - 90, 28), m,
                               expansion_height_limit=260), "add")
            add(UIButton(pygame.Rect(x0 + inner - 86, y, 86, 28), "Remove", m,
                         tool_tip_text="remove the focused car (Tab picks it)"), "remove")
        else:
            heading("Driver")
            options = [(t, f"driver:{s}") for t, s in MENU] + [("Model file…", "driver:@file")]
            current = next(((t, i) for t, i in options if i == f"driver:{state['driver']}"), None)
            if current is None:
                options.insert(0, (state["driver_label"], f"driver:{state['driver']}"))
                current = options[0]
            add(UIDropDownMenu(options, current, pygame.Rect(x0, y, inner, 28), m, expansion_height_limit=300),
                "driver")
        y += 34

        heading("Track")
        options = track_menu(self.track_names)
        current = next(((t, i) for t, i in options if i == f"track:{state['track']}"), None)
        if current is None:
            options.insert(0, (state["track"], f"track:{state['track']}"))
            current = options[0]
        add(UIDropDownMenu(options, current, pygame.Rect(x0, y, inner, 28), m, expansion_height_limit=330), "track")
        y += 34

        heading("Simulation")
        bw = (inner - 8) // 3
        for i, (label, key, tip) in enumerate([("Reset", "reset", "R: car to the start, cones back"),
                                               ("Pause", "pause", "Space"), ("Step", "step", "N: one 0.1 s step")]):
            add(UIButton(pygame.Rect(x0 + i * (bw + 4), y, bw, 28), label, m, tool_tip_text=tip), key)
        y += 32
        sw = (inner - 6 * 2) // len(SPEEDS)
        for i, s in enumerate(SPEEDS):
            add(UIButton(pygame.Rect(x0 + i * (sw + 2), y, sw, 26), speed_label(s), m,
                         tool_tip_text="simulation speed (+ / −)"), f"speed:{s}")
        y += 32
        bw = (inner - 4) // 2
        add(UIButton(pygame.Rect(x0, y, bw, 28), "Take the wheel", m, tool_tip_text="H, or just steer"), "wheel")
        add(UIButton(pygame.Rect(x0 + bw + 4, y, bw, 28), "Follow camera", m,
                     tool_tip_text="C: follow / free;  F: fit track"), "follow")
        y += 36

        heading("What the agent sees")
        cw = inner // 2
        for i, layer in enumerate(LAYERS):
            col, row = i % 2, i // 2
            add(UICheckBox(pygame.Rect(x0 + col * cw, y + row * 23, 18, 18), f"{layer.hotkey}  {layer.label}", m,
                           initial_state=state["layers"][layer.key]), f"layer:{layer.key}")
        y += 23 * ((len(LAYERS) + 1) // 2) + 6

        heading("Record")
        bw = (inner - 8) // 3
        for i, (label, key, tip) in enumerate([("Screenshot", "shot", "P: save a PNG"),
                                               ("GIF", "gif", "V: start / stop a GIF"),
                                               ("MP4", "mp4", "Shift+V: start / stop an MP4")]):
            add(UIButton(pygame.Rect(x0 + i * (bw + 4), y, bw, 28), label, m, tool_tip_text=tip), key)
        y += 34
        add(UIButton(pygame.Rect(x0, y, inner, 26), "Keys and mouse (F1)", m), "help")
        y += 32
        log_h = h - y - 10
        if log_h >= 60:
            self.log_box = add(UITextBox("", pygame.Rect(x0, y, inner, log_h), m), "log")
            self._log_text = None
        self.sync(state)

    def clear(self) -> None:
        for el in self.elements:
            el.kill()
        self.elements = []
        self._by_id = {}
        self.log_box = None

    # ------------------------------------------------------------------ state -> widgets
    def sync(self, state: dict) -> None:
        for _, mode in MODES:
            b = self._by_id.get(f"mode:{mode}")
            if b is not None:
                (b.select if state["mode"] == mode else b.unselect)()
        for s in SPEEDS:
            b = self._by_id.get(f"speed:{s}")
            if b is not None:
                (b.select if abs(state["speed"] - s) < 1e-9 else b.unselect)()
        b = self._by_id.get("pause")
        if b is not None:
            b.set_text("Resume" if state["paused"] else "Pause")
        b = self._by_id.get("wheel")
        if b is not None:
            b.set_text("Hand back" if state["human_driving"] else "Take the wheel")
            if state["mode"] == "drive":
                b.disable()
            else:
                b.enable()
        b = self._by_id.get("follow")
        if b is not None:
            b.set_text("Free camera" if state["follow"] else "Follow camera")
        for key in ("gif", "mp4"):
            b = self._by_id.get(key)
            if b is not None:
                rec = state["recording"]
                b.set_text("Stop" if rec == key else key.upper())
        for layer in LAYERS:
            box = self._by_id.get(f"layer:{layer.key}")
            if box is not None and bool(box.get_state()) != state["layers"][layer.key]:
                box.set_state(state["layers"][layer.key])
        self.set_log(state["log"])

    def set_log(self, lines: list[str]) -> None:
        if self.log_box is None:
            return
        html = "<br>".join(lines[-40:][::-1]) if lines else "<font color='#6c7280'>events appear here</font>"
        if html != self._log_text:
            self.log_box.set_text(html)
            self._log_text = html

    # ------------------------------------------------------------------ widgets -> actions
    def handle(self, event) -> tuple | None:
        """An action for a pygame_gui event, or None."""
        if event.type == pygame_gui.UI_BUTTON_PRESSED:
            key = self._key_of(event.ui_element)
            if key is None:
                return None
            if key.startswith("mode:"):
                return ("mode", key[5:])
            if key.startswith("speed:"):
                return ("speed", float(key[6:]))
            return (key, None)
        if event.type == pygame_gui.UI_DROP_DOWN_MENU_CHANGED:
            option = getattr(event, "selected_option_id", None) or ""
            if option.startswith("driver:"):
                spec = option[7:]
                if spec == "@file":
                    self.open_file("model")
                    return None
                return ("driver", spec)
            if option.startswith("track:"):
                name = option[6:]
                if name == "@file":
                    self.open_file("track")
                    return None
                if name == "@random":
                    return ("random_track", None)
                return ("track", name)
            if option.startswith("add:"):
                spec = option[4:]
                return None if spec == "@none" else ("add_car", spec)
        if event.type in (pygame_gui.UI_CHECK_BOX_CHECKED, pygame_gui.UI_CHECK_BOX_UNCHECKED):
            key = self._key_of(event.ui_element)
            if key and key.startswith("layer:"):
                return ("layer", (key[6:], event.type == pygame_gui.UI_CHECK_BOX_CHECKED))
        if event.type == pygame_gui.UI_FILE_DIALOG_PATH_PICKED and event.ui_element is self.file_dialog:
            purpose, self.file_dialog = self._file_purpose, None
            return ("driver" if purpose == "model" else "track_file", str(event.text))
        if event.type == pygame_gui.UI_WINDOW_CLOSE and event.ui_element is self.file_dialog:
            self.file_dialog = None
        return None

    def _key_of(self, element):
        for k, el in self._by_id.items():
            if el is element:
                return k
        return None

    def open_file(self, purpose: str) -> None:
        from pygame_gui.windows import UIFileDialog

        from coil_lab.tracks.library import PROJECT_ROOT

        if self.file_dialog is not None:
            self.file_dialog.kill()
        start = PROJECT_ROOT / ("models" if purpose == "model" else "tracks")
        w, h = self.manager.get_root_container().get_rect().size
        rect = pygame.Rect(0, 0, min(520, w - 40), min(460, h - 40))
        rect.center = (w // 2, h // 2)
        self._file_purpose = purpose
        self.file_dialog = UIFileDialog(rect, self.manager,
                                        window_title="Open a model" if purpose == "model" else "Open a track",
                                        initial_file_path=str(start if start.exists() else PROJECT_ROOT),
                                        allow_existing_files_only=True)
