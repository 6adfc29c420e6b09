"""Raw environment throughput: steps per second on one core with random actions, and where the time goes.

    python benchmarks/env_step.py [--steps 50000] [--track summit]

Prints steps/s through ``gym.make`` (with Gymnasium's default wrappers) and on
the bare environment, a per-step breakdown (physics, perception, progress +
reward + bookkeeping, resets) and the peak memory of one environment.
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import gymnasium as gym
import numpy as np

import coil_lab  # noqa: F401  (registers the environment)


def run(env, actions) -> tuple[float, int]:
    env.reset(seed=0)
    episodes = 0
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
            episodes += 1
    return time.perf_counter() - t0, episodes


def breakdown(env, actions) -> dict[str, float]:
    """Time the pieces of a step separately on the same action sequence (bare environment)."""
    base = env.unwrapped
    base.reset(seed=0)
    clock = time.perf_counter
    world_cls = type(base.world)
    world_step = world_cls.step
    orig_perceive = base._perceive
    totals = {"physics": 0.0, "perception": 0.0}
    in_step = [False]

    def timed_world_step(self, steer):
        t = clock()
        out = world_step(self, steer)
        totals["physics"] += clock() - t
        return out

    def timed_perceive():
        t = clock()
        out = orig_perceive()
        if in_step[0]:
            totals["perception"] += clock() - t
        return out

    world_cls.step = timed_world_step
    base._perceive = timed_perceive
    t_steps = t_resets = 0.0
    try:
        for a in actions:
            in_step[0] = True
            t = clock()
            _, _, terminated, truncated, _ = base.step(a)
            t_steps += clock() - t
            in_step[0] = False
            if terminated or truncated:
                t = clock()
                base.reset()
                t_resets += clock() - t
    finally:
        world_cls.step = world_step
        del base._perceive
    parts = {
        "physics": totals["physics"],
        "perception": totals["perception"],
        "progress+reward+info": t_steps - totals["physics"] - totals["perception"],
        "reset (amortised)": t_resets,
    }
    return {k: v / len(actions) * 1e6 for k, v in parts.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=50_000)
    ap.add_argument("--track", default="train", help="track name or set (default: the 7 training tracks)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    rng = np.random.default_rng(args.seed)
    actions = rng.uniform(-80, 80, size=(args.steps, 1)).astype(np.float32)
    wrapped = gym.make("CoilLab/ConeTrack-v1", tracks=args.track)
    wrapped.reset(seed=0)
    run(wrapped, actions[:2000])  # warm caches
    # Three repeats each: this machine's speed drifts from minute to minute; the median is quoted.
    timings = [run(wrapped, actions) for _ in range(3)]
    episodes = timings[0][1]
    rates = sorted(args.steps / t for t, _ in timings)
    bare = wrapped.unwrapped
    bare_rates = sorted(args.steps / run(bare, actions)[0] for _ in range(3))
    parts = breakdown(wrapped, actions)

    # The other regime: a driver that laps (the oracle's actions replayed, so only the env is timed).
    from coil_lab.env.oracle import CentreLineOracle

    lap_env = gym.make("CoilLab/ConeTrack-v1", tracks="summit")
    oracle = CentreLineOracle(lap_env)
    lap_env.reset(seed=0)
    lap_actions = []
    while True:
        a = np.array([oracle.act()], dtype=np.float32)
        lap_actions.append(a)
        _, _, te, tr, _ = lap_env.step(a)
        if te or tr:
            break
    lap_rates = sorted(len(lap_actions) / run(lap_env, lap_actions)[0] for _ in range(3))

    tracemalloc.start()
    env = gym.make("CoilLab/ConeTrack-v1", tracks=args.track)
    env.reset(seed=0)
    for a in actions[:5000]:
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()

    print(f"random actions, {args.steps} steps, tracks={args.track}, {episodes} episodes "
          f"(mean {args.steps / max(episodes, 1):.1f} steps each)")
    print(f"  gym.make env : {rates[1]:10,.0f} steps/s (median of 3; {rates[0]:,.0f}-{rates[2]:,.0f})")
    print(f"  bare env     : {bare_rates[1]:10,.0f} steps/s (median of 3; {bare_rates[0]:,.0f}-{bare_rates[2]:,.0f})")
    print(f"  lapping (3 laps of summit, {len(lap_actions)} steps, gym.make env): "
          f"{lap_rates[1]:,.0f} steps/s (median of 3; {lap_rates[0]:,.0f}-{lap_rates[2]:,.0f})")
    print("  per step (bare, random actions, microseconds):")
    for k, v in parts.items():
        print(f"    {k:22s} {v:7.1f}")
    print(f"  peak Python memory of one environment (tracemalloc): {peak / 2**20:.1f} MiB")
    print(f"  process max RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
