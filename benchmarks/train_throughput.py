"""Training throughput: PPO steps/s on CoilLab/ConeTrack-v1 against a zero-cost environment of the same spaces.

    python benchmarks/train_throughput.py [--methods ppo,coil] [--steps 8192] [--repeats 3] [--n-envs 1]

For each method (RL: plain PPO; COIL: PPO with the centre guide in the
observation), the same PPO (the preset's settings, one torch thread) trains on
the real training stack (``make_vec_env``: the environment, the guide, the
wrappers, Monitor) and on a zero-cost environment of the same spaces (a
constant observation, reward 0, episodes of 1000 steps, under Monitor), so the
difference is what simulating, perceiving and asking the guide cost. Each is
timed after ``--warmup`` steps of training (torch start-up; perception caches
its spline fits by the set of cones in view, so a track's first laps cost more
than the rest of a run). The four runs (each method on each environment) go
round-robin, ``--repeats`` times, so a change in the machine's speed touches
them alike. Each real run is paired with the zero-cost run right after it
(the same minute of the machine); the figure is the median of the paired
ratios (goal >= 0.8), printed with the load average before and after, beside
the ratio of the medians and of the fastest runs (the least disturbed ones,
timeit's reading: on a shared machine a disturbance only ever slows a run).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import gymnasium as gym
import numpy as np


class ZeroCostEnv(gym.Env):
    """The spaces of the policy environment and nothing else."""

    def __init__(self, obs_size: int, episode: int = 1000) -> None:
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (obs_size,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.episode = episode
        self._obs = np.zeros(obs_size, np.float32)
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return self._obs.copy(), {}

    def step(self, action):
        self._t += 1
        return self._obs.copy(), 0.0, False, self._t >= self.episode, {}


class ZeroFactory:
    def __init__(self, obs_size: int) -> None:
        self.obs_size = obs_size

    def __call__(self):
        from stable_baselines3.common.monitor import Monitor

        return Monitor(ZeroCostEnv(self.obs_size))


def measure(vec_env, hp: dict, steps: int, seed: int, warmup: int) -> float:
    from stable_baselines3 import PPO

    from coil_lab.agents.hyperparams import sb3_kwargs

    model = PPO("MlpPolicy", vec_env, seed=seed, device="cpu", verbose=0, **sb3_kwargs(hp))
    model.learn(warmup)  # warm-up: torch start-up, first rollouts, perception spline caches
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    elapsed = time.perf_counter() - t0
    vec_env.close()
    return steps / elapsed


def load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import coil_lab  # noqa: F401
    from coil_lab.agents.envs import make_vec_env, safe_start_method
    from coil_lab.agents.training import hyperparameters
    from coil_lab.env import EnvConfig

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--methods", default="ppo,coil", help="comma-separated: ppo (RL), coil (default both)")
    p.add_argument("--steps", type=int, default=8192, help="timed steps per measurement")
    p.add_argument("--repeats", type=int, default=3, help="measurements of each (real, zero-cost), alternating")
    p.add_argument("--n-envs", type=int, default=1)
    p.add_argument("--vec", default="auto", choices=["auto", "dummy", "subproc"])
    p.add_argument("--preset", default="fast")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--warmup", type=int, default=4096, help="steps trained before timing (default 4096)")
    p.add_argument("--json", help="write the figures as JSON")
    args = p.parse_args()
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    for m in methods:
        if m not in ("ppo", "coil"):
            p.error(f"--methods: unknown method {m!r} (ppo, coil)")
    torch.set_num_threads(1)
    hp = hyperparameters("ppo", args.preset)
    use_sub = args.vec == "subproc" or (args.vec == "auto" and args.n_envs > 1)
    out = {"preset": args.preset, "n_envs": args.n_envs, "vec": "subproc" if use_sub else "dummy",
           "steps": args.steps, "repeats": args.repeats, "load_before": load(), "methods": {}}
    real: dict = {m: [] for m in methods}
    zero: dict = {m: [] for m in methods}
    for _ in range(args.repeats):  # round-robin over every (method, environment), so drift touches all alike
        for method in methods:
            guides = ["centre"] if method == "coil" else []
            real[method].append(measure(make_vec_env(args.n_envs, "train", guides, EnvConfig(), None, args.vec), hp,
                                        args.steps, args.seed, args.warmup))
            fns = [ZeroFactory(20 + len(guides)) for _ in range(args.n_envs)]
            zero_env = SubprocVecEnv(fns, start_method=safe_start_method()) if use_sub else DummyVecEnv(fns)
            zero[method].append(measure(zero_env, hp, args.steps, args.seed, args.warmup))
    for method in methods:
        r, z = float(np.median(real[method])), float(np.median(zero[method]))
        paired = float(np.median([a / b for a, b in zip(real[method], zero[method], strict=True)]))
        out["methods"][method] = {"cone_track_steps_per_s": round(r, 1), "zero_cost_steps_per_s": round(z, 1),
                                  "ratio": round(paired, 3), "ratio_of_medians": round(r / z, 3),
                                  "ratio_of_fastest": round(max(real[method]) / max(zero[method]), 3),
                                  "cone_track_runs": [round(x, 1) for x in real[method]],
                                  "zero_cost_runs": [round(x, 1) for x in zero[method]]}
    out["load_after"] = load()
    print(f"PPO ({args.preset} preset, {args.n_envs} env(s), {out['vec']}), {args.steps} steps x {args.repeats} "
          f"each; load average {out['load_before']} before, {out['load_after']} after:")
    for method, m in out["methods"].items():
        name = "RL (PPO)" if method == "ppo" else "COIL (centre guide)"
        print(f"  {name:20s} ConeTrack {m['cone_track_steps_per_s']:7.0f} steps/s, zero-cost "
              f"{m['zero_cost_steps_per_s']:7.0f} steps/s, ratio {m['ratio']:.3f} (goal >= 0.8; of the medians "
              f"{m['ratio_of_medians']:.3f}, of the fastest {m['ratio_of_fastest']:.3f})")
    if args.json:
        from coil_lab.fileio import atomic_write_text

        atomic_write_text(args.json, json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
