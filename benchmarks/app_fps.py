"""Frame time of the desktop app with every overlay on and 4 ghost cars (SDL's dummy video driver).

    python benchmarks/app_fps.py [--frames 900] [--time-warp 2] [--cars 4] [--mode compare] [--size 1280x720]
                                 [--drivers coil,guide:racing,ppo,bc] [--track NAME] [--real-time] [--no-adaptive]

Runs the app frame by frame with a fixed 1/60 s frame (so the simulation owes
the same steps as at 60 fps) and measures the wall time of each whole frame:
events, simulation, drawing, widgets and the display flip. Prints
percentiles of frame time and the frame rate they allow, then the split
between simulating and drawing. The 60 fps bar means p50 (and ideally p95)
under 16.7 ms. The world is the drivers' (the shipped models: classic), or
the paper's for guides alone (``--drivers guide:centre,guide:racing,...``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from coil_lab.app.app import App, AppOptions  # noqa: E402

DRIVERS = ["coil", "guide:racing", "ppo", "bc", "guide:straights", "guide:centre"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=900)
    ap.add_argument("--warmup", type=int, default=60)
    ap.add_argument("--time-warp", "--speed", dest="time_warp", type=float, default=2.0,
                    help="the chosen time warp (default x2, the paper's rate; --speed: its old name)")
    ap.add_argument("--cars", type=int, default=4)
    ap.add_argument("--mode", default="compare", choices=["compare", "watch", "drive"])
    ap.add_argument("--track", default=None, help="default: a test track of the drivers' world")
    ap.add_argument("--drivers", default=",".join(DRIVERS), help="comma list (compare mode takes the first --cars)")
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--no-adaptive", dest="adaptive", action="store_false",
                    help="keep full detail (the app drops optional detail when frames cost too much)")
    ap.add_argument("--real-time", action="store_true",
                    help="run as the app does: each frame owes the wall time it really took (60 fps cap); "
                         "reports the time warp the app held against the chosen one")
    args = ap.parse_args(argv)
    size = tuple(int(v) for v in args.size.split("x"))
    pool = [d.strip() for d in args.drivers.split(",") if d.strip()]
    drivers = (pool * 6)[:args.cars] if args.mode == "compare" else pool[:1]
    app = App(AppOptions(mode=args.mode, drivers=drivers, track=args.track, time_warp=args.time_warp, size=size,
                         fixed_dt=None if args.real_time else 1.0 / 60.0, remember=False, adaptive=args.adaptive))
    assert all(app.overlays.enabled.values())
    dt = 1.0 / 60.0
    frame_ms, sim_ms = [], []
    original = app.simulate

    def timed(steps):
        t = time.perf_counter()
        original(steps)
        sim_ms.append((time.perf_counter() - t) * 1e3)

    app.simulate = timed
    pg_clock = app._pg_clock
    start_steps = start_wall = None
    for i in range(args.warmup + args.frames):
        if i == args.warmup:
            start_steps, start_wall = app.clock.steps, time.perf_counter()
        if args.real_time:
            dt = pg_clock.tick(60) / 1000.0
        t = time.perf_counter()
        app.frame(dt)
        if i >= args.warmup:
            frame_ms.append((time.perf_counter() - t) * 1e3)
    wall = time.perf_counter() - start_wall
    held = (app.clock.steps - start_steps) * app.clock.control_dt / wall
    steps = app.clock.steps
    levels = app.detail.changes
    notes = app.notes
    app.close()
    f = np.array(frame_ms)
    s = np.array(sim_ms[args.warmup:])
    print(f"app frame time, {args.mode} mode, {len(app.runs)} car(s) ({', '.join(r.choice.label for r in app.runs)}), "
          f"{app.config.world} world, {app.track.name}, every overlay on, {size[0]}x{size[1]}, "
          f"time warp x{args.time_warp:g}, {args.frames} frames (SDL_VIDEODRIVER={os.environ['SDL_VIDEODRIVER']})")
    for q in (50, 90, 95, 99):
        v = np.percentile(f, q)
        print(f"  p{q:<3d} {v:6.2f} ms   ({1000 / v:6.1f} fps)")
    print(f"  max  {f.max():6.2f} ms   mean {f.mean():.2f} ms ({1000 / f.mean():.1f} fps)")
    print(f"  simulation {s.mean():.2f} ms/frame, drawing + widgets + flip {f.mean() - s.mean():.2f} ms/frame; "
          f"{steps} control steps per car")
    print(f"  detail level changes (frame, level): {levels or 'none'}; adaptive {app.detail.adaptive}")
    if args.real_time:
        print(f"  real time: {args.frames / wall:.1f} fps over {wall:.1f} s; time warp held "
              f"x{held:.2f} of x{args.time_warp:g} chosen")
    try:
        print(f"  load average {', '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    except OSError:
        pass
    for n in notes:
        print(f"  note: {n}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
