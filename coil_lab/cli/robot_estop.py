"""``python main.py robot-estop``: e-stop the robot from anywhere, a signed ESTOP frame the robot acknowledges."""

from __future__ import annotations

import sys

from coil_lab.cli.robot_options import key_args
from coil_lab.errors import UserError
from coil_lab.robot.command import CommandError, send_estop


def register(sub) -> None:
    e = sub.add_parser("robot-estop", help="e-stop the robot from anywhere: a signed ESTOP frame, latched "
                                           "until the robot side restarts")
    e.add_argument("--cmd", default="udp://127.0.0.1:5601", help="the robot's command address")
    e.add_argument("--wait", type=float, default=2.0,
                   help="seconds to keep retrying until the robot acknowledges (default 2)")
    key_args(e)
    e.set_defaults(func=cmd_estop)


def cmd_estop(args) -> int:
    """Exit 0 only when the robot side acknowledged the e-stop (a signed ESTOP_ACK); otherwise 1 and why."""
    from coil_lab.cli.robot_options import robot_key  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.robot.limits import check_cli  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    check_cli("--wait", args.wait, "estop_wait_s")
    key = robot_key(args, create=False)  # never a new key: one made here could only be the wrong one
    try:
        result = send_estop(args.cmd, key, args.allow_remote, timeout=args.wait)
    except CommandError as exc:
        raise UserError(str(exc)) from None
    if not result.acknowledged:
        print(f"error: E-STOP NOT confirmed: {result.reason}; the robot may still be moving", file=sys.stderr)
        return 1
    print(f"E-STOP {result.reason}: the robot side stays stopped until it is restarted", file=sys.stderr)
    return 0
