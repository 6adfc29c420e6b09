"""File dialogs that list only the files a program can open (tracks, models), over pygame_gui's.

``open_file_dialog(manager, kind, start)``: ``kind`` is ``"track"`` (JSON and
CSV track files, not ``sets.json`` or scripts) or ``"model"`` (``.zip``,
``.skops``). Hidden folders and ``__pycache__`` are left out too.
"""

from __future__ import annotations

from pathlib import Path

import pygame
from pygame_gui.windows import UIFileDialog

from coil_lab.tracks.io import track_file_kind  # the library's (no pygame): the editor's dialogs use it too

NOT_TRACKS = {"sets.json", "package.json"}
SUFFIXES = {"track": (".json", ".csv"), "model": (".zip", ".skops")}


def is_track_file(path) -> bool:
    """Whether ``path`` is a track file the lab can read (see :func:`track_file_kind`)."""
    return Path(path).name not in NOT_TRACKS and track_file_kind(path) is not None


def keep(path: Path, kind: str) -> bool:
    if kind == "track":
        return is_track_file(path)
    return path.suffix.lower() in SUFFIXES.get(kind, ())


class FilteredFileDialog(UIFileDialog):
    """A :class:`~pygame_gui.windows.UIFileDialog` whose list keeps only files ``keep(path)`` accepts."""

    def __init__(self, rect, manager, kind: str, **kwargs) -> None:
        self.kind = kind
        super().__init__(rect, manager, allowed_suffixes=set(SUFFIXES.get(kind, ("",))), **kwargs)

    def _create_list_of_directories_and_files_on_current_path(self):
        super()._create_list_of_directories_and_files_on_current_path()
        here = Path(self.current_directory_path)
        out = []
        for item in self.current_file_list:
            name, kind = item if isinstance(item, tuple) else (item, "#file_list_item")
            if kind == "#directory_list_item":
                if not name.startswith(".") and name != "__pycache__":
                    out.append(item)
            elif keep(here / name, self.kind):
                out.append(item)
        self.current_file_list = out

    def listed(self) -> list[str]:
        """The names the dialog lists now (folders and files)."""
        return [item[0] if isinstance(item, tuple) else item for item in self.current_file_list]


def open_file_dialog(manager, kind: str, start: Path, title: str | None = None, size=(560, 480)) -> FilteredFileDialog:
    """A centred dialog to open a ``kind`` file, starting in folder ``start``."""
    w, h = manager.get_root_container().get_rect().size
    rect = pygame.Rect(0, 0, min(size[0], w - 40), min(size[1], h - 40))
    rect.center = (w // 2, h // 2)
    return FilteredFileDialog(rect, manager, kind, window_title=title or f"Open a {kind}",
                              initial_file_path=str(start), allow_existing_files_only=True)
