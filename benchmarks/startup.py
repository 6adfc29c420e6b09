"""Start-up time of the desktop app: command to first frame and command to first moving car.

    python benchmarks/startup.py [--runs 3] [--busy] [--tree PATH] [--timeout 180] [-- ARGS...]

Runs the real ``python main.py`` (ARGS after ``--``, default none: the desktop demo) as a child process
with SDL's dummy video driver, ``COIL_LAB_STARTUP_LOG`` naming a file the app writes its start-up
markers to (:mod:`coil_lab.app.startup`) and ``COIL_LAB_STARTUP_EXIT=1`` so it quits after the first
moving car. Times are from just before the child is started. ``--busy`` first starts 2 CPU hogs
(``while True: pass``, one per core of a 2-core laptop) and stops them after. ``--tree`` runs another
checkout (a baseline, from ``git archive``). The load average is printed before and after, since the
figures depend on it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def one_run(tree: Path, args: list[str], timeout: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "startup.log"
        env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy", PYTHONPATH=str(tree),
                   COIL_LAB_STARTUP_LOG=str(log), COIL_LAB_STARTUP_EXIT="1", HOME=tmp,
                   XDG_CONFIG_HOME=tmp)  # no saved settings from this machine
        t0 = time.time()
        proc = subprocess.Popen([sys.executable, "main.py", *args], cwd=tree, env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            _, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
        marks = {}
        if log.exists():
            for line in log.read_text().splitlines():
                name, stamp = line.split()
                marks[name] = float(stamp) - t0
        marks["exit"] = time.time() - t0
        marks["rc"] = proc.returncode
        marks["stderr_lines"] = len([x for x in err.splitlines() if x.strip()])
        return marks


def loadavg() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "unknown"


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--busy", action="store_true", help="with 2 CPU-hog processes running beside it")
    ap.add_argument("--tree", type=Path, default=ROOT, help="the checkout to run (default: this one)")
    ap.add_argument("--timeout", type=float, default=180.0)
    a = ap.parse_args(argv)
    hogs = []
    if a.busy:
        hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
        time.sleep(1.0)
    try:
        print(f"tree {a.tree}  command: python main.py {' '.join(extra)}  "
              f"{'busy (2 CPU hogs)' if a.busy else 'no extra load'}  load average before {loadavg()}")
        rows = []
        for i in range(a.runs):
            m = one_run(a.tree.resolve(), extra, a.timeout)
            rows.append(m)
            print(f"run {i + 1}: first frame {m.get('first_frame', float('nan')):6.2f} s   track drawn "
                  f"{m.get('first_track', float('nan')):6.2f} s   first moving car "
                  f"{m.get('first_moving_car', float('nan')):6.2f} s   exit {m['exit']:6.2f} s  rc {m['rc']}  "
                  f"({m['stderr_lines']} lines on stderr)", flush=True)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    for key in ("first_frame", "first_track", "first_moving_car"):
        vals = [r[key] for r in rows if key in r]
        if vals:
            print(f"median {key.replace('_', ' ')}: {statistics.median(vals):.2f} s "
                  f"(min {min(vals):.2f}, max {max(vals):.2f}, {len(vals)} runs)")
        else:
            print(f"median {key.replace('_', ' ')}: never reached")
    print(f"load average after {loadavg()}")
    return 0 if all("first_moving_car" in r for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
