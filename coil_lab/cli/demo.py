"""``python main.py demo``: a headless drive — a driver laps a track and the result is printed.

Also what ``python main.py`` falls back to when the desktop app cannot open.
"""

from __future__ import annotations

import sys

import gymnasium as gym

import coil_lab  # noqa: F401
from coil_lab.app.options import window_options
from coil_lab.cli.args import check_output_file, positive_int, track_spec
from coil_lab.errors import UserError
from coil_lab.fileio import safe_filename
from coil_lab.guides.centre import CentreGuide
from coil_lab.tracks import TrackError, resolve_tracks


def register(sub) -> None:
    p = sub.add_parser("demo", help="headless drive: the centre guide laps a track and prints the result")
    p.add_argument("--track", type=track_spec, default="test",
                   help="track name, file or set (default: the 3 test tracks)")
    p.add_argument("--laps", type=positive_int, default=3)
    p.add_argument("--frame", help="save the last frame of each drive as a PNG with this prefix")
    p.set_defaults(func=cmd_demo)


def frame_path(prefix: str, track_name: str) -> str:
    """``--frame PREFIX``'s file for a track: the prefix, then the track's name made a safe file name
    (a name is data: ``../../x`` or ``/etc/x`` become ``x`` and ``etc_x``, inside the prefix's folder)."""
    return f"{prefix}{safe_filename(track_name, 'track')}.png"


def drive(track, laps: int = 3, frame: str | None = None) -> dict:
    from coil_lab.agents.rollout import rollout  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    env = gym.make("CoilLab/ConeTrack-v1", tracks=[track], laps=laps,
                   render_mode="rgb_array" if frame else None)
    ep = rollout(env, CentreGuide(), seed=0)
    info, ret = ep.info, ep.reward
    if frame:
        import pygame  # noqa: PLC0415 - heavy: pygame

        image = env.render()
        pygame.image.save(pygame.surfarray.make_surface(image.transpose(1, 0, 2)), frame_path(frame, track.name))
    env.close()
    return {"track": track.name, "laps": info["laps"], "crash": info["crash"], "lap_times": info["lap_times"],
            "return": ret}


def cmd_demo(args) -> int:
    try:
        tracks = resolve_tracks(args.track)
    except TrackError as exc:
        raise UserError(str(exc)) from None
    if args.frame:
        for track in tracks:
            check_output_file(frame_path(args.frame, track.name), "--frame")
    for track in tracks:
        r = drive(track, args.laps, args.frame)
        laps = ", ".join(f"{t:.1f}s" for t in r["lap_times"]) or "-"
        status = "finished" if r["laps"] >= args.laps else f"crashed ({r['crash']})" if r["crash"] else "timed out"
        print(f"{r['track']:10s} {status:18s} laps {r['laps']}/{args.laps}  lap times {laps}  reward {r['return']:.1f}")
    return 0


def default_demo(args=None) -> int:
    """``python main.py`` (with the window options, ``--size`` and the rest, or none): the desktop app when
    there is one, else a headless drive."""
    try:
        from coil_lab.app.main import run_default  # noqa: PLC0415 - optional: may be missing; the desktop app
    except ImportError:
        run_default = None
    if run_default is not None:
        window = window_options(getattr(args, "demo_size", None), getattr(args, "demo_ui_scale", None),
                                getattr(args, "demo_fullscreen", False))
        return run_default(getattr(args, "demo_frames", None), **window)
    print("The desktop app is not installed in this build; running a headless drive instead "
          "(python main.py --help lists every command).", file=sys.stderr)
    return cmd_demo(type("Args", (), {"track": "test", "laps": 3, "frame": None})())
