"""The one rollout loop: a driver drives an environment until its episode ends.

Every place that drives an episode — evaluation trials, the best-checkpoint
check during training, Behavioral Cloning's demonstrations, the headless
``demo``, the editor's test-drive and the tests — goes through
:class:`Rollout` (step by step, for a client that animates) or
:func:`rollout` (to the end). So a driver is seeded, reset and asked for its
action the same way everywhere:

* ``reset(seed)``: a driver with a ``seed`` method is seeded with
  ``derive_seed(seed, "driver")`` (:mod:`coil_lab.seeding`), every driver with
  a ``reset`` method is reset, then the environment is reset with ``seed``
  and ``options``.
* each step: ``action = driver.act(observation, info)``; a plain number is
  sent as ``[action]`` (the steering in the environment's units), an array
  (an SB3 model's raw action, see :class:`ModelPolicy`) as it is.

An :class:`Episode` keeps the return, the step count, the last info and,
with ``record=True``, every observation the driver was given, its action and
the step's info (what Behavioral Cloning's demonstrations need).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from coil_lab.seeding import derive_seed


class ModelPolicy:
    """An in-memory SB3 model as a driver of the environment it was trained in (its own action units)."""

    def __init__(self, model, deterministic: bool = True) -> None:
        self.model = model
        self.deterministic = deterministic

    def act(self, observation, info=None):
        action, _ = self.model.predict(observation, deterministic=self.deterministic)
        return action


@dataclass
class Episode:
    """One episode's outcome (``observations``, ``actions``, ``infos``: only with ``record=True``)."""

    steps: int = 0
    reward: float = 0.0
    info: dict = field(default_factory=dict)
    terminated: bool = False
    truncated: bool = False
    observation: Any = None  # the latest observation (after the last step)
    observations: list = field(default_factory=list)  # what the driver saw before each action
    actions: list = field(default_factory=list)
    infos: list = field(default_factory=list)  # each step's info (after the action)

    @property
    def done(self) -> bool:
        return self.terminated or self.truncated


def _as_action(action):
    if isinstance(action, np.ndarray):
        return action
    return [float(action)]


def seed_driver(driver, seed: int | None) -> None:
    """Seed (when it can be seeded and ``seed`` is given) and reset a driver, as every rollout does."""
    if seed is not None and hasattr(driver, "seed"):
        driver.seed(derive_seed(seed, "driver"))
    if hasattr(driver, "reset"):
        driver.reset()


class Rollout:
    """An episode in progress: :meth:`reset`, then :meth:`step` until :attr:`done`."""

    def __init__(self, env, driver, record: bool = False,
                 on_step: Callable[[Any, Any, float, dict], None] | None = None) -> None:
        self.env = env
        self.driver = driver
        self.record = record
        self.on_step = on_step
        self.episode = Episode()
        self.observation = None
        self.info: dict = {}

    @property
    def done(self) -> bool:
        return self.episode.done

    def reset(self, seed: int | None = None, options: dict | None = None, reset_driver: bool = True):
        """Seed and reset the driver (``reset_driver``), reset the environment; returns ``(observation, info)``."""
        if reset_driver:
            seed_driver(self.driver, seed)
        self.observation, self.info = self.env.reset(seed=seed, options=options)
        self.episode = Episode(info=self.info, observation=self.observation)
        return self.observation, self.info

    def step(self):
        """One control step; returns the environment's ``(observation, reward, terminated, truncated, info)``."""
        if self.done:
            raise RuntimeError("the episode has ended: reset the rollout first")
        obs = self.observation
        action = self.driver.act(obs, self.info)
        result = self.env.step(_as_action(action))
        self.observation, reward, terminated, truncated, self.info = result
        ep = self.episode
        ep.steps += 1
        ep.reward += float(reward)
        ep.info, ep.observation = self.info, self.observation
        ep.terminated, ep.truncated = bool(terminated), bool(truncated)
        if self.record:
            ep.observations.append(obs)
            ep.actions.append(action)
            ep.infos.append(self.info)
        if self.on_step is not None:
            self.on_step(obs, action, float(reward), self.info)
        return result

    def run(self, max_steps: int | None = None) -> Episode:
        """Step until the episode ends (or ``max_steps`` more steps: then ``RuntimeError``)."""
        n = 0
        while not self.done:
            if max_steps is not None and n >= max_steps:
                raise RuntimeError(f"the episode did not end within {max_steps} steps")
            self.step()
            n += 1
        return self.episode


def rollout(env, driver, seed: int | None = None, options: dict | None = None, *, record: bool = False,
            on_step: Callable[[Any, Any, float, dict], None] | None = None, max_steps: int | None = None,
            reset_driver: bool = True) -> Episode:
    """Drive one episode to its end and return it (see the module docstring)."""
    r = Rollout(env, driver, record=record, on_step=on_step)
    r.reset(seed=seed, options=options, reset_driver=reset_driver)
    return r.run(max_steps)
