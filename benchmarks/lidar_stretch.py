"""The lidar side of "perception keeps to the car's own stretch of road" (issue 26), offline:

    python benchmarks/lidar_stretch.py [--stride 3]

For each track, the car of the simulator is steered by the centre guide on what a whole 360-sample lidar rotation
(at the car's centre, a new one every 6 steps: 5.5 Hz) shows through the robot link's cone detector and the
perception (``perceive_points``), once with the rule (a cone ahead that no left/right chain reaches is dropped) and
once without it (such a cone goes to a side by the sign of y, as before). Printed per track and rule: laps and
crash, rotations, and how many cones the rule dropped in the perception's view (range and field of view) and in
how many rotations.

Then, on the S-bend (its return leg 5 units beside the first straight; ``tests/test_robot_failsafe.py``), every
``--stride``-th pose of a centre-guide lap of the simulator seen by one rotation: poses where a side's cones in view
are not one run of their own boundary (a stretch mixed in), and cones in view put on the wrong side.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
SCALE = 0.15  # metres a unit: the paper robot's 0.15 m/s at 1 unit/s, the link's default
SAMPLES = 360


def s_bend(gap: float = 5.0):
    from coil_lab.tracks import track_from_centre_line

    pts = [(0, 0), (10, 0), (20, 0), (30, 0), (34, gap / 2), (30, gap), (20, gap), (10, gap), (4, gap + 1),
           (0, gap + 6), (0, 20), (20, 26), (45, 20), (48, 0), (45, -10), (20, -13), (-5, -9), (-8, -4)]
    return track_from_centre_line("s-bend", np.array(pts, dtype=float))


def rotation(track, pose, radius):
    from coil_lab.robot.virtual import raycast

    cones = np.vstack([track.left, track.right]) * SCALE
    d = raycast((pose[0] * SCALE, pose[1] * SCALE), pose[2], cones, np.full(len(cones), radius), SAMPLES, 12.0)
    return [(47, 360.0 * i / SAMPLES, v * 1000.0 if np.isfinite(v) else 0.0) for i, v in enumerate(d)]


def use_rule(rule: bool, original) -> None:
    import coil_lab.robot.cones as cones

    cones._classify_by_side = original if rule else functools.partial(original, drop_unreached=False)


def setup(world: str):
    from coil_lab.env.worlds import world_config
    from coil_lab.perception import BoundaryPerception
    from coil_lab.robot.cones import ConeDetector, ConeDetectorConfig

    env = world_config(world)
    radius = env.sim.cone_radius * SCALE
    det = ConeDetector(ConeDetectorConfig(cone_radius_m=radius, max_range_m=1.5 * env.sensor.range * SCALE))
    return env, radius, det, BoundaryPerception(env.sensor)


def lidar_lap(track, world: str) -> dict:
    from coil_lab.env import ConeTrackEnv
    from coil_lab.guides import make_guide

    env_config, radius, det, perception = setup(world)
    env = ConeTrackEnv(tracks=[track], laps=1, world=world)
    env.reset(seed=0)
    guide = make_guide("centre")
    guide.reset()
    action, rotations, in_view, with_drop = 0.0, 0, 0, 0
    info: dict = {}
    for step in range(40000):
        if step % 6 == 0:
            cones = det.detect(rotation(track, env.world.pose, radius))
            rotations += 1
            if len(cones.other):
                seen = int(perception.detect((0.0, 0.0, 0.0), cones.other / SCALE).sum())
                in_view += seen
                with_drop += seen > 0
            p = perception.perceive_points((0.0, 0.0, 0.0), cones.left / SCALE, cones.right / SCALE)
            action = float(guide.act(p.observation, {"perception": p}))
        _, _, term, trunc, info = env.step(np.array([action], np.float32))
        if term or trunc:
            break
    return {"laps": int(info.get("laps", 0)), "crash": info.get("crash"), "rotations": rotations,
            "dropped_in_view": in_view, "rotations_dropping": with_drop}


def mixing(track, stride: int) -> dict:
    from scipy.spatial import cKDTree

    from coil_lab.agents.rollout import rollout
    from coil_lab.env import ConeTrackEnv
    from coil_lab.guides import make_guide

    env, radius, det, _ = setup("paper")
    poses = []
    rollout(ConeTrackEnv(tracks=[track], laps=1, world="paper"), make_guide("centre"), seed=0,
            on_step=lambda obs, action, reward, info: poses.append(info["perception"].pose))
    side_of = np.r_[np.zeros(len(track.left), int), np.ones(len(track.right), int)]
    index_of = np.r_[np.arange(len(track.left)), np.arange(len(track.right))]
    tree = cKDTree(np.vstack([track.left, track.right]))
    fov = math.radians(env.sensor.fov_deg)
    mixed = wrong = 0
    for x, y, h in poses[::stride]:
        cones = det.detect(rotation(track, (x, y, h), radius))
        bad = False
        for side, found in ((0, cones.left), (1, cones.right)):
            p = found / SCALE
            p = p[(np.hypot(*p.T) <= env.sensor.range) & (np.abs(np.arctan2(p[:, 1], p[:, 0])) <= fov)]
            if not len(p):
                continue
            c, s = math.cos(h), math.sin(h)
            _, j = tree.query(np.column_stack([x + p[:, 0] * c - p[:, 1] * s, y + p[:, 0] * s + p[:, 1] * c]))
            wrong += int((side_of[j] != side).sum())
            k = np.unique(index_of[j[side_of[j] == side]])
            if len(k) > 1:
                gaps = np.diff(np.r_[k, k[0] + (len(track.left), len(track.right))[side]])
                bad |= bool((gaps > 3).sum() > 1)
        mixed += bad
    return {"poses": len(poses[::stride]), "mixed": mixed, "wrong_side": wrong}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stride", type=int, default=3, help="every N-th pose of the S-bend lap (default 3)")
    args = parser.parse_args()
    import coil_lab.robot.cones as cones
    from coil_lab.tracks import load_track, read_track_file

    original = cones._classify_by_side
    data = ROOT / "tests" / "data" / "tracks"
    tracks = [("s-bend (return leg 5 units beside)", s_bend(), "paper"), ("lagoon", load_track("lagoon"), "paper"),
              ("harbour", load_track("harbour"), "paper")]
    tracks += [(f.name, read_track_file(f), "paper") for f in sorted(data.glob("orig-*.csv"))]
    tracks += [(f.name, read_track_file(f), "paper") for f in (data / "eufs-Hairpin_02_03_2023.csv",
                                                               data / "fs-hairpin-file-order.csv")]
    print(f"lidar_stretch: {SAMPLES}-sample rotations at 5.5 Hz, scale {SCALE} m/unit; load average "
          f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    t0 = time.perf_counter()
    for label, track, world in tracks:
        row = []
        for rule in (True, False):
            use_rule(rule, original)
            r = lidar_lap(track, world)
            row.append(f"{'rule' if rule else 'by y'}: {r['laps']} lap{'' if r['laps'] == 1 else 's'}, crash "
                       f"{r['crash']}, {r['rotations']} rotations" + (
                           f", {r['dropped_in_view']} cones in view dropped in {r['rotations_dropping']}" if rule
                           else ""))
        print(f"  {label}: " + "; ".join(row), flush=True)
    for rule in (True, False):
        use_rule(rule, original)
        m = mixing(s_bend(), args.stride)
        print(f"  s-bend, one pose in {args.stride} of a guide lap, {'rule' if rule else 'by y'}: {m['mixed']} of "
              f"{m['poses']} poses with a stretch mixed into a side, {m['wrong_side']} cones in view on the wrong "
              "side", flush=True)
    use_rule(True, original)
    print(f"({time.perf_counter() - t0:.0f} s; load average {' '.join(f'{v:.2f}' for v in os.getloadavg())})")


if __name__ == "__main__":
    main()
