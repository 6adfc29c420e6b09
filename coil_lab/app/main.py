"""Entry points: ``run_default`` (``python main.py``), ``run_app`` (the subcommands) and ``record`` (headless).

Without a display the app does not open: it says so and names the headless
ways in (``--record``, ``demo``). ``record`` never needs a display — it draws
the app's view on an off-screen surface, frame by frame at a fixed step.
"""

from __future__ import annotations

import os
import sys
from dataclasses import replace

NO_DISPLAY = """\
COIL Lab: no display found ({why}), so the desktop app cannot open a window.

Without a display:
  python main.py watch --policy coil --track monza --record run.gif
        the app's view (overlays, HUD, chart) of one lap recorded to a GIF (.mp4 works too)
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
    import pygame  # noqa: PLC0415 - heavy: pygame

    try:
        pygame.display.init()
    except pygame.error as exc:
        return f"SDL could not open a video device: {exc}"
    return None


def run_app(options=None, max_frames: int | None = None) -> int:
    """Open the app with ``options`` (an :class:`~coil_lab.app.app.AppOptions`); 0 when closed, 1 without a display."""
    from coil_lab.app.app import App, AppOptions  # noqa: PLC0415 - heavy: pygame

    why = display_problem()
    if why is not None:
        print(NO_DISPLAY.format(why=why), file=sys.stderr)
        return 1
    app = App(options or AppOptions())
    return app.run_loop(max_frames)


def run_default(max_frames: int | None = None, **window) -> int:
    """``python main.py``: the shipped COIL driver laps a test track of its world (unseen in training), the
    guide's suggestion drawn beside its steering. ``window``: AppOptions' size, ui_scale, fullscreen,
    fit_screen (default: a window that fits the screen)."""
    from coil_lab.app.app import AppOptions  # noqa: PLC0415 - heavy: pygame

    window.setdefault("fit_screen", "size" not in window)
    return run_app(AppOptions(mode="watch", drivers=["coil"], track=None, **window), max_frames)


class RecordRefused(ValueError):
    """A recording that would not show what was asked for (a driver that could not be loaded)."""


def lap_seconds(app) -> float:
    """Wall-clock seconds one lap takes at the app's time warp (the car's speed, in m/s, is constant)."""
    run = app.run
    return run.track.length / run.config.sim.speed / app.clock.time_warp


def record(options, path, frames: int | None = None, seconds: float | None = None, fps: float | None = None,
           screenshot: str | None = None) -> dict:
    """Draw the app's view off-screen frame by frame and write it to ``path`` (.gif or .mp4); needs no display.

    Length: ``frames``, else ``seconds`` × fps, else until the focused car has
    driven its first lap (or its episode ended) and one second more. The
    simulation runs at the options' time warp in fixed steps of 1/fps seconds, so
    the file plays back at that warp. Refuses (:class:`RecordRefused`) when
    a driver could not be loaded: a recording must show the driver asked for.
    """
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

    from coil_lab.app.app import App  # noqa: PLC0415 - heavy: pygame
    from coil_lab.app.recorder import Recorder  # noqa: PLC0415 - heavy: pygame

    kind = str(path).lower().rsplit(".", 1)[-1]
    fps = float(fps or (20.0 if kind == "gif" else 30.0))
    options = replace(options, headless=True, sidebar=False, fixed_dt=1.0 / fps, remember=False)
    app = App(options)
    if app.notes:
        app.close()
        raise RecordRefused("; ".join(app.notes).replace(" The centre guide drives instead.", "")
                            + " (nothing recorded)")
    app.clock.max_frame_dt = max(app.clock.max_frame_dt, 1.0 / fps)  # a slow frame rate still plays in time
    until_lap = frames is None and seconds is None
    if frames is None:
        frames = int(round((seconds if seconds is not None else 1.5 * lap_seconds(app) + 2.0) * fps))
    app.recorder = Recorder(path, fps=fps, max_width=options.size[0], max_seconds=0)
    rec = app.recorder
    try:
        _record_frames(app, frames, fps, until_lap)
        if screenshot:
            from coil_lab.app.recorder import save_png  # noqa: PLC0415 - heavy: pygame

            save_png(app.screen, screenshot)
        app.recorder = None
        rec.close()
        summary = {"path": str(rec.path), "frames": rec.frames, "fps": fps, "steps": app.clock.steps,
                   "seconds": rec.frames / fps,
                   "laps": {r.choice.label: r.laps_total for r in app.runs},
                   "lap_times": {r.choice.label: [round(t, 2) for t in r.lap_times] or
                                 ([round(r.last_lap, 2)] if r.last_lap else []) for r in app.runs},
                   "notes": app.notes, "log": app.log_lines()}
    finally:
        app.close()
    return summary


def screenshot(options, path, frames: int | None = None, fps: float = 30.0) -> dict:
    """Draw the app's view off-screen for ``frames`` frames (default 2 s) and save the last as a PNG at
    ``path``; needs no display (``watch ... --screenshot out.png`` without ``--record``)."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

    from coil_lab.app.app import App  # noqa: PLC0415 - heavy: pygame
    from coil_lab.app.recorder import save_png  # noqa: PLC0415 - heavy: pygame

    options = replace(options, headless=True, fixed_dt=1.0 / fps, remember=False)
    app = App(options)
    try:
        if app.notes:
            raise RecordRefused("; ".join(app.notes).replace(" The centre guide drives instead.", "")
                                + " (no screenshot)")
        n = int(frames if frames is not None else 2 * fps)
        for _ in range(max(1, n)):
            app.frame(1.0 / fps)
        save_png(app.screen, path)
        return {"path": str(path), "frames": n, "size": app.screen.get_size()}
    finally:
        app.close()


def _record_frames(app, frames: int, fps: float, until_lap: bool) -> None:
    after = None  # frames still to record once the first lap is done (or the episode ended)
    for _ in range(frames):
        app.frame(1.0 / fps)
        if not until_lap:
            continue
        run = app.run
        if after is None and (run.laps_total >= 1 or not run.running):
            after = int(fps)
        elif after is not None:
            after -= 1
            if after <= 0:
                return


def summary_line(summary: dict) -> str:
    """One line for the terminal: the file, its length, and each car's laps and lap times."""
    cars = []
    for name, laps in summary["laps"].items():
        times = summary["lap_times"].get(name) or []
        cars.append(f"{name}: {laps} lap{'s' if laps != 1 else ''}"
                    + (f" ({', '.join(f'{t:.2f} s' for t in times)})" if times else ""))
    return (f"wrote {summary['path']}: {summary['frames']} frames at {summary['fps']:g} fps "
            f"({summary['seconds']:.1f} s), {summary['steps']} control steps; " + "; ".join(cars))
