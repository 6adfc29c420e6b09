"""Can a first-timer lap at ×1 and ×2? A scripted human on the keyboard wheel, the old one and today's (issue 28).

    python benchmarks/scripted_human_laps.py [--tracks lagoon,summit,harbour,fjord,willow]

The human of ``tests/helpers/scripted_human.py``, without the window (the test drives the real App with posted key
events; this runs the same decisions on a :class:`~coil_lab.app.car_run.CarRun` so that 60 laps take a minute):
it looks ``N`` times a wall second at the dial's G (the centre guide's suggestion) and A (the wheel), and holds
Left when G is more than 3° left of A, Right when more than 3° right, and lets go otherwise, as a key press
does in the app (a tap's nudge on the way down, then the hold). ``lag`` is how many looks late it acts (1 look
= 0.2 s at 5 a second: a careful first-timer's reaction). The wheel is the keyboard's
(:class:`~coil_lab.app.human.HumanDriver`): "old" its rates before issue 28 (20°/s rising to 100°/s over 1 s held,
back to the centre at 30°/s), "new" today's defaults. Each cell: the lap time (simulated s), or where on the
lap it crashed. Deterministic: the same figures on any machine.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from coil_lab.app.car_run import CarRun  # noqa: E402
from coil_lab.app.driver_choices import human_choice  # noqa: E402
from coil_lab.app.human import HumanDriver  # noqa: E402
from coil_lab.tracks import load_track  # noqa: E402

WHEELS = {"old": dict(rate=20.0, max_rate=100.0, ramp_s=1.0, return_rate=30.0),
          "new": {k: getattr(HumanDriver(80.0), k) for k in ("rate", "max_rate", "ramp_s", "return_rate")}}
# (time warp, looks a second, looks late)
CASES = ((1, 5, 0), (1, 5, 1), (1, 3, 1), (2, 5, 0), (2, 5, 1), (2, 4, 1))


def lap(track, warp: float, looks: float, lag: int, wheel: dict, band: float = 3.0, limit_s: float = 200.0):
    run = CarRun(track, human_choice(), laps=3)
    h = run.human
    for k, v in wheel.items():
        setattr(h, k, v)
    run.waiting = False
    every = max(1, round(warp / looks / run.config.sim.control_dt))  # control steps between two looks
    seen, held, n = [], 0, 0
    while run.running and run.laps_total < 1 and run.world.time < limit_s:
        if n % every == 0:
            seen.append(run.current_suggestions[0][1] - run.world.steering_deg)
            if len(seen) > lag:
                error = seen.pop(0)
                want = 1 if error > band else -1 if error < -band else 0
                if want != held:
                    if want:
                        h.nudge(want)
                    h.set_input(want)
                    held = want
        run.step()
        n += 1
    if run.laps_total:
        return f"{run.last_lap:.1f} s"
    return f"crash {run.info['lap_progress']:.0%}" if run.crashes else "no lap"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", default="lagoon,summit,harbour,fjord,willow")
    args = ap.parse_args()
    tracks = [load_track(n) for n in args.tracks.split(",")]
    for name, wheel in WHEELS.items():
        print(f"\nwheel {name}: {', '.join(f'{k} {v:g}' for k, v in wheel.items())}")
        print(f"{'case':<26}" + "".join(f"{t.name:>13}" for t in tracks) + "   laps")
        for warp, looks, lag in CASES:
            cells = [lap(t, warp, looks, lag, wheel) for t in tracks]
            ok = sum(c.endswith(" s") for c in cells)
            label = f"x{warp:g}, {looks:g}/s, {lag * 1 / looks:.2f} s late"
            print(f"{label:<26}" + "".join(f"{c:>13}" for c in cells) + f"   {ok}/{len(cells)}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
