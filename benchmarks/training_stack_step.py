"""The training stack's step, without PPO: µs per ``DummyVecEnv.step`` of the environments training uses.

    python benchmarks/training_stack_step.py [--steps 30000] [--repeats 3] [--methods ppo,coil]

For RL (no guide) and COIL (the centre guide) it builds what ``train`` builds
for one environment (``make_vec_env``: the environment, the guide, the
wrappers, Monitor, Resumable, SB3's ``DummyVecEnv``) and steps it with a
seeded, smoothly varying steering (the same for both), after a warm-up of
10,000 steps (perception caches its spline fits). It prints the best of
``--repeats`` timings. To compare two versions of the code, run it in each
checkout in turn (``PYTHONPATH=CHECKOUT python benchmarks/training_stack_step.py``),
alternating, on an otherwise idle machine: the difference is what a change
saves per training step (``train_throughput.py`` gives what that is worth
against PPO's own cost).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def steering(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a, out = 0.0, np.empty(n, np.float32)
    for i in range(n):
        a = float(np.clip(0.9 * a + rng.normal(0, 0.15), -1, 1))
        out[i] = a
    return out.reshape(-1, 1, 1)


def main() -> None:
    from coil_lab.agents.envs import make_vec_env
    from coil_lab.env import EnvConfig

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=30000, help="timed steps per repeat (default 30000)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--methods", default="ppo,coil", help="comma-separated: ppo (RL), coil")
    args = p.parse_args()
    warmup = 10_000
    actions = steering(warmup + args.steps)
    print(f"load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for method in [m.strip() for m in args.methods.split(",") if m.strip()]:
        if method not in ("ppo", "coil"):
            p.error(f"--methods: unknown method {method!r} (ppo, coil)")
        venv = make_vec_env(1, "train", ["centre"] if method == "coil" else [], EnvConfig(), None, "dummy")
        venv.reset()
        for i in range(warmup):
            venv.step(actions[i])
        best = float("inf")
        for _ in range(args.repeats):
            venv.reset()
            t0 = time.perf_counter()
            for i in range(warmup, warmup + args.steps):
                venv.step(actions[i])
            best = min(best, (time.perf_counter() - t0) / args.steps * 1e6)
        venv.close()
        name = "RL (PPO)" if method == "ppo" else "COIL (centre guide)"
        print(f"  {name:20s} {best:6.1f} us a step (best of {args.repeats} x {args.steps} steps)")


if __name__ == "__main__":
    main()
