"""``python main.py transfer``: Table 3, each driver drives the virtual robot; lap time and smoothness."""

from __future__ import annotations

import dataclasses
import json
import os
import sys

from coil_lab.cli.args import check_output_dir
from coil_lab.cli.robot_options import common_args
from coil_lab.errors import UserError
from coil_lab.fileio import atomic_write_text
from coil_lab.tracks import TrackError, load_track


def register(sub) -> None:
    t = sub.add_parser("transfer", help="Table 3: each driver drives the virtual robot; lap time and smoothness")
    t.add_argument("--policies", default="guide,bc,ppo,coil", help="guide, bc, ppo, coil or any policy specs")
    t.add_argument("--track", default="lagoon")
    t.add_argument("--noise-levels", default="0", help="lidar range noise levels, m, comma-separated")
    t.add_argument("--attempts", type=int, default=3)
    t.add_argument("--laps", type=int, default=1)
    t.add_argument("--scan-hz", type=float, default=5.5)
    t.add_argument("--real-time", action="store_true",
                   help="run the virtual robot in real time (a lap takes its lap time) instead of lockstep")
    t.add_argument("--out", default="runs/transfer", help="folder for report.md and transfer.json")
    common_args(t, keys=False)  # each attempt makes its own random key and loopback ports
    t.set_defaults(func=cmd_transfer)


def cmd_transfer(args) -> int:
    from coil_lab.cli.robot_options import check_flags  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.robot.config import RobotConfig  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.robot.limits import check_cli  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.robot.transfer import format_report, transfer  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.robot.virtual import LidarSimConfig  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    check_flags(args, (("--attempts", "attempts", "attempts"), ("--laps", "laps", "transfer_laps"),
                        ("--scan-hz", "scan_hz", "scan_hz"), ("--speed", "speed", "speed"),
                        ("--scale", "scale", "scale")))
    policies = [p.strip() for p in args.policies.split(",") if p.strip()]
    if not policies:
        raise UserError(f"--policies {args.policies!r}: name at least one driver (guide, bc, ppo, coil or a spec)")
    check_output_dir(args.out, "--out")  # before any attempt is driven, not after all of them
    try:
        noise = [float(v) for v in args.noise_levels.split(",") if v.strip()]
    except ValueError:
        raise UserError(f"--noise-levels {args.noise_levels!r}: expected numbers in metres, comma-separated") from None
    if not noise:
        raise UserError(f"--noise-levels {args.noise_levels!r}: name at least one level (0 = none)")
    for level in noise:
        check_cli("--noise-levels", level, "noise_m")
    try:
        track = load_track(args.track)
    except TrackError as exc:
        raise UserError(str(exc)) from None
    robot = RobotConfig(**{k: v for k, v in (("speed", args.speed), ("scale", args.scale)) if v is not None})
    lidar = dataclasses.replace(LidarSimConfig(), scan_hz=args.scan_hz)

    def show(row):
        lt = "-" if row["lap_time"] is None else f"{row['lap_time']:.2f} s"
        print(f"{row['policy']:8s} noise {row['noise_m']:g} m: {row['completed']}/{row['attempts']} complete, "
              f"lap {lt}, smoothness {row['smoothness']:.3f}, watchdog stops {row['watchdog_stops']}",
              file=sys.stderr)

    try:
        result = transfer(policies, track, noise, args.attempts, args.laps, robot, lidar, args.world, progress=show,
                          real_time=args.real_time)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    os.makedirs(args.out, exist_ok=True)
    atomic_write_text(os.path.join(args.out, "transfer.json"), json.dumps(result, indent=1) + "\n")
    report = format_report(result)
    atomic_write_text(os.path.join(args.out, "report.md"), report)
    print(report)
    print(f"-> {args.out}/report.md, {args.out}/transfer.json")
    return 0
