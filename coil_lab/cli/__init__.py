"""``python main.py``: one entry point. No arguments opens the desktop demo; subcommands do the rest.

Each subcommand lives in its own module here with a ``register(subparsers)``
function that adds its parser and sets ``func`` (called with the parsed args,
returning an exit code). Add a module name to ``COMMANDS`` to add a subcommand.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMANDS = ["tracks", "demo", "editor", "demos", "train", "eval", "app", "reproduce", "robot", "lesson", "study"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python main.py",
        description="COIL Lab: a 2D driving lab for Contextual Online Imitation Learning. "
                    "Run without a subcommand to open the desktop demo.",
    )
    from coil_lab.cli.app import add_window_options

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
            from coil_lab.cli.demo import default_demo

            return default_demo(args)
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


class UserError(Exception):
    """An error the user can fix (bad file, bad value): printed as one line, exit code 2."""
