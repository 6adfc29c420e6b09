"""The COIL Lab desktop app: watch, compare and take over drivers, with what they see drawn live.

A client of the library: it builds environments and drivers through the
public API (``ConeTrackEnv``, ``load_policy``, the guides) and only reads the
world, the perception and ``info``. It draws with the shared UI layer
(:mod:`coil_lab.ui`: camera, palette, text, track, cones, car, keymap), which
the track editor uses too. Nothing outside ``coil_lab.app`` imports it.

Modules, one idea each:

* :mod:`~coil_lab.app.main` — entry points (``run_default``, ``run_app``), display detection, headless recording
* :mod:`~coil_lab.app.app` — the :class:`App`: cars, the frame loop, layout and UI scale
* :mod:`~coil_lab.app.options` — how the app opens: ``AppOptions``, and the watch/drive/compare arguments
* :mod:`~coil_lab.app.commands` — every key: the keymap (keys, handler, help) that also writes the help and README
* :mod:`~coil_lab.app.actions` — what each key and widget does (the keymap's handlers)
* :mod:`~coil_lab.app.events` — pygame events to actions: keys via the keymap, mouse, resize, gamepads
* :mod:`~coil_lab.app.view` — drawing a frame: the world, the cars and their labels, the panels
* :mod:`~coil_lab.app.layout` — where panels go and what folds, so the car is never hidden
* :mod:`~coil_lab.app.clock` — fixed-step simulation clock; speed changes steps per frame, never the step
* :mod:`~coil_lab.app.car_run` — one car: environment, driver, human takeover, history, crash coasting
* :mod:`~coil_lab.app.driver_choices` — driver names and kinds, model loading with a fallback, guide suggestions
* :mod:`~coil_lab.app.human` — the human driver (keys, gamepad)
* :mod:`~coil_lab.app.overlays` — what the agent sees: field of view, cones, splines, samples, centre path, needles
* :mod:`~coil_lab.app.listening_map` — the path coloured by |A − G|, its scale bar and lap summaries
* :mod:`~coil_lab.app.chart`, :mod:`~coil_lab.app.dial` — steering strip chart and dial
* :mod:`~coil_lab.app.hud`, :mod:`~coil_lab.app.legend`, :mod:`~coil_lab.app.minimap`, :mod:`~coil_lab.app.observation`
* :mod:`~coil_lab.app.helpscreen`, :mod:`~coil_lab.app.concepts` — the help: keys, and "What am I looking at"
* :mod:`~coil_lab.app.sidebar` — the pygame_gui widgets
* :mod:`~coil_lab.app.recorder` — PNG screenshots, GIF and MP4 recording
"""

import os as _os

_os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no pygame banner in a terminal the class watches
