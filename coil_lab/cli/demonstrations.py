"""``python main.py demos``: a guide drives laps of each track; every (observation, guide action) pair is saved."""

from __future__ import annotations

from coil_lab.cli.args import check_output_file, positive_int, seed, track_spec
from coil_lab.errors import UserError
from coil_lab.guides import DEFAULT_GUIDE
from coil_lab.tracks import TrackError


def register(sub) -> None:
    p = sub.add_parser("demos", help="record a guide's demonstrations (observation, action pairs) for BC")
    p.add_argument("--guide", default=DEFAULT_GUIDE, help="guide spec (centre, racing, noisy:0.1, bc:PATH, ...)")
    p.add_argument("--tracks", type=track_spec, default="train",
                   help="track set, names or files (default: the 7 training tracks)")
    p.add_argument("--laps", type=positive_int, default=3)
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("-o", "--output", default="data/demos.npz", help="output .npz (default data/demos.npz)")
    p.set_defaults(func=cmd_demos)


def cmd_demos(args) -> int:
    from coil_lab.agents.bc import collect_demos, save_demos  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    if args.laps < 1:
        raise UserError(f"--laps must be at least 1, got {args.laps}")
    output = args.output if str(args.output).endswith(".npz") else str(args.output) + ".npz"
    check_output_file(output)
    try:
        demos = collect_demos(args.guide, args.tracks, args.laps, args.seed)
    except (TrackError, ValueError) as exc:
        raise UserError(str(exc)) from None
    try:
        path = save_demos(args.output, demos)
    except OSError as exc:
        raise UserError(f"{args.output}: cannot write it ({exc.strerror or exc})") from None
    for ep in demos["meta"]["episodes"]:
        status = f"crashed ({ep['crash']})" if ep["crash"] else ("finished" if ep["laps"] >= args.laps else "timed out")
        print(f"{ep['track']:10s} {status:18s} laps {ep['laps']}/{args.laps}  pairs {ep['steps']}")
    print(f"{demos['meta']['pairs']} pairs from guide {args.guide} -> {path}")
    return 0
