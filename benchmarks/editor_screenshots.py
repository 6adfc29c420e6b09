"""Screenshots of the track editor (no window needed): drawing, a problem, a test-drive, the help overlay.

    python benchmarks/editor_screenshots.py [--out shots/]

Writes editor_draw.png, editor_problem.png, editor_drive.png, editor_help.png
and prints how long the scripted session took.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import pygame  # noqa: E402

from track_editor.app import EditorApp  # noqa: E402


def click(app: EditorApp, world, button: int = 1) -> None:
    px = tuple(int(v) for v in app.to_screen([world])[0])
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=px, rel=(0, 0), buttons=(0, 0, 0)))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=px, button=button))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=px, button=button))
    app.step()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="shots", help="folder for the PNGs")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    app = EditorApp(size=(1360, 860))
    app.camera.scale = 16.0
    app.step()
    for k in range(10):
        a = 2 * math.pi * k / 10
        r = 20 + 3 * math.cos(2 * a)
        click(app, (r * math.cos(a), 0.7 * r * math.sin(a)))
    app.set_tool("select")
    app.step()
    app.screenshot(str(out / "editor_draw.png"))
    # Drag a control point into the track: the cones cross.
    app.set_tool("centre")
    p = app.doc.state.control_points[2]
    q = app.doc.state.control_points[7]
    src = tuple(int(v) for v in app.to_screen([p])[0])
    dst = tuple(int(v) for v in app.to_screen([(p * 0.25 + q * 0.75)])[0])
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=src, button=1))
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=dst, rel=(0, 0), buttons=(1, 0, 0)))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=dst, button=1))
    app.step()
    app.step()
    app.screenshot(str(out / "editor_problem.png"))
    app.undo()
    app.start_drive()
    for _ in range(120):
        app.step(1 / 15)
    app.screenshot(str(out / "editor_drive.png"))
    app.finish_drive()
    app.step()
    app.screenshot(str(out / "editor_drive_done.png"))
    app.toggle_help()
    app.step()
    app.screenshot(str(out / "editor_help.png"))
    print(f"scripted session and 5 screenshots in {time.perf_counter() - t0:.2f} s -> {out}/")
    print(app.drive.result.summary() if app.drive else "no drive")
    pygame.quit()


if __name__ == "__main__":
    main()
