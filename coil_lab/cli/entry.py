"""``python main.py``'s parser and entry point (re-exported by :mod:`coil_lab.cli`).

The subcommand modules are imported by name (``COMMANDS``) as the parser is built; they import
:class:`~coil_lab.errors.UserError` from :mod:`coil_lab.errors` (the lowest layer, so the app raises the
same one), never this module or the package, so no two modules of the CLI import each other.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from coil_lab.app.options import add_window_options
from coil_lab.cli.args import check_outputs
from coil_lab.cli.demo import default_demo
from coil_lab.errors import UserError

COMMANDS = ["tracks", "demo", "editor", "demonstrations", "train", "eval", "app", "reproduce", "robot", "virtual_robot",
            "transfer", "robot_bridge", "robot_estop", "lesson", "study", "learn",
            "leaderboard"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python main.py",
        description="COIL Lab: a 2D driving lab for Contextual Online Imitation Learning. "
                    "Run without a subcommand to open the desktop demo.",
    )
    demo = parser.add_argument_group("the desktop demo (no COMMAND)")
    add_window_options(demo, dest="demo_")
    demo.add_argument("--frames", dest="demo_frames", type=int, default=None, help="quit after this many frames")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"coil_lab.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    for stream in (sys.stdout, sys.stderr):  # a file name or track name that is not printable text: escape it
        if hasattr(stream, "reconfigure"):
            try:
                stream.reconfigure(errors="backslashreplace")
            except (ValueError, OSError):  # pragma: no cover - a stream that cannot be reconfigured
                pass
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command is None:
            return default_demo(args)
        check_outputs(args)  # every output path, before the command runs anything (cli/args.OUTPUTS)
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (`tracks list | head`): stop quietly, as other tools do
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so the interpreter's final flush does not fail again
        return 141  # 128 + SIGPIPE, as a shell reports a writer stopped by a closed pipe
