"""Small helpers shared by tests."""

from __future__ import annotations

import gymnasium as gym

import coil_lab  # noqa: F401


def run_episode(env, driver, seed=0, options=None, max_steps=100_000):
    """Drive one episode; returns (steps, total reward, last info, observations)."""
    obs, info = env.reset(seed=seed, options=options)
    total = 0.0
    observations = [obs]
    for steps in range(1, max_steps + 1):
        obs, reward, terminated, truncated, info = env.step([driver.act(obs, info)])
        total += reward
        observations.append(obs)
        if terminated or truncated:
            return steps, total, info, observations
    raise AssertionError("episode did not end")


def make_env(**kwargs):
    return gym.make("CoilLab/ConeTrack-v0", **kwargs)
