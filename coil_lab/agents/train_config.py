"""A training run's settings: :class:`TrainConfig`, its checks and defaults (:func:`normalise`), and the identity a
resume file must share with its run (:func:`run_identity`).

The CLI (``python main.py train`` / ``learn``) and the Python API (:func:`coil_lab.agents.training.train_ppo`)
build the same :class:`TrainConfig` and go through the same :func:`normalise`, so a setting has one check and
one default. A whole-number setting's range is beside the field (:func:`coil_lab.configs.ranged`, as
``EnvConfig``'s are); :func:`in_range` is what the CLI checks its flags with before anything runs, and
:func:`normalise` raises the API's message from the same ranges.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field

import numpy as np

from coil_lab.agents import methods
from coil_lab.agents.hyperparams import ALGOS, MAX_ENVS, MAX_TRAIN_STEPS, TRAIN_STEPS_WHY, check_n_envs, hyperparameters
from coil_lab.agents.modelfile import box_action
from coil_lab.argtypes import MAX_SEED
from coil_lab.configs import ranged
from coil_lab.env import EnvConfig
from coil_lab.guides import DEFAULT_GUIDE, guide_from_spec
from coil_lab.tracks import resolve_tracks

METHODS = ("ppo", "coil", "bc-ppo", "jsrl", "residual")  # coil_lab.agents.methods says how each uses its guide

#: What ``checkpoint_every=0`` means for an off-policy run: a checkpoint (with its replay buffer) every
#: this many steps, not at each single-step rollout.
OFF_POLICY_CHECKPOINT_EVERY = 10_000


@dataclass(frozen=True)
class TrainConfig:
    """Everything that defines a PPO / COIL training run: the CLI's flags, the API's arguments and the run
    folder's ``config.json`` are this one dataclass (``python main.py train`` takes its defaults from here).

    ``checkpoint_every``: 0 (default) writes ``checkpoints/last`` at every rollout boundary (for SAC, TD3
    and DQN, whose rollouts are single steps, every ``OFF_POLICY_CHECKPOINT_EVERY`` steps); N > 0 at the
    first boundary at least N steps after the previous one. ``eval_laps``: ``None`` = the
    environment config's laps.
    """

    method: str = "coil"
    guides: tuple[str, ...] = (DEFAULT_GUIDE,)
    steps: int = ranged(200_000, 1, MAX_TRAIN_STEPS, integer=True)
    seed: int = ranged(0, 0, MAX_SEED, integer=True)
    n_envs: int = ranged(2, 1, MAX_ENVS, integer=True)
    preset: str = "fast"
    algo: str = "ppo"
    tracks: str | tuple = "train"
    eval_tracks: str | None = "test"
    eval_laps: int | None = None
    eval_gap: int = ranged(0, 0, None, integer=True)
    checkpoint_every: int = ranged(0, 0, None, integer=True)
    best_window: int = ranged(10, 1, None, integer=True)
    best_min_episodes: int = ranged(1, 0, None, integer=True)
    stop_when_solved: bool = False
    overrides: dict = field(default_factory=dict)
    discrete: int | None = None
    vec: str = "auto"
    threads: int = ranged(1, 1, None, integer=True)
    env_config: dict = field(default_factory=dict)  # an EnvConfig dict (EnvConfig.to_dict()); {} = the default

    # Settings that may differ on --resume (they change neither the numbers nor what is logged).
    RESUMABLE = ("steps", "checkpoint_every", "vec", "threads")

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["guides"] = list(self.guides)
        if isinstance(self.tracks, tuple):
            d["tracks"] = list(self.tracks)
        return d

    @classmethod
    def from_dict(cls, data: dict) -> TrainConfig:
        """A config from ``config.json`` (older files: missing keys take today's defaults, extra keys are ignored)."""
        names = {f.name for f in dataclasses.fields(cls)}
        kw = {k: v for k, v in data.items() if k in names}
        if "guides" in kw:
            kw["guides"] = tuple(kw["guides"] or ())
        if isinstance(kw.get("tracks"), list):
            kw["tracks"] = tuple(kw["tracks"])
        if "overrides" not in kw and isinstance(data.get("hyperparameters"), dict):
            kw["overrides"] = {}
        return cls(**kw)

    def differences(self, other: TrainConfig) -> list[str]:
        """``key: mine -> other's`` for each setting that must match on resume."""
        a, b = self.to_dict(), other.to_dict()
        return [f"{k}: {a[k]!r} -> {b[k]!r}" for k in a if k not in self.RESUMABLE and a[k] != b[k]]


DEFAULTS = TrainConfig()


def guides_for(method: str, guides) -> list[str]:
    """The guide specs ``method`` trains with: a list or comma string, stripped; COIL's default
    :data:`~coil_lab.guides.DEFAULT_GUIDE`; none for PPO (a ``ValueError`` if some were given)."""
    guides = [g.strip() for g in (guides.split(",") if isinstance(guides, str) else (guides or [])) if g.strip()]
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; training methods: {', '.join(METHODS)} (and bc)")
    if method in methods.GUIDED:
        return guides or [DEFAULT_GUIDE]
    if guides:
        raise ValueError(f"method ppo trains without a guide (RL); got guides {guides} — use --method coil")
    return []


def setting_range(name: str) -> tuple[int, int | None]:
    """(lowest, highest or ``None``) of a whole-number :class:`TrainConfig` setting (its :func:`ranged` field)."""
    lo, hi = next(f for f in dataclasses.fields(TrainConfig) if f.name == name).metadata["range"][:2]
    return lo, hi


def in_range(name: str, value) -> bool:
    """Whether ``value`` is a whole number in the range of the :class:`TrainConfig` setting ``name``."""
    lo, hi = setting_range(name)
    return (not isinstance(value, bool) and isinstance(value, int) and value >= lo
            and (hi is None or value <= hi))


def _check_counts(config: TrainConfig) -> None:
    """The whole-number settings in their ranges, the lowest first (one-line ``ValueError`` s)."""
    for key in ("steps", "n_envs", "best_window", "threads", "checkpoint_every", "eval_gap", "best_min_episodes",
                "seed"):
        value = getattr(config, key)
        lo, _ = setting_range(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < lo:
            raise ValueError(f"{key} must be a whole number >= {lo}, got {value!r}")
    check_n_envs(config.n_envs)  # the CLI's table, for the API too: before the run folder is written
    if not in_range("steps", config.steps):
        raise ValueError(f"steps={config.steps}: at most {MAX_TRAIN_STEPS:,}: {TRAIN_STEPS_WHY}")
    if not in_range("seed", config.seed):
        raise ValueError(f"seed must be a whole number 0..{MAX_SEED} (what gymnasium and SB3 take), "
                         f"got {config.seed}")
    if config.vec not in ("auto", "dummy", "subproc"):
        raise ValueError(f"vec must be auto, dummy or subproc, got {config.vec!r}")


def normalise(config: TrainConfig) -> tuple[TrainConfig, dict]:
    """Check a config (one-line ``ValueError`` s) and resolve its defaults; returns it and what it implies."""
    algo = config.algo.lower()
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {config.algo!r}; known: {', '.join(ALGOS)}")
    guide_list = guides_for(config.method, list(config.guides))
    for spec in guide_list:  # fail here, with the spec's message, not inside a worker process
        guide_from_spec(spec)
    if isinstance(config.tracks, str) and not config.tracks.replace(",", "").strip():
        raise ValueError(f"no training tracks in {config.tracks!r}")
    resolve_tracks(config.tracks)
    eval_tracks = None if config.eval_tracks in (None, "", "none") else config.eval_tracks
    if eval_tracks:
        resolve_tracks(eval_tracks)
    _check_counts(config)
    discrete = config.discrete
    if algo == "dqn":
        discrete = discrete or 9
    elif discrete:
        raise ValueError("discrete steering is for --algo dqn only")
    hp = hyperparameters(algo, config.preset, config.overrides)
    env_cfg = EnvConfig.coerce(config.env_config)  # {} = the paper world
    if config.eval_laps is not None and (not isinstance(config.eval_laps, int) or config.eval_laps < 1):
        raise ValueError(f"eval_laps must be a whole number >= 1, got {config.eval_laps!r}")
    max_steer = env_cfg.sim.car.max_steer_deg
    if discrete:
        action = {"kind": "discrete", "values_deg": np.linspace(-max_steer, max_steer, discrete).tolist()}
    else:
        action = box_action(max_steer)
    config = dataclasses.replace(config, algo=algo, guides=tuple(guide_list), eval_tracks=eval_tracks,
                                 discrete=discrete, env_config=env_cfg.to_dict())
    derived = {"hyperparameters": hp, "action": action, "eval_laps": config.eval_laps or env_cfg.laps,
               "observation_size": int(env_cfg.observation_size), "env_config": env_cfg.to_dict()}
    return config, derived


def run_identity(config: TrainConfig, derived: dict) -> dict:
    """What a resume file must share with the run it resumes: the seed, algorithm, method, guides, the
    observation and action layouts, and a hash of every setting that must match on resume (``config.json``
    without the ``RESUMABLE`` keys). Stored in each resume file;
    :func:`coil_lab.agents.run_folder.check_resume` compares it first."""
    fixed = {k: v for k, v in config.to_dict().items() if k not in TrainConfig.RESUMABLE}
    digest = hashlib.sha256(json.dumps(fixed, sort_keys=True, default=str).encode("utf-8")).hexdigest()
    return {"seed": int(config.seed), "algorithm": config.algo, "method": config.method,
            "guides": list(config.guides), "observation_size": int(derived["observation_size"]),
            "action": derived["action"], "config_sha256": digest}
