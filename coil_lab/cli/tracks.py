"""``python main.py tracks ...``: list, show, validate, import, export and generate tracks."""

from __future__ import annotations

import json
import sys

from coil_lab.cli.args import check_output_file, positive_float, seed
from coil_lab.errors import UserError
from coil_lab.tracks import (
    TrackError,
    export_fs_csv,
    generate_track,
    import_fs_csv,
    import_original_csv,
    inspect_track,
    load_track,
    read_track_file,
    safe_name,
    save_track_json,
    track_names,
    track_sets,
)
from coil_lab.tracks.densify import check_spacing
from coil_lab.tracks.generator import KINDS
from coil_lab.tracks.io import csv_format, csv_header


def register(sub) -> None:
    p = sub.add_parser("tracks", help="list, show, validate, import, export and generate tracks")
    tsub = p.add_subparsers(dest="tracks_command", metavar="ACTION", required=True)

    q = tsub.add_parser("list", help="the shipped tracks and their sets")
    q.set_defaults(func=cmd_list)

    q = tsub.add_parser("show", help="summary of a track: length, width, cones, curvature")
    q.add_argument("name", help="shipped track name or a file")
    q.add_argument("--json", action="store_true", help="print the summary as JSON")
    q.set_defaults(func=cmd_show)

    q = tsub.add_parser("validate", help="check a track file against every track rule")
    q.add_argument("file")
    q.add_argument("--format", choices=["json", "original", "fs"], help="default: from the file")
    q.add_argument("--scale", type=positive_float, help="metres per unit (default 1: the original's units and FS "
                                                          "metres are the paper world's metres)")
    q.add_argument("--world", choices=["paper", "classic"], default="paper",
                   help="check against this world's car and sensor (default paper)")
    q.set_defaults(func=cmd_validate)

    q = tsub.add_parser("import", help="convert an original-simulator or Formula Student CSV to COIL Lab JSON")
    q.add_argument("file")
    q.add_argument("--format", choices=["original", "fs"],
                   help="default: from the file's header (,Cone_Type,... is original, tag,x,y is fs)")
    q.add_argument("--scale", type=positive_float,
                   help="metres per unit (default 1: the original's units and FS metres are the paper world's)")
    q.add_argument("--densify", type=float, default=None, metavar="M",
                   help="fs: add cones so no gap exceeds M metres (default 1.65, the original's spacing; 0: none; "
                        "otherwise 0.25 to 10)")
    q.add_argument("--world", choices=["paper", "classic"], default="paper",
                   help="check against this world's car and sensor (default paper)")
    q.add_argument("--name", help="track name (default: the file name)")
    q.add_argument("-o", "--output", required=True, help="JSON file to write")
    q.set_defaults(func=cmd_import)

    q = tsub.add_parser("export", help="write a track as a Formula Student tag,x,y CSV")
    q.add_argument("name", help="shipped track name or a file")
    q.add_argument("--format", choices=["fs"], default="fs")
    q.add_argument("-o", "--output", required=True)
    q.set_defaults(func=cmd_export)

    q = tsub.add_parser("generate", help="a random valid closed track from a seed")
    q.add_argument("--seed", type=seed, required=True)
    q.add_argument("--world", choices=["paper", "classic"], default="paper",
                   help="the kind of track and the rules it must pass (default paper: the original's kind)")
    q.add_argument("--name", help="track name (default: generated-SEED)")
    q.add_argument("-o", "--output", required=True, help="JSON file to write")
    q.set_defaults(func=cmd_generate)


def _write(writer, track, path) -> None:
    try:
        writer(track, path)
    except OSError as exc:
        raise UserError(f"{path}: cannot write it ({exc.strerror or exc})") from None


def _load(name: str):
    try:
        return load_track(name)
    except TrackError as exc:
        raise UserError(str(exc)) from None


def cmd_list(args) -> int:
    sets = track_sets()
    membership = {n: s for s, names in sets.items() for n in names}
    print(f"{'name':12s} {'set':13s} {'length':>9s} {'cones':>6s}  description")
    for name in track_names():
        track = _load(name)
        print(f"{name:12s} {membership.get(name, '-'):13s} {track.length:8.1f}m {track.cone_count:6d}  {track.description}")
    return 0


def cmd_show(args) -> int:
    track = _load(args.name)
    summary = track.summary()
    if args.json:
        print(json.dumps(summary, indent=1))
        return 0
    print(f"{track.name}: {track.description}")
    for key, value in summary.items():
        if key != "name":
            print(f"  {key:26s} {value}")
    return 0


def cmd_validate(args) -> int:
    try:
        track = read_track_file(args.file, args.format, args.scale)
    except TrackError as exc:
        raise UserError(str(exc)) from None
    problems, warnings = inspect_track(track, _rules(args.world))
    if not problems:
        _warn(args.file, warnings)
        s = track.summary()
        note = f"; {len(warnings)} warning{'s' if len(warnings) != 1 else ''}" if warnings else ""
        print(f"{args.file}: valid ({s['length_m']} m, {track.cone_count} cones, {s['direction']}{note})")
        return 0
    for p in problems:
        print(f"{args.file}: {p.location}: {p.message}")
    return 1


def _warn(path, warnings) -> None:
    """Each warning on one line of stderr, naming its place: the track is used all the same."""
    for w in warnings:
        print(f"warning: {path}: {w.location}: {w.message}", file=sys.stderr)


def _name(name):
    """``--name`` as given, or a one-line refusal: a track name is data, never a path."""
    if name is None:
        return None
    try:
        return safe_name(name)
    except TrackError as exc:
        raise UserError(f"--name: {exc}") from None


def _sniff_csv(path) -> str:
    """``original`` or ``fs`` from a CSV's header line (as :func:`~coil_lab.tracks.read_track_file` sniffs)."""
    try:
        head = csv_header(path)
    except TrackError as exc:
        raise UserError(str(exc)) from None
    fmt = csv_format(head)
    if fmt is None:
        raise UserError(f"{path}: not a track CSV I know (header {head[:40]!r}); "
                        "expected ',Cone_Type,Cone_X,Cone_Y' (original) or 'tag,x,y' (fs), or pass --format")
    return fmt


def cmd_import(args) -> int:
    check_output_file(args.output)
    name = _name(args.name)
    try:
        if args.densify is not None:
            check_spacing(args.densify, args.file)
        fmt = args.format or _sniff_csv(args.file)
        if fmt == "original":
            track = import_original_csv(args.file, 1.0 if args.scale is None else args.scale, name=name)
        else:
            track = import_fs_csv(args.file, 1.0 if args.scale is None else args.scale, name=name,
                                  densify_to=args.densify)
        problems, warnings = inspect_track(track, _rules(args.world))
        if problems:
            raise problems[0].as_error(track.source or track.name)
    except TrackError as exc:
        raise UserError(str(exc)) from None
    _warn(args.file, warnings)
    _write(save_track_json, track, args.output)
    print(f"wrote {args.output}: {track.name}, {track.length:.1f} m, {track.cone_count} cones")
    return 0


def cmd_export(args) -> int:
    check_output_file(args.output)
    track = _load(args.name)
    _write(export_fs_csv, track, args.output)
    print(f"wrote {args.output}: {len(track.left)} blue, {len(track.right)} yellow, 2 big_orange")
    return 0


def _rules(world: str):
    from coil_lab.env.track_rules import world_track_rules  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    return world_track_rules(world)


def cmd_generate(args) -> int:
    check_output_file(args.output)
    name = _name(args.name)
    try:
        track = generate_track(args.seed, KINDS[args.world], name=name or f"generated-{args.seed}",
                               rules=_rules(args.world))
    except ValueError as exc:
        raise UserError(str(exc)) from None
    _write(save_track_json, track, args.output)
    s = track.summary()
    print(f"wrote {args.output}: {track.description}; {s['length_m']} m, {track.cone_count} cones, "
          f"tightest turn {s['min_turn_radius_m']} m")
    return 0


