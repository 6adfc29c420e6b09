"""``python main.py robot | virtual-robot | transfer | robot-bridge``: the robot link (see coil_lab/robot/)."""

from __future__ import annotations

import json
import os
import signal
import sys
import threading

from coil_lab.errors import UserError

DEFAULT_LOG = "robot_log.jsonl"


def _mount(text):
    if text is None:
        return None
    from coil_lab.robot.cones import LidarMount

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


def _key_args(p) -> None:
    p.add_argument("--key-file", help="shared HMAC key (hex) for the command frames "
                                      "(default ~/.config/coil_lab/robot.key, created on first use)")
    p.add_argument("--allow-remote", action="store_true", help="allow a non-loopback address")


def _limit_args(p, what: str) -> None:
    from coil_lab.robot.command import DEFAULT_MAX_SPEED, DEFAULT_MAX_YAW_RATE

    p.add_argument("--max-speed", type=float, help=f"{what} |v| above this, m/s (default {DEFAULT_MAX_SPEED:g})")
    p.add_argument("--max-yaw-rate", type=float,
                   help=f"{what} |ω| above this, rad/s (default {DEFAULT_MAX_YAW_RATE:g})")


def _common(p, keys: bool = True) -> None:
    if keys:
        _key_args(p)
    p.add_argument("--world", help="simulated world (default: the model's own, else the default world)")
    p.add_argument("--speed", type=float, help="robot speed, m/s (default 0.15, the paper's robot)")
    p.add_argument("--scale", type=float, help="metres on the real track per simulated unit "
                                               "(default: speed / the world's speed, so time runs as in training)")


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
    _limit_args(p, "clamp commands with")
    _common(p)
    p.set_defaults(func=cmd_robot)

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
    _limit_args(v, "refuse commands with")
    _common(v)
    v.set_defaults(func=cmd_virtual)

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
    _common(t, keys=False)  # each attempt makes its own random key and loopback ports
    t.set_defaults(func=cmd_transfer)

    b = sub.add_parser("robot-bridge", help="reference bridge: authenticated UDP commands -> ROS 2 cmd_vel")
    b.add_argument("--listen", default="udp://127.0.0.1:5601")
    b.add_argument("--topic", default="cmd_vel")
    _key_args(b)
    b.add_argument("--timeout", type=float, help="publish zero after this long without a command, s (default 0.5)")
    _limit_args(b, "refuse commands with")
    b.set_defaults(func=cmd_bridge)

    e = sub.add_parser("robot-estop", help="e-stop the robot from anywhere: a signed ESTOP frame, latched "
                                           "until the robot side restarts")
    e.add_argument("--cmd", default="udp://127.0.0.1:5601", help="the robot's command address")
    e.add_argument("--wait", type=float, default=2.0,
                   help="seconds to keep retrying until the robot acknowledges (default 2)")
    _key_args(e)
    e.set_defaults(func=cmd_estop)


# ---------------------------------------------------------------------- helpers
def _key(args, create: bool = True):
    from coil_lab.robot.command import CommandError, load_key

    try:
        return load_key(args.key_file, create=create)
    except CommandError as exc:
        raise UserError(str(exc)) from None


def _radii(text):
    if not text:
        return None, None
    from coil_lab.robot.limits import check_cli

    try:
        left, right = (float(v) for v in text.split(","))
    except ValueError:
        raise UserError(f"--cone-sizes {text!r}: expected LEFT,RIGHT radii in metres") from None
    check_cli("--cone-sizes LEFT", left, "left_radius_m")
    check_cli("--cone-sizes RIGHT", right, "right_radius_m")
    if not (left > 0 and right > 0):
        raise UserError(f"--cone-sizes {text!r}: both radii must be > 0 m")
    return left, right


def _check_flags(args, table) -> None:
    """Each given flag of ``table`` ((flag, attribute, limit name), ...) finite and in range, in one line."""
    from coil_lab.robot.limits import check_cli

    for flag, attr, name in table:
        check_cli(flag, getattr(args, attr, None), name)


_LINK_FLAGS = (("--speed", "speed", "speed"), ("--scale", "scale", "scale"),
               ("--cone-radius", "cone_radius", "cone_radius_m"), ("--watchdog", "watchdog", "watchdog_s"),
               ("--max-speed", "max_speed", "max_speed"), ("--max-yaw-rate", "max_yaw_rate", "max_yaw_rate"))


def _robot_config(args, env):
    from coil_lab.robot.config import load_robot_config

    _check_flags(args, _LINK_FLAGS)
    left, right = _radii(getattr(args, "cone_sizes", None))
    try:
        return load_robot_config(getattr(args, "config", None), speed=args.speed, scale=args.scale,
                                 classify=getattr(args, "classify", None),
                                 cone_radius_m=getattr(args, "cone_radius", None), left_radius_m=left,
                                 right_radius_m=right, mount=_mount(getattr(args, "mount", None)),
                                 watchdog_s=getattr(args, "watchdog", None),
                                 max_speed=getattr(args, "max_speed", None),
                                 max_yaw_rate=getattr(args, "max_yaw_rate", None)).resolved(env)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def _world(args, policy=None):
    from coil_lab.robot.config import world_for

    try:
        return world_for(args.world, policy)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def _on_sigterm(*_):
    raise KeyboardInterrupt


def _real_time_process() -> None:
    """Before a real-time loop: one thread for torch (one small forward pass a cycle; more threads only
    contend on a busy machine), and everything allocated so far out of the garbage collector's full passes
    (gc.freeze), so a collection never scans the libraries' objects in the middle of a cycle."""
    import gc

    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)
    gc.collect()
    gc.freeze()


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
        import termios
        import tty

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
            import termios

            termios.tcsetattr(sys.stdin, termios.TCSADRAIN, self._old)


# ---------------------------------------------------------------------- commands
def cmd_robot(args) -> int:
    from coil_lab.agents.loading import load_policy
    from coil_lab.agents.modelfile import ModelFileError
    from coil_lab.robot.command import CommandError, CommandSender
    from coil_lab.robot.lidar import LidarError, RPLidar
    from coil_lab.robot.link import RobotLink

    env = _world(args, args.policy)
    robot = _robot_config(args, env)
    _check_flags(args, (("--duration", "duration", "duration_s"),))
    if args.replay and not os.path.isfile(args.replay):
        raise UserError(f"--replay {args.replay}: no such recording (a regular file)")
    log_path, record_path = _outputs(args)  # before the driver loads, the robot is asked or any file opens
    try:
        driver = load_policy(args.policy)
    except (ValueError, ModelFileError) as exc:
        raise UserError(str(exc)) from None
    _check_world(args.policy, env)
    print(f"robot link: driver {getattr(driver, 'name', args.policy)}, world {env.world}, "
          f"scale {robot.scale:g} m/unit, speed {robot.speed:g} m/s, cone radius {robot.cone_radius_m:g} m, "
          f"sensor {env.sensor.range * robot.scale:.3f} m at ±{env.sensor.fov_deg:g}°, classify {robot.classify}",
          file=sys.stderr)
    sender = None
    if not args.replay or args.cmd != "udp://127.0.0.1:5601":
        try:
            sender = CommandSender(args.cmd, _key(args), args.allow_remote)
            if not args.replay and not sender.connect(timeout=2.0):
                print(f"warning: no answer from the robot at {args.cmd} yet; moving commands wait for its "
                      "handshake (stops go out regardless)", file=sys.stderr)
        except CommandError as exc:
            if sender is not None:
                sender.close()
            raise UserError(str(exc)) from None
    def make_link():
        """The link, its log and recording created now (exclusively: an existing file is never cut)."""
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
                from coil_lab.robot.limits import problem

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
    old = signal.signal(signal.SIGTERM, _on_sigterm)
    old_usr1 = _estop_on_signal(link)
    _real_time_process()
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


def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _outputs(args) -> tuple[str | None, str | None]:
    """(log path or None, record path or None), checked before anything opens: never the ``--replay`` input,
    never each other, never an existing file without ``--force`` (the default log takes a new name instead),
    a regular file in an existing, writable folder (never in /proc, /sys or /dev)."""
    from coil_lab.cli.args import check_output_file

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


def _check_world(policy, env) -> None:
    """A model driven in another world than it was trained in is refused (its observation would mean nothing)."""
    if policy.startswith("guide:"):
        return
    from coil_lab.robot.config import world_for

    try:
        from coil_lab.env.worlds import world_mismatch
    except ImportError:  # pragma: no cover
        return
    trained = world_for(None, policy)
    why = world_mismatch(trained, env)
    if why:
        raise UserError(f"policy {policy}: {why}; leave --world out to use the model's own")


def cmd_virtual(args) -> int:
    import dataclasses

    from coil_lab.robot.command import CommandError
    from coil_lab.robot.virtual import LidarSimConfig, VirtualRobot
    from coil_lab.tracks import TrackError, load_track

    _check_flags(args, (("--timeout", "timeout", "timeout_s"), ("--time-scale", "time_scale", "time_scale"),
                        ("--lidar-port", "lidar_port", "port"), ("--duration", "duration", "duration_s"),
                        ("--noise", "noise", "noise_m"), ("--dropout", "dropout", "dropout"),
                        ("--samples", "samples", "samples"), ("--scan-hz", "scan_hz", "scan_hz"),
                        ("--laps", "laps", "laps")))
    from coil_lab.robot.limits import A1_SAMPLE_US

    period_us = 1e6 / (args.samples * args.scan_hz)
    if not A1_SAMPLE_US[0] <= period_us <= A1_SAMPLE_US[1]:
        raise UserError(f"--samples {args.samples} at --scan-hz {args.scan_hz:g} is {period_us:.0f} µs a sample; the "
                        f"link drives only on {A1_SAMPLE_US[0]}-{A1_SAMPLE_US[1]} µs (an A1: 125-500)")
    env = _world(args)
    robot = _robot_config(args, env)
    try:
        track = load_track(args.track)
    except TrackError as exc:
        raise UserError(str(exc)) from None
    left, right = _radii(args.cone_sizes)
    try:
        lidar = LidarSimConfig(samples_per_scan=args.samples, scan_hz=args.scan_hz, noise_m=args.noise,
                               dropout=args.dropout, left_radius_m=left or 0.0, right_radius_m=right or 0.0)
        if args.mount:
            lidar = dataclasses.replace(lidar, mount=_mount(args.mount))
    except ValueError as exc:
        raise UserError(str(exc)) from None
    import ipaddress

    try:
        if not args.allow_remote and not ipaddress.ip_address(args.host).is_loopback:
            raise UserError(f"--host {args.host} is not a loopback address; pass --allow-remote to listen on it")
    except ValueError:
        raise UserError(f"--host {args.host!r}: expected an IP address") from None
    try:
        vr = VirtualRobot(track, env, robot.scale, _key(args), lidar, args.host, args.lidar_port, args.cmd,
                          args.allow_remote, lockstep=args.lockstep, time_scale=args.time_scale,
                          max_speed=robot.max_speed, max_yaw_rate=robot.max_yaw_rate,
                          **({"command_timeout_s": args.timeout} if args.timeout is not None else {}))
    except (CommandError, OSError) as exc:
        raise UserError(str(exc)) from None
    print(f"virtual robot: track {track.name} ({track.length * robot.scale:.2f} m a lap), world {env.world}, "
          f"scale {robot.scale:g} m/unit; lidar {vr.lidar_url}, commands udp://{vr.cmd_address[0]}:"
          f"{vr.cmd_address[1]}{' (lockstep)' if args.lockstep else ''}", file=sys.stderr)
    old = signal.signal(signal.SIGTERM, _on_sigterm)
    last_laps = [0]

    crashed = [False]

    def report(robot_):
        if robot_.laps > last_laps[0]:
            last_laps[0] = robot_.laps
            print(f"lap {robot_.laps}: {robot_.lap_times[-1]:.2f} s", file=sys.stderr)
        if robot_.crash is not None and not crashed[0]:
            crashed[0] = True
            print(f"crash: {robot_.crash} at {robot_.time:.1f} s", file=sys.stderr)

    _real_time_process()
    try:
        vr.run(max_time=args.duration, laps=args.laps or None, on_step=report)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, old)
        vr.close()
    print(json.dumps(vr.status()))
    return 0


def cmd_transfer(args) -> int:
    import dataclasses

    from coil_lab.cli.args import check_output_dir
    from coil_lab.fileio import atomic_write_text
    from coil_lab.robot.config import RobotConfig
    from coil_lab.robot.limits import check_cli
    from coil_lab.robot.transfer import format_report, transfer
    from coil_lab.robot.virtual import LidarSimConfig
    from coil_lab.tracks import TrackError, load_track

    _check_flags(args, (("--attempts", "attempts", "attempts"), ("--laps", "laps", "transfer_laps"),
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


def _limits(args):
    from coil_lab.robot.command import DEFAULT_MAX_SPEED, DEFAULT_MAX_YAW_RATE

    _check_flags(args, (("--max-speed", "max_speed", "max_speed"), ("--max-yaw-rate", "max_yaw_rate", "max_yaw_rate")))
    speed = DEFAULT_MAX_SPEED if args.max_speed is None else args.max_speed
    yaw = DEFAULT_MAX_YAW_RATE if args.max_yaw_rate is None else args.max_yaw_rate
    return speed, yaw


def cmd_bridge(args) -> int:
    from coil_lab.robot.command import DEFAULT_ROBOT_TIMEOUT_S, CommandError, CommandReceiver
    from coil_lab.robot.ros2_bridge import BridgeError, make_ros_publisher, run_bridge

    max_speed, max_yaw = _limits(args)
    _check_flags(args, (("--timeout", "timeout", "timeout_s"),))
    timeout = DEFAULT_ROBOT_TIMEOUT_S if args.timeout is None else args.timeout
    key = _key(args)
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


def cmd_estop(args) -> int:
    """Exit 0 only when the robot side acknowledged the e-stop (a signed ESTOP_ACK); otherwise 1 and why."""
    from coil_lab.robot.command import CommandError, send_estop
    from coil_lab.robot.limits import check_cli

    check_cli("--wait", args.wait, "estop_wait_s")
    key = _key(args, create=False)  # never a new key: one made here could only be the wrong one
    try:
        result = send_estop(args.cmd, key, args.allow_remote, timeout=args.wait)
    except CommandError as exc:
        raise UserError(str(exc)) from None
    if not result.acknowledged:
        print(f"error: E-STOP NOT confirmed: {result.reason}; the robot may still be moving", file=sys.stderr)
        return 1
    print(f"E-STOP {result.reason}: the robot side stays stopped until it is restarted", file=sys.stderr)
    return 0
