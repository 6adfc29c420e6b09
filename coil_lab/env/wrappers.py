"""Wrappers: COIL's guide observation, normalised and discretised steering, and slimmer infos for training.

:class:`GuideObservation` is the paper's equation (4) and its multi-guide
generalisation: π(s₁…s_m, π_guide₁(s), …, π_guideₙ(s), a). It works on any
environment whose ``info`` carries ``"perception"`` (as ``CoilLab/ConeTrack-v1``
does), with any number of guides, and under every Stable-Baselines3 algorithm
with a Box action space (PPO, A2C, SAC, TD3); :class:`DiscreteSteering` turns
the steering into ``n`` choices so DQN can run too.

The observation layout a policy was trained with is an :class:`ObservationLayout`;
model files store it and loading a model into another layout fails with a
message that states both (:func:`check_layout`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from coil_lab.env.config import EnvConfig
from coil_lab.guides import guide_from_spec
from coil_lab.perception import OBS_SIZE
from coil_lab.seeding import derive_seed


class LayoutMismatch(ValueError):
    """A policy and an environment disagree on what the observation holds."""


@dataclass(frozen=True)
class ObservationLayout:
    """What each number of an observation is: ``base_size`` boundary samples, then one suggestion per guide."""

    base_size: int = OBS_SIZE
    guides: tuple[str, ...] = field(default_factory=tuple)

    @property
    def size(self) -> int:
        return self.base_size + len(self.guides)

    def describe(self) -> str:
        text = f"{self.base_size} boundary samples"
        if self.guides:
            n = len(self.guides)
            text += f" + {n} guide suggestion{'s' if n > 1 else ''} ({', '.join(self.guides)})"
        else:
            text += ", no guide"
        return f"[{text}] = {self.size} numbers"

    def to_dict(self) -> dict:
        return {"base_size": self.base_size, "guides": list(self.guides), "size": self.size}

    @classmethod
    def from_dict(cls, data: dict) -> ObservationLayout:
        return cls(int(data.get("base_size", OBS_SIZE)), tuple(str(g) for g in data.get("guides", ())))


def check_layout(expected: ObservationLayout, actual: ObservationLayout, what: str = "the model") -> None:
    """Raise :class:`LayoutMismatch` stating both layouts unless they are the same."""
    if expected != actual:
        raise LayoutMismatch(
            f"observation layout mismatch: {what} was trained with {expected.describe()}, "
            f"but the environment gives {actual.describe()}")


def env_layout(env) -> ObservationLayout:
    """The observation layout of an environment (plain or wrapped in :class:`GuideObservation`)."""
    e = env
    while e is not None:
        if isinstance(e, GuideObservation):
            return e.layout
        e = getattr(e, "env", None)
    shape = env.observation_space.shape
    return ObservationLayout(int(shape[0]) if shape else 0, ())


def _guide_name(guide) -> str:
    return str(getattr(guide, "name", type(guide).__name__))


class CallableGuide:
    """A guide from a plain function ``fn(observation, info) -> action`` (or an object's ``act`` without ``reset``)."""

    def __init__(self, fn, name: str | None = None) -> None:
        self.fn = fn
        self.name = name or str(getattr(fn, "__name__", type(fn).__name__))

    def act(self, observation, info):
        return self.fn(observation, info)

    def reset(self) -> None:
        pass


def as_guide(guide):
    """A guide object (``act`` and ``reset``) from a spec string, a guide object or a callable."""
    if isinstance(guide, str):
        return guide_from_spec(guide)
    if hasattr(guide, "act"):
        return guide if hasattr(guide, "reset") else CallableGuide(guide.act, _guide_name(guide))
    if callable(guide):
        return CallableGuide(guide)
    raise ValueError(f"a guide is a spec string, an object with act(obs, info) or a callable guide(obs, info); "
                     f"got {type(guide).__name__}")


class GuideObservation(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Append each guide's suggested steering, normalised to [-1, 1], to the observation (COIL).

    ## Observation Space
    ``Box(-1, 1, (base + n,), float32)``: the wrapped observation, then guide
    1's suggestion / ``max_steer_deg``, …, guide n's (clipped to [-1, 1]).

    ## Info
    Adds ``guide_actions``: a list of each guide's raw suggestion in degrees,
    in the order of ``guides``, and ``guide_names``.

    ## Arguments
    ``guides``: spec strings (see :func:`coil_lab.guides.guide_from_spec`),
    objects with ``act(observation, info)`` or callables ``guide(observation, info)``.
    ``max_steer_deg``: the normalisation (default: the environment's steering limit, else 80).

    ## Any environment with a Box action space
    On an environment that is not COIL Lab's (no ``config.sim``), with guides
    that are all objects or callables (no spec strings) and no ``max_steer_deg``,
    each guide returns an action of the environment's action space; it is
    appended normalised to [-1, 1] by the action space's bounds (which must be
    finite), one number per action component, guide after guide. The layout
    names each number ``NAME[j]`` when the action has more than one component.

    Guides are reset at every ``reset``; a guide with a ``seed`` method (noisy,
    random) is reseeded from the reset seed, so a seeded run is reproducible.
    """

    def __init__(self, env: gym.Env, guides, max_steer_deg: float | None = None) -> None:
        # recorded (not copied) so that env.spec.make() rebuilds the wrapper, as Gymnasium's check_env asks
        gym.utils.RecordConstructorArgs.__init__(self, guides=guides, max_steer_deg=max_steer_deg,
                                                 _disable_deepcopy=True)
        gym.Wrapper.__init__(self, env)
        guides = list(guides) if isinstance(guides, (list, tuple)) else [guides]
        if not guides:
            raise ValueError("GuideObservation needs at least one guide")
        config = getattr(env.unwrapped, "config", None)
        if (max_steer_deg is None and not hasattr(config, "sim")
                and not any(isinstance(g, str) for g in guides)):
            self._init_generic(env, guides)
            return
        self.guides = [guide_from_spec(g) if isinstance(g, str) else as_guide(g) for g in guides]
        self.guide_specs = tuple(g if isinstance(g, str) else _guide_name(g) for g in guides)
        if max_steer_deg is None:
            config = getattr(env.unwrapped, "config", None)
            max_steer_deg = (config if config is not None else EnvConfig()).sim.car.max_steer_deg
        self.max_steer_deg = float(max_steer_deg)
        base = env.observation_space
        if not isinstance(base, spaces.Box) or len(base.shape) != 1:
            raise ValueError(f"GuideObservation needs a flat Box observation, got {base}")
        n = len(self.guides)
        low = np.concatenate([base.low, -np.ones(n)]).astype(np.float32)
        high = np.concatenate([base.high, np.ones(n)]).astype(np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        inner = env_layout(env)
        self.layout = ObservationLayout(inner.base_size, inner.guides + self.guide_specs)

    def _init_generic(self, env: gym.Env, guides) -> None:
        """Any environment: each guide suggests an action of its Box action space (see the class docstring)."""
        act, base = env.action_space, env.observation_space
        if not isinstance(act, spaces.Box):
            raise ValueError(f"GuideObservation needs a Box action space, got {act}")
        if not (np.all(np.isfinite(act.low)) and np.all(np.isfinite(act.high))):
            raise ValueError(f"GuideObservation needs a Box action space with finite bounds, got {act}")
        if not isinstance(base, spaces.Box) or len(base.shape) != 1:
            raise ValueError(f"GuideObservation needs a flat Box observation, got {base}")
        self.guides = [as_guide(g) for g in guides]
        self.guide_specs = tuple(_guide_name(g) for g in self.guides)
        self.max_steer_deg = None
        self._shape = act.shape
        self._low = act.low.astype(np.float64).reshape(-1)
        self._span = np.maximum((act.high.astype(np.float64) - act.low).reshape(-1), 1e-12)
        k = self._low.size
        n = len(self.guides) * k
        low = np.concatenate([base.low, -np.ones(n)]).astype(np.float32)
        high = np.concatenate([base.high, np.ones(n)]).astype(np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        names = self.guide_specs if k == 1 else tuple(f"{g}[{j}]" for g in self.guide_specs for j in range(k))
        self.layout = ObservationLayout(int(base.shape[0]), names)
        self._augment = self._augment_actions

    def _augment_actions(self, observation, info):
        raw = np.stack([np.asarray(g.act(observation, info), dtype=np.float64).reshape(self._shape).reshape(-1)
                        for g in self.guides])
        info["guide_actions"] = raw.tolist()
        info["guide_names"] = list(self.guide_specs)
        norm = np.clip(2.0 * (raw - self._low) / self._span - 1.0, -1.0, 1.0).reshape(-1)
        return np.concatenate([np.asarray(observation, dtype=np.float32).reshape(-1), norm.astype(np.float32)]), info

    def suggestions(self, observation, info) -> np.ndarray:
        """Each guide's suggestion in degrees for this step."""
        return suggest(self.guides, observation, info)

    def _augment(self, observation, info):
        raw = suggestion_list(self.guides, observation, info)
        info["guide_actions"] = raw
        info["guide_names"] = list(self.guide_specs)
        return augment(observation, raw, self.max_steer_deg), info

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        seed_guides(self.guides, seed)
        return self._augment(obs, info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        obs, info = self._augment(obs, info)
        return obs, reward, terminated, truncated, info


def suggest(guides, observation, info) -> np.ndarray:
    """Each guide's suggested steering in degrees for this step (float64), in the order of ``guides``."""
    return np.array(suggestion_list(guides, observation, info), dtype=np.float64)


def suggestion_list(guides, observation, info) -> list[float]:
    """:func:`suggest`'s values as a list of floats (what a training step needs: no array built)."""
    if "perception" not in info:
        raise ValueError("a guide needs an environment whose info has 'perception' "
                         "(CoilLab/ConeTrack-v1 does); this one's info has: " + ", ".join(sorted(info)))
    return [float(g.act(observation, info)) for g in guides]


def augment(observation, suggestions_deg, max_steer_deg: float) -> np.ndarray:
    """The COIL observation (paper eq. 4): the observation, then each suggestion / ``max_steer_deg`` clipped to [-1, 1].

    The one place it is built: :class:`GuideObservation` (training) and a loaded
    model's :meth:`~coil_lab.agents.model_driver.ModelDriver.model_input` (inference)
    both call it, so the network sees the same numbers in both (float32).
    """
    base = np.asarray(observation, dtype=np.float32).reshape(-1)
    if type(suggestions_deg) is list and all(type(v) is float for v in suggestions_deg):  # suggestion_list's
        values = suggestions_deg
    else:
        values = np.asarray(suggestions_deg, dtype=np.float64).reshape(-1).tolist()
    out = np.empty(base.size + len(values), dtype=np.float32)
    out[:base.size] = base
    scale = float(max_steer_deg)
    for i, deg in enumerate(values):  # a handful of numbers: plain floats beat array calls here
        v = deg / scale
        out[base.size + i] = -1.0 if v < -1.0 else 1.0 if v > 1.0 else v  # NaN stays NaN, as np.clip leaves it
    return out


def seed_guides(guides, seed: int | None) -> None:
    """Seed (when ``seed`` is given) and reset guides as an episode starts: guide i gets ``derive_seed(seed, "guide", i)``."""
    for i, g in enumerate(guides):
        if seed is not None and hasattr(g, "seed"):
            g.seed(derive_seed(seed, "guide", i))
        g.reset()


def augment_observation(observation, info, guides, max_steer_deg: float) -> np.ndarray:
    """The COIL observation outside an environment: :func:`augment` of :func:`suggest`."""
    return augment(observation, suggest(guides, observation, info), max_steer_deg)


class NormalizedSteering(gym.ActionWrapper):
    """The steering as [-1, 1] (× the limit in degrees): what PPO trains in.

    PPO's Gaussian starts with a standard deviation of about 1 in action units;
    on the raw ±80° space that explores almost nothing. Actions outside
    [-1, 1] are clipped. Model metadata records this scaling so a loaded model
    returns degrees.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        box = env.action_space
        if not isinstance(box, spaces.Box) or box.shape != (1,):
            raise ValueError(f"NormalizedSteering needs a (1,) Box action space, got {box}")
        self._low, self._high = float(box.low[0]), float(box.high[0])
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def action(self, action):
        if type(action) is np.ndarray and action.shape == (1,):  # what SB3 passes: read it without a new array
            a = float(action[0])
        else:
            a = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        a = -1.0 if a < -1.0 else 1.0 if a > 1.0 else a
        return np.array([self._low + (a + 1.0) * 0.5 * (self._high - self._low)], dtype=np.float32)


class DiscreteSteering(gym.ActionWrapper):
    """``Discrete(n)`` steering: action k is the k-th of ``n`` evenly spaced angles over the Box range (for DQN)."""

    def __init__(self, env: gym.Env, n: int = 9) -> None:
        super().__init__(env)
        box = env.action_space
        if not isinstance(box, spaces.Box) or box.shape != (1,):
            raise ValueError(f"DiscreteSteering needs a (1,) Box action space, got {box}")
        if n < 2:
            raise ValueError(f"DiscreteSteering needs n >= 2, got {n}")
        self.values = np.linspace(float(box.low[0]), float(box.high[0]), int(n)).astype(np.float32)
        self.action_space = spaces.Discrete(int(n))

    def action(self, action):
        return np.array([self.values[int(np.asarray(action).reshape(-1)[0])]], dtype=np.float32)


class DropInfo(gym.Wrapper):
    """Remove info entries nobody downstream reads: ``keys`` (default ``perception``), or with ``keep`` every
    entry but those; with ``at_end_only`` as well, on every step but an episode's last an info of only
    ``step_keys`` (default none: empty).

    Training keeps only what its logs read, and only when they read it (the
    episode log and SB3's Monitor read an episode's last info): SB3's
    vectorised environments copy every step's info (``DummyVecEnv``
    deep-copies it, ``SubprocVecEnv`` pickles it between processes), and the
    full info of ``CoilLab/ConeTrack-v1`` costs more to copy than the
    environment's physics costs to step.
    """

    def __init__(self, env: gym.Env, keys=("perception",), keep=None, at_end_only: bool = False,
                 step_keys=()) -> None:
        super().__init__(env)
        self.keys = tuple(keys)
        self.step_keys = tuple(step_keys)
        self.keep = None if keep is None else tuple(keep)
        self.at_end_only = bool(at_end_only)

    def _drop(self, info):
        if self.keep is not None:
            return {k: info[k] for k in self.keep if k in info}
        for k in self.keys:
            info.pop(k, None)
        return info

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, {} if self.at_end_only else self._drop(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self.at_end_only and not (terminated or truncated):
            return obs, reward, terminated, truncated, {k: info[k] for k in self.step_keys if k in info}
        return obs, reward, terminated, truncated, self._drop(info)
