"""Entry points: ``run_default`` (``python main.py``), ``run_app`` (the subcommands) and ``record`` (headless).

Without a display the app does not open: it says so and names the headless
ways in (``--record``, ``demo``). ``record`` never needs a display — it draws
the app's view on an off-screen surface, frame by frame at a fixed step.
"""

from __future__ import annotations

import os
import sys

DEFAULT_TRACK = "monza"  # a test track (unseen in training), as in the paper's Table 2

NO_DISPLAY = """\
COIL Lab: no display found ({why}), so the desktop app cannot open a window.

Without a display:
  python main.py watch --policy coil --track monza --record run.gif --seconds 20
        the app's view (overlays, HUD, chart) recorded to a GIF (.mp4 works too)
  python main.py demo --track test
        the guide drives the test tracks; lap times are printed
  python main.py --help
        every command (training, evaluation and the rest need no display)

To open the app, run it on a desktop, over ssh -X, or on a virtual display:
  xvfb-run -s "-screen 0 1280x720x24" python main.py
"""


def display_problem() -> str | None:
    """Why no window can open here, or None when one can."""
    driver = os.environ.get("SDL_VIDEODRIVER")
    if not driver and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "neither DISPLAY nor WAYLAND_DISPLAY is set"
    import pygame

    try:
        pygame.display.init()
    except pygame.error as exc:
        return f"SDL could not open a video device: {exc}"
    return None


def run_app(options=None, max_frames: int | None = None) -> int:
    """Open the app with ``options`` (an :class:`~coil_lab.app.app.AppOptions`); 0 when closed, 1 without a display."""
    from coil_lab.app.app import App, AppOptions

    why = display_problem()
    if why is not None:
        print(NO_DISPLAY.format(why=why), file=sys.stderr)
        return 1
    app = App(options or AppOptions())
    return app.run_loop(max_frames)


def run_default(max_frames: int | None = None) -> int:
    """``python main.py``: the shipped COIL driver laps a test track, the guide's suggestion drawn beside its steering."""
    from coil_lab.app.app import AppOptions

    return run_app(AppOptions(mode="watch", drivers=["coil"], track=DEFAULT_TRACK), max_frames)


def record(options, path, frames: int | None = None, seconds: float | None = None, fps: float | None = None,
           screenshot: str | None = None) -> dict:
    """Draw ``frames`` (or ``seconds`` × fps) frames of the app's view off-screen and write them to ``path``.

    Needs no display. The simulation runs at the options' speed in fixed steps
    of 1/fps seconds, so the file plays back in real time (× speed).
    """
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    from dataclasses import replace

    from coil_lab.app.app import App
    from coil_lab.app.recorder import Recorder

    kind = str(path).lower().rsplit(".", 1)[-1]
    fps = float(fps or (20.0 if kind == "gif" else 30.0))
    if frames is None:
        frames = int(round((seconds if seconds is not None else 10.0) * fps))
    options = replace(options, headless=True, sidebar=False, fixed_dt=1.0 / fps)
    app = App(options)
    app.recorder = Recorder(path, fps=fps, max_width=options.size[0], max_seconds=0)
    rec = app.recorder
    try:
        for _ in range(frames):
            app.frame(1.0 / fps)
        if screenshot:
            from coil_lab.app.recorder import save_png

            save_png(app.screen, screenshot)
        app.recorder = None
        rec.close()
        summary = {"path": str(rec.path), "frames": rec.frames, "fps": fps, "steps": app.clock.steps,
                   "laps": [r.info["laps"] for r in app.runs], "notes": app.notes,
                   "log": app.log_lines()}
    finally:
        app.close()
    return summary
