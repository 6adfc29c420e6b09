"""Start-up markers for ``benchmarks/startup.py``: with ``COIL_LAB_STARTUP_LOG=FILE`` set, the app appends
``EVENT UNIX_TIME`` to FILE the first time each event happens (``first_frame``: the first picture on the
window; ``first_track``: the first with the track drawn; ``first_moving_car``: the first frame drawn after a car has stepped). Nothing is written without
the variable. ``COIL_LAB_STARTUP_EXIT=1`` also makes the app quit after the first moving car (the
benchmark's runs end by themselves)."""

from __future__ import annotations

import os
import time

ENV = "COIL_LAB_STARTUP_LOG"
EXIT_ENV = "COIL_LAB_STARTUP_EXIT"
_done: set[str] = set()


def mark(event: str) -> None:
    """Note ``event`` once (a no-op without ``COIL_LAB_STARTUP_LOG``)."""
    if event in _done:
        return
    _done.add(event)
    path = os.environ.get(ENV)
    if path:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(f"{event} {time.time():.4f}\n")


def exit_after_first_car() -> bool:
    return os.environ.get(EXIT_ENV) == "1" and "first_moving_car" in _done
