"""``python main.py watch | drive | compare``: open the desktop app straight in a mode (or record it headless).

    python main.py watch --policy coil --track monza
    python main.py watch --policy guide:racing --track clover --time-warp 4
    python main.py drive --track kidney
    python main.py compare coil ppo bc guide:centre --track esses
    python main.py watch --policy coil --track monza --record run.gif   # one lap, no display needed
"""

from __future__ import annotations

from pathlib import Path

from coil_lab.cli.args import check_output_file, positive_float, positive_int, seed
from coil_lab.cli.errors import UserError

MAX_RECORD_FPS = 120

POLICY_HELP = ("coil, ppo, bc, guide:NAME (centre, racing, straights, noisy:SIGMA, random), human, "
               "or a model file (models/coil.zip, bc:models/bc.skops)")


def _common(p, record: bool = True) -> None:
    p.add_argument("--track", default=None,
                   help="shipped track name or a track file (default: a test track of the driver's world)")
    p.add_argument("--laps", type=positive_int, default=3, help="laps per episode (default 3, as in the paper)")
    p.add_argument("--time-warp", "--speed", dest="time_warp", type=float, default=None,
                   choices=[0.25, 0.5, 1, 2, 4, 8, 16],
                   help="simulated seconds per wall-clock second (default: the paper's rate, x2 in its world); "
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
        p.add_argument("--screenshot", metavar="PNG", help="with --record: also save the last frame as a PNG")


def add_window_options(p, dest: str = "") -> None:
    """--size, --ui-scale and --fullscreen (``dest`` prefixes their names in the namespace)."""
    p.add_argument("--size", dest=f"{dest}size", default=None, metavar="WxH",
                   help="window size, for example 1024x600 (default: 1280x720, or less to fit the screen)")
    p.add_argument("--ui-scale", dest=f"{dest}ui_scale", type=float, default=None, metavar="X",
                   help="text and panels X times their automatic size (0.6 to 2.5; default: the saved setting, "
                        "which Ctrl +/- changes)")
    p.add_argument("--fullscreen", dest=f"{dest}fullscreen", action="store_true",
                   help="open full screen (F11 toggles)")


def window_options(size, ui_scale, fullscreen) -> dict:
    """AppOptions fields from the window options (a one-line UserError for a bad value)."""
    out = {"ui_scale": _ui_scale(ui_scale), "fullscreen": bool(fullscreen), "fit_screen": size is None}
    if size is not None:
        out["size"] = _size(size)
    return out


def register(sub) -> None:
    p = sub.add_parser("watch", help="open the app: watch a driver lap a track, take the wheel any time")
    p.add_argument("--policy", default="coil", help=POLICY_HELP + " (default: coil)")
    _common(p)
    p.set_defaults(func=cmd_app, mode="watch")

    p = sub.add_parser("drive", help="open the app: drive the track yourself, reward shown as you drive")
    _common(p, record=False)
    p.set_defaults(func=cmd_app, mode="drive", policy="human")

    p = sub.add_parser("compare", help="open the app: several drivers on one track as ghost cars, with lap times")
    p.add_argument("policies", nargs="*", default=["coil", "ppo", "bc", "guide:centre"],
                   help=POLICY_HELP + " (default: coil ppo bc guide:centre)")
    _common(p)
    p.set_defaults(func=cmd_app, mode="compare")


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


def options_from_args(args):
    from coil_lab.app.app import AppOptions
    from coil_lab.tracks import TrackError, load_track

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
                      seed=args.seed, **window)


def _ui_scale(value):
    if value is not None and not 0.6 <= value <= 2.5:
        raise UserError(f"--ui-scale {value:g}: expected a factor from 0.6 to 2.5")
    return value


def cmd_app(args) -> int:
    options = options_from_args(args)
    if getattr(args, "record", None):
        from coil_lab.app.main import record, summary_line

        if not str(args.record).lower().endswith((".gif", ".mp4")):
            raise UserError(f"--record {args.record}: the file must end in .gif or .mp4")
        check_output_file(args.record, "--record")  # before the first frame
        if args.fps is not None and not 1 <= args.fps <= MAX_RECORD_FPS:
            raise UserError(f"--fps {args.fps:g}: a recording's frame rate is 1..{MAX_RECORD_FPS} frames a second")
        if args.screenshot:
            check_output_file(args.screenshot, "--screenshot")
        try:
            summary = record(options, args.record, frames=args.frames, seconds=args.seconds, fps=args.fps,
                             screenshot=args.screenshot)
        except ValueError as exc:  # a driver that could not be loaded (RecordRefused), a bad format
            raise UserError(str(exc)) from None
        if not Path(args.record).is_file() or Path(args.record).stat().st_size == 0:
            raise UserError(f"--record {args.record}: the recording was not written")  # never claim a file
        print(summary_line(summary))
        return 0
    from coil_lab.app.main import run_app

    return run_app(options, args.frames)
