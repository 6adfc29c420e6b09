"""``python main.py editor [TRACK]``: the track editor window (the editor itself lives in ``track_editor/``)."""

from __future__ import annotations

import os
from pathlib import Path

from coil_lab.app.options import add_window_options, window_options
from coil_lab.cli.args import check_output_file
from coil_lab.errors import UserError
from coil_lab.tracks import track_names, tracks_dir


def register(sub) -> None:
    p = sub.add_parser("editor", help="draw, edit, validate and test-drive cone tracks (a window)")
    p.add_argument("track", nargs="?", help="a shipped track name or a JSON file to open (default: a new track)")
    add_window_options(p)  # --size, --ui-scale, --fullscreen: the app's, with its bounds
    p.add_argument("--driver", default="guide:centre", help="who test-drives: guide:centre (default) or a model file")
    p.add_argument("--screenshot", metavar="PNG", help="draw one frame into this PNG and exit (no window needed)")
    p.set_defaults(func=cmd_editor)


def resolve_track_path(track: str | None) -> str | None:
    """A file path for ``track``: an existing file, or a shipped track's name."""
    if track is None:
        return None
    path = Path(track)
    if path.exists():
        return str(path)

    candidate = tracks_dir() / f"{track}.json"
    if candidate.exists():
        return str(candidate)
    raise UserError(f"{track}: no such file or shipped track; shipped tracks are: {', '.join(track_names())}")


def cmd_editor(args) -> int:
    from track_editor import run_editor  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    window = window_options(args.size, args.ui_scale, args.fullscreen)  # a one-line UserError for a bad value
    path = resolve_track_path(args.track)
    if args.screenshot:
        check_output_file(args.screenshot, "--screenshot")

        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

    return run_editor(path, size=window.get("size"), screenshot=args.screenshot, driver=args.driver,
                      ui_scale=window["ui_scale"], fullscreen=window["fullscreen"])
