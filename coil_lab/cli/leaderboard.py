"""``python main.py leaderboard``: the class leaderboard of this machine (each student's best whole lap on each
track, kept in the settings folder by the app's Drive mode); ``--csv`` exports it, ``--clear`` empties it.

    python main.py leaderboard                    # print it
    python main.py leaderboard --csv board.csv    # export it (written atomically)
    python main.py leaderboard --clear            # the teacher empties it (asks first; --yes does not)
"""

from __future__ import annotations

import sys

from coil_lab.errors import UserError
from coil_lab.fileio import atomic_write_text


def register(sub) -> None:
    p = sub.add_parser("leaderboard", help="the class leaderboard: best laps on each track on this machine "
                                           "(--csv exports it, --clear empties it)")
    p.add_argument("--track", help="only this track")
    p.add_argument("--csv", metavar="OUT", help="write the board as CSV (track, place, name, lap time, date)")
    p.add_argument("--clear", action="store_true", help="forget every lap on the board (asks first)")
    p.add_argument("--yes", action="store_true", help="with --clear: do not ask")
    p.set_defaults(func=cmd_leaderboard)


def cmd_leaderboard(args) -> int:
    from coil_lab.app.class_board import Board  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    board = Board()
    if board.problem:
        print(board.problem, file=sys.stderr)
    if args.clear:
        return _clear(board, args.yes)
    if args.track is not None:
        board.tracks = {k: v for k, v in board.tracks.items() if k == args.track}
    if args.csv:
        try:
            atomic_write_text(args.csv, board.csv())
        except OSError as exc:
            raise UserError(f"--csv {args.csv}: {exc.strerror or exc}") from None
        print(f"wrote {args.csv}: {board.laps} lap{'s' if board.laps != 1 else ''} on {len(board.tracks)} "
              f"track{'s' if len(board.tracks) != 1 else ''}")
        return 0
    print(f"class leaderboard: {board.path}")
    if not board.tracks:
        print("  no laps yet (a whole lap driven in Drive mode goes on it)")
    for track, entries in sorted(board.tracks.items()):
        print(f"  {track}")
        for i, e in enumerate(entries):
            print(f"    {i + 1:2d}. {e['name']:<24} {e['time']:8.2f} s   {e['date']}")
    return 0


def _clear(board, yes: bool) -> int:
    n = board.laps
    if n == 0 and not board.broken:
        print(f"the class leaderboard {board.path} is already empty")
        return 0
    if not yes:
        if not sys.stdin.isatty():
            raise UserError(f"leaderboard --clear would forget {n} laps: add --yes to clear without asking "
                            "(no terminal to ask on)")
        answer = input(f"Forget all {n} laps on {len(board.tracks)} tracks of {board.path}? [y/N] ")
        if answer.strip().lower() not in ("y", "yes"):
            print("kept the leaderboard")
            return 1
    try:
        board.clear()
    except OSError as exc:
        raise UserError(f"{board.path}: cannot clear it: {exc.strerror or exc}") from None
    print(f"cleared the class leaderboard {board.path} ({n} laps forgotten)")
    return 0
