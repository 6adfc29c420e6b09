"""``python main.py robot-bridge``: the reference bridge, authenticated UDP commands to ROS 2 ``cmd_vel``."""

from __future__ import annotations

import json

from coil_lab.cli.robot_options import key_args, limit_args
from coil_lab.errors import UserError
from coil_lab.robot.command import DEFAULT_ROBOT_TIMEOUT_S, CommandError, CommandReceiver


def register(sub) -> None:
    b = sub.add_parser("robot-bridge", help="reference bridge: authenticated UDP commands -> ROS 2 cmd_vel")
    b.add_argument("--listen", default="udp://127.0.0.1:5601")
    b.add_argument("--topic", default="cmd_vel")
    key_args(b)
    b.add_argument("--timeout", type=float, help="publish zero after this long without a command, s (default 0.5)")
    limit_args(b, "refuse commands with")
    b.set_defaults(func=cmd_bridge)


def cmd_bridge(args) -> int:
    from coil_lab.cli.robot_options import check_flags, limits, robot_key  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.robot.ros2_bridge import BridgeError, make_ros_publisher, run_bridge  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    max_speed, max_yaw = limits(args)
    check_flags(args, (("--timeout", "timeout", "timeout_s"),))
    timeout = DEFAULT_ROBOT_TIMEOUT_S if args.timeout is None else args.timeout
    key = robot_key(args)
    try:
        publish, shutdown = make_ros_publisher(args.topic)
    except BridgeError as exc:
        raise UserError(str(exc)) from None
    try:
        receiver = CommandReceiver(args.listen, key, args.allow_remote, max_speed, max_yaw)
    except (CommandError, OSError) as exc:
        shutdown()
        raise UserError(str(exc)) from None
    try:
        print(json.dumps(run_bridge(receiver, publish, timeout)))
    except KeyboardInterrupt:
        pass
    finally:
        shutdown()
        receiver.close()
    return 0
