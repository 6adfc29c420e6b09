"""``python main.py watch | drive | compare``: open the desktop app straight in a mode (or record it headless).

    python main.py watch --policy coil --track monza
    python main.py watch --policy guide:racing --track clover --time-warp 4
    python main.py drive --track kidney
    python main.py compare coil ppo bc guide:centre --track esses
    python main.py watch --policy coil --track monza --record run.gif   # one lap, no display needed
"""

from __future__ import annotations

from pathlib import Path

from coil_lab.app.options import add_commands, options_from_args
from coil_lab.cli.args import check_output_file
from coil_lab.errors import UserError

MAX_RECORD_FPS = 120


def register(sub) -> None:
    add_commands(sub, func=cmd_app)


def cmd_app(args) -> int:
    from coil_lab.app.main import record, run_app, screenshot, summary_line  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    options = options_from_args(args)
    if getattr(args, "record", None):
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
    if getattr(args, "screenshot", None):  # a screenshot alone: drawn off-screen, no display needed

        check_output_file(args.screenshot, "--screenshot")
        try:
            shot = screenshot(options, args.screenshot, frames=args.frames)
        except ValueError as exc:
            raise UserError(str(exc)) from None
        print(f"wrote {shot['path']}: the app's window ({shot['size'][0]}x{shot['size'][1]}) after "
              f"{shot['frames']} frames")
        return 0

    return run_app(options, args.frames)
