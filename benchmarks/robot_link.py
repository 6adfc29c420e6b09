"""Robot link figures: per-cycle latency (scan complete -> command sent), watchdog delay, a guide lap.

    python benchmarks/robot_link.py [--track lagoon] [--silences 5]

1. The virtual robot runs in its own process (``python main.py virtual-robot
   --lockstep --laps 1``), so the link's timings are not shared with the
   simulation's; the link (this process) drives one lap with ``guide:centre``
   at the paper robot's 0.15 m/s through the emulated RPLidar's bytes and
   authenticated UDP. Prints the lap time and latency p50 / p99 over every cycle.
2. Watchdog: an in-process virtual robot in real time at 10 Hz; the lidar is
   made silent ``--silences`` times; prints the delay from the last valid scan
   to the stop command (max over the silences) and whether the car stopped.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def free_port(kind) -> int:
    import socket

    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def lap(track: str) -> None:
    import socket

    from coil_lab.agents.loading import load_policy
    from coil_lab.robot.command import CommandSender, load_key
    from coil_lab.robot.config import RobotConfig, world_for
    from coil_lab.robot.lidar import LidarError, RPLidar
    from coil_lab.robot.link import RobotLink

    tmp = tempfile.mkdtemp()
    key_file = os.path.join(tmp, "robot.key")
    key = load_key(key_file)
    lp, cp = free_port(socket.SOCK_STREAM), free_port(socket.SOCK_DGRAM)
    proc = subprocess.Popen([sys.executable, "main.py", "virtual-robot", "--track", track, "--lockstep", "--laps", "1",
                             "--key-file", key_file, "--lidar-port", str(lp), "--cmd", f"udp://127.0.0.1:{cp}"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lidar = None
    for _ in range(100):
        try:
            lidar = RPLidar(f"socket://127.0.0.1:{lp}", timeout=0.02)
            break
        except LidarError:
            time.sleep(0.1)
    lidar.start_scan()
    env = world_for()
    link = RobotLink(load_policy("guide:centre"), env, RobotConfig(), CommandSender(f"udp://127.0.0.1:{cp}", key),
                     suggest=False)
    done = threading.Event()
    threading.Thread(target=lambda: (proc.wait(), done.set()), daemon=True).start()
    t0 = time.monotonic()
    summary = link.run(lidar, max_time=600, stop_event=done)
    wall = time.monotonic() - t0
    out, err = proc.communicate(timeout=10)
    lidar.close()
    import json

    status = json.loads(out.strip().splitlines()[-1])
    print(f"lap: track {track}, guide:centre at {link.robot.speed} m/s (scale {link.scale:g} m/unit): "
          f"laps {status['laps']}, lap time {status['lap_times'][0] if status['lap_times'] else '-'} s, "
          f"crash {status['crash']}; {summary['cycles']} cycles in {wall:.1f} s wall")
    print(f"latency scan complete -> command sent: p50 {summary['latency_ms_p50']:.2f} ms, "
          f"p99 {summary['latency_ms_p99']:.2f} ms over {summary['cycles']} cycles")


def watchdog(track: str, silences: int) -> None:
    from coil_lab.agents.loading import load_policy
    from coil_lab.env.worlds import world_config
    from coil_lab.robot.command import CommandSender
    from coil_lab.robot.config import RobotConfig
    from coil_lab.robot.lidar import RPLidar
    from coil_lab.robot.link import RobotLink
    from coil_lab.robot.virtual import LidarSimConfig, VirtualRobot
    from coil_lab.tracks import load_track

    env = world_config()
    key = os.urandom(32)
    vr = VirtualRobot(load_track(track), env, 0.15, key, LidarSimConfig(scan_hz=10), lidar_port=0,
                      cmd_url="udp://127.0.0.1:0", command_timeout_s=5.0)
    stop = threading.Event()
    threading.Thread(target=vr.run, kwargs={"stop_event": stop}, daemon=True).start()
    lidar = RPLidar(vr.lidar_url, timeout=0.02)
    lidar.start_scan()
    link = RobotLink(load_policy("guide:centre"), env, RobotConfig(),
                     CommandSender(f"udp://127.0.0.1:{vr.cmd_address[1]}", key), suggest=False)
    runner = threading.Thread(target=link.run, args=(lidar,), kwargs={"stop_event": stop}, daemon=True)
    runner.start()
    stopped = []
    for _ in range(silences):
        deadline = time.monotonic() + 3
        while vr.v == 0 and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(0.3)
        vr.emulator.silent = True
        t = time.monotonic()
        while vr.v > 0 and time.monotonic() < t + 2:
            time.sleep(0.001)
        stopped.append(vr.v == 0)
        vr.emulator.silent = False
    stop.set()
    runner.join(timeout=3)
    delays = link.stats.watchdog_delays_s
    print(f"watchdog: {len(delays)} silences, last valid scan -> stop sent: max {max(delays) * 1000:.0f} ms, "
          f"mean {sum(delays) / len(delays) * 1000:.0f} ms (goal <= 300 ms + one poll); car stopped each time: "
          f"{all(stopped)}")
    lidar.close()
    vr.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--track", default="lagoon")
    ap.add_argument("--silences", type=int, default=5)
    args = ap.parse_args()
    lap(args.track)
    watchdog(args.track, args.silences)


if __name__ == "__main__":
    main()
