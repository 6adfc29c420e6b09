"""The editor's file operations, on top of the library's readers and writers (no pygame).

Everything goes through :mod:`coil_lab.tracks.io`, so a track saved, imported
or exported by the editor is byte-for-byte what the command line would write.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from coil_lab.tracks import (
    Track,
    TrackError,
    export_fs_csv,
    generate_track,
    import_fs_csv,
    import_original_csv,
    load_track_json,
    save_track_json,
    track_from_centre_line,
    tracks_dir,
)
from coil_lab.tracks.generator import PAPER_KIND, GeneratorConfig
from coil_lab.tracks.io import track_file_kind  # what the file dialogs list (shared with the app's)
from track_editor.document import Document, EditorState


def shipped_track_paths() -> set[Path]:
    """The files of the shipped tracks (listed in tracks/sets.json): never overwritten without asking."""
    root = tracks_dir()
    try:
        data = json.loads((root / "sets.json").read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return set()
    names = {n for v in data.values() if isinstance(v, list) for n in v}
    return {(root / f"{n}.json").resolve() for n in names}


def is_shipped(path: str | os.PathLike) -> bool:
    return Path(path).resolve() in shipped_track_paths()


def user_tracks_dir() -> Path:
    """Where the user's own tracks go: the tracks folder, outside the shipped sets, so the app lists them."""
    return tracks_dir()


def provenance(path: str | os.PathLike | None) -> str:
    """Whose a track file is, in words for the panel: "shipped (test set)", "your track" or "not saved yet"."""
    if path is None:
        return "not saved yet"
    resolved = Path(path).resolve()
    if resolved in shipped_track_paths():
        try:
            sets = json.loads((tracks_dir() / "sets.json").read_text(encoding="utf-8"))
            which = next(k for k, v in sets.items() if isinstance(v, list) and resolved.stem in v)
            return f"shipped ({which} set)"
        except (OSError, json.JSONDecodeError, StopIteration):
            return "shipped"
    return "your track"


def default_save_path(name: str) -> Path:
    """Where "save" puts a new track: the user's tracks folder, under a name no shipped track has."""
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in name.strip()) or "untitled"
    target = user_tracks_dir() / f"{safe}.json"
    k = 2
    while is_shipped(target):
        target = user_tracks_dir() / f"{safe}_{k}.json"
        k += 1
    return target


def free_user_path(name: str) -> Path:
    """A path in the user's tracks for ``name`` that no file has yet (``name``, ``name_2`` ...)."""
    first = default_save_path(name)
    target, k = first, 2
    while target.exists() or is_shipped(target):
        target = first.with_name(f"{first.stem}_{k}.json")
        k += 1
    return target


def open_json(path: str | os.PathLike) -> Document:
    """A document for a COIL Lab JSON track file (raises :class:`TrackError` for a bad file)."""
    track = load_track_json(path)
    return Document(EditorState.from_track(track), path=str(path))


def save_json(doc: Document, path: str | os.PathLike | None = None) -> Path:
    """Write the document as COIL Lab JSON (atomically) and mark it saved."""
    target = Path(path if path is not None else (doc.path or default_save_path(doc.state.name)))
    if target.suffix.lower() != ".json":
        target = target.with_suffix(".json")
    save_track_json(doc.state.to_track(), target)
    doc.mark_saved(str(target))
    return target


def import_original(path: str | os.PathLike, scale: float) -> Document:
    """A new, unsaved document from the paper's original CSV at ``scale`` metres per unit."""
    track = import_original_csv(path, scale)
    return Document(EditorState.from_track(track), path=None)


def import_fs(path: str | os.PathLike) -> Document:
    """A new, unsaved document from a Formula Student ``tag,x,y`` CSV."""
    track = import_fs_csv(path)
    return Document(EditorState.from_track(track), path=None)


def export_fs(doc: Document, path: str | os.PathLike) -> Path:
    target = Path(path)
    export_fs_csv(doc.state.to_track(), target)
    return target


def generated_state(seed: int, config: GeneratorConfig = PAPER_KIND) -> EditorState:
    """The seeded generator's track (its cones exactly), with its centre line editable when it can be recovered.

    Generated tracks of the paper's kind vary in width along the lap; the
    editor's centre line has one width (their mean), so the cones are the
    generator's until the centre line is edited, which rebuilds them at that
    width (undo brings the generator's back).
    """
    track = generate_track(seed, config)
    state = EditorState.from_track(track)
    found = _generator_centre_line(seed, config, track)
    if found is not None:
        ctrl, mean_width = found
        state = state.replace(control_points=ctrl, width=float(round(mean_width, 2)), spacing=config.cone_spacing,
                              start_manual=False)
    return state


def _generator_centre_line(seed: int, config: GeneratorConfig, track: Track) -> tuple[np.ndarray, float] | None:
    """Replay the generator's random stream to find the control points and mean width it drew (checked)."""
    try:
        from coil_lab.tracks.generator import _draft, _width_profile  # noqa: PLC0415 - optional: may be missing

        attempt = int(track.metadata["generator"]["attempt"])
        rng = np.random.default_rng(seed)
        for _ in range(attempt + 1):
            ctrl, _features = _draft(rng, config)
            width, mean_width = _width_profile(rng, config)
        again = track_from_centre_line(track.name, ctrl, width=width, spacing=config.cone_spacing)
    except (ImportError, KeyError, TypeError, ValueError):
        return None
    same = (again.left.shape == track.left.shape and again.right.shape == track.right.shape
            and np.allclose(again.left, track.left) and np.allclose(again.right, track.right))
    return (np.array(ctrl), float(mean_width)) if same else None


def describe_error(exc: Exception) -> str:
    """One line for the status bar."""
    if isinstance(exc, TrackError):
        return str(exc)
    if isinstance(exc, OSError):
        return f"{getattr(exc, 'filename', '') or ''}: {exc.strerror or exc}".lstrip(": ")
    return f"{type(exc).__name__}: {exc}"


__all__ = ["default_save_path", "describe_error", "free_user_path", "export_fs", "generated_state", "import_fs", "import_original",
           "is_shipped", "open_json", "provenance", "save_json", "shipped_track_paths", "track_file_kind",
           "user_tracks_dir"]
