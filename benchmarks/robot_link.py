"""Robot link figures, live and in real time: end-to-end latency and the watchdog as the robot measures them,
and whole laps of the README's two-process setup, optionally with a CPU-bound process beside it.

    python benchmarks/robot_link.py [--track lagoon] [--laps 3] [--policies guide:centre,models/coil.zip]
                                    [--silences 5] [--hog] [--skip-drive] [--skip-watchdog]

1. Drive: ``python main.py virtual-robot`` (real time, 5.5 Hz, its own process) and ``python main.py robot``
   (its own process), exactly the README's two terminals, for ``--laps`` laps per policy. Printed per
   policy: laps, lap times, crash; the link's counts (cycles, dropped and stale rotations, watchdog stops);
   rotations the lidar completed, rotations the link decoded, and whether every decoded rotation was
   driven on or counted as dropped; the robot's own timeout stops; and the end-to-end latency measured at
   the robot: from the rotation's last sample leaving the virtual lidar (the robot stamps it) to the command
   computed from that rotation arriving at the robot — p50 / p99 / max.
2. Watchdog, as the robot sees it: a virtual robot in this process (real time, 10 Hz) driven by
   ``python main.py robot`` in another; ``--silences`` times the lidar stream pauses, and as many times
   the lidar connection is cut; the robot measures from its lidar's last bytes to the first stop arriving.

``--hog`` runs a CPU-bound process (a busy Python loop) beside it all. The load average (1 min) is printed
at the start and end of each part: the machine may be shared, so quote it with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def free_port(kind) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def load() -> str:
    return "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def _cli(*args, **kw):
    return subprocess.Popen([sys.executable, "main.py", *args], cwd=ROOT, stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def drive(track: str, policy: str, laps: int, key_file: str) -> dict:
    """The README's two-process setup, in real time, for ``laps`` laps; returns both sides' figures."""
    lp, cp = free_port(socket.SOCK_STREAM), free_port(socket.SOCK_DGRAM)
    vr = _cli("virtual-robot", "--track", track, "--key-file", key_file, "--lidar-port", str(lp),
              "--cmd", f"udp://127.0.0.1:{cp}")
    lines: list[str] = []
    lap_seen = threading.Event()

    def watch():
        for line in vr.stderr:
            lines.append(line)
            if line.startswith(f"lap {laps}:"):
                lap_seen.set()
        lap_seen.set()  # the robot process ended (a crash ends nothing, so this is an error)

    threading.Thread(target=watch, daemon=True).start()
    time.sleep(1.5)
    link = _cli("robot", "--lidar", f"socket://127.0.0.1:{lp}", "--cmd", f"udp://127.0.0.1:{cp}",
                "--key-file", key_file, "--policy", policy, "--no-log")
    t0 = time.monotonic()
    load_start = os.getloadavg()[0]
    limit = 3.0 * laps * 75.0
    crashed = False
    while not lap_seen.wait(1.0):
        if time.monotonic() - t0 > limit or link.poll() is not None:
            break
        try:  # the car stops moving on a crash: a stalled lap counter with a crash is the end
            if any("crash" in ln for ln in lines):
                crashed = True
                break
        except RuntimeError:
            pass
    wall = time.monotonic() - t0
    load_end = os.getloadavg()[0]
    link.send_signal(signal.SIGTERM)  # the link first: it sends stop; the robot then has nothing to time out
    link_out, link_err = link.communicate(timeout=20)
    time.sleep(0.3)
    vr.send_signal(signal.SIGTERM)
    vr_out, _ = vr.communicate(timeout=20)
    try:
        status = json.loads(vr_out.strip().splitlines()[-1])
        summary = json.loads(link_out.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        raise SystemExit(f"drive {policy}: no result; link said:\n{link_err}\nrobot said:\n{''.join(lines)}") \
            from None
    return {"policy": policy, "wall_s": wall, "load_start": load_start, "load_end": load_end, "robot": status,
            "link": summary, "crashed": crashed or status.get("crash") is not None}


def report_drive(r: dict, laps: int) -> None:
    st, lk = r["robot"], r["link"]
    dec = lk["decoder"]
    lat = st["latency_ms"]
    accounted = lk["cycles"] + lk["dropped_scans"] + lk["errors"] + lk["interrupted"] == dec["scans"]
    print(f"drive {r['policy']}: {st['laps']}/{laps} laps, lap times {st['lap_times']} s, crash {st['crash']}; "
          f"{r['wall_s']:.0f} s wall, load average {r['load_start']:.2f} -> {r['load_end']:.2f}")
    print(f"  link: {lk['cycles']} cycles, {lk['dropped_scans']} dropped, {lk['stale_scans']} stale, "
          f"{lk['watchdog_stops']} watchdog stops, {lk['errors']} errors, {lk['unsent']} unsent, "
          f"{lk['interrupted']} interrupted by the exit; "
          f"rotations: lidar completed {st['scans']}, link decoded {dec['scans']} "
          f"({'each driven on or counted as dropped' if accounted else 'NOT all accounted for'}), "
          f"bad samples {dec['bad_samples']}")
    print(f"  robot: {st['commands_accepted']} commands accepted, refused {st['commands_refused'] or 0}, "
          f"{st['timeout_stops']} timeout stops; end-to-end latency (last sample of a rotation leaves the lidar "
          f"-> its command arrives) p50 {lat['p50']} ms, p99 {lat['p99']} ms, max {lat['max']} ms over "
          f"{lat['n']} commands; the link's own (scan in -> command out) p50 {lk['latency_ms_p50']:.1f} / "
          f"p99 {lk['latency_ms_p99']:.1f} ms")


def watchdog(track: str, silences: int, key_file: str) -> None:
    """Pauses and cuts of the lidar stream; the robot times each stop from its lidar's last bytes."""
    from coil_lab.env.worlds import world_config
    from coil_lab.robot.command import load_key
    from coil_lab.robot.virtual import LidarSimConfig, VirtualRobot
    from coil_lab.tracks import load_track

    env = world_config("paper")
    vr = VirtualRobot(load_track(track), env, 0.15, load_key(key_file), LidarSimConfig(scan_hz=10), lidar_port=0,
                      cmd_url="udp://127.0.0.1:0", command_timeout_s=5.0)
    stop = threading.Event()
    threading.Thread(target=vr.run, kwargs={"stop_event": stop}, daemon=True).start()
    link = _cli("robot", "--lidar", vr.lidar_url, "--cmd", f"udp://127.0.0.1:{vr.cmd_address[1]}",
                "--key-file", key_file, "--no-log")
    print(f"watchdog ({load()} at start): 10 Hz lidar, the link in its own process")
    results = {}
    try:
        for kind in ("stream paused", "connection lost"):
            delays, stopped = [], []
            for _ in range(silences):
                deadline = time.monotonic() + 30  # the link's start-up (imports) can take seconds under load
                while vr.v == 0 and time.monotonic() < deadline:
                    time.sleep(0.005)
                time.sleep(0.4)
                t = time.monotonic()
                if kind == "stream paused":
                    vr.emulator.silent = True
                else:
                    with vr.emulator._lock:
                        vr.emulator._drop_client()
                first = None
                while first is None and time.monotonic() < t + 2:
                    time.sleep(0.001)
                    first = next((a for a in list(vr.stop_arrivals) if a > t), None)
                stopped.append(vr.v == 0)
                if first is not None:  # no lidar bytes go out meanwhile: the last ones are the last before it
                    delays.append((first - vr.last_lidar_send) * 1000.0)
                time.sleep(0.3)
                vr.emulator.silent = False
            results[kind] = delays
            print(f"  {kind}: {len(delays)}/{silences} stops; lidar's last bytes -> first stop at the robot: "
                  f"max {max(delays):.0f} ms, mean {sum(delays) / len(delays):.0f} ms (goal <= 300 ms); "
                  f"car stopped each time: {all(stopped)}")
    finally:
        link.send_signal(signal.SIGTERM)
        link.communicate(timeout=20)
        stop.set()
        vr.close()
    print(f"watchdog ({load()} at end)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--track", default="lagoon")
    ap.add_argument("--laps", type=int, default=1)
    ap.add_argument("--policies", default="guide:centre", help="comma-separated, e.g. guide:centre,models/coil.zip")
    ap.add_argument("--silences", type=int, default=5)
    ap.add_argument("--hog", action="store_true", help="run a CPU-bound process beside it all")
    ap.add_argument("--skip-drive", action="store_true")
    ap.add_argument("--skip-watchdog", action="store_true")
    args = ap.parse_args()
    key_file = os.path.join(tempfile.mkdtemp(), "robot.key")
    hog = None
    if args.hog:
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    print(f"robot link benchmark, {os.cpu_count()} CPUs, {load()}"
          f"{', a CPU-bound process beside it' if hog else ''}")
    try:
        if not args.skip_drive:
            for policy in [p.strip() for p in args.policies.split(",") if p.strip()]:
                report_drive(drive(args.track, policy, args.laps, key_file), args.laps)
        if not args.skip_watchdog:
            watchdog(args.track, args.silences, key_file)
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()


if __name__ == "__main__":
    main()
