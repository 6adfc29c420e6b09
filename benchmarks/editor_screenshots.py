"""Screenshots of the track editor (no window needed): a scripted session on a paper-sized track.

    python benchmarks/editor_screenshots.py [--out docs/screenshots]

Writes editor-draw.png (a loop drawn by clicks), editor-problem.png (a control
point dragged across the track: the callouts), editor-problem-details.png (a
callout clicked open), editor-drive.png (a test-drive with the perception
overlays), editor-drive-done.png, editor-help.png and editor-small.png (the
smallest window, 900x640); prints how long the session took and how the drive
went. Tracks are saved into a temporary folder, never into tracks/.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import numpy as np  # noqa: E402
import pygame  # noqa: E402


def post(kind, **attrs) -> None:
    pygame.event.post(pygame.event.Event(kind, **attrs))


def click(app, world, button: int = 1) -> None:
    px = tuple(int(v) for v in app.to_screen([world])[0])
    post(pygame.MOUSEMOTION, pos=px, rel=(0, 0), buttons=(0, 0, 0))
    post(pygame.MOUSEBUTTONDOWN, pos=px, button=button)
    post(pygame.MOUSEBUTTONUP, pos=px, button=button)
    app.step()


def draw_loop(app, scale: float = 1.0) -> None:
    """A paper-sized loop (about 100 m round) drawn by clicking ten control points."""
    for k in range(10):
        a = 2 * math.pi * k / 10
        r = scale * (15 + 2.5 * math.cos(2 * a))
        click(app, (r * math.cos(a), 0.72 * r * math.sin(a)))


def session(out: Path) -> str:
    from track_editor.app import EditorApp

    app = EditorApp(size=(1360, 860))
    app.step()
    draw_loop(app)
    app.set_tool("select")
    app.step()
    app.screenshot(str(out / "editor-draw.png"))
    # Drag a control point across the track: the edges cross and the track narrows.
    app.set_tool("centre")
    p, q = app.doc.state.control_points[2], app.doc.state.control_points[7]
    src = tuple(int(v) for v in app.to_screen([p])[0])
    dst = tuple(int(v) for v in app.to_screen([(p * 0.3 + q * 0.7)])[0])
    post(pygame.MOUSEBUTTONDOWN, pos=src, button=1)
    post(pygame.MOUSEMOTION, pos=dst, rel=(0, 0), buttons=(1, 0, 0))
    post(pygame.MOUSEBUTTONUP, pos=dst, button=1)
    app.step()
    app.step()
    app.screenshot(str(out / "editor-problem.png"))
    if app.callouts.boxes:
        box, _problem = app.callouts.boxes[0]
        post(pygame.MOUSEBUTTONDOWN, pos=box.center, button=1)
        post(pygame.MOUSEBUTTONUP, pos=box.center, button=1)
        app.step()
        app.step()
        app.screenshot(str(out / "editor-problem-details.png"))
    app.undo()
    app.canvas.camera.scale = 34.0
    app.start_drive()
    for _ in range(70):
        app.step(1 / 15)
    x, y, _h = app.testdrive.drive.pose
    app.canvas.camera.centre = np.array([x, y])  # look at the car
    app.step(1 / 60)
    app.screenshot(str(out / "editor-drive.png"))
    app.finish_drive()
    app.fit_view()
    app.step()
    app.screenshot(str(out / "editor-drive-done.png"))
    summary = app.testdrive.drive.result.summary()
    app.toggle_help()
    app.step()
    app.screenshot(str(out / "editor-help.png"))
    app.toggle_help()
    app.resize((900, 640))
    app.fit_view()
    app.step()
    app.screenshot(str(out / "editor-small.png"))
    pygame.display.quit()
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="shots", help="folder for the PNGs")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    summary = session(out)
    print(f"scripted session and 7 screenshots in {time.perf_counter() - t0:.2f} s -> {out}/")
    print(summary)


if __name__ == "__main__":
    main()
