"""The shipped tracks in ``tracks/`` and the named sets ``train`` and ``test``.

``tracks/sets.json`` lists which shipped tracks are for training (7) and which
are held out for testing (3), as in the paper. Any other ``*.json`` track in
``tracks/`` (for example one saved by the editor) is listed too, in no set.
"""

from __future__ import annotations

import csv
import json
import os
import sys
from functools import lru_cache
from importlib.resources import files
from pathlib import Path

from coil_lab.tracks.io import read_track_file
from coil_lab.tracks.model import Track, TrackError
from coil_lab.tracks.validate import validate_track

PROJECT_ROOT = Path(__file__).resolve().parents[2]


def data_dir(kind: str) -> Path:
    """The one place shipped data is found: ``kind`` is ``"tracks"`` or ``"models"``.

    In this order: the environment variable ``COIL_LAB_TRACKS`` / ``COIL_LAB_MODELS``; the package's own
    data (``coil_lab/data/<kind>`` through :mod:`importlib.resources`); the checkout's ``<kind>/`` folder
    (a clone, or an editable install); the copy an installed wheel puts in ``<prefix>/share/coil-lab/<kind>``.
    Falls back to the checkout's path (which then does not exist: errors name it).
    """
    if kind not in ("tracks", "models"):
        raise ValueError(f"unknown data kind {kind!r}")
    override = os.environ.get(f"COIL_LAB_{kind.upper()}")
    if override:
        return Path(override)
    candidates = []
    try:
        candidates.append(Path(str(files("coil_lab") / "data" / kind)))
    except (ImportError, TypeError):  # pragma: no cover - not a plain folder (a zip import)
        pass
    candidates += [PROJECT_ROOT / kind, Path(sys.prefix) / "share" / "coil-lab" / kind]
    for c in candidates:
        if c.is_dir():
            return c
    return PROJECT_ROOT / kind


def tracks_dir() -> Path:
    """Where shipped tracks live (see :func:`data_dir`; override with ``COIL_LAB_TRACKS``)."""
    return data_dir("tracks")


def models_dir() -> Path:
    """Where shipped models live (see :func:`data_dir`; override with ``COIL_LAB_MODELS``)."""
    return data_dir("models")


def track_sets() -> dict[str, list[str]]:
    path = tracks_dir() / "sets.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise TrackError(f"cannot read the track sets ({exc})", str(path)) from None
    return {k: list(v) for k, v in data.items() if isinstance(v, list)}


def track_names() -> list[str]:
    """Names of every track file in the tracks folder, shipped sets first."""
    sets = track_sets()
    ordered = [n for names in sets.values() for n in names]
    extra = sorted(p.stem for p in tracks_dir().glob("*.json") if p.stem != "sets" and p.stem not in ordered)
    return ordered + extra


@lru_cache(maxsize=64)
def _load_cached(path: str, mtime: float) -> Track:
    return validate_track(read_track_file(path))


def looks_like_path(text: str) -> bool:
    """Whether a track spec is a file path rather than a name: it holds a path separator (``./lagoon``,
    ``tracks/x.json``) or ends in ``.json`` or ``.csv``."""
    return any(sep and sep in text for sep in ("/", os.sep, os.altsep)) or text.lower().endswith((".json", ".csv"))


def load_track(name_or_path: str | os.PathLike) -> Track:
    """A validated track, by shipped name (``"kidney"``) or by file path (JSON or CSV).

    A shipped track's name always means the shipped track, whatever the working folder holds (a folder
    ``lagoon/`` or a file ``harbour`` there does not hide it); a path is a path: ``./harbour`` for that file.
    """
    text = str(name_or_path)
    try:
        if not looks_like_path(text) and text.strip():
            shipped = tracks_dir() / f"{text}.json"
            if shipped.is_file():
                return _load_cached(str(shipped), shipped.stat().st_mtime).copy()
        path = Path(text)
        found = path.exists()
    except (OSError, ValueError) as exc:  # a name too long for the file system, a NUL byte
        raise TrackError(f"no such track ({getattr(exc, 'strerror', None) or exc})", text[:60]) from None
    if not found:
        raise TrackError(f"no such track; shipped tracks are: {', '.join(track_names())}", text)
    return _load_cached(str(path), path.stat().st_mtime).copy()


def split_spec(text: str) -> list[str]:
    """The items of a comma-separated track spec. The comma is the list separator; an item that holds one is
    given in double quotes (``'"my,track.json",lagoon'``), and a whole spec that is the path of an existing
    file is that one file (``tracks/a,b.json``)."""
    if '"' not in text and looks_like_path(text) and Path(text).is_file():
        return [text]

    try:
        parts = next(csv.reader([text], skipinitialspace=True, strict=True))
    except (csv.Error, StopIteration) as exc:
        raise TrackError(f"cannot read the list of tracks ({exc}); items are comma-separated, and one that "
                         'holds a comma goes in double quotes: "my,track.json",lagoon', text) from None
    return [p.strip() for p in parts if p.strip()]


def resolve_tracks(spec) -> list[Track]:
    """Tracks for a spec: a set (``"train"``, ``"test"``, ``"classic-train"``, ...), ``"all"`` (train + test),
    ``"classic"`` (classic-train + classic-test), a name, a path, a comma list (:func:`split_spec`), a list,
    or Track objects."""
    if isinstance(spec, Track):
        return [spec]
    if isinstance(spec, (list, tuple)):
        out: list[Track] = []
        for item in spec:
            out.extend(resolve_tracks(item))
        return out
    text = str(spec)
    if "," in text or '"' in text:
        out = []
        for item in split_spec(text):
            out.extend(_resolve_one(item))
        return out
    return _resolve_one(text)


def _resolve_one(text: str) -> list[Track]:
    """One item of a spec: a set's tracks, or one track by name or path."""
    if not looks_like_path(text):
        sets = track_sets()
        if text in ("all", "classic"):
            prefix = "" if text == "all" else "classic-"
            return [load_track(n) for key in (f"{prefix}train", f"{prefix}test") for n in sets.get(key, [])]
        if text in sets:
            return [load_track(n) for n in sets[text]]
    return [load_track(text)]
