"""The editor's dialogs: file choosers that list track files only, confirmations and small prompts.

At most one dialog is open at a time (:attr:`Dialogs.current`); while it is,
the canvas and the keymap ignore input. :meth:`Dialogs.handle` takes the
pygame_gui events that answer a dialog and calls the action it was opened with.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pygame
import pygame_gui
from pygame_gui.elements import UIButton, UILabel, UITextEntryLine, UIWindow
from pygame_gui.windows import UIConfirmationDialog

from coil_lab.ui.dialogs import FilteredFileDialog
from track_editor import files

# What each of the editor's file dialogs lists: the shared dialog's kind, and the track format it keeps.
KINDS: dict[str, tuple[str, str | None]] = {
    "track": ("track", "json"),  # COIL Lab JSON tracks (not sets.json, not scripts)
    "original": ("track", "original"),  # the paper's original-simulator CSVs
    "fs": ("track", "fs"),  # Formula Student tag,x,y CSVs
    "model": ("model", None),  # trained models (.zip, .skops)
}


class EditorFileDialog(FilteredFileDialog):
    """The shared file dialog (track files only), narrowed to one track format (:func:`files.track_file_kind`)."""

    def __init__(self, rect, manager, kind: str, fmt: str | None = None, **kwargs) -> None:
        self.fmt = fmt
        super().__init__(rect, manager, kind, **kwargs)

    def _create_list_of_directories_and_files_on_current_path(self) -> None:
        super()._create_list_of_directories_and_files_on_current_path()
        if self.fmt is None:
            return
        here = Path(self.current_directory_path)
        self.current_file_list = [item for item in self.current_file_list
                                  if isinstance(item, tuple) and item[1] == "#directory_list_item"
                                  or files.track_file_kind(here / (item[0] if isinstance(item, tuple) else item))
                                  == self.fmt]

    def listed_files(self) -> list[str]:
        """The file names the dialog lists now (not its folders)."""
        return [i[0] for i in self.current_file_list if isinstance(i, tuple) and i[1] == "#file_list_item"]


class Dialogs:
    """The one open dialog, if any, and what answering it does."""

    def __init__(self, manager: pygame_gui.UIManager, size: tuple[int, int]) -> None:
        self.manager = manager
        self.size = size
        self.current = None  # a file or confirmation dialog
        self.action: Callable[[str], None] | None = None
        self.prompt: UIWindow | None = None  # a small window of our own (unsaved changes, scale)
        self.buttons: dict = {}  # name -> (element, action)

    @property
    def modal(self) -> bool:
        return self.current is not None or self.prompt is not None

    def forget(self) -> None:
        """After the UI manager was reset (a resize): nothing is open any more."""
        self.current = self.action = self.prompt = None
        self.buttons = {}

    def _rect(self, w: int, h: int) -> pygame.Rect:
        r = pygame.Rect(0, 0, min(w, self.size[0] - 20), min(h, self.size[1] - 20))
        r.center = (self.size[0] // 2, self.size[1] // 2)
        return r

    # ------------------------------------------------------------------ opening
    def file(self, title: str, action: Callable[[str], None], kind: str, initial: str, existing: bool = False) -> None:
        """A file chooser listing only files of ``kind`` (see :data:`KINDS`)."""
        if self.current is not None:
            self.current.kill()
        shared_kind, fmt = KINDS[kind]
        self.current = EditorFileDialog(self._rect(560, 460), self.manager, shared_kind, fmt, window_title=title,
                                        initial_file_path=initial, allow_existing_files_only=existing)
        self.action = action

    def confirm(self, text: str, ok: str, action: Callable[[str], None]) -> None:
        if self.current is not None:
            self.current.kill()
        self.current = UIConfirmationDialog(self._rect(420, 220), text, self.manager, window_title="Please confirm",
                                            action_short_name=ok)
        self.action = action

    def close_prompt(self) -> None:
        if self.prompt is not None:
            self.prompt.kill()
        self.prompt = None
        self.buttons = {}

    def ask_unsaved(self, name: str, save_then: Callable[[], None], discard: Callable[[], None]) -> None:
        self.close_prompt()
        m = self.manager
        win = UIWindow(self._rect(440, 180), m, window_display_title="Unsaved changes")
        UILabel(pygame.Rect(16, 14, 400, 24), f"'{name}' has unsaved changes.", m, container=win)
        UILabel(pygame.Rect(16, 38, 400, 24), "Save them first?", m, container=win)
        self.buttons = {
            "save": (UIButton(pygame.Rect(16, 80, 120, 34), "Save", m, container=win, object_id="#primary"),
                     save_then),
            "discard": (UIButton(pygame.Rect(146, 80, 130, 34), "Don't save", m, container=win), discard),
            "cancel": (UIButton(pygame.Rect(286, 80, 120, 34), "Cancel", m, container=win), lambda: None),
        }
        self.prompt = win

    def ask_scale(self, path: str, initial: float, ok: Callable[[str], None]) -> None:
        """Ask for the metres per unit of an original-simulator CSV; ``ok`` gets the typed text."""
        self.close_prompt()
        m = self.manager
        win = UIWindow(self._rect(440, 200), m, window_display_title="Import the paper's original CSV")
        UILabel(pygame.Rect(16, 10, 400, 24), Path(path).name, m, container=win)
        UILabel(pygame.Rect(16, 40, 250, 28), "scale (metres per original unit):", m, container=win)
        entry = UITextEntryLine(pygame.Rect(270, 40, 140, 28), m, container=win, initial_text=f"{initial:g}")
        UILabel(pygame.Rect(16, 68, 400, 22), "1 keeps the paper's proportions (1 unit = 1 m)", m, container=win)
        self.buttons = {
            "entry": (entry, None),
            "ok": (UIButton(pygame.Rect(16, 100, 120, 34), "Import", m, container=win, object_id="#primary"),
                   lambda: ok(entry.get_text())),
            "cancel": (UIButton(pygame.Rect(146, 100, 120, 34), "Cancel", m, container=win), lambda: None),
        }
        self.prompt = win

    # ------------------------------------------------------------------ answers
    def handle(self, event) -> bool:
        """Carry out a dialog's answer; True when ``event`` was one."""
        t = event.type
        el = getattr(event, "ui_element", None)
        if t == pygame_gui.UI_BUTTON_PRESSED:
            for _name, (button, action) in list(self.buttons.items()):
                if el is button and action is not None:
                    self.close_prompt()
                    action()
                    return True
            return False
        if t == pygame_gui.UI_TEXT_ENTRY_FINISHED and self.prompt is not None and el is self.buttons.get(
                "entry", (None,))[0]:
            action = self.buttons["ok"][1]
            self.close_prompt()
            action()
            return True
        if t == pygame_gui.UI_TEXT_ENTRY_FINISHED and el is not None and \
                el is getattr(self.current, "file_path_text_line", None):
            return self._return_in_file_field(getattr(event, "text", "") or el.get_text())
        if t in (pygame_gui.UI_FILE_DIALOG_PATH_PICKED, pygame_gui.UI_CONFIRMATION_DIALOG_CONFIRMED) and \
                el is self.current and el is not None:
            action, self.current, self.action = self.action, None, None
            if action is not None:
                action(getattr(event, "text", ""))
            return True
        if t == pygame_gui.UI_WINDOW_CLOSE:
            if el is self.current:
                self.current = self.action = None
            elif el is self.prompt:
                self.prompt, self.buttons = None, {}
        return False


    def _return_in_file_field(self, typed: str) -> bool:
        """Return in a file dialog's path field: a file name there is picked, as OK would (a folder is opened)."""
        path = Path(typed).expanduser().absolute()
        dialog = self.current
        only_existing = getattr(dialog, "allow_existing_files_only", False)
        if not path.name or path.is_dir() or not path.parent.is_dir() or (only_existing and not path.is_file()):
            return False  # the dialog itself goes to the folder
        action, self.current, self.action = self.action, None, None
        dialog.kill()
        if action is not None:
            action(str(path))
        return True


__all__ = ["Dialogs", "EditorFileDialog", "KINDS"]
