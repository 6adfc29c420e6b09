"""How the app opens: :class:`AppOptions`, and the ``watch``, ``drive`` and ``compare`` commands that fill them.

The one definition of those three commands' arguments: the CLI adds them to ``python main.py``
(:mod:`coil_lab.cli.app`, which also records a run headless), and the app parses a lesson step's
``python main.py watch ...`` command with them (:func:`parse_command`), so the app never imports the CLI.
A bad value is a one-line :class:`~coil_lab.errors.UserError`.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field

from coil_lab.argtypes import positive_float, positive_int, seed
from coil_lab.errors import UserError
from coil_lab.tracks import TrackError, load_track
from coil_lab.ui.settings import UI_SCALE_RANGE


@dataclass
class AppOptions:
    """How the app opens. ``fixed_dt`` makes every frame last exactly that long (tests, benchmarks, recording)."""

    mode: str = "watch"
    drivers: list = field(default_factory=lambda: ["coil"])
    track: object = None  # a shipped name, a file, or a Track; None: a test track of the world (monza, lagoon)
    laps: int = 3
    time_warp: float | None = None  # simulated seconds per wall second; None: the paper's rate (×2 in its world)
    size: tuple = (1280, 720)
    fps: int = 60
    guides: list | None = None  # guides whose suggestions are drawn (default: the driver's, else centre)
    sidebar: bool = True
    follow: bool = True
    zoom: float | None = None  # pixels per metre when following; None: the sensor's view fills the free area
    seed: int = 0
    output_dir: str = "recordings"
    fixed_dt: float | None = None
    headless: bool = False  # no window, no widgets: draw the view on an off-screen surface (recording)
    config: object = None  # an EnvConfig (or its dict) for every car; None: the first model's world, else paper
    ui_scale: float | None = None  # × the automatic size; None: the saved setting (Ctrl +/−), else 1
    remember: bool = True  # save the UI scale to the settings file when it changes
    fit_screen: bool = False  # a window that fits the screen, not ``size`` (the command line's default window)
    fullscreen: bool = False  # open full screen (F11 toggles)
    adaptive: bool | None = None  # drop optional detail when frames cost too much; None: unless fixed_dt is set
    lesson: int | None = None  # open the lesson menu on this lesson (``python main.py lesson N``)
    demos_out: str = "my-laps.npz"  # where K saves your laps as demonstrations (coil_lab.app.my_laps)


POLICY_HELP = ("coil, ppo, bc, guide:NAME (centre, racing, straights, noisy:SIGMA, random), human, "
               "or a model file (models/coil.zip, bc:models/bc.skops)")


def _common(p, record: bool = True) -> None:
    p.add_argument("--track", default=None,
                   help="shipped track name or a track file (default: a test track of the driver's world)")
    p.add_argument("--laps", type=positive_int, default=3, help="laps per episode (default 3, as in the paper)")
    p.add_argument("--time-warp", "--speed", dest="time_warp", type=float, default=None,
                   choices=[0.25, 0.5, 1, 2, 4, 8, 16],
                   help="simulated seconds per wall-clock second (default: the paper's rate, x2 in its world; "
                        "x1 in drive); "
                        "the physics step never changes (--speed: its old name, still taken)")
    p.add_argument("--guides", help="comma list of guides whose suggestions are drawn (default: the driver's)")
    add_window_options(p)
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--no-sidebar", action="store_true", help="open without the widget sidebar (F2 shows it)")
    p.add_argument("--free-camera", action="store_true", help="start with the whole track in view")
    p.add_argument("--frames", type=positive_int, help="quit after this many frames (scripted runs)")
    if record:
        p.add_argument("--record", metavar="OUT", help="no window: record the app's view to OUT (.gif or .mp4)")
        p.add_argument("--seconds", type=positive_float, default=None,
                       help="length of a --record run (default: until the first lap is done, and 1 s more)")
        p.add_argument("--fps", type=positive_float,
                       help="frames per second of a --record run (default: 20 GIF, 30 MP4)")
        p.add_argument("--screenshot", metavar="PNG", help="save the last frame as a PNG: with --record, of the recording; alone, of the window "
                            "drawn off-screen for --frames frames (default 2 s; no display needed)")


def add_window_options(p, dest: str = "") -> None:
    """--size, --ui-scale and --fullscreen (``dest`` prefixes their names in the namespace)."""
    p.add_argument("--size", dest=f"{dest}size", default=None, metavar="WxH",
                   help="window size, for example 1024x600 (default: one that fits the screen, 85%% of it; "
                        "the text follows the window's size)")
    p.add_argument("--ui-scale", dest=f"{dest}ui_scale", type=float, default=None, metavar="X",
                   help="text and panels X times their automatic size, which follows the screen (0.6 to 2.5; "
                        "default: the saved setting, which Ctrl +/- changes)")
    p.add_argument("--fullscreen", dest=f"{dest}fullscreen", action="store_true",
                   help="open full screen (F11 toggles)")


def window_options(size, ui_scale, fullscreen) -> dict:
    """AppOptions fields from the window options (a one-line UserError for a bad value)."""
    out = {"ui_scale": _ui_scale(ui_scale), "fullscreen": bool(fullscreen), "fit_screen": size is None}
    if size is not None:
        out["size"] = _size(size)
    return out


def add_commands(sub, func=None) -> None:
    """The ``watch``, ``drive`` and ``compare`` subcommands on ``sub`` (argparse subparsers); ``func`` is each
    one's ``func`` default (the CLI's: open or record the app)."""
    p = sub.add_parser("watch", help="open the app: watch a driver lap a track, take the wheel any time")
    p.add_argument("--policy", default="coil", help=POLICY_HELP + " (default: coil)")
    _common(p)
    p.set_defaults(func=func, mode="watch")

    p = sub.add_parser("drive", help="open the app: drive the track yourself, reward shown as you drive; "
                                     "K records your laps as demonstrations")
    _common(p, record=False)
    p.add_argument("--demos-out", default="my-laps.npz",
                   help="where K saves your laps as demonstrations, the .npz `demos` writes (default my-laps.npz)")
    p.set_defaults(func=func, mode="drive", policy="human")

    p = sub.add_parser("compare", help="open the app: several drivers on one track as ghost cars, with lap times")
    p.add_argument("policies", nargs="*", default=["coil", "ppo", "bc", "guide:centre"],
                   help=POLICY_HELP + " (default: coil ppo bc guide:centre)")
    _common(p)
    p.set_defaults(func=func, mode="compare")


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise UserError(f"--size {text!r}: expected WIDTHxHEIGHT, for example 1280x720") from None
    if w < 640 or h < 480:
        raise UserError(f"--size {text!r}: the app needs at least 640x480")
    if w > 8192 or h > 8192:
        raise UserError(f"--size {text!r}: at most 8192x8192")
    return w, h


def options_from_args(args) -> AppOptions:
    """:class:`AppOptions` from the parsed arguments of a watch, drive or compare command."""
    try:
        track = load_track(args.track) if args.track is not None else None
    except TrackError as exc:
        raise UserError(str(exc)) from None
    if args.mode == "compare":
        drivers = list(args.policies)
        if not 1 <= len(drivers) <= 6:
            raise UserError(f"compare takes 1 to 6 drivers, got {len(drivers)}")
    else:
        drivers = [args.policy]
    if args.laps < 1:
        raise UserError(f"--laps must be at least 1, got {args.laps}")
    time_warp = None if args.time_warp is None else float(args.time_warp)
    window = window_options(args.size, args.ui_scale, args.fullscreen)
    return AppOptions(mode=args.mode, drivers=drivers, track=track, laps=args.laps, time_warp=time_warp,
                      guides=[g.strip() for g in args.guides.split(",") if g.strip()]
                      if args.guides else None, sidebar=not args.no_sidebar, follow=not args.free_camera,
                      seed=args.seed, demos_out=getattr(args, "demos_out", None) or "my-laps.npz", **window)


def _ui_scale(value):
    lo, hi = UI_SCALE_RANGE
    if value is not None and not lo <= value <= hi:
        raise UserError(f"--ui-scale {value:g}: expected a factor from {lo:g} to {hi:g}")
    return value


class _CommandParser(argparse.ArgumentParser):
    """An argument parser that raises what it would print and exit with (inside the app: a message, not an exit)."""

    def error(self, message):
        raise UserError(message)


def parse_command(argv) -> AppOptions:
    """:class:`AppOptions` for ``python main.py ARGV``, a watch, drive or compare command: a UserError naming
    what is wrong for anything else (argparse's own message: an unknown command, a bad or missing value)."""
    parser = _CommandParser(prog="python main.py")
    add_commands(parser.add_subparsers(dest="command", metavar="COMMAND", required=True))
    return options_from_args(parser.parse_args(list(argv)))
