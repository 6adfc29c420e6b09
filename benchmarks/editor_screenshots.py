"""Screenshots of the track editor (no window needed): a scripted session on a paper-sized track.

    python benchmarks/editor_screenshots.py [--out docs/screenshots]

Writes editor-draw.png (a loop drawn by clicks), editor-problem.png (a control
point dragged across the track: the callouts), editor-problem-details.png (a
callout clicked open), editor-drive.png (a test-drive with the perception
overlays), editor-drive-done.png, editor-help.png and editor-small.png (the
smallest window, 900x640); with ``--loop-too-small``, only editor-loop-too-small-WxH.png at 1024x600,
1920x1080 and 3840x2160; prints how long the session took and how the drive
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


def loop_too_small(out: Path, sizes=((1024, 600), (1920, 1080), (3840, 2160))) -> list[str]:
    """editor-loop-too-small-WxH.png: a loop too small for its cones after a drag, its problem opened in the
    panel (the panel's long detail must end inside it), at each size with the editor's automatic scale."""
    from track_editor.app import EditorApp

    written = []
    for w, h in sizes:
        app = EditorApp(size=(w, h))
        pygame.event.clear()
        app.canvas.camera.scale = 60.0
        app.step()
        app.set_tool("centre")
        n = app.ui  # events are in window pixels, the editor draws n × n of them a pixel

        def at(world, app=app, n=n):
            return tuple(int(v) * n for v in app.to_screen([world])[0])

        for k in range(6):
            a = 2 * math.pi * k / 6
            p = at((2.6 * math.cos(a), 2.0 * math.sin(a)))
            post(pygame.MOUSEMOTION, pos=p, rel=(0, 0), buttons=(0, 0, 0))
            post(pygame.MOUSEBUTTONDOWN, pos=p, button=1)
            post(pygame.MOUSEBUTTONUP, pos=p, button=1)
            app.step()
        p = app.doc.state.control_points[1]
        src, dst = at(p), at(p * 1.08)
        post(pygame.MOUSEBUTTONDOWN, pos=src, button=1)
        post(pygame.MOUSEMOTION, pos=dst, rel=(0, 0), buttons=(1, 0, 0))
        post(pygame.MOUSEBUTTONUP, pos=dst, button=1)
        app.step()
        app.step()
        rects = app.panel.problem_rects
        if rects:  # open the first problem's details, as a click on it does
            c = (rects[0][0].centerx * n, rects[0][0].centery * n)
            post(pygame.MOUSEBUTTONDOWN, pos=c, button=1)
            post(pygame.MOUSEBUTTONUP, pos=c, button=1)
            app.step()
            app.step()
        name = out / f"editor-loop-too-small-{w}x{h}.png"
        app.screenshot(str(name))
        written.append(str(name))
        pygame.display.quit()
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="shots", help="folder for the PNGs")
    parser.add_argument("--loop-too-small", action="store_true",
                        help="only editor-loop-too-small-{1024x600,1920x1080,3840x2160}.png")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.loop_too_small:
        print("\n".join(loop_too_small(out)))
        return
    t0 = time.perf_counter()
    summary = session(out)
    print(f"scripted session and 7 screenshots in {time.perf_counter() - t0:.2f} s -> {out}/")
    print(summary)


if __name__ == "__main__":
    main()
