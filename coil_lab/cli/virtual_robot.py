"""``python main.py virtual-robot``: a simulated robot, an RPLidar emulator on TCP and a UDP command receiver."""

from __future__ import annotations

import dataclasses
import ipaddress
import json
import signal
import sys

from coil_lab.cli.robot_options import common_args, limit_args
from coil_lab.errors import UserError
from coil_lab.robot.command import CommandError
from coil_lab.tracks import TrackError, load_track


def register(sub) -> None:
    v = sub.add_parser("virtual-robot", help="a simulated robot: RPLidar emulator on TCP + UDP command receiver")
    v.add_argument("--track", default="lagoon", help="track name or file (default lagoon, a test track of the paper world)")
    v.add_argument("--lidar-port", type=int, default=5600, help="TCP port of the emulated lidar (default 5600)")
    v.add_argument("--host", default="127.0.0.1", help="lidar listen address (non-loopback needs --allow-remote)")
    v.add_argument("--cmd", default="udp://127.0.0.1:5601", help="UDP address to receive commands on")
    v.add_argument("--noise", type=float, default=0.0, help="lidar range noise, m (std)")
    v.add_argument("--dropout", type=float, default=0.0, help="probability a lidar sample has no return")
    v.add_argument("--samples", type=int, default=360, help="samples per rotation (angular resolution)")
    v.add_argument("--scan-hz", type=float, default=5.5, help="rotations per second (A1: 5.5-10)")
    v.add_argument("--mount", help="lidar position on the car: X,Y,YAW (m forward, m left, deg)")
    v.add_argument("--cone-sizes", help="LEFT,RIGHT cone radii the lidar sees, m (two sizes for --classify size)")
    v.add_argument("--lockstep", action="store_true", help="wait for each command after each scan (as fast as the CPU)")
    v.add_argument("--time-scale", type=float, default=1.0, help="simulated seconds per wall second (real-time mode)")
    v.add_argument("--laps", type=int, default=0, help="stop after this many laps (default: run until Ctrl-C)")
    v.add_argument("--duration", type=float, default=float("inf"), help="simulated seconds to run")
    v.add_argument("--timeout", type=float, help="stop the car after this long without a valid command, s "
                                                 "(default 0.5)")
    limit_args(v, "refuse commands with")
    common_args(v)
    v.set_defaults(func=cmd_virtual)


def cmd_virtual(args) -> int:
    from coil_lab.cli.robot_options import (  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
        check_flags,
        mount,
        on_sigterm,
        radii,
        real_time_process,
        robot_config,
        robot_key,
        world,
    )
    from coil_lab.robot.limits import A1_SAMPLE_US  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.robot.virtual import LidarSimConfig, VirtualRobot  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    check_flags(args, (("--timeout", "timeout", "timeout_s"), ("--time-scale", "time_scale", "time_scale"),
                        ("--lidar-port", "lidar_port", "port"), ("--duration", "duration", "duration_s"),
                        ("--noise", "noise", "noise_m"), ("--dropout", "dropout", "dropout"),
                        ("--samples", "samples", "samples"), ("--scan-hz", "scan_hz", "scan_hz"),
                        ("--laps", "laps", "laps")))

    period_us = 1e6 / (args.samples * args.scan_hz)
    if not A1_SAMPLE_US[0] <= period_us <= A1_SAMPLE_US[1]:
        raise UserError(f"--samples {args.samples} at --scan-hz {args.scan_hz:g} is {period_us:.0f} µs a sample; the "
                        f"link drives only on {A1_SAMPLE_US[0]}-{A1_SAMPLE_US[1]} µs (an A1: 125-500)")
    env = world(args)
    robot = robot_config(args, env)
    try:
        track = load_track(args.track)
    except TrackError as exc:
        raise UserError(str(exc)) from None
    left, right = radii(args.cone_sizes)
    try:
        lidar = LidarSimConfig(samples_per_scan=args.samples, scan_hz=args.scan_hz, noise_m=args.noise,
                               dropout=args.dropout, left_radius_m=left or 0.0, right_radius_m=right or 0.0)
        if args.mount:
            lidar = dataclasses.replace(lidar, mount=mount(args.mount))
    except ValueError as exc:
        raise UserError(str(exc)) from None

    try:
        if not args.allow_remote and not ipaddress.ip_address(args.host).is_loopback:
            raise UserError(f"--host {args.host} is not a loopback address; pass --allow-remote to listen on it")
    except ValueError:
        raise UserError(f"--host {args.host!r}: expected an IP address") from None
    try:
        vr = VirtualRobot(track, env, robot.scale, robot_key(args), lidar, args.host, args.lidar_port, args.cmd,
                          args.allow_remote, lockstep=args.lockstep, time_scale=args.time_scale,
                          max_speed=robot.max_speed, max_yaw_rate=robot.max_yaw_rate,
                          **({"command_timeout_s": args.timeout} if args.timeout is not None else {}))
    except (CommandError, OSError) as exc:
        raise UserError(str(exc)) from None
    print(f"virtual robot: track {track.name} ({track.length * robot.scale:.2f} m a lap), world {env.world}, "
          f"scale {robot.scale:g} m/unit; lidar {vr.lidar_url}, commands udp://{vr.cmd_address[0]}:"
          f"{vr.cmd_address[1]}{' (lockstep)' if args.lockstep else ''}", file=sys.stderr)
    old = signal.signal(signal.SIGTERM, on_sigterm)
    last_laps = [0]

    crashed = [False]

    def report(robot_):
        if robot_.laps > last_laps[0]:
            last_laps[0] = robot_.laps
            print(f"lap {robot_.laps}: {robot_.lap_times[-1]:.2f} s", file=sys.stderr)
        if robot_.crash is not None and not crashed[0]:
            crashed[0] = True
            print(f"crash: {robot_.crash} at {robot_.time:.1f} s", file=sys.stderr)

    real_time_process()
    try:
        vr.run(max_time=args.duration, laps=args.laps or None, on_step=report)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, old)
        vr.close()
    print(json.dumps(vr.status()))
    return 0
