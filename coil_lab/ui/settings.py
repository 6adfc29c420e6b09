"""A small settings file in the user's config folder (the UI scale, the steering sensitivity and such), remembered between runs.

``~/.config/coil-lab/settings.json`` on Linux (``$XDG_CONFIG_HOME`` when set),
``~/Library/Application Support/coil-lab`` on macOS, ``%APPDATA%\\coil-lab`` on
Windows; ``COIL_LAB_CONFIG_DIR`` overrides it (tests point it at a temporary
folder). Each program keeps its own section (``"app"``, ``"editor"``). A
missing or unreadable file gives the defaults — settings never stop a
program from opening — and writes are atomic.

The file is data from elsewhere (hand-edited, copied from another version): every value a program reads is
checked (:data:`FIELDS`) as it is loaded. A value that fails, a section that is not an object or a file that is
not JSON gives the default instead, and one line saying so waits in :func:`take_problems` (the app shows it in
its HUD, the first frame).
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

from coil_lab.fileio import read_small_json

UI_SCALE_RANGE = (0.6, 2.5)  # the text-size factor the app offers (Ctrl +/-) and --ui-scale takes


def _ui_scale_problem(value) -> str | None:
    lo, hi = UI_SCALE_RANGE
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not lo <= value <= hi:
        return f"a number from {lo:g} to {hi:g}"
    return None


STEER_SENSITIVITY_RANGE = (0.35, 2.0)  # the app's steering sensitivity (, and .): coil_lab.app.human


def _sensitivity_problem(value) -> str | None:
    lo, hi = STEER_SENSITIVITY_RANGE
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not lo <= value <= hi:
        return f"a number from {lo:g} to {hi:g}"
    return None


# section -> key -> (what the value must be, or None when it is fine; the default a program uses instead)
FIELDS: dict[str, dict[str, tuple]] = {
    "app": {"ui_scale": (_ui_scale_problem, 1.0), "steer_sensitivity": (_sensitivity_problem, 1.0)},
}
_problems: list[str] = []


def _report(message: str) -> None:
    if message not in _problems:
        _problems.append(message)


def take_problems() -> list[str]:
    """The one-line reports of bad settings found since the last call (each once), and forget them."""
    out = list(_problems)
    _problems.clear()
    return out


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


def _read_all(report: bool = False) -> dict:
    path = settings_path()
    try:
        data = read_small_json(path, "settings file")  # a regular file of at most 1 MiB, never a FIFO
    except ValueError as exc:
        if report and path.exists():
            _report(f"{path}: cannot read it ({exc}); the default settings are used")
        return {}
    if not isinstance(data, dict):
        if report:
            _report(f"{path}: not an object of sections; the default settings are used")
        return {}
    return data


def load(section: str) -> dict:
    """The saved settings of ``section`` (empty when none), each value checked (:data:`FIELDS`): one that
    fails is left out, so the program uses its default, and reported (:func:`take_problems`)."""
    path = settings_path()
    data = _read_all(report=True).get(section)
    if data is None:
        return {}
    if not isinstance(data, dict):
        _report(f"{path}: {section}: not an object of settings; the defaults are used")
        return {}
    out = dict(data)
    for key, (problem_of, default) in FIELDS.get(section, {}).items():
        if key in out:
            problem = problem_of(out[key])
            if problem:
                shown = repr(out[key])
                shown = shown if len(shown) <= 40 else shown[:37] + "..."
                _report(f"{path}: {section}.{key} = {shown} is not {problem}; the default {default:g} is used")
                del out[key]
    return out


def save(section: str, values: dict) -> bool:
    """Merge ``values`` into ``section`` and write the file atomically; False when it cannot be written."""
    data = _read_all()
    merged = dict(data[section]) if isinstance(data.get(section), dict) else {}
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
