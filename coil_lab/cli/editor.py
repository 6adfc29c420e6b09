"""``python main.py editor [TRACK]``: the track editor window (the editor itself lives in ``track_editor/``)."""

from __future__ import annotations

import os
from pathlib import Path

from coil_lab.cli.args import check_output_file
from coil_lab.errors import UserError
from coil_lab.tracks import track_names, tracks_dir
from track_editor import run_editor


def register(sub) -> None:
    p = sub.add_parser("editor", help="draw, edit, validate and test-drive cone tracks (a window)")
    p.add_argument("track", nargs="?", help="a shipped track name or a JSON file to open (default: a new track)")
    p.add_argument("--size", help="window size WIDTHxHEIGHT (default: 85 %% of the screen; F11 toggles full screen)")
    p.add_argument("--fullscreen", action="store_true", help="open full screen (F11 toggles)")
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
    size = None  # fit the screen
    if args.size is not None:
        try:
            w, h = (int(v) for v in args.size.lower().split("x"))
        except ValueError:
            raise UserError(f"--size must look like 1360x860, got {args.size!r}") from None
        if w < 320 or h < 240:
            raise UserError(f"--size {args.size}: give at least 320x240")
        size = (w, h)
    path = resolve_track_path(args.track)
    if args.screenshot:
        check_output_file(args.screenshot, "--screenshot")

        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

    return run_editor(path, size=size, screenshot=args.screenshot, driver=args.driver,
                      fullscreen=bool(getattr(args, "fullscreen", False)))
