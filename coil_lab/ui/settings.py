"""A small settings file in the user's config folder (the UI scale and such), remembered between runs.

``~/.config/coil-lab/settings.json`` on Linux (``$XDG_CONFIG_HOME`` when set),
``~/Library/Application Support/coil-lab`` on macOS, ``%APPDATA%\\coil-lab`` on
Windows; ``COIL_LAB_CONFIG_DIR`` overrides it (tests point it at a temporary
folder). Each program keeps its own section (``"app"``, ``"editor"``). A
missing or unreadable file gives the defaults — settings never stop a
program from opening — and writes are atomic.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path


def config_dir() -> Path:
    override = os.environ.get("COIL_LAB_CONFIG_DIR")
    if override:
        return Path(override)
    if sys.platform == "win32":
        return Path(os.environ.get("APPDATA", Path.home())) / "coil-lab"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Application Support" / "coil-lab"
    return Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config") / "coil-lab"


def settings_path() -> Path:
    return config_dir() / "settings.json"


def _read_all() -> dict:
    try:
        data = json.loads(settings_path().read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def load(section: str) -> dict:
    """The saved settings of ``section`` (empty when none)."""
    data = _read_all().get(section)
    return dict(data) if isinstance(data, dict) else {}


def save(section: str, values: dict) -> bool:
    """Merge ``values`` into ``section`` and write the file atomically; False when it cannot be written."""
    data = _read_all()
    merged = dict(data.get(section) or {})
    merged.update(values)
    data[section] = merged
    path = settings_path()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".part")
        tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        return False
    return True
