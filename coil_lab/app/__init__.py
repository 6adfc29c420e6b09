"""The COIL Lab desktop app: watch, compare and take over drivers, with what they see drawn live.

A client of the library: it builds environments and drivers through the
public API (``ConeTrackEnv``, ``load_policy``, ``make_guide``) and only reads
the world, the perception and ``info``. Nothing outside ``coil_lab.app``
imports it.

Modules, one idea each:

* :mod:`~coil_lab.app.main` — entry points (``run_default``, ``run_app``), display detection, headless recording
* :mod:`~coil_lab.app.app` — the :class:`App`: main loop, modes, keys and mouse
* :mod:`~coil_lab.app.clock` — fixed-step simulation clock; speed changes steps per frame, never the step
* :mod:`~coil_lab.app.car_run` — one car: environment, driver, human takeover, history, crash coasting
* :mod:`~coil_lab.app.drivers` — driver menu entries, model loading with a fallback, guide suggestions
* :mod:`~coil_lab.app.human` — the human driver (keys, gamepad)
* :mod:`~coil_lab.app.camera` — follow / free camera, pan, zoom, fit
* :mod:`~coil_lab.app.scene` — track, cones and cars
* :mod:`~coil_lab.app.overlays` — what the agent sees: field of view, cones, splines, samples, centre path, needles
* :mod:`~coil_lab.app.chart`, :mod:`~coil_lab.app.dial` — steering strip chart and dial
* :mod:`~coil_lab.app.hud`, :mod:`~coil_lab.app.legend`, :mod:`~coil_lab.app.minimap`, :mod:`~coil_lab.app.helpscreen`
* :mod:`~coil_lab.app.sidebar` — the pygame_gui widgets
* :mod:`~coil_lab.app.recorder` — PNG screenshots, GIF and MP4 recording
* :mod:`~coil_lab.app.theme`, :mod:`~coil_lab.app.text`, :mod:`~coil_lab.app.draw` — colours, fonts, anti-aliased primitives
"""

import os as _os

_os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no pygame banner in a terminal the class watches
