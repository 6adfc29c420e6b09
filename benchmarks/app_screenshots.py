"""Screenshots of every mode of the desktop app, without a display (SDL's dummy video driver).

    python benchmarks/app_screenshots.py [--out screenshots/app] [--size 1280x720]

Writes one PNG per scene — watch, takeover, drive, compare, crash, free
camera, help, and a small window — so the app can be reviewed anywhere.
Frames advance at a fixed 1/60 s, so the pictures are the same on every run.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import pygame  # noqa: E402

from coil_lab.app.app import App, AppOptions  # noqa: E402

DT = 1.0 / 60.0


def key(k, down=True, mod=0):
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN if down else pygame.KEYUP, key=k, mod=mod,
                                         unicode="", scancode=0))


def shoot(out: Path, name: str, options: AppOptions, frames: int, script=None) -> Path:
    app = App(options)
    try:
        for i in range(frames):
            if script is not None:
                script(app, i)
            app.frame(DT)
        path = out / f"{name}.png"
        app.screenshot(path)
        app.toasts = []
    finally:
        app.close()
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="screenshots/app")
    ap.add_argument("--size", default="1280x720")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    size = tuple(int(v) for v in args.size.split("x"))
    base = dict(size=size, fixed_dt=DT, output_dir=str(out))
    t0 = time.perf_counter()
    shots = []

    shots.append(shoot(out, "watch", AppOptions(mode="watch", drivers=["coil"], track="monza", **base), 420))

    def takeover(app, i):  # the human steers left for a moment: the chart shades it violet
        if i == 300:
            key(pygame.K_LEFT)
        if i == 306:
            key(pygame.K_LEFT, down=False)
    shots.append(shoot(out, "takeover", AppOptions(mode="watch", drivers=["coil"], track="clover", **base), 330,
                       takeover))

    def drive(app, i):
        if i == 5:
            key(pygame.K_UP)
        if i in (150, 260):
            key(pygame.K_RIGHT)
        if i in (175, 280):
            key(pygame.K_RIGHT, down=False)
    shots.append(shoot(out, "drive", AppOptions(mode="drive", track="kidney", **base), 300, drive))

    shots.append(shoot(out, "compare", AppOptions(mode="compare", track="esses",
                                                  drivers=["coil", "guide:racing", "guide:straights",
                                                           "guide:noisy:0.3:1"], **base), 700))

    def crash(app, i):  # steer hard left into the cones, then let the car coast through them
        if i == 120:
            key(pygame.K_LEFT)
    shots.append(shoot(out, "crash", AppOptions(mode="watch", drivers=["guide:centre"], track="hairpin",
                                                zoom=40.0, **base), 200, crash))

    shots.append(shoot(out, "free_camera", AppOptions(mode="compare", track="monza", follow=False,
                                                      drivers=["guide:centre", "guide:racing"], speed=4.0, **base),
                       420))

    def helpscreen(app, i):
        if i == 10:
            app.help_visible = True
    shots.append(shoot(out, "help", AppOptions(mode="watch", drivers=["coil"], track="monza", **base), 30,
                       helpscreen))

    small = dict(base, size=(960, 600))
    shots.append(shoot(out, "small_window", AppOptions(mode="watch", drivers=["guide:racing"], track="snake",
                                                       **small), 240))
    for p in shots:
        print(p)
    print(f"{len(shots)} screenshots in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
