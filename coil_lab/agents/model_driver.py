"""Drivers backed by trained SB3 models (PPO, COIL, and the other algorithms), loaded from a model file.

A :class:`ModelDriver` is what ``load_policy("models/coil.zip")`` returns. It
computes its guides' suggestions itself from ``info["perception"]`` and builds
the observation its model was trained with, so a client (the app, the robot
link, the evaluator) calls ``act(obs20, info)`` on any driver alike.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from gymnasium import spaces

from coil_lab.agents.modelfile import ModelFileError, check_world, find_model, layout_of, read_metadata, to_degrees
from coil_lab.agents.safe_load import load_sb3_policy
from coil_lab.env.wrappers import LayoutMismatch, ObservationLayout, augment, check_layout, env_layout, suggest
from coil_lab.guides import guide_from_spec
from coil_lab.seeding import derive_seed

ALGORITHMS = ("PPO", "A2C", "SAC", "TD3", "DQN")


def algorithm_class(name: str):
    import stable_baselines3 as sb3  # noqa: PLC0415 - heavy: stable_baselines3

    if name.upper() not in ALGORITHMS:
        raise ModelFileError(f"unknown algorithm {name!r}; known: {', '.join(ALGORITHMS)}")
    return getattr(sb3, name.upper())


def resolve_guide_spec(spec: str, model_path: Path) -> str:
    """A ``bc:PATH`` guide spec with a relative path is tried relative to the model file too."""
    if spec.startswith("bc:"):
        p = Path(spec[3:])
        if not p.is_absolute() and not p.exists() and (model_path.parent / p).exists():
            return "bc:" + str(model_path.parent / p)
    return spec


class ModelDriver:
    """An SB3 model as a driver: ``act(obs20, info)`` → degrees.

    ``deterministic`` (default True) uses the policy's mean action, as
    evaluation does; False samples from it.
    """

    def __init__(self, model, meta: dict, path: str | Path, deterministic: bool = True) -> None:
        self.model = model
        self.meta = meta
        self.path = Path(path)
        self.deterministic = deterministic
        self.layout: ObservationLayout = layout_of(meta)
        self.action_meta = meta["action"]
        # validate_metadata made sure a box action has both ends and a discrete one its angles
        ends = (self.action_meta["low_deg"], self.action_meta["high_deg"]) if self.action_meta["kind"] == "box" \
            else self.action_meta["values_deg"]
        self.max_steer_deg = float(max(abs(v) for v in ends))
        self.guides = [guide_from_spec(resolve_guide_spec(s, self.path)) for s in self.layout.guides]
        self.name = meta.get("name") or f"{meta['method']}:{self.path.stem}"
        self.last_suggestions_deg: list[float] = []
        self.last_input: np.ndarray | None = None  # what the network saw at the last act (agents.influence)
        self.guide_input = None  # a test-time replacement of the guide inputs (agents.guide_input), None = real
        shape = getattr(model.observation_space, "shape", None)
        if shape is not None and tuple(shape) != (self.layout.size,):
            raise ModelFileError(f"{self.path}: the network takes {shape[0]} inputs but its metadata says "
                                 f"{self.layout.describe()}")
        model.set_training_mode(False)  # once: a driver never trains (SB3's predict sets it on every call)

    @classmethod
    def load(cls, path, deterministic: bool = True, env=None) -> ModelDriver:
        """Load ``path`` (``.zip``, extension optional) without running anything in it.

        The network is rebuilt from the metadata and only its tensors are read
        (:mod:`coil_lab.agents.safe_load`); ``model`` is the SB3 policy. With
        ``env``, the observation layout and the world are checked first.
        Every failure is a one-line :class:`ModelFileError` or ``LayoutMismatch``.
        """
        file = find_model(path)
        meta = read_metadata(file)
        if meta["algorithm"] not in ALGORITHMS:
            raise ModelFileError(f"{file}: its metadata says algorithm {meta['algorithm']!r}; a .zip model is one "
                                 f"of {', '.join(ALGORITHMS)}")
        if env is not None:
            check_layout(layout_of(meta), env_layout(env), what=f"model {file}")
            check_world(meta, env, what=f"model {file}")
        policy = load_sb3_policy(file, meta)
        try:
            return cls(policy, meta, file, deterministic)
        except (ValueError, OSError) as exc:  # a guide spec in the metadata that does not load
            raise ModelFileError(f"{file}: a guide in its metadata does not load: {' '.join(str(exc).split())}") \
                from None

    def reset(self) -> None:
        for g in self.guides:
            g.reset()

    def seed(self, seed: int | None) -> None:
        for i, g in enumerate(self.guides):
            if hasattr(g, "seed"):
                g.seed(derive_seed(seed, "guide", i))  # as GuideObservation seeds them (coil_lab.seeding)

    def model_input(self, observation, info) -> np.ndarray:
        """The observation the network sees: the 20 samples plus this model's guides' suggestions."""
        obs = np.asarray(observation, dtype=np.float32).reshape(-1)
        if obs.size != self.layout.base_size:
            got = ObservationLayout(obs.size, ())
            raise LayoutMismatch(
                f"observation layout mismatch: model {self.path} was trained with {self.layout.describe()} "
                f"and computes its own guide suggestions from the {self.layout.base_size} boundary samples, "
                f"but it was given {got.describe().split(' = ')[1]} (pass the plain environment observation)")
        if not self.guides:
            self.last_suggestions_deg = []
            self.last_input = obs
            return obs
        raw = suggest(self.guides, obs, info)  # the same two steps as GuideObservation (training)
        full = augment(obs, raw, self.max_steer_deg)
        base = self.layout.base_size
        self.last_suggestions_deg = [float(v) * self.max_steer_deg for v in full[base:]]
        if self.guide_input is not None:  # eval --guide-input: only the guide inputs change
            full[base:] = self.guide_input(full[base:], self.max_steer_deg)
        self.last_input = full
        return full

    def act(self, observation, info) -> float:
        """Steering in degrees; afterwards ``last_suggestions_deg`` holds what each guide suggested (clipped)."""
        return to_degrees(self.action_meta, self.predict(self.model_input(observation, info)))

    def predict(self, x: np.ndarray) -> np.ndarray:
        """The policy's action for one network input ``x``: what SB3's ``policy.predict(x, deterministic)``
        returns, bit for bit, without what it repeats on every call (switching every module to evaluation
        mode, the input checks): 190 µs a step instead of 670 on this machine's CPU."""
        import torch  # noqa: PLC0415 - heavy: torch

        policy = self.model
        with torch.no_grad():
            actions = policy._predict(torch.as_tensor(np.asarray(x, dtype=np.float32).reshape(1, -1)),
                                      deterministic=self.deterministic)
        space = policy.action_space
        actions = actions.cpu().numpy().reshape((-1, *space.shape))
        if isinstance(space, spaces.Box):
            actions = policy.unscale_action(actions) if policy.squash_output else np.clip(actions, space.low,
                                                                                          space.high)
        return actions.squeeze(axis=0)
