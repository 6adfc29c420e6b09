"""The editor's keymap: every key's action, handler and help text in one table.

The same table dispatches key presses (:meth:`EditorApp.handle_event`),
names what the side panel's and toolbar's buttons do (a button runs the action
of its name), fills the help screen, and prints the key table of docs/editor.md::

    python -c "from track_editor.keys import markdown; print(markdown())"

While a text field has the keyboard, only Ctrl shortcuts (except the text
field's own Ctrl-A/C/V/X/Z/Y), the function keys and Esc reach the keymap.
"""

from __future__ import annotations

import os

import pygame

from coil_lab.ui.keymap import KeyMap
from track_editor.tools import MOUSE_HELP

TEXT_FIELD_CTRL = {pygame.K_a, pygame.K_c, pygame.K_v, pygame.K_x, pygame.K_z, pygame.K_y}
FUNCTION_KEYS = {getattr(pygame, f"K_F{i}") for i in range(1, 13)} | {pygame.K_ESCAPE}


def reaches_keymap_while_typing(event) -> bool:
    """Whether a key pressed while a text field is focused is a shortcut (Ctrl-S) rather than typing."""
    ctrl = bool(event.mod & pygame.KMOD_CTRL)
    return (ctrl and event.key not in TEXT_FIELD_CTRL) or event.key in FUNCTION_KEYS


def build_keymap(ed) -> KeyMap:
    """The editor's actions bound to ``ed`` (an :class:`~track_editor.app.EditorApp`, or None for the table only)."""
    km = KeyMap()

    def h(name, *args):
        """A handler that calls ``ed.NAME(*args)`` (None when only the table is wanted)."""
        if ed is None:
            return lambda: None
        fn = getattr(ed, name)
        return (lambda: fn(*args)) if args else fn

    editing = (lambda: not ed.driving) if ed is not None else None
    s = "Tools"
    for tool, key, what in (("select", "V", "select / move tool"), ("centre", "C", "centre-line tool"),
                            ("left", "L", "add left (blue) cones"), ("right", "R", "add right (amber) cones"),
                            ("start", "T", "start/finish line tool")):
        km.add(f"tool_{tool}", key, what, h("set_tool", tool), section=s, when=editing)
    km.add("reverse", "D", "reverse the driving direction", h("reverse"), section=s, when=editing)
    for keys_text, what in MOUSE_HELP:
        km.note(keys_text, what, section="Mouse")
    s = "Edit"
    km.add("undo", "Ctrl+Z", "undo", h("undo"), section=s)
    km.add("redo", ["Ctrl+Y", "Ctrl+Shift+Z"], "redo", h("redo"), section=s)
    km.add("delete", ["Delete", "Backspace"], "delete the selection", h("delete_selection"), section=s, when=editing)
    km.add("flip", "F", "flip the selected cones to the other side", h("flip_selection"), section=s, when=editing)
    km.add("select_all", "Ctrl+A", "select every cone", h("select_all"), section=s, when=editing)
    for i, (key, d) in enumerate((("Left", (-1, 0)), ("Right", (1, 0)), ("Up", (0, 1)), ("Down", (0, -1)))):
        km.add(f"nudge_{key.lower()}", key, "nudge the selection 0.1 m (nothing selected: pan)" if i == 0 else "",
               h("nudge", d, 0.1), section=s, when=editing, label="arrows")
        km.add(f"push_{key.lower()}", f"Shift+{key}", "nudge the selection 1 m" if i == 0 else "",
               h("nudge", d, 1.0), section=s, when=editing, label="Shift + arrows")
    km.add("narrower", "[", "track width −0.1 m", h("change_width", -0.1), section=s, when=editing)
    km.add("wider", "]", "track width +0.1 m", h("change_width", 0.1), section=s, when=editing)
    km.add("denser", "Shift+[", "cone spacing −0.1 m", h("change_spacing", -0.1), section=s, when=editing)
    km.add("sparser", "Shift+]", "cone spacing +0.1 m", h("change_spacing", 0.1), section=s, when=editing)
    km.add("cancel", "Escape", "clear the selection, stop a test-drive, close the help", h("cancel"), section=s)
    s = "View"
    km.add("grid", "G", "grid on/off", h("toggle_grid"), section=s)
    km.add("snap", "S", "snap to the grid on/off", h("toggle_snap"), section=s)
    km.add("zoom_in", ["+", "="], "zoom in", h("zoom", 1.25), section=s)
    km.add("zoom_out", "-", "zoom out", h("zoom", 0.8), section=s)
    km.add("fit", ["Home", "0"], "fit the track in the view", h("fit_view"), section=s)
    km.add("fullscreen", "F11", "full screen / window", h("toggle_fullscreen"), section=s)
    km.add("ui_bigger", ["Ctrl+=", "Ctrl++"], "larger text and panels (the app's setting too)", h("ui_step", 1.5),
           section=s, label="Ctrl++")
    km.add("ui_smaller", "Ctrl+-", "smaller text and panels", h("ui_step", 1 / 1.5), section=s, label="Ctrl+−")
    _add_drive_and_file_actions(km, h)
    return km


def _add_drive_and_file_actions(km: KeyMap, h) -> None:
    s = "Test-drive"
    km.add("drive", ["Space", "F5"], "test-drive with the chosen driver; again: skip to the end", h("toggle_drive"),
           section=s)
    km.add("overlays", "O", "show / hide what the driver sees (cones seen, boundary splines, the guide's target)",
           h("toggle_overlays"), section=s)
    km.add("watch", "W", "watch in the app: open COIL Lab on this track (saves it first)", h("watch_in_app"),
           section=s)
    km.add("choose_model", [], "choose a trained model file to drive", h("choose_model_dialog"), section=s,
           in_help=False)
    s = "Files"
    km.add("new", "Ctrl+N", "new track", h("new"), section=s)
    km.add("open", "Ctrl+O", "open a JSON track", h("open_dialog"), section=s)
    km.add("save", "Ctrl+S", "save (a new track goes to your tracks)", h("save"), section=s)
    km.add("save_as", "Ctrl+Shift+S", "save as", h("save_as_dialog"), section=s)
    km.add("import_fs", "Ctrl+I", "import a Formula Student CSV", h("import_fs_dialog"), section=s)
    km.add("import_original", "Ctrl+Shift+I", "import the paper's original CSV", h("import_original_dialog"),
           section=s)
    km.add("export_fs", "Ctrl+E", "export a Formula Student CSV", h("export_fs_dialog"), section=s)
    km.add("generate", "Ctrl+G", "generate a random track from the seed", h("generate"), section=s)
    km.add("help", ["F1", "H", "?"], "this help", h("toggle_help"), section=s)
    km.add("quit", "Ctrl+Q", "quit (asks about unsaved changes)", h("request_quit"), section=s)


def markdown() -> str:
    """The editor's key table for docs/editor.md."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    pygame.display.init()  # pygame names keys once its display is up
    return build_keymap(None).markdown()


__all__ = ["build_keymap", "markdown", "reaches_keymap_while_typing"]
