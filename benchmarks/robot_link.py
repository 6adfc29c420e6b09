"""Robot link figures, live and in real time: end-to-end latency and the watchdog as the robot measures them,
and whole laps of the README's two-process setup, optionally with a CPU-bound process beside it.

    python benchmarks/robot_link.py [--track lagoon] [--laps 3] [--policies guide:centre,models/coil.zip]
                                    [--silences 5] [--hog] [--skip-drive] [--skip-watchdog]
    python benchmarks/robot_link.py --faults [--repeats 3] [--hog]      # fault injection only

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

3. Faults (``--faults``, instead of 1 and 2): a virtual robot in this process (real time, 5.5 Hz, its own 0.5 s
   command timeout) driven by ``python main.py robot`` in another; each fault is injected ``--repeats`` times
   while the car drives, and the robot measures the time from the fault to the first moment it stands still
   (a stop frame, or its own timeout):

   * ``blind``: every sample "no return" (``--dropout 0.99999``); the link's blind stop, goal <= watchdog 0.3 s;
   * ``stall``: the lidar stops sending (a stalled motor); the link's watchdog, goal <= 0.3 s;
   * ``noise``: the stream is replaced by random bytes (200 KB/s); the watchdog, goal <= 0.3 s;
   * ``flood``: three processes send forged 64-byte frames at the robot's receiver; a poll that refuses 32 or
     more is a flood and the robot stands still at once, goal <= 0.3 s (its own 0.5 s timeout runs from the
     last accepted command whatever arrives: the time from that command is printed too);
   * ``clutter``: every sample without a return gets a random range (isolated returns, each a cone
     candidate); the cycle must stay bounded (the link's latency, stale rotations); a stop is not required;
   * ``wrong key``: ``robot-estop`` with another key must exit non-zero saying the robot did not acknowledge
     it, and the robot must not be stopped; then with the right key it must exit 0 after the acknowledgement,
     and the car must stand still.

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


FLOOD = """
import socket, sys, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
frame = bytes.fromhex(sys.argv[2])
end = time.monotonic() + float(sys.argv[3])
while time.monotonic() < end:
    try:
        s.sendto(frame, ("127.0.0.1", int(sys.argv[1])))
    except OSError:
        pass
"""


def faults(track: str, repeats: int, key_file: str) -> None:
    """Fault injection: for each fault, the time from injecting it to the car standing still, at the robot."""
    import dataclasses

    import numpy as np

    from coil_lab.env.worlds import world_config
    from coil_lab.robot.command import DEFAULT_ROBOT_TIMEOUT_S, encode_frame, load_key
    from coil_lab.robot.virtual import LidarSimConfig, VirtualRobot
    from coil_lab.tracks import load_track

    env = world_config("paper")
    vr = VirtualRobot(load_track(track), env, 0.15, load_key(key_file), LidarSimConfig(scan_hz=5.5), lidar_port=0,
                      cmd_url="udp://127.0.0.1:0")
    stop = threading.Event()
    threading.Thread(target=vr.run, kwargs={"stop_event": stop}, daemon=True).start()
    port = vr.cmd_address[1]
    link = _cli("robot", "--lidar", vr.lidar_url, "--cmd", f"udp://127.0.0.1:{port}", "--key-file", key_file,
                "--no-log")
    rng = np.random.default_rng(0)
    measure = vr._measure
    watchdog_s = 0.3
    print(f"faults ({load()} at start): 5.5 Hz lidar, the link in its own process, watchdog {watchdog_s} s, "
          f"the robot's own timeout {DEFAULT_ROBOT_TIMEOUT_S} s")

    def driving(timeout=60.0) -> bool:
        deadline = time.monotonic() + timeout  # the link's start-up (imports) can take seconds under load
        while vr.v == 0 and time.monotonic() < deadline:
            time.sleep(0.005)
        return vr.v > 0

    def still_after(t: float, limit: float = 3.0):
        """Seconds from t to the car's command being zero (a stop frame or the robot's timeout), or None."""
        while time.monotonic() < t + limit:
            if vr.v == 0:
                return time.monotonic() - t
            time.sleep(0.0005)
        return None

    def noise_thread(until: threading.Event) -> None:
        while not until.is_set():
            vr.emulator.publish_raw(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())
            time.sleep(0.02)

    def clutter(k):
        d = measure(k)
        empty = d == 0
        d[empty] = rng.uniform(100.0, 1500.0, int(empty.sum()))
        return d

    def inject(kind: str):
        """Start a fault; returns a callable that ends it."""
        if kind == "blind":
            vr.lidar = dataclasses.replace(vr.lidar, dropout=0.99999)
            return lambda: setattr(vr, "lidar", dataclasses.replace(vr.lidar, dropout=0.0))
        if kind == "stall":
            vr.emulator.silent = True
            return lambda: setattr(vr.emulator, "silent", False)
        if kind == "noise":
            vr.emulator.silent = True
            done = threading.Event()
            th = threading.Thread(target=noise_thread, args=(done,), daemon=True)
            th.start()

            def end():
                done.set()
                th.join()
                vr.emulator.silent = False
            return end
        if kind == "flood":
            forged = encode_frame(b"not the robot's key!" * 2, 1, 0.2, 0.0).hex()
            procs = [subprocess.Popen([sys.executable, "-c", FLOOD, str(port), forged, "2.0"]) for _ in range(3)]

            def end():
                for pr in procs:
                    pr.wait()
            return end
        if kind == "clutter":
            vr._measure = clutter
            return lambda: setattr(vr, "_measure", measure)
        raise ValueError(kind)

    results: dict = {}
    try:
        if not driving():
            raise SystemExit("faults: the car never started")
        for kind in ("blind", "stall", "noise", "flood", "clutter"):
            times, extra = [], []
            for _ in range(repeats):
                if not driving(10.0):
                    st = vr.status()
                    print(f"  {kind}: the car did not drive again after the previous fault; skipped (robot: crash "
                          f"{st['crash']}, laps {st['laps']}, timeout stops {st['timeout_stops']}, accepted "
                          f"{st['commands_accepted']}, sessions {st['sessions']}; the link still running: "
                          f"{link.poll() is None})")
                    break
                time.sleep(0.6)
                if kind == "flood":  # the flood processes start (interpreter start-up) before their first frame
                    accepted0 = vr.receiver.verifier.accepted
                    refused0 = vr.receiver.verifier.refused_total
                    end = inject(kind)
                    deadline = time.monotonic() + 30
                    while vr.receiver.verifier.refused_total == refused0 and time.monotonic() < deadline:
                        time.sleep(0.0005)
                    t = time.monotonic()
                    last_ok = vr.receiver.last_time
                else:
                    t = time.monotonic()
                    end = inject(kind)
                took = still_after(t)
                if kind == "flood":
                    extra.append((vr.receiver.verifier.accepted - accepted0,
                                  None if took is None else t + took - max(last_ok, vr.receiver.last_time)))
                times.append(took)
                end()
                time.sleep(0.5 if kind != "flood" else 0.2)
            results[kind] = times
            got = [x * 1000 for x in times if x is not None]
            goal = watchdog_s
            line = (f"  {kind}: stopped {len(got)}/{len(times)}; fault -> car standing still at the robot: "
                    + (f"max {max(got):.0f} ms, mean {sum(got) / len(got):.0f} ms" if got else "never"))
            if kind == "flood":
                since = [e[1] * 1000 for e in extra if e[1] is not None]
                line += (f"; last accepted command -> standing still: max {max(since):.0f} ms" if since else "")
                line += f"; valid commands that got through: {[e[0] for e in extra]}"
            if kind == "clutter":
                line += " (no stop required: the cycle must stay bounded)"
            else:
                met = got and len(got) == len(times) and max(got) <= goal * 1000
                line += f" (goal <= {goal * 1000:.0f} ms): {'met' if met else 'NOT met'}"
            print(line)
        # the wrong key, then the right one
        driving(10.0)
        time.sleep(0.5)
        wrong = os.path.join(os.path.dirname(key_file), "wrong.key")
        with open(wrong, "w") as f:
            f.write(os.urandom(32).hex() + "\n")
        t = time.monotonic()
        out = subprocess.run([sys.executable, "main.py", "robot-estop", "--cmd", f"udp://127.0.0.1:{port}",
                              "--key-file", wrong], cwd=ROOT, capture_output=True, text=True, timeout=60)
        print(f"  wrong key: robot-estop exit {out.returncode} after {time.monotonic() - t:.2f} s, said "
              f"{out.stderr.strip().splitlines()[-1]!r}; robot e-stopped: {vr.receiver.estopped}, "
              f"car moving: {vr.v > 0}")
        t = time.monotonic()
        proc = subprocess.Popen([sys.executable, "main.py", "robot-estop", "--cmd", f"udp://127.0.0.1:{port}",
                                 "--key-file", key_file], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        while not vr.receiver.estopped and proc.poll() is None:
            time.sleep(0.0005)
        latched = time.monotonic() - t  # includes the interpreter's start-up
        still = still_after(t, 5.0)
        _, err = proc.communicate(timeout=60)
        print(f"  right key: robot-estop exit {proc.returncode} after {time.monotonic() - t:.2f} s (Python start-up "
              f"included), said {err.strip().splitlines()[-1]!r}; robot e-stopped {vr.receiver.estopped} "
              f"{latched:.2f} s after the start, car standing still {still if still is None else round(still, 2)} s "
              "after the start")
    finally:
        link.send_signal(signal.SIGTERM)
        link_out, _ = link.communicate(timeout=20)
        stop.set()
        vr.close()
    try:
        lk = json.loads(link_out.strip().splitlines()[-1])
        print(f"  the link over all faults: {lk['cycles']} cycles, {lk['stale_scans']} stale, {lk['watchdog_stops']} "
              f"watchdog stops, {lk['blind_stops']} blind stops ({lk['blind_scans']} blind rotations), "
              f"{lk['dropped_cones']} cone candidates dropped, {lk['other_stretch']} cones ahead no left/right chain "
              f"reached dropped (another stretch, clutter; in {lk['other_stretch_scans']} rotations), "
              f"{lk['errors']} errors; its own latency (scan in -> "
              f"command out) p50 {lk['latency_ms_p50']:.1f} / p99 {lk['latency_ms_p99']:.1f} ms; decoder: "
              f"{lk['decoder']['bad_samples']} bad samples, {lk['decoder']['skipped_bytes']} bytes skipped")
    except (IndexError, KeyError, json.JSONDecodeError):
        print("  the link printed no summary")
    print(f"faults ({load()} at end)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--track", default="lagoon")
    ap.add_argument("--laps", type=int, default=1)
    ap.add_argument("--policies", default="guide:centre", help="comma-separated, e.g. guide:centre,models/coil.zip")
    ap.add_argument("--silences", type=int, default=5)
    ap.add_argument("--hog", action="store_true", help="run a CPU-bound process beside it all")
    ap.add_argument("--skip-drive", action="store_true")
    ap.add_argument("--skip-watchdog", action="store_true")
    ap.add_argument("--faults", action="store_true", help="fault injection only (blind, stall, noise, flood, "
                                                          "clutter, wrong key)")
    ap.add_argument("--repeats", type=int, default=3, help="--faults: injections of each fault")
    args = ap.parse_args()
    key_file = os.path.join(tempfile.mkdtemp(), "robot.key")
    hog = None
    if args.hog:
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    print(f"robot link benchmark, {os.cpu_count()} CPUs, {load()}"
          f"{', a CPU-bound process beside it' if hog else ''}")
    try:
        if args.faults:
            faults(args.track, args.repeats, key_file)
            return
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
