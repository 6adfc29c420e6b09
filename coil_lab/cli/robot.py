"""``python main.py robot``: drive a lidar robot (or the virtual robot) with any driver (see coil_lab/robot/)."""

from __future__ import annotations

import json
import os
import signal
import sys
import threading

from coil_lab.agents.loading import load_policy
from coil_lab.agents.modelfile import ModelFileError
from coil_lab.cli.args import check_output_file
from coil_lab.cli.robot_options import common_args, limit_args
from coil_lab.errors import UserError
from coil_lab.robot.command import CommandError, CommandSender

DEFAULT_LOG = "robot_log.jsonl"

def register(sub) -> None:
    p = sub.add_parser("robot", help="drive a lidar robot (or the virtual robot) with any driver")
    p.add_argument("--policy", default="guide:centre", help="guide:NAME, bc:PATH or a model file (models/coil.zip)")
    p.add_argument("--lidar", default="socket://127.0.0.1:5600",
                   help="lidar: any pyserial URL, /dev/ttyUSB0 or socket://HOST:PORT (default: the virtual robot)")
    p.add_argument("--baud", type=int, default=115200)
    p.add_argument("--cmd", default="udp://127.0.0.1:5601", help="where commands go: udp://HOST:PORT or serial:PORT")
    p.add_argument("--config", help="robot config JSON (speed, scale, classify, cone radii, mount, limits)")
    p.add_argument("--classify", choices=["side", "size"], help="cones left/right by side of travel or by size")
    p.add_argument("--cone-radius", type=float, help="cone radius on the real track, m (default: the world's x scale)")
    p.add_argument("--cone-sizes", help="LEFT,RIGHT cone radii in m, for --classify size")
    p.add_argument("--mount", help="lidar position on the car: X,Y,YAW (m forward, m left, deg)")
    p.add_argument("--watchdog", type=float, help="stop when no valid scan for this long, s (default 0.3)")
    p.add_argument("--log", help=f"per-cycle log, JSON lines (default {DEFAULT_LOG}, or {DEFAULT_LOG[:-6]}-2.jsonl "
                                 "... when that exists: a log is never overwritten)")
    p.add_argument("--no-log", action="store_true", help="write no per-cycle log")
    p.add_argument("--record", metavar="SCANS.bin", help="save raw scans")
    p.add_argument("--force", action="store_true", help="let --log and --record replace an existing file")
    p.add_argument("--replay", metavar="SCANS.bin", help="run a recording through the pipeline, offline")
    p.add_argument("--duration", type=float, default=float("inf"), help="seconds to run (default: until Ctrl-C)")
    p.add_argument("--estop", default="e", metavar="KEY",
                   help="console key that stops the robot for good (default e); SIGUSR1 does the same")
    limit_args(p, "clamp commands with")
    common_args(p)
    p.set_defaults(func=cmd_robot)


def _estop_on_signal(link):
    """SIGUSR1 latches the link's e-stop (no terminal needed); returns the previous handler."""
    def handler(*_):
        link.estopped = True
        os.write(2, b"\nE-STOP (SIGUSR1): robot stopped; restart the link to drive again\n")

    return signal.signal(signal.SIGUSR1, handler)


class _Console:
    """Reads single keys from a terminal: the e-stop key latches stop, q quits. Without a TTY it says so
    (the other e-stops: SIGUSR1 to this process, ``robot-estop`` to the robot)."""

    def __init__(self, link, key: str) -> None:
        self.link, self.key = link, key
        self._old = None
        if not sys.stdin.isatty():
            print(f"warning: no terminal, so the e-stop key {key!r} is unavailable; e-stop with "
                  f"'kill -USR1 {os.getpid()}' or 'python main.py robot-estop --cmd ADDRESS'", file=sys.stderr)
            return
        import termios  # noqa: PLC0415 - POSIX only
        import tty  # noqa: PLC0415 - POSIX only

        self._old = termios.tcgetattr(sys.stdin)
        tty.setcbreak(sys.stdin.fileno())
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        while True:
            ch = sys.stdin.read(1)
            if ch == self.key:
                self.link.estopped = True
                print("\nE-STOP: robot stopped; restart the link to drive again", file=sys.stderr)
            elif ch == "q":
                self.link.quit = True
                return

    def close(self) -> None:
        if self._old is not None:
            import termios  # noqa: PLC0415 - POSIX only

            termios.tcsetattr(sys.stdin, termios.TCSADRAIN, self._old)


def cmd_robot(args) -> int:
    from coil_lab.cli.robot_options import check_flags, check_world, on_sigterm, real_time_process, robot_config, world  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.robot.lidar import LidarError  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    env = world(args, args.policy)
    robot = robot_config(args, env)
    check_flags(args, (("--duration", "duration", "duration_s"),))
    if args.replay and not os.path.isfile(args.replay):
        raise UserError(f"--replay {args.replay}: no such recording (a regular file)")
    log_path, record_path = _outputs(args)  # before the driver loads, the robot is asked or any file opens
    try:
        driver = load_policy(args.policy)
    except (ValueError, ModelFileError) as exc:
        raise UserError(str(exc)) from None
    check_world(args.policy, env)
    print(f"robot link: driver {getattr(driver, 'name', args.policy)}, world {env.world}, "
          f"scale {robot.scale:g} m/unit, speed {robot.speed:g} m/s, cone radius {robot.cone_radius_m:g} m, "
          f"sensor {env.sensor.range * robot.scale:.3f} m at ±{env.sensor.fov_deg:g}°, classify {robot.classify}",
          file=sys.stderr)
    sender = _sender(args)

    def make_link():
        return _make_link(args, driver, env, robot, sender, log_path, record_path)

    if args.replay:
        link = make_link()
        try:
            summary = link.replay(args.replay)
        except (OSError, ValueError) as exc:
            raise UserError(f"replay {args.replay}: {exc}") from None
        finally:
            link.close()
        print(json.dumps(summary))
        return 0

    def open_lidar():
        return _open_lidar(args)

    try:
        lidar = open_lidar()
    except LidarError as exc:
        if sender is not None:
            sender.stop()
        raise UserError(str(exc)) from None
    try:
        link = make_link()  # after the lidar answered: a failed start leaves no empty log behind
    except UserError:
        lidar.close()
        raise
    old = signal.signal(signal.SIGTERM, on_sigterm)
    old_usr1 = _estop_on_signal(link)
    real_time_process()
    console = _Console(link, args.estop)
    try:
        summary = link.run(lidar, max_time=args.duration, reopen=open_lidar)
    except KeyboardInterrupt:
        summary = link.stats.summary()
        print("stopped (interrupt): stop sent", file=sys.stderr)
    finally:
        console.close()
        signal.signal(signal.SIGTERM, old)
        signal.signal(signal.SIGUSR1, old_usr1)
        if link.lidar is None and lidar.port.is_open:  # interrupted before run() took it
            link.lidar = lidar
        link.close_lidar()  # STOP and motor off to the live lidar, after any number of reconnects
        link.close()
    summary["decoder"] = link.decoder_stats()
    print(json.dumps(summary))
    return 0


def _sender(args):
    """The command sender (none when a replay sends nothing), after the robot's handshake or a warning."""
    from coil_lab.cli.robot_options import robot_key  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    if args.replay and args.cmd == "udp://127.0.0.1:5601":
        return None
    sender = None
    try:
        sender = CommandSender(args.cmd, robot_key(args), args.allow_remote)
        if not args.replay and not sender.connect(timeout=2.0):
            print(f"warning: no answer from the robot at {args.cmd} yet; moving commands wait for its "
                  "handshake (stops go out regardless)", file=sys.stderr)
    except CommandError as exc:
        if sender is not None:
            sender.close()
        raise UserError(str(exc)) from None
    return sender


def _make_link(args, driver, env, robot, sender, log_path, record_path):
    """The link, its log and recording created now (exclusively: an existing file is never cut)."""
    from coil_lab.robot.link import RobotLink  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    try:
        return RobotLink(driver, env, robot, sender, log_path=log_path, record_path=record_path,
                         overwrite=args.force)
    except FileExistsError as exc:  # made between the check and the open: still never cut
        if sender is not None:
            sender.close()
        raise UserError(f"{exc.filename} exists: refusing to overwrite it (pass --force)") from None
    except OSError as exc:
        if sender is not None:
            sender.close()
        raise UserError(f"cannot open {exc.filename}: {exc.strerror or exc}") from None


def _open_lidar(args):
    """The lidar, healthy, with a sample rate the link can date scans by, its motor on and scanning."""
    from coil_lab.robot.lidar import LidarError, RPLidar  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.robot.limits import problem  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    lidar = RPLidar(args.lidar, args.baud, timeout=0.01)  # the watchdog checks once a poll
    try:
        health = lidar.get_health()
        if health.status == 2:
            raise LidarError(f"lidar {args.lidar} reports health 'error' (code {health.error_code}); "
                             "power-cycle it")
        try:
            t_std, _ = lidar.get_samplerate()  # the sample period dates each scan's last bytes
        except LidarError:
            t_std = None  # older firmware: the A1's standard 0.5 ms is assumed
        if t_std is not None:
            why = problem("sample_us", t_std, "GET_SAMPLERATE")
            if why:  # every scan would be dated wrong (65535 µs: all "stale", and no word why)
                raise LidarError(f"lidar {args.lidar}: {why}; refusing to drive (is it an A1, and is its "
                                 "motor spinning?)")
        lidar.motor(True)
        lidar.start_scan()
    except LidarError:
        lidar.close()
        raise
    return lidar


def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _outputs(args) -> tuple[str | None, str | None]:
    """(log path or None, record path or None), checked before anything opens: never the ``--replay`` input,
    never each other, never an existing file without ``--force`` (the default log takes a new name instead),
    a regular file in an existing, writable folder (never in /proc, /sys or /dev)."""
    log = None if args.no_log else args.log
    if args.no_log and args.log:
        raise UserError("--log and --no-log: choose one")
    if log is None and not args.no_log:
        log = DEFAULT_LOG
        k = 1
        while os.path.lexists(log):  # the last run's log is kept: this one takes the next free name
            k += 1
            log = f"{DEFAULT_LOG[:-6]}-{k}.jsonl"
        if k > 1:
            print(f"{DEFAULT_LOG} exists (kept): this run logs to {log}", file=sys.stderr)
    outputs = [("--log", log), ("--record", args.record)]
    for flag, path in outputs:
        if path is None:
            continue
        if args.replay and _same_file(path, args.replay):
            raise UserError(f"{flag} {path} is the --replay input: refusing to overwrite the recording being read")
        check_output_file(path, flag)
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise UserError(f"{flag} {path}: folder {folder} does not exist")
        if os.path.lexists(path) and not args.force:
            raise UserError(f"{flag} {path} exists: refusing to overwrite it (pass --force, or another name)")
    if log and args.record and _same_file(log, args.record):
        raise UserError(f"--log and --record are the same file ({log})")
    return log, args.record
