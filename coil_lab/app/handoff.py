"""One app window per job: the track editor's ``W`` sends its track to the app it already opened instead of
starting a second one (issue 28).

The editor starts the app with ``COIL_LAB_HANDOFF=FILE`` in its environment; a later ``W`` writes
``{"track": PATH}`` to FILE (atomically: a temporary file, then a rename). The app looks for FILE twice a
second, takes the request (deleting the file), opens the track (asking first if a drive would be lost, as
any track change does) and raises its window. A file rather than a pipe: nothing blocks on either side,
and an app that has already quit leaves only a small file in the temporary folder, which the editor
removes when it starts another app.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

ENV = "COIL_LAB_HANDOFF"


def new_channel() -> Path:
    """A fresh request file's path for an app about to be started (the file does not exist yet)."""
    fd, name = tempfile.mkstemp(prefix="coil-lab-handoff-", suffix=".json")
    os.close(fd)
    os.unlink(name)
    return Path(name)


def send(channel, track) -> None:
    """Ask the app listening on ``channel`` to open ``track`` (a file path)."""
    channel = Path(channel)
    tmp = channel.with_name(channel.name + ".tmp")
    tmp.write_text(json.dumps({"track": str(track)}), encoding="utf-8")
    os.replace(tmp, channel)


def receive(channel=None) -> str | None:
    """The track a request on ``channel`` (default: this app's, from ``COIL_LAB_HANDOFF``) asks for, taking
    the request; None when there is none (or it cannot be read: it is dropped, never retried for ever)."""
    channel = channel or os.environ.get(ENV)
    if not channel:
        return None
    path = Path(channel)
    try:
        data = path.read_text(encoding="utf-8")
    except OSError:
        return None
    try:
        path.unlink()
    except OSError:
        pass
    try:
        track = json.loads(data).get("track")
    except (ValueError, AttributeError):
        return None
    return str(track) if isinstance(track, str) and track else None
