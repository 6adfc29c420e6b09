"""What the robot link's subcommands share (``robot``, ``virtual-robot``, ``transfer``, ``robot-bridge``,
``robot-estop``): their common flags, the key, the limits checked in one place (:mod:`coil_lab.robot.limits`),
the robot config and world from the flags, and the real-time process set-up."""

from __future__ import annotations

import gc
import sys

from coil_lab.env.worlds import world_mismatch
from coil_lab.errors import UserError
from coil_lab.robot.command import DEFAULT_MAX_SPEED, DEFAULT_MAX_YAW_RATE, CommandError, load_key


def mount(text):
    from coil_lab.robot.cones import LidarMount  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    if text is None:
        return None

    try:
        parts = [float(v) for v in text.split(",")]
        if len(parts) != 3:
            raise ValueError
    except ValueError:
        raise UserError(f"--mount {text!r}: expected X,Y,YAW (metres forward, metres left, degrees)") from None
    try:
        return LidarMount(*parts)
    except ValueError as exc:
        raise UserError(f"--mount {text!r}: {exc}") from None


def key_args(p) -> None:
    p.add_argument("--key-file", help="shared HMAC key (hex) for the command frames "
                                      "(default ~/.config/coil_lab/robot.key, created on first use)")
    p.add_argument("--allow-remote", action="store_true", help="allow a non-loopback address")


def limit_args(p, what: str) -> None:
    p.add_argument("--max-speed", type=float, help=f"{what} |v| above this, m/s (default {DEFAULT_MAX_SPEED:g})")
    p.add_argument("--max-yaw-rate", type=float,
                   help=f"{what} |ω| above this, rad/s (default {DEFAULT_MAX_YAW_RATE:g})")


def common_args(p, keys: bool = True) -> None:
    if keys:
        key_args(p)
    p.add_argument("--world", help="simulated world (default: the model's own, else the default world)")
    p.add_argument("--speed", type=float, help="robot speed, m/s (default 0.15, the paper's robot)")
    p.add_argument("--scale", type=float, help="metres on the real track per simulated unit "
                                               "(default: speed / the world's speed, so time runs as in training)")


def robot_key(args, create: bool = True):
    try:
        return load_key(args.key_file, create=create)
    except CommandError as exc:
        raise UserError(str(exc)) from None


def radii(text):
    from coil_lab.robot.limits import check_cli  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    if not text:
        return None, None

    try:
        left, right = (float(v) for v in text.split(","))
    except ValueError:
        raise UserError(f"--cone-sizes {text!r}: expected LEFT,RIGHT radii in metres") from None
    check_cli("--cone-sizes LEFT", left, "left_radius_m")
    check_cli("--cone-sizes RIGHT", right, "right_radius_m")
    if not (left > 0 and right > 0):
        raise UserError(f"--cone-sizes {text!r}: both radii must be > 0 m")
    return left, right


def check_flags(args, table) -> None:
    """Each given flag of ``table`` ((flag, attribute, limit name), ...) finite and in range, in one line."""
    from coil_lab.robot.limits import check_cli  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    for flag, attr, name in table:
        check_cli(flag, getattr(args, attr, None), name)


LINK_FLAGS = (("--speed", "speed", "speed"), ("--scale", "scale", "scale"),
               ("--cone-radius", "cone_radius", "cone_radius_m"), ("--watchdog", "watchdog", "watchdog_s"),
               ("--max-speed", "max_speed", "max_speed"), ("--max-yaw-rate", "max_yaw_rate", "max_yaw_rate"))


def robot_config(args, env):
    from coil_lab.robot.config import load_robot_config  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    check_flags(args, LINK_FLAGS)
    left, right = radii(getattr(args, "cone_sizes", None))
    try:
        return load_robot_config(getattr(args, "config", None), speed=args.speed, scale=args.scale,
                                 classify=getattr(args, "classify", None),
                                 cone_radius_m=getattr(args, "cone_radius", None), left_radius_m=left,
                                 right_radius_m=right, mount=mount(getattr(args, "mount", None)),
                                 watchdog_s=getattr(args, "watchdog", None),
                                 max_speed=getattr(args, "max_speed", None),
                                 max_yaw_rate=getattr(args, "max_yaw_rate", None)).resolved(env)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def world(args, policy=None):
    from coil_lab.robot.config import world_for  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    try:
        return world_for(args.world, policy)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def on_sigterm(*_):
    raise KeyboardInterrupt


def real_time_process() -> None:
    """Before a real-time loop: one thread for torch (one small forward pass a cycle; more threads only
    contend on a busy machine), and everything allocated so far out of the garbage collector's full passes
    (gc.freeze), so a collection never scans the libraries' objects in the middle of a cycle."""
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)
    gc.collect()
    gc.freeze()


def limits(args):
    check_flags(args, (("--max-speed", "max_speed", "max_speed"), ("--max-yaw-rate", "max_yaw_rate", "max_yaw_rate")))
    speed = DEFAULT_MAX_SPEED if args.max_speed is None else args.max_speed
    yaw = DEFAULT_MAX_YAW_RATE if args.max_yaw_rate is None else args.max_yaw_rate
    return speed, yaw


def check_world(policy, env) -> None:
    """A model driven in another world than it was trained in is refused (its observation would mean nothing)."""
    from coil_lab.robot.config import world_for  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    if policy.startswith("guide:"):
        return

    trained = world_for(None, policy)
    why = world_mismatch(trained, env)
    if why:
        raise UserError(f"policy {policy}: {why}; leave --world out to use the model's own")
