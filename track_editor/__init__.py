"""COIL Lab's track editor: draw, edit, validate and test-drive cone tracks.

``python main.py editor [TRACK]`` opens it. The model (:mod:`track_editor.document`,
:mod:`track_editor.files`, :mod:`track_editor.drive`) is pure logic with no
pygame; the window (:mod:`track_editor.app`) is a Pygame + pygame_gui view and
controller on top of it.
"""

from track_editor.document import Document, EditorState

__all__ = ["Document", "EditorState", "run_editor"]


def run_editor(path: str | None = None, **kwargs) -> int:
    """Open the editor window (on ``path`` when given); returns an exit code."""
    from track_editor.app import run  # noqa: PLC0415 - heavy: pygame, pygame_gui

    return run(path, **kwargs)
