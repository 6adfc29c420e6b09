"""What measuring influence costs: one lap of lagoon by the shipped COIL, agreement only vs agreement + influence.

    python benchmarks/influence_cost.py [--repeats 3]

Prints the median wall time of each and the cost of the influence probe per control step (one batched forward
pass of 1 + 3 rows per step, coil_lab.agents.influence). Quote it with the load average beside it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time


def lap(with_influence: bool) -> tuple[float, int]:
    from coil_lab.agents.listening import EpisodeListener
    from coil_lab.agents.loading import load_policy
    from coil_lab.agents.rollout import Rollout
    from coil_lab.env import ConeTrackEnv

    env = ConeTrackEnv(tracks="lagoon", laps=1)
    driver = load_policy("models/coil.zip")
    listener = EpisodeListener(env.tracks[0], ["centre"], seed=0, driver=driver if with_influence else None)
    run = Rollout(env, driver, on_step=listener.on_step)
    listener.start(*run.reset(seed=0, options={"track": "lagoon"}))
    t = time.perf_counter()
    run.run()
    return time.perf_counter() - t, run.episode.steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    plain, probed = [], []
    steps = 0
    for _ in range(args.repeats):
        w, steps = lap(False)
        plain.append(w)
        probed.append(lap(True)[0])
    a, b = statistics.median(plain), statistics.median(probed)
    print(f"one lap of lagoon, {steps} control steps, load average {os.getloadavg()[0]:.1f}:")
    print(f"  agreement only         {a:6.2f} s  ({1e3 * a / steps:.2f} ms a step)")
    print(f"  agreement + influence  {b:6.2f} s  ({1e3 * b / steps:.2f} ms a step)")
    print(f"  influence probe        {1e3 * (b - a) / steps:+.2f} ms a step ({100 * (b - a) / a:+.0f} %)")


if __name__ == "__main__":
    main()
