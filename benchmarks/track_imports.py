"""Track import and validation, measured: every file in tests/data/tracks imported with no flags and lapped by the
centre guide, and the time validation takes on the biggest legal track.

    python benchmarks/track_imports.py [--laps 3] [--dir tests/data/tracks] [--repeat 3]

For each CSV: how it was read (cone order kept from the file or walked,
repeated cones dropped, cones added by densifying), its warnings, the time the
import and validation took, and whether the centre guide drove ``--laps`` laps
of it in the paper world with no crash, with its lap time on both clocks.
Then a track of 2,000 cones a side (the limit, ``tracks.sanity.MAX_CONES_PER_SIDE``)
is validated ``--repeat`` times: the best and the median wall time, and the
process time. Timings depend on the machine and its load: quote them with
``uptime`` beside them.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

import coil_lab  # noqa: F401  (registers the environment)
from coil_lab.agents.rollout import rollout
from coil_lab.env import ConeTrackEnv
from coil_lab.env.track_rules import world_track_rules
from coil_lab.guides import make_guide
from coil_lab.tracks import inspect_track, read_track_file, track_from_centre_line
from coil_lab.tracks.sanity import MAX_CONES_PER_SIDE

ROOT = Path(__file__).resolve().parents[1]
# how each side's order was found (left/right): the file's, the file's untangled, a nearest-neighbour walk untangled
SHORT = {"file": "file", "file, untangled": "file*", "nearest-neighbour walk, untangled": "walk"}


def imported(path: Path, laps: int) -> dict:
    rules = world_track_rules("paper")
    t0 = time.perf_counter()
    track = read_track_file(path)
    errors, warnings = inspect_track(track, rules)
    read_s = time.perf_counter() - t0
    row = {"file": path.name, "read_s": read_s, "errors": len(errors), "warnings": len(warnings),
           "cones": track.cone_count, "length": track.length,
           "order": "/".join(SHORT[v] for v in track.metadata.get("cone_order", {"left": "file",
                                                                                  "right": "file"}).values()),
           "dropped": sum(len(v) for v in track.metadata.get("repeated_cones_dropped", {}).values()),
           "added": sum(track.metadata.get("densified", {}).get(k, 0) for k in ("added_left", "added_right"))}
    if errors:
        row.update(laps=0, crash=errors[0].message, lap=None, paper_lap=None, steps=0)
        return row
    ep = rollout(ConeTrackEnv(tracks=[track], laps=laps), make_guide("centre"), seed=0)
    info = ep.info
    row.update(laps=info["laps"], crash=info["crash"], steps=ep.steps,
               lap=info["lap_times"][0] if info["lap_times"] else None,
               paper_lap=info["paper_lap_times"][0] if info["paper_lap_times"] else None)
    return row


def biggest_legal_track():
    """A loop of the paper world's kind with as close to MAX_CONES_PER_SIDE cones a side as fits under it."""
    pts = np.array([(-20, -20), (0, -22), (20, -20), (22, 0), (20, 20), (0, 22), (-20, 20), (-22, 0)], float)
    scale = 9.0
    while True:
        track = track_from_centre_line("big", pts * scale, width=2.4, spacing=0.75)
        if max(len(track.left), len(track.right)) <= MAX_CONES_PER_SIDE:
            return track
        scale *= 0.995


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dir", default=str(ROOT / "tests" / "data" / "tracks"))
    p.add_argument("--laps", type=int, default=3)
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}")
    rows = [imported(f, args.laps) for f in sorted(Path(args.dir).glob("*.csv"))]
    done = sum(r["laps"] >= args.laps and not r["crash"] for r in rows)
    print(f"\nthe centre guide drove {args.laps} laps with no crash on {done} of {len(rows)} imported files")
    print(f"  {'file':28s} {'cones':>5s} {'length':>7s} {'order':>11s} {'drop':>4s} {'added':>5s} {'warn':>4s} "
          f"{'read+val':>8s} {'laps':>4s} {'steps':>6s} {'lap (s)':>8s} {'paper':>7s}  crash")
    for r in rows:
        lap = f"{r['lap']:8.2f}" if r["lap"] else "       -"
        paper = f"{r['paper_lap']:7.2f}" if r["paper_lap"] else "      -"
        print(f"  {r['file']:28s} {r['cones']:5d} {r['length']:7.1f} {r['order']:>11s} {r['dropped']:4d} "
              f"{r['added']:5d} {r['warnings']:4d} {r['read_s']:7.2f}s {r['laps']:4d} {r['steps']:6d} {lap} {paper}  "
              f"{r['crash'] or ''}")
    big = biggest_legal_track()
    rules = world_track_rules("paper")
    walls, cpus = [], []
    for _ in range(args.repeat):
        track = big.copy()  # no cached centre line
        w0, c0 = time.perf_counter(), time.process_time()
        errors, warnings = inspect_track(track, rules)
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    print(f"\nvalidation of the biggest legal track ({len(big.left)} + {len(big.right)} cones, {big.length:.0f} m; "
          f"{len(errors)} errors, {len(warnings)} warnings): best {min(walls):.2f} s, median "
          f"{statistics.median(walls):.2f} s wall; median {statistics.median(cpus):.2f} s process time "
          f"({args.repeat} runs)")
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}")


if __name__ == "__main__":
    main()
