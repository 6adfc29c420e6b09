"""Small helpers shared by tests: an episode through the rollout loop, the registered environment (the app's
window: :mod:`tests.helpers.app_window`; a scripted driver: :mod:`tests.helpers.scripted_human`; processes:
:mod:`tests.helpers.processes`)."""

from __future__ import annotations

import gymnasium as gym

import coil_lab  # noqa: F401


def run_episode(env, driver, seed=0, options=None, max_steps=100_000):
    """Drive one episode through the project's rollout loop; returns (steps, total reward, last info, observations).

    ``observations``: the reset observation, then each step's.
    """
    from coil_lab.agents.rollout import rollout

    try:
        ep = rollout(env, driver, seed=seed, options=options, record=True, max_steps=max_steps)
    except RuntimeError as exc:
        raise AssertionError(f"episode did not end: {exc}") from None
    return ep.steps, ep.reward, ep.info, ep.observations + [ep.observation]


def make_env(**kwargs):
    return gym.make("CoilLab/ConeTrack-v1", **kwargs)
