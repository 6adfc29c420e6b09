"""Robot link fail-safe figures (issue 26), offline and on one machine:

    python benchmarks/robot_failsafe.py [--repeats 3]

1. The RPLidar decoder on random bytes: 1 MB fed at once and in 4 KB reads (the old decoder: 16 KB 0.16 s,
   256 KB 4.8 s, 1 MB 79 s), goal under 1 s.
2. Cone detection (``ConeDetector.detect``) and a whole link cycle (``RobotLink.process``: cones, perception,
   driver) on one rotation of isolated returns (clutter: each return its own cone candidate): 720, 2,000,
   8,000 and 20,000 returns (the old detection: 258 ms, 3 s, MemoryError), goal: one cycle within the
   watchdog time (0.3 s).
3. A flood at the bridge: one valid moving command, then three processes send forged 64-byte frames at the
   reference bridge's receiver (``run_bridge``); printed: from the last accepted command to the first zero
   published (before the bounded poll: 0.61-4.02 s; the timeout is 0.5 s, a flood now stops at once).

CPU times are per process (``time.process_time``), wall times are printed beside them: the machine may be
shared, so quote the load average with the figures.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FLOOD = """
import socket, sys, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
frame = bytes.fromhex(sys.argv[2])
sys.stdin.readline()
end = time.monotonic() + float(sys.argv[3])
while time.monotonic() < end:
    try:
        s.sendto(frame, ("127.0.0.1", int(sys.argv[1])))
    except OSError:
        pass
"""


def load() -> str:
    return "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def timed(fn, repeats: int) -> tuple[float, float]:
    """(best CPU s, best wall s) of ``repeats`` calls."""
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return min(cpu), min(wall)


def decoder(repeats: int) -> None:
    import numpy as np

    from coil_lab.robot.protocol import ScanDecoder

    noise = np.random.default_rng(1).integers(0, 256, 1 << 20, dtype=np.uint8).tobytes()
    for chunk in (1 << 20, 4096):
        def run(chunk=chunk):
            d = ScanDecoder()
            for i in range(0, len(noise), chunk):
                d.feed(noise[i:i + chunk])
        cpu, wall = timed(run, repeats)
        print(f"  decoder: 1 MB of random bytes in {chunk}-byte reads: {cpu * 1000:.0f} ms CPU ({wall * 1000:.0f} ms "
              f"wall), goal < 1000 ms")


def clutter(repeats: int) -> None:
    import numpy as np

    from coil_lab.agents.loading import load_policy
    from coil_lab.env.worlds import world_config
    from coil_lab.robot.config import RobotConfig
    from coil_lab.robot.link import RobotLink

    env = world_config("paper")
    link = RobotLink(load_policy("guide:centre"), env, RobotConfig(), None, suggest=False)
    for n in (720, 2000, 8000, 20000):
        rng = np.random.default_rng(n)
        scan = list(zip([47] * n, np.sort(rng.uniform(0, 360, n)).tolist(), rng.uniform(100, 1500, n).tolist(),
                        strict=True))
        cones = link.detector.detect(scan)
        cpu_d, wall_d = timed(lambda s=scan: link.detector.detect(s), repeats)
        cpu_c, wall_c = timed(lambda s=scan: link.process(s), repeats)
        print(f"  clutter: {n} returns ({cones.clusters} clusters, {cones.dropped_cones} candidates beyond the cap of "
              f"300 dropped): cone detection {cpu_d * 1000:.0f} ms CPU ({wall_d * 1000:.0f} ms wall), the whole "
              f"cycle {cpu_c * 1000:.0f} ms CPU ({wall_c * 1000:.0f} ms wall), goal < 300 ms")


def flood() -> None:
    from coil_lab.robot.command import CommandReceiver, CommandSender, encode_frame
    from coil_lab.robot.ros2_bridge import run_bridge

    key = os.urandom(32)
    rx = CommandReceiver("udp://127.0.0.1:0", key)
    published: list = []
    stop = threading.Event()
    result: dict = {}
    th = threading.Thread(target=lambda: result.update(run_bridge(
        rx, lambda v, w: published.append((time.monotonic(), v)), 0.5, stop_event=stop)), daemon=True)
    th.start()
    port = rx.address[1]
    forged = encode_frame(b"not the key" * 3, 5, 0.2, 0.0).hex()
    procs = [subprocess.Popen([sys.executable, "-c", FLOOD, str(port), forged, "2"], stdin=subprocess.PIPE,
                              text=True) for _ in range(3)]
    try:
        sender = CommandSender(f"udp://127.0.0.1:{port}", key)
        if not sender.connect():
            raise SystemExit("flood: no handshake with the bridge")
        time.sleep(1.0)
        sender.send(0.2, 0.0)
        deadline = time.monotonic() + 2
        while not [v for _, v in published if v > 0] and time.monotonic() < deadline:
            time.sleep(0.001)
        for p in procs:
            p.stdin.write("go\n")
            p.stdin.flush()
        accepted = rx.last_time
        time.sleep(1.5)
        sender.close()
    finally:
        for p in procs:
            p.kill()
            p.wait()
        stop.set()
        th.join(timeout=3)
        rx.close()
    zeros = [t for t, v in published if v == 0 and t > accepted]
    moving_after = [t for t, v in published if v > 0 and zeros and t > min(zeros)]
    print(f"  flood: {rx.verifier.refused_total} forged frames refused, {result.get('floods')} polls were floods; "
          f"last accepted command -> first zero published: "
          f"{(min(zeros) - accepted) * 1000:.0f} ms" if zeros else "  flood: no zero published")
    print(f"  flood: moving commands published after that zero: {len(moving_after)} (goal 0)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print(f"robot fail-safe benchmark, {os.cpu_count()} CPUs, {load()}")
    decoder(args.repeats)
    clutter(args.repeats)
    flood()
    print(f"({load()} at end)")


if __name__ == "__main__":
    socket.setdefaulttimeout(None)
    main()
