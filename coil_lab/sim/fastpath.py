"""The simulator's fast path: chipmunk's C functions through pymunk's cffi ``lib``.

Setting the car's velocity and stepping the space through ``pymunk._chipmunk.lib``
skips pymunk's Python attribute hooks and its ``Space.step`` wrapper: about
7 µs a control step against 20 µs through the public API. Those names are
pymunk internals, so they are used only on pymunk versions checked here
(``SUPPORTED``); on any other version, or when ``COIL_LAB_PUBLIC_PYMUNK=1`` is
set, :func:`lib` returns ``None`` and :class:`~coil_lab.sim.world.World` uses
the public API. A test runs both paths and compares the trajectories bit for bit.
"""

from __future__ import annotations

import os
from functools import lru_cache

import pymunk

SUPPORTED = ("7.",)  # pymunk major versions whose cffi layout the fast path was checked against
_NEEDED = ("cpBodySetPosition", "cpBodySetAngle", "cpBodySetVelocity", "cpBodySetAngularVelocity",
           "cpBodyGetPosition", "cpBodyGetAngle", "cpSpaceStep")


def lib():
    """pymunk's cffi function table when the fast path is safe to use, else ``None``."""
    if os.environ.get("COIL_LAB_PUBLIC_PYMUNK", "") not in ("", "0"):
        return None
    return _probe()


@lru_cache(maxsize=1)
def _probe():
    """The version and layout checks, done once a process (a World is built per track and per env)."""
    if not str(getattr(pymunk, "version", "")).startswith(SUPPORTED):
        return None
    try:
        from pymunk._chipmunk import lib as cp  # noqa: PLC0415 - optional: may be missing; private to pymunk: only where the version matches (optional)
    except ImportError:  # pragma: no cover - other pymunk builds
        return None
    if not all(hasattr(cp, name) for name in _NEEDED):  # pragma: no cover
        return None
    body = pymunk.Body(1.0, 1.0)
    if not hasattr(body, "_body") or not hasattr(pymunk.Space(), "_space"):  # pragma: no cover
        return None
    return cp
