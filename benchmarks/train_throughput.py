"""Training throughput: PPO steps/s on CoilLab/ConeTrack-v1 against a zero-cost environment of the same shapes.

    python benchmarks/train_throughput.py [--steps 20480] [--n-envs 2] [--vec auto] [--method coil] [--preset fast]

Both runs use the same PPO settings (the preset), the same vectorisation and
the same wrappers (normalised steering, Monitor); the zero-cost environment
returns a constant observation of the same shape, reward 0 and episodes of
1000 steps, so the difference is what simulating, perceiving and (COIL)
asking the guide cost. Each is timed after ``--warmup`` steps of training
(torch start-up; perception caches its spline fits by the set of cones in
view, so a track's first laps cost more than the rest of a run). Prints
steps/s of each and their ratio (goal ≥ 0.8).
"""

from __future__ import annotations

import argparse
import json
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

    from coil_lab.agents.training import _sb3_kwargs

    model = PPO("MlpPolicy", vec_env, seed=seed, device="cpu", verbose=0, **_sb3_kwargs(hp))
    model.learn(warmup)  # warm-up: torch start-up, first rollouts, perception spline caches
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    elapsed = time.perf_counter() - t0
    vec_env.close()
    return steps / elapsed


def main() -> None:
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import coil_lab  # noqa: F401
    from coil_lab.agents.envs import make_vec_env
    from coil_lab.agents.training import hyperparameters
    from coil_lab.env import EnvConfig

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20480)
    p.add_argument("--n-envs", type=int, default=2)
    p.add_argument("--vec", default="auto", choices=["auto", "dummy", "subproc"])
    p.add_argument("--method", default="coil", choices=["coil", "ppo"])
    p.add_argument("--preset", default="fast")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--warmup", type=int, default=10240, help="steps trained before timing (default 10240)")
    p.add_argument("--json", help="write the figures as JSON")
    args = p.parse_args()
    torch.set_num_threads(1)
    hp = hyperparameters("ppo", args.preset)
    guides = ["centre"] if args.method == "coil" else []
    real = measure(make_vec_env(args.n_envs, "train", guides, EnvConfig(), None, args.vec), hp, args.steps, args.seed, args.warmup)
    use_sub = args.vec == "subproc" or (args.vec == "auto" and args.n_envs > 1)
    fns = [ZeroFactory(20 + len(guides)) for _ in range(args.n_envs)]
    zero_env = SubprocVecEnv(fns, start_method="fork") if use_sub else DummyVecEnv(fns)
    zero = measure(zero_env, hp, args.steps, args.seed, args.warmup)
    out = {"method": args.method, "preset": args.preset, "n_envs": args.n_envs,
           "vec": "subproc" if use_sub else "dummy", "steps": args.steps, "cone_track_steps_per_s": round(real, 1),
           "zero_cost_steps_per_s": round(zero, 1), "ratio": round(real / zero, 3)}
    print(f"PPO ({args.preset} preset, {args.method}, {args.n_envs} env(s), {out['vec']}), {args.steps} steps each:")
    print(f"  CoilLab/ConeTrack-v1  {real:8.0f} steps/s")
    print(f"  zero-cost env         {zero:8.0f} steps/s")
    print(f"  ratio                 {real / zero:8.3f}   (goal >= 0.8)")
    if args.json:
        from coil_lab.tracks.io import atomic_write_text

        atomic_write_text(args.json, json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
