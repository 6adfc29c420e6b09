"""One editor per file: an editor window claims the track file it edits, so a second editor (or the app's E)
is told the file is already open instead of opening a copy that would overwrite the first one's saves.

A claim is a small JSON file (the editor's process id and the track's path)
in ``<config dir>/editor-open/`` named after the track file's resolved path.
A claim whose process has ended counts for nothing (a crashed editor never
locks a file for good). No pygame here: the app asks :func:`holder` before
it starts an editor.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from coil_lab.processes import pid_alive
from coil_lab.ui.settings import config_dir


def _claim_file(path) -> Path:
    key = hashlib.sha1(str(Path(path).resolve()).encode("utf-8", "backslashreplace")).hexdigest()[:20]
    return config_dir() / "editor-open" / f"{key}.json"


def holder(path) -> int | None:
    """The process id of another live editor that has ``path`` open, or None."""
    if path is None:
        return None
    try:
        pid = int(json.loads(_claim_file(path).read_text(encoding="utf-8")).get("pid", 0))
    except (OSError, ValueError, TypeError, AttributeError):
        return None
    return pid if pid != os.getpid() and pid_alive(pid) else None


def claim(path) -> bool:
    """Claim ``path`` for this process; False when another live editor holds it."""
    if holder(path) is not None:
        return False
    f = _claim_file(path)
    try:
        f.parent.mkdir(parents=True, exist_ok=True)
        tmp = f.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"pid": os.getpid(), "path": str(Path(path).resolve())}), encoding="utf-8")
        os.replace(tmp, f)
    except OSError:
        pass  # a read-only config folder: no claim, the editor still opens
    return True


def release(path) -> None:
    """Give up this process's claim on ``path`` (nothing when another process holds it)."""
    if path is None:
        return
    f = _claim_file(path)
    try:
        if int(json.loads(f.read_text(encoding="utf-8")).get("pid", 0)) == os.getpid():
            f.unlink()
    except (OSError, ValueError, TypeError, AttributeError):
        pass
