"""COIL on environments no one here wrote: Gymnasium tasks with a guide that exists for them.

``TASKS`` names each task: its Gymnasium id, its guide, and the score that
counts as solved. :func:`make_task_env` builds it, with the guide's
suggestion appended to the observation (:class:`GuideObservation`) for COIL.

* ``lunar``: ``LunarLanderContinuous-v3`` (Box2D: the optional ``box2d``
  extra), guided by the heuristic controller Gymnasium ships
  (``gymnasium.envs.box2d.lunar_lander.heuristic``); solved at 200.
* ``pendulum``: ``Pendulum-v1``, guided by :class:`PendulumGuide` (energy-pumping
  swing-up, then a PD controller near the top); solved at -200 (about what
  good agents reach; the guide itself scores about -150).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium.envs.box2d.lunar_lander import heuristic

from coil_lab.env.wrappers import GuideObservation


class LunarHeuristicGuide:
    """Gymnasium's own LunarLander heuristic (continuous actions) as a guide of ``env``."""

    name = "lunar-heuristic"

    def __init__(self, env: gym.Env) -> None:
        self.env = env.unwrapped

    def reset(self) -> None:
        pass

    def act(self, observation, info):
        return np.asarray(heuristic(self.env, np.asarray(observation, dtype=np.float64)), dtype=np.float32)


class PendulumGuide:
    """Swing up by pumping energy, balance with a PD law once within ``catch_deg`` of the top.

    Pendulum-v1's dynamics (g = 10, m = l = 1): θ'' = 15 sin θ + 3u, so
    E = ½θ'² + 15 cos θ is conserved without torque and is 15 at rest upright;
    the swing-up torque is ``k (15 - E) θ'`` (clipped to ±2), which raises E
    towards the top's.
    """

    name = "pendulum-energy-pd"

    def __init__(self, k_energy: float = 0.5, kp: float = 12.0, kd: float = 2.5, catch_deg: float = 30.0) -> None:
        self.k_energy, self.kp, self.kd = k_energy, kp, kd
        self.catch = math.cos(math.radians(catch_deg))

    def reset(self) -> None:
        pass

    def act(self, observation, info):
        c, s, w = (float(v) for v in np.asarray(observation).reshape(-1)[:3])
        theta = math.atan2(s, c)
        if c > self.catch:
            u = -self.kp * theta - self.kd * w
        else:
            energy = 0.5 * w * w + 15.0 * c
            u = self.k_energy * (15.0 - energy) * (w if abs(w) > 1e-3 else 1.0)
        return np.array([max(-2.0, min(2.0, u))], dtype=np.float32)


@dataclass(frozen=True)
class Task:
    env_id: str
    guide: type
    solved: float
    needs: str | None = None  # the optional extra it needs


TASKS = {
    "lunar": Task("LunarLanderContinuous-v3", LunarHeuristicGuide, 200.0, needs="box2d"),
    "pendulum": Task("Pendulum-v1", PendulumGuide, -200.0),
}


def task_guide(name: str, env: gym.Env):
    task = TASKS[name]
    return task.guide(env) if task.guide is LunarHeuristicGuide else task.guide()


def make_task_env(name: str, guided: bool = True, **kwargs) -> gym.Env:
    """Task ``name``'s environment; ``guided`` appends its guide's suggestion (COIL). One-line errors."""
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; known tasks: {', '.join(TASKS)}")
    task = TASKS[name]
    try:
        env = gym.make(task.env_id, **kwargs)
    except (ImportError, gym.error.DependencyNotInstalled) as exc:
        raise ValueError(f"task {name}: {task.env_id} needs the optional {task.needs} extra "
                         f"(pip install -e .[{task.needs}]): {' '.join(str(exc).split())[:120]}") from None
    return GuideObservation(env, [task_guide(name, env)]) if guided else env


def guide_observation(env: gym.Env) -> GuideObservation:
    """The :class:`GuideObservation` layer of a (wrapped) environment."""
    e = env
    while e is not None and not isinstance(e, GuideObservation):
        e = getattr(e, "env", None)
    if e is None:
        raise ValueError("this environment has no guide observation")
    return e
