"""Screenshots of the desktop app at classroom sizes, without a display (SDL's dummy video driver).

    python benchmarks/app_screenshots.py [--out docs/screenshots] [--sizes 1024x600,1600x900,3840x2160]

Writes ``app-<scene>-<W>x<H>[-uiX].png``: at every size (and UI scale) the
watch mode (listening map on), compare mode with four ghost cars, and the
help's "What am I looking at" page; at the middle size also a takeover,
drive mode, a crash, the free camera, the keys page, the quit question and
the lesson menu; and the track editor at 3840x2160. Frames advance at a fixed 1/60 s and the
UI scale is the automatic one (no saved setting is read), so the pictures
are the same on every run. Look at them: nothing may hide the car, and no
panel or label may overlap another.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("COIL_LAB_CONFIG_DIR", tempfile.mkdtemp(prefix="coil-lab-shots-"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import pygame  # noqa: E402

from coil_lab.app.app import App, AppOptions  # noqa: E402

DT = 1.0 / 60.0
COMPARE = ["coil", "ppo", "bc", "guide:centre"]  # the shipped models: the classic world, on its monza


def key(k, down=True, mod=0, unicode=""):
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN if down else pygame.KEYUP, key=k, mod=mod,
                                         unicode=unicode, scancode=0))


ONLY: set = set()  # --only: the scenes to shoot (empty: all)


def shoot(out: Path, name: str, options: AppOptions, frames: int, script=None) -> Path | None:
    if ONLY and name not in ONLY:
        return None
    app = App(options)
    try:
        for i in range(frames):
            if script is not None:
                script(app, i)
            app.frame(DT)
        app.toasts = [t for t in app.toasts if "saved" not in t[0]]
        app.frame(0.0)
        scale = f"-ui{options.ui_scale:g}" if options.ui_scale not in (None, 1.0) else ""
        path = out / f"app-{name}-{options.size[0]}x{options.size[1]}{scale}.png"
        pygame.image.save(app.screen, str(path))
    finally:
        app.close()
    return path


def scenes_every_size(out, base) -> list[Path]:
    shots = [shoot(out, "watch", AppOptions(mode="watch", drivers=["guide:racing"], track="summit", **base), 900),
             shoot(out, "compare", AppOptions(mode="compare", drivers=COMPARE, track="monza", **base), 420)]

    def concepts(app, i):
        if i == 200:
            app.help_visible, app.help_page = True, 1
    shots.append(shoot(out, "help-concepts", AppOptions(mode="watch", drivers=["coil"], **base), 210, concepts))
    return shots


def scenes_middle_size(out, base) -> list[Path]:
    def takeover(app, i):  # you steer left a moment, straighten, hand back: violet on the chart and the path
        if i == 400:
            key(pygame.K_LEFT)
        if i == 402:
            key(pygame.K_LEFT, down=False)
            key(pygame.K_DOWN)
        if i == 404:
            key(pygame.K_DOWN, down=False)
        if i == 440:
            key(pygame.K_h, unicode="h")

    def drive(app, i):  # start, then a touch of right and straighten again
        if i == 5:
            key(pygame.K_UP)
        if i == 150:
            key(pygame.K_RIGHT)
        if i == 152:
            key(pygame.K_RIGHT, down=False)
            key(pygame.K_DOWN)
        if i == 160:
            key(pygame.K_DOWN, down=False)

    def crash(app, i):  # steer hard left into the cones, then let the car coast
        if i == 120:
            key(pygame.K_LEFT)

    def keys(app, i):
        if i == 20:
            app.help_visible, app.help_page = True, 0

    def quit_question(app, i):  # you drove a little, then pressed Esc: the app asks before quitting
        if i == 5:
            key(pygame.K_UP)
        if i == 7:
            key(pygame.K_UP, down=False)
        if i == 200:
            key(pygame.K_ESCAPE)
            key(pygame.K_ESCAPE, down=False)

    def lessons(app, i):  # F3, lesson 3: its goals and steps
        if i == 20:
            key(pygame.K_F3)
        if i == 22:
            key(pygame.K_3, unicode="3")

    return [
        shoot(out, "takeover", AppOptions(mode="watch", drivers=["coil"], **base), 500, takeover),
        shoot(out, "drive", AppOptions(mode="drive", track="harbour", **base), 260, drive),
        shoot(out, "crash", AppOptions(mode="watch", drivers=["guide:centre"], track="summit", **base), 220, crash),
        shoot(out, "free-camera", AppOptions(mode="compare", track="summit", follow=False,
                                             drivers=["guide:centre", "guide:racing"], **base), 420),
        shoot(out, "help-keys", AppOptions(mode="watch", drivers=["coil"], **base), 30, keys),
        shoot(out, "quit-question", AppOptions(mode="drive", track="harbour", **base), 210, quit_question),
        shoot(out, "lesson-menu", AppOptions(mode="watch", drivers=["guide:centre"], **base), 30, lessons),
    ]


def editor_4k(out) -> Path | None:
    """The track editor on a 3840x2160 screen: drawn at 1280x720 and shown 3x3 (the shared UI scale)."""
    if ONLY and "editor-4k" not in ONLY:
        return None
    from coil_lab.tracks import tracks_dir
    from track_editor.app import EditorApp

    app = EditorApp(str(tracks_dir() / "lagoon.json"), size=(3840, 2160))
    app.step()
    app.start_drive()
    for _ in range(40):
        app.step(0.1)
    path = out / "editor-drive-3840x2160.png"
    app.screenshot(str(path))
    pygame.display.quit()
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="docs/screenshots")
    ap.add_argument("--sizes", default="1024x600,1920x1080,1920x1080@2,3840x2160",
                    help="WxH, or WxH@X for UI scale X (default: %(default)s)")
    ap.add_argument("--middle", default="1920x1080", help="the size of the one-size scenes")
    ap.add_argument("--only", default="", help="comma list of scene names (default: every scene)")
    args = ap.parse_args(argv)
    ONLY.update(n for n in args.only.split(",") if n)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    shots = []
    for spec in args.sizes.split(","):
        dims, _, scale = spec.partition("@")
        size = tuple(int(v) for v in dims.split("x"))
        base = dict(size=size, fixed_dt=DT, output_dir=str(out), remember=False,
                    ui_scale=float(scale) if scale else None)
        shots += scenes_every_size(out, base)
    middle = tuple(int(v) for v in args.middle.split("x"))
    shots += scenes_middle_size(out, dict(size=middle, fixed_dt=DT, output_dir=str(out), remember=False))
    shots.append(editor_4k(out))
    shots = [p for p in shots if p is not None]
    for p in shots:
        print(p)
    print(f"{len(shots)} screenshots in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
