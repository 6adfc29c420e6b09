"""The paper world's promises, measured: the centre guide's laps on shipped, generated and imported tracks.

    python benchmarks/paper_world.py [--generated 20] [--original-dir DIR] [--laps 3]

Prints, for the shipped paper-world tracks, a set of generated ones (seeds
1000...) and, with ``--original-dir``, every original-simulator CSV in that
folder (imported without flags): each track's length, mean and narrowest
width, tightest centre-line radius, and whether the centre guide drove
``--laps`` laps without a crash, with its lap time on both clocks.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import coil_lab  # noqa: F401  (registers the environment)
from coil_lab.agents.rollout import rollout
from coil_lab.env import ConeTrackEnv
from coil_lab.guides import make_guide
from coil_lab.tracks import generate_track, read_track_file, resolve_tracks


def drive(track, laps: int) -> dict:
    env = ConeTrackEnv(tracks=[track], laps=laps)
    ep = rollout(env, make_guide("centre"), seed=0)
    info = ep.info
    s = track.summary()
    return {"name": track.name, "length": s["length_m"], "width": s["width_mean_m"], "narrowest": s["width_min_m"],
            "radius": s["min_turn_radius_m"], "laps": info["laps"], "crash": info["crash"],
            "lap": info["lap_times"][0] if info["lap_times"] else None,
            "paper_lap": info["paper_lap_times"][0] if info["paper_lap_times"] else None}


def report(title: str, rows: list[dict], laps: int) -> None:
    done = sum(r["laps"] >= laps for r in rows)
    print(f"\n{title}: the centre guide drove {laps} laps on {done} of {len(rows)} "
          f"({100 * done / max(len(rows), 1):.0f} %)")
    print(f"  {'track':14s} {'length':>7s} {'width':>6s} {'narrow':>6s} {'radius':>6s} {'laps':>4s} "
          f"{'lap (s)':>8s} {'paper':>7s}  crash")
    for r in rows:
        lap = f"{r['lap']:8.2f}" if r["lap"] else "       -"
        paper = f"{r['paper_lap']:7.2f}" if r["paper_lap"] else "      -"
        print(f"  {r['name']:14s} {r['length']:7.1f} {r['width']:6.2f} {r['narrowest']:6.2f} {r['radius']:6.2f} "
              f"{r['laps']:4d} {lap} {paper}  {r['crash'] or ''}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--generated", type=int, default=20, help="generated tracks to drive (seeds 1000...)")
    p.add_argument("--original-dir", help="a folder of the original simulator's CSV track files")
    p.add_argument("--laps", type=int, default=3)
    args = p.parse_args()
    t0 = time.perf_counter()
    report("shipped paper-world tracks (train + test)", [drive(t, args.laps) for t in resolve_tracks("all")],
           args.laps)
    report(f"generated tracks (seeds 1000-{999 + args.generated})",
           [drive(generate_track(s), args.laps) for s in range(1000, 1000 + args.generated)], args.laps)
    if args.original_dir:
        files = sorted(Path(args.original_dir).glob("*.csv"))
        report(f"original-simulator files in {args.original_dir}",
               [drive(read_track_file(f), args.laps) for f in files], args.laps)
    print(f"\n{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
