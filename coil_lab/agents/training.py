"""PPO (RL) and COIL training: ``train_ppo(...)`` — the Python API behind ``python main.py train``.

A run writes everything to one place. With ``out="models/coil"``:

``models/coil.zip`` + ``models/coil.json``
    the final model: the checkpoint with the highest average training
    episode reward (what the paper tests), with its metadata.
``models/coil.run/``
    ``config.json`` (the run's settings, checked on ``resume``),
    ``state.json`` (steps, wall time, best reward and step, solved),
    ``episodes.csv`` (one row per training episode), ``iterations.csv`` (PPO
    and A2C: one row of the algorithm's own diagnostics per update,
    :mod:`coil_lab.agents.iterations`), ``evals.csv`` (each new best
    checkpoint driven round the test tracks), ``tb/`` (TensorBoard),
    ``checkpoints/last.zip``, ``checkpoints/best.zip`` (the best mean of the
    last ``best_window`` episodes) and ``checkpoints/best-iteration.zip``
    (on-policy: the policy whose rollout had the highest mean episode reward,
    the paper's model selection), each with metadata.

``resume=True`` continues from ``checkpoints/last.zip`` with the step count,
best reward and wall time intact. SIGTERM and Ctrl-C write that checkpoint
and return (``result.interrupted``).

Presets (``PRESETS``) — both use the paper's network: actor and critic MLPs of
2×64, tanh, Adam. Both train in normalised steering ([-1, 1] = ±80°).

* ``paper``: learning rate 1e-5 (paper §3.1) and SB3's PPO defaults for the
  rest (n_steps 2048, batch 64, 10 epochs, γ 0.99, λ 0.95, clip 0.2,
  initial log-std 0).
* ``fast``: tuned so COIL laps the test tracks within minutes on 2 cores
  (see docs/training.md, "Presets", for how): learning rate 3e-4,
  n_steps 1024 per env, batch 256, 10 epochs, γ 0.99, λ 0.95, clip 0.2,
  initial log-std −1.6 (σ ≈ 0.2 = 16°: the car survives its own exploration).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import shutil
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from coil_lab.agents import methods
from coil_lab.agents.hyperparams import ALGOS, OFF_POLICY, POLICY_KEYS, check_overrides
from coil_lab.agents.modelfile import box_action, library_versions, model_stem, write_metadata
from coil_lab.env import EnvConfig, ObservationLayout, check_layout
from coil_lab.tracks.io import atomic_write_text

METHODS = ("ppo", "coil", "bc-ppo", "jsrl", "residual")  # coil_lab.agents.methods says how each uses its guide


@dataclass(frozen=True)
class Preset:
    """PPO's hyperparameters (the network: actor and critic MLPs of ``net_arch``, ``activation_fn``)."""

    learning_rate: float = 3e-4
    n_steps: int = 2048
    batch_size: int = 64
    n_epochs: int = 10
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    net_arch: tuple[int, ...] = (64, 64)
    activation_fn: str = "tanh"
    log_std_init: float = 0.0

    def hyperparameters(self) -> dict:
        """SB3's keyword arguments, JSON-friendly (the activation as a name)."""
        d = dataclasses.asdict(self)
        arch = [int(n) for n in d.pop("net_arch")]
        policy = {"net_arch": {"pi": arch, "vf": list(arch)}, "activation_fn": d.pop("activation_fn"),
                  "log_std_init": d.pop("log_std_init")}
        return {**d, "policy_kwargs": policy}


PRESETS: dict[str, Preset] = {
    "paper": Preset(learning_rate=1e-5),  # paper §3.1; SB3's PPO defaults for the rest
    "fast": Preset(learning_rate=3e-4, n_steps=1024, batch_size=256, log_std_init=-1.6),
}

# Other SB3 algorithms: the same network, SB3's defaults otherwise (learning rate from the preset).
OTHER_ALGOS = {
    "a2c": {"policy_kwargs": {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "activation_fn": "tanh",
                              "log_std_init": -1.6}},
    "sac": {"policy_kwargs": {"net_arch": [64, 64], "activation_fn": "tanh"}, "learning_starts": 1000},
    "td3": {"policy_kwargs": {"net_arch": [64, 64], "activation_fn": "tanh"}, "learning_starts": 1000},
    "dqn": {"policy_kwargs": {"net_arch": [64, 64], "activation_fn": "tanh"}, "learning_starts": 1000},
}


def hyperparameters(algo: str, preset: str, overrides: dict | None = None) -> dict:
    """The keyword arguments for the SB3 algorithm (JSON-friendly: activation as a name)."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; known presets: {', '.join(PRESETS)}")
    algo = algo.lower()
    if algo == "ppo":
        hp = PRESETS[preset].hyperparameters()
    elif algo in OTHER_ALGOS:
        hp = copy.deepcopy(OTHER_ALGOS[algo])
        hp["learning_rate"] = PRESETS[preset].learning_rate
    else:
        raise ValueError(f"unknown algorithm {algo!r}; known: {', '.join(ALGOS)}")
    for k, v in check_overrides(overrides or {}, algo).items():  # the table the CLI checks --set with
        if k in POLICY_KEYS:
            if k == "net_arch" and isinstance(v, list) and isinstance(hp.get("policy_kwargs", {}).get("net_arch"),
                                                                       dict):
                v = {"pi": list(v), "vf": list(v)}
            hp.setdefault("policy_kwargs", {})[k] = v
        else:
            hp[k] = v
    return hp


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
    guides: tuple[str, ...] = ("centre",)
    steps: int = 200_000
    seed: int = 0
    n_envs: int = 2
    preset: str = "fast"
    algo: str = "ppo"
    tracks: str | tuple = "train"
    eval_tracks: str | None = "test"
    eval_laps: int | None = None
    eval_gap: int = 0
    checkpoint_every: int = 0
    best_window: int = 10
    best_min_episodes: int = 1
    stop_when_solved: bool = False
    overrides: dict = field(default_factory=dict)
    discrete: int | None = None
    vec: str = "auto"
    threads: int = 1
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


def _sb3_kwargs(hp: dict) -> dict:
    import torch

    kw = copy.deepcopy(hp)
    pk = kw.get("policy_kwargs", {})
    if isinstance(pk.get("activation_fn"), str):
        pk["activation_fn"] = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[pk["activation_fn"]]
    if kw.pop("lr_schedule", "constant") == "linear":  # SB3 calls it with the progress remaining, 1 -> 0
        kw["learning_rate"] = LinearSchedule(float(kw["learning_rate"]))
    return kw


@dataclass(frozen=True)
class LinearSchedule:
    """A learning rate decaying linearly from ``start`` to 0 over the run (``--set lr_schedule=linear``): SB3
    evaluates it at the progress remaining, which a resumed run continues (it is 1 - steps / total steps)."""

    start: float

    def __call__(self, progress_remaining: float) -> float:
        return self.start * float(progress_remaining)


@dataclass
class TrainResult:
    """What a run produced and measured."""

    model_path: Path
    run_dir: Path
    steps: int
    wall_s: float
    best_reward: float
    best_step: int | None
    solved: dict | None  # {"step", "wall_s", "best_step"} the first time the best checkpoint lapped every test track
    interrupted: str | None = None  # the signal's name when SIGTERM / Ctrl-C stopped the run
    evals: list = field(default_factory=list)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["model_path"], d["run_dir"] = str(self.model_path), str(self.run_dir)
        return d


class Run:
    """One training run's files and state (used by :class:`~coil_lab.agents.callbacks.RunCallback`)."""

    def __init__(self, out, config: TrainConfig, derived: dict, progress: bool = True,
                 command: str | None = None) -> None:
        self.stem = model_stem(out)
        self.dir = Path(str(self.stem) + ".run")
        self.ckpt_dir = self.dir / "checkpoints"
        self.config = config
        self.derived = derived  # hyperparameters, action, env config, observation size: what config implies
        self.command = command
        self.target_steps = int(config.steps)
        # 0 = every rollout boundary; an off-policy algorithm's rollout is one step, and its checkpoint holds
        # the replay buffer, so there 0 means every OFF_POLICY_CHECKPOINT_EVERY steps
        self.checkpoint_every = int(config.checkpoint_every) or (
            OFF_POLICY_CHECKPOINT_EVERY if config.algo in OFF_POLICY else 0)
        self.best_window = int(config.best_window)
        self.best_min_episodes = int(config.best_min_episodes)
        self.eval_tracks = config.eval_tracks
        self.eval_laps = int(derived["eval_laps"])
        self.eval_gap = int(config.eval_gap)
        self.stop_when_solved = bool(config.stop_when_solved)
        self.progress = bool(progress)
        self.print_every_s = 30.0
        self.best_reward = -math.inf
        self.best_step: int | None = None
        self.best_iteration_reward = -math.inf  # the best mean episode reward of one update's rollout
        self.best_iteration_step: int | None = None
        self.best_policy: dict | None = None  # the best checkpoint's weights (to check it on the eval tracks)
        self.solved: dict | None = None
        self.wall_offset = 0.0
        self.should_stop = False
        self.stop_flag = None  # the StopFlag of the training in progress (SIGTERM, Ctrl-C)
        self.model = None
        self.evals: list[dict] = []
        self._eval_env = None

    def file_config(self) -> dict:
        """``config.json``: the TrainConfig, and what it implies (hyperparameters, action, name)."""
        implied = {k: v for k, v in self.derived.items() if k not in ("eval_laps", "env_config")}
        return {"name": self.stem.name, **self.config.to_dict(), **implied, "command": self.command}

    # ------------------------------------------------------------------ state
    def state(self, steps: int, wall_s: float) -> dict:
        return {"steps": steps, "wall_s": round(wall_s, 2), "best_reward": self.best_reward
                if math.isfinite(self.best_reward) else None, "best_step": self.best_step, "solved": self.solved,
                "best_iteration_reward": self.best_iteration_reward if math.isfinite(self.best_iteration_reward)
                else None, "best_iteration_step": self.best_iteration_step}

    def write_state(self, steps: int, wall_s: float) -> None:
        atomic_write_text(self.dir / "state.json", json.dumps(self.state(steps, wall_s), indent=1) + "\n")

    def metadata(self, steps: int, checkpoint: str, wall_s: float) -> dict:
        c, d = self.config, self.derived
        return {
            "name": self.stem.name, **methods.metadata(c.method), "algorithm": c.algo.upper(),
            "observation": ObservationLayout(d["observation_size"], methods.observation_guides(c.method, c.guides))
            .to_dict(),
            "action": d["action"], "preset": c.preset, "hyperparameters": d["hyperparameters"],
            "seed": c.seed, "steps": steps, "checkpoint": checkpoint, "wall_s": round(wall_s, 2),
            "best_reward": self.best_reward if math.isfinite(self.best_reward) else None,
            "best_step": self.best_step, "n_envs": c.n_envs,
            "env": {"tracks": list(c.tracks) if isinstance(c.tracks, tuple) else c.tracks,
                    "config": d["env_config"]},
            "versions": library_versions(), "command": self.command,
        }

    def save_model(self, which: str, wall_s: float) -> Path:
        """``checkpoints/{which}.zip`` (SB3's format, for ``eval`` / ``watch``) + its metadata, atomically."""
        self.ckpt_dir.mkdir(parents=True, exist_ok=True)
        path = self.ckpt_dir / f"{which}.zip"
        tmp = self.ckpt_dir / f".{which}.tmp.zip"
        try:
            self.model.save(str(tmp))
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        write_metadata(path, self.metadata(int(self.model.num_timesteps), which, wall_s))
        return path

    def save_best(self, wall_s: float) -> Path:
        self.best_policy = {k: v.detach().clone() for k, v in self.model.policy.state_dict().items()}
        return self.save_model("best", wall_s)

    def save_last(self, wall_s: float, callback) -> Path:
        """At a rollout boundary: ``checkpoints/last.zip`` and ``last.resume.pt`` (everything an exact
        resume needs), then ``state.json`` — the resume file is complete on its own, written atomically."""
        path = self.save_model("last", wall_s)
        steps = int(self.model.num_timesteps)
        save_resume_state(self.ckpt_dir / "last.resume.pt", self.model, {
            "steps": steps, "wall_s": wall_s, "run": self.state(steps, wall_s), "callback": callback.resume_state(),
            "identity": run_identity(self.config, self.derived),
        }, self.best_policy)
        self.write_state(steps, wall_s)
        return path

    # ------------------------------------------------------------------ test-track check
    def evaluate_best(self, model, step: int, wall_s: float) -> dict:
        """Drive the best checkpoint round each eval track (deterministic); log to ``evals.csv``."""
        from coil_lab.agents.callbacks import append_csv, drive_model
        from coil_lab.agents.envs import make_policy_env
        from coil_lab.tracks import resolve_tracks

        c, d = self.config, self.derived
        if self._eval_env is None:
            cfg = dict(d["env_config"], laps=self.eval_laps)
            self._eval_env = make_policy_env(self.eval_tracks, methods.observation_guides(c.method, c.guides), cfg,
                                             c.discrete, wrap=methods.evaluation_wrap(c.method))
        swap = self.best_step != step and self.best_policy is not None
        if swap:  # the in-memory weights moved on since the best was saved: drive the best's weights
            current = {k: v.detach().clone() for k, v in model.policy.state_dict().items()}
            model.policy.load_state_dict(self.best_policy)
        try:
            t0 = time.perf_counter()
            outcomes = [drive_model(model, self._eval_env, t.name) for t in resolve_tracks(self.eval_tracks)]
        finally:
            if swap:
                model.policy.load_state_dict(current)
        row = {"step": step, "wall_s": round(wall_s, 2), "best_step": self.best_step,
               "best_reward": round(self.best_reward, 3), "eval_s": round(time.perf_counter() - t0, 2),
               "all_complete": int(all(o["success"] for o in outcomes))}
        for o in outcomes:
            row[f"{o['track']}_laps"] = o["laps"]
            row[f"{o['track']}_reward"] = round(o["reward"], 1)
        append_csv(self.dir / "evals.csv", list(row), [row])
        self.evals.append(row)
        if row["all_complete"] and self.solved is None:
            self.solved = {"step": step, "wall_s": round(wall_s, 2), "best_step": self.best_step}
            if self.progress:
                print(f"best checkpoint (step {self.best_step}) completes {self.eval_laps} laps of every test "
                      f"track: step {step}, {wall_s / 60:.1f} min", flush=True)
        return row


# ---------------------------------------------------------------------- exact resume
def _tensor(a):
    import numpy as np
    import torch

    return torch.from_numpy(np.ascontiguousarray(a))


def _torch_parts(model) -> tuple[dict, dict]:
    """The model's optimizers and extra tensors beside ``policy`` (SB3's own save list): PPO and A2C have
    ``policy.optimizer``; SAC ``actor.optimizer``, ``critic.optimizer``, ``ent_coef_optimizer`` and
    ``log_ent_coef``; TD3 and DQN their own."""
    names, variables = model._get_torch_save_params()

    def attr(name):
        obj = model
        for part in name.split("."):
            obj = getattr(obj, part)
        return obj

    return {n: attr(n) for n in names if n != "policy"}, {n: attr(n) for n in (variables or [])}


def torch_save(data, path) -> None:
    """``torch.save(data, path)``, its write failures as :class:`OSError` (torch's zip writer reports a full
    disk as a ``RuntimeError`` such as "unexpected pos 704 vs 598"), so callers say it in one line."""
    import errno
    import shutil

    import torch

    try:
        torch.save(data, path)
    except RuntimeError as exc:
        try:
            full = shutil.disk_usage(Path(path).parent).free < 2**20
        except OSError:
            full = False
        detail = " ".join(str(exc).split())[:120]
        if full:
            raise OSError(errno.ENOSPC, f"No space left on device (torch: {detail})", str(path)) from None
        raise OSError(errno.EIO, f"torch could not write the file ({detail})", str(path)) from None


def save_resume_state(path: Path, model, extra: dict, best_policy: dict | None) -> None:
    """Everything an exact resume needs, as one file (tensors and JSON text only: it loads weights-only).

    The policy and optimizer state, the model's counters and last observations, the episode-info buffer,
    the random generators of torch, numpy and Python, and each environment's current episode
    (:class:`~coil_lab.agents.envs.Resumable`); ``extra`` (steps, wall time, the run's and the callback's
    state) and the best checkpoint's weights.
    """
    import random

    import numpy as np
    import torch

    from coil_lab.agents.offpolicy_state import counters_state, replay_state

    mt = np.random.get_state()
    optimizers, variables = _torch_parts(model)
    replay = replay_state(model)
    data = {
        "format": "coil-lab-resume", "version": 1,
        "policy": model.policy.state_dict(),
        "optimizers": {n: o.state_dict() for n, o in optimizers.items()},
        "variables": {n: v.detach().clone() for n, v in variables.items()},
        "best_policy": best_policy or {},
        "torch_rng": torch.get_rng_state(),
        "numpy_rng_keys": _tensor(np.asarray(mt[1], dtype=np.uint32).view(np.int32)),
        "last_obs": _tensor(np.asarray(model._last_obs)),
        "last_episode_starts": _tensor(np.asarray(model._last_episode_starts, dtype=np.bool_)),
        "json": json.dumps({
            "num_timesteps": int(model.num_timesteps), "n_updates": int(getattr(model, "_n_updates", 0)),
            "episode_num": int(getattr(model, "_episode_num", 0)),
            "progress_remaining": float(model._current_progress_remaining),
            "numpy_rng": [mt[0], int(mt[2]), int(mt[3]), float(mt[4])],
            "python_rng": random.getstate(),
            "ep_info_buffer": [dict(e) for e in (model.ep_info_buffer or [])],
            "ep_success_buffer": [bool(e) for e in (model.ep_success_buffer or [])],
            "envs": model.get_env().env_method("resume_state"),
            "off_policy": counters_state(model),
            "replay_buffer": replay[1] if replay else None,
            **extra,
        }, default=_json_default),
    }
    if replay:
        data["replay_buffer"] = replay[0]
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        torch_save(data, tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def load_resume_state(path: Path) -> dict:
    import torch

    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - a damaged file is reported in one line
        raise ValueError(f"--resume: cannot read {path} ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict) or data.get("format") != "coil-lab-resume":
        raise ValueError(f"--resume: {path} is not a COIL Lab resume file")
    data["meta"] = json.loads(data.pop("json"))
    return data


def restore_resume_state(model, data: dict) -> bool:
    """Put a fresh model (built with the run's settings on fresh environments) where the checkpoint was.

    Returns True when every environment's episode was rebuilt exactly (its replayed observation equals
    the saved one); False when one was not, and then the environments start new episodes instead.
    """
    import random
    from collections import deque

    import numpy as np
    import torch

    from coil_lab.agents.offpolicy_state import restore_counters

    meta = data["meta"]
    model.policy.load_state_dict(data["policy"])
    optimizers, variables = _torch_parts(model)
    saved = data.get("optimizers") or {"policy.optimizer": data.get("optimizer")}  # older files: PPO's one
    for name, optimizer in optimizers.items():
        if saved.get(name) is not None:
            optimizer.load_state_dict(saved[name])
    with torch.no_grad():
        for name, variable in variables.items():
            if name in (data.get("variables") or {}):
                variable.copy_(data["variables"][name])
    model.num_timesteps = int(meta["num_timesteps"])
    model._n_updates = int(meta["n_updates"])
    model._episode_num = int(meta["episode_num"])
    model._current_progress_remaining = float(meta["progress_remaining"])
    model.ep_info_buffer = deque(meta["ep_info_buffer"], maxlen=model._stats_window_size)
    model.ep_success_buffer = deque(meta["ep_success_buffer"], maxlen=model._stats_window_size)
    last_obs = data["last_obs"].numpy()
    vec = model.get_env()
    exact = True
    try:
        obs = [vec.env_method("restore", state, indices=[i])[0] for i, state in enumerate(meta["envs"])]
        exact = len(obs) == vec.num_envs and np.array_equal(np.stack(obs).reshape(last_obs.shape), last_obs)
    except RuntimeError:
        exact = False
    if exact:
        model._last_obs = last_obs
        model._last_episode_starts = data["last_episode_starts"].numpy()
    else:
        model._last_obs = None  # SB3 resets the environments when learning starts
    torch.set_rng_state(data["torch_rng"])
    name, pos, has_gauss, cached = meta["numpy_rng"]
    np.random.set_state((name, data["numpy_rng_keys"].numpy().view(np.uint32), pos, has_gauss, cached))
    version, internal, gauss = meta["python_rng"]
    random.setstate((version, tuple(internal), gauss))
    restore_counters(model, meta.get("off_policy"))
    return exact


# ---------------------------------------------------------------------- the trainer
def _guides_for(method: str, guides) -> list[str]:
    guides = [g.strip() for g in (guides.split(",") if isinstance(guides, str) else (guides or [])) if g.strip()]
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; training methods: {', '.join(METHODS)} (and bc)")
    if method in methods.GUIDED:
        return guides or ["centre"]
    if guides:
        raise ValueError(f"method ppo trains without a guide (RL); got guides {guides} — use --method coil")
    return []


def train_ppo(
    method: str = DEFAULTS.method,
    guides=DEFAULTS.guides,
    steps: int = DEFAULTS.steps,
    seed: int = DEFAULTS.seed,
    n_envs: int = DEFAULTS.n_envs,
    preset: str = DEFAULTS.preset,
    out="runs/coil",
    resume: bool = False,
    *,
    env_config: EnvConfig | dict | None = None,
    overrides: dict | None = None,
    progress: bool = True,
    tensorboard: bool = True,
    command: str | None = None,
    **settings,
) -> TrainResult:
    """Train PPO without a guide (``method="ppo"``, the paper's RL) or with guides (``"coil"``).

    The keyword form of :func:`train`: every :class:`TrainConfig` field may be given (``algo``,
    ``tracks``, ``eval_tracks``, ``eval_laps``, ``eval_gap``, ``checkpoint_every``, ``best_window``,
    ``stop_when_solved``, ``discrete``, ``vec``, ``threads`` …), with the same defaults as the CLI.

    ``guides``: guide specs (a list or comma string; COIL's default ``centre``),
    appended to the observation in that order. ``steps``: total environment
    steps (a resumed run trains up to the same total). ``n_envs`` environments
    (``SubprocVecEnv`` when > 1, or ``vec="dummy"``). ``preset``: ``"fast"`` or
    ``"paper"`` (``PRESETS``); ``overrides`` replace single hyperparameters.
    ``out``: the model path without extension (``models/coil`` →
    ``models/coil.zip``, ``.json``, ``models/coil.run/``). ``resume``: continue
    ``out``'s run from its last checkpoint, exactly (its settings must match).
    ``algo``: ``ppo`` (default), ``a2c``, ``sac``, ``td3`` or ``dqn``
    (``discrete`` steering choices, default 9). ``eval_tracks``: where each new
    best checkpoint is checked (``None``: never); ``stop_when_solved`` stops
    the run once it completes ``eval_laps`` laps of all of them.
    ``best_window``: the best checkpoint is judged by the mean reward of the
    last this-many finished training episodes.

    Returns a :class:`TrainResult`. Raises ``ValueError`` (bad settings, or resume with other
    settings), :class:`~coil_lab.env.LayoutMismatch` (resume with other guides).
    """
    names = {f.name for f in dataclasses.fields(TrainConfig)}
    unknown = sorted(set(settings) - names)
    if unknown:
        raise TypeError(f"train_ppo() got unknown setting(s): {', '.join(unknown)}")
    if isinstance(env_config, EnvConfig):
        env_config = env_config.to_dict()
    if isinstance(guides, str):
        guides = [g for g in guides.split(",")]
    config = TrainConfig(method=method, guides=tuple(guides or ()), steps=int(steps), seed=int(seed),
                         n_envs=int(n_envs), preset=preset, overrides=dict(overrides or {}),
                         env_config=dict(env_config or {}), **settings)
    return train(config, out, resume, progress=progress, tensorboard=tensorboard, command=command)


def normalise(config: TrainConfig) -> tuple[TrainConfig, dict]:
    """Check a config (one-line ``ValueError`` s) and resolve its defaults; returns it and what it implies."""
    from coil_lab.guides import guide_from_spec
    from coil_lab.tracks import resolve_tracks

    algo = config.algo.lower()
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {config.algo!r}; known: {', '.join(ALGOS)}")
    guide_list = _guides_for(config.method, list(config.guides))
    for spec in guide_list:  # fail here, with the spec's message, not inside a worker process
        guide_from_spec(spec)
    if isinstance(config.tracks, str) and not config.tracks.replace(",", "").strip():
        raise ValueError(f"no training tracks in {config.tracks!r}")
    resolve_tracks(config.tracks)
    eval_tracks = None if config.eval_tracks in (None, "", "none") else config.eval_tracks
    if eval_tracks:
        resolve_tracks(eval_tracks)
    for key in ("steps", "n_envs", "best_window", "threads"):
        value = getattr(config, key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{key} must be a whole number >= 1, got {value!r}")
    for key in ("checkpoint_every", "eval_gap", "best_min_episodes"):
        value = getattr(config, key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ValueError(f"{key} must be a whole number >= 0, got {value!r}")
    if not isinstance(config.seed, int) or config.seed < 0:
        raise ValueError(f"seed must be a whole number >= 0, got {config.seed!r}")
    from coil_lab.agents.hyperparams import MAX_TRAIN_STEPS, TRAIN_STEPS_WHY, check_n_envs

    check_n_envs(config.n_envs)  # the CLI's table, for the API too: before the run folder is written
    if config.steps > MAX_TRAIN_STEPS:
        raise ValueError(f"steps={config.steps}: at most {MAX_TRAIN_STEPS:,}: {TRAIN_STEPS_WHY}")
    if config.vec not in ("auto", "dummy", "subproc"):
        raise ValueError(f"vec must be auto, dummy or subproc, got {config.vec!r}")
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
        import numpy as np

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
    without the ``RESUMABLE`` keys). Stored in each resume file; :func:`_check_resume` compares it first."""
    import hashlib

    fixed = {k: v for k, v in config.to_dict().items() if k not in TrainConfig.RESUMABLE}
    digest = hashlib.sha256(json.dumps(fixed, sort_keys=True, default=str).encode("utf-8")).hexdigest()
    return {"seed": int(config.seed), "algorithm": config.algo, "method": config.method,
            "guides": list(config.guides), "observation_size": int(derived["observation_size"]),
            "action": derived["action"], "config_sha256": digest}


def _identity_differences(saved: dict, mine: dict) -> list[str]:
    names = {"seed": "seed", "algorithm": "algorithm", "method": "method", "guides": "guides",
             "observation_size": "observation layout", "action": "action layout", "config_sha256": "settings"}
    out = []
    for key, name in names.items():
        if key in saved and saved[key] != mine[key]:
            out.append(f"{name} {saved[key]!r}, this run's {mine[key]!r}" if key != "config_sha256"
                       else "settings (its config hash differs from this run's)")
    return out


def _check_resume(run: Run, config: TrainConfig) -> dict:
    """The resume file of ``run``, after checking that ``config`` is the run's own (one error listing every
    difference) and that the resume file belongs to this run (its identity: :func:`run_identity`). Nothing in
    the run folder is touched before both checks pass."""
    resume_file = run.ckpt_dir / "last.resume.pt"
    if not resume_file.exists():
        what = "checkpoints/last.resume.pt" + (" (it was written by an older COIL Lab, which could not resume "
                                               "exactly)" if (run.ckpt_dir / "last.zip").exists() else "")
        raise FileNotFoundError(f"--resume: {run.dir} has no checkpoint ({what}) to resume from")
    try:
        saved_dict = json.loads((run.dir / "config.json").read_text(encoding="utf-8"))
        if not isinstance(saved_dict, dict):
            raise ValueError(f"a JSON object was expected, not {type(saved_dict).__name__}")
        saved = TrainConfig.from_dict(saved_dict)
    except (OSError, ValueError, TypeError) as exc:
        raise ValueError(f"--resume: cannot read {run.dir / 'config.json'} ({exc})") from None
    check_layout(ObservationLayout(20, tuple(saved.guides)), ObservationLayout(20, tuple(config.guides)),
                 what=f"the run in {run.dir}")
    changed = saved.differences(config)
    if changed:
        raise ValueError(f"--resume: the run in {run.dir} was started with different settings "
                         f"({', '.join(changed)}); resume it with its own settings, or choose another output")
    state = load_resume_state(resume_file)
    saved_identity = state["meta"].get("identity")  # (a resume file of an older COIL Lab has none)
    if saved_identity is not None:
        if not isinstance(saved_identity, dict):
            raise ValueError(f"--resume: {resume_file}: its identity is not an object")
        differ = _identity_differences(saved_identity, run_identity(config, run.derived))
        if differ:
            raise ValueError(f"--resume: {resume_file} belongs to another run ({'; '.join(differ)}); nothing was "
                             "changed: put the run's own checkpoints back, or start afresh in another output")
    return state


def _truncate_csv(path: Path, max_step: int) -> None:
    """Drop the rows of a log written after step ``max_step`` (by an attempt that was killed), atomically."""
    if not path.exists():
        return
    import csv
    import io

    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        rows = list(reader)
    if not rows:
        return
    header, body = rows[0], rows[1:]
    kept = [r for r in body if r and _step_of(r[0]) <= max_step]
    if len(kept) == len(body):
        return
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(kept)
    atomic_write_text(path, buf.getvalue())


def _step_of(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.inf


def train(config: TrainConfig, out="runs/coil", resume: bool = False, *, progress: bool = True,
          tensorboard: bool = True, command: str | None = None, callbacks=()) -> TrainResult:
    """Train as ``config`` says, into ``out`` (see :func:`train_ppo` for what the settings mean).

    ``callbacks``: more SB3 callbacks, run after the run's own; one with a ``bind(run)`` method gets the
    :class:`Run` first. They must only read (``learn``'s :class:`~coil_lab.agents.learner.LivePublisher`):
    a callback that draws a random number or changes the model changes the run.

    The run folder is locked first (:mod:`coil_lab.agents.runlock`): a second training into it refuses
    with :class:`~coil_lab.agents.runlock.RunLocked` before it touches anything.
    """
    from coil_lab.agents.runlock import RunLock

    with RunLock(Path(str(model_stem(out)) + ".run")):
        return _train(config, out, resume, progress=progress, tensorboard=tensorboard, command=command,
                      callbacks=callbacks)


def _train(config: TrainConfig, out="runs/coil", resume: bool = False, *, progress: bool = True,
           tensorboard: bool = True, command: str | None = None, callbacks=()) -> TrainResult:
    """:func:`train`'s work, with the run folder's lock held.

    Resume is exact: checkpoints are written at rollout boundaries with the random generators and each
    environment's episode, so an interrupted and resumed run gives the numbers of an uninterrupted one
    (docs/guarantees.md says what differs: wall-clock times and TensorBoard's event files).
    """
    import torch

    from coil_lab.agents.callbacks import RunCallback, StopFlag
    from coil_lab.agents.drivers import algorithm_class
    from coil_lab.agents.envs import make_vec_env
    from coil_lab.agents.offpolicy_state import restore_replay

    config, derived = normalise(config)
    stem = model_stem(out)
    run = Run(stem, config, derived, progress=progress, command=command or " ".join(sys.argv))
    state = None
    if resume:
        state = _check_resume(run, config)
    elif run.dir.exists() and ((run.ckpt_dir / "last.zip").exists() or (run.ckpt_dir / "last.resume.pt").exists()):
        raise FileExistsError(f"{run.dir} already holds a run; pass resume=True (--resume) to continue it "
                              "or choose another output")
    run.dir.mkdir(parents=True, exist_ok=True)
    if state is not None:
        resumed_at = int(state["meta"]["steps"])
        for log in ("episodes.csv", "evals.csv", "iterations.csv"):  # the killed attempt's rows after the checkpoint go
            _truncate_csv(run.dir / log, resumed_at)
        rs = state["meta"]["run"]
        run.best_reward = rs["best_reward"] if rs.get("best_reward") is not None else -math.inf
        if rs.get("best_iteration_reward") is not None:  # (a resume file of an older COIL Lab has none)
            run.best_iteration_reward = float(rs["best_iteration_reward"])
            run.best_iteration_step = rs.get("best_iteration_step")
        run.best_step, run.solved = rs.get("best_step"), rs.get("solved")
        run.wall_offset = float(state["meta"]["wall_s"])
        run.best_policy = state["best_policy"] or None
        run.evals = _read_csv(run.dir / "evals.csv")
    else:
        for stale in ("episodes.csv", "evals.csv", "iterations.csv", "state.json"):
            (run.dir / stale).unlink(missing_ok=True)
    atomic_write_text(run.dir / "config.json", json.dumps(run.file_config(), indent=1, default=str) + "\n")

    torch.set_num_threads(max(1, int(config.threads)))
    vec_env = make_vec_env(config.n_envs, config.tracks, methods.observation_guides(config.method, config.guides),
                           EnvConfig.from_dict(config.env_config), config.discrete, config.vec,
                           wrap=methods.training_wrap(config.method, config.guides))
    cls = algorithm_class(config.algo)
    tb = str(run.dir / "tb") if tensorboard else None
    try:
        from coil_lab.agents.squashed import policy_for

        model = cls(policy_for(derived["hyperparameters"].get("policy_kwargs")), vec_env, seed=int(config.seed),
                    device="cpu", tensorboard_log=tb, verbose=0, **_sb3_kwargs(derived["hyperparameters"]))
        run.model = model
        if state is None:  # a method's preparation of the fresh model (BC pre-training); a resume has it already
            prepared = methods.before_learning(model, config)
            if prepared is not None:
                atomic_write_text(run.dir / "pretrain.json", json.dumps(prepared, indent=1) + "\n")
        stop = StopFlag()
        run.stop_flag = stop
        callback = RunCallback(run, stop)
        for extra in callbacks:
            if hasattr(extra, "bind"):
                extra.bind(run)
        if state is not None:
            callback.load_resume_state(state["meta"]["callback"])
            if not restore_resume_state(model, state):
                print(f"warning: {run.dir}: an environment's episode could not be rebuilt exactly; the "
                      "environments start new episodes (the resumed run is not bit-identical)", file=sys.stderr)
            try:
                kept = restore_replay(model, state.get("replay_buffer"), state["meta"].get("replay_buffer"))
            except ValueError as exc:
                raise ValueError(f"--resume: {run.ckpt_dir / 'last.resume.pt'}: {exc}") from None
            if not kept:
                print(f"warning: {run.dir}: its checkpoint (written by an older COIL Lab) keeps no replay buffer; "
                      f"the resumed {config.algo} run refills it from this step (not bit-identical to an "
                      "uninterrupted run)", file=sys.stderr)
        start = int(model.num_timesteps)
        remaining = int(config.steps) - start
        validate = torch.distributions.Distribution._validate_args
        # torch re-checks every action distribution's parameters at each step (a few % of PPO's time); the
        # numbers are the same without it, and a NaN action is still refused by the environment.
        torch.distributions.Distribution.set_default_validate_args(False)
        hooks = _stop_between_minibatches(model, stop)
        try:
            if remaining > 0:
                model.learn(total_timesteps=remaining, callback=[callback, *callbacks] if callbacks else callback,
                            reset_num_timesteps=state is None,
                            tb_log_name=config.method, progress_bar=False)
        except StoppedInUpdate:  # SIGTERM / Ctrl-C inside an update: the run is where its last checkpoint is
            callback.stopped_by = signal.Signals(stop.signal).name
            callback.stopped_early = True
        finally:
            for hook in hooks:
                hook.remove()
            torch.distributions.Distribution.set_default_validate_args(validate)
            stop.restore()
        wall = callback.wall_s() if remaining > 0 else run.wall_offset
        interrupted = callback.stopped_by if remaining > 0 else None
        if not callback.stopped_early or remaining <= 0:
            run.save_last(wall, callback)  # a rollout boundary: the end of the run
        steps = int(model.num_timesteps)
        if remaining > 0 and callback.stopped_early:  # the run is where its last checkpoint is
            steps = int(callback.checkpoint_steps)
        if interrupted is None:
            _export(run, stem)
        if progress:
            where = "interrupted" if interrupted else "finished"
            print(f"{where} at step {model.num_timesteps} after {wall / 60:.1f} min; best average episode "
                  f"reward {run.best_reward:.1f} at step {run.best_step}"
                  + (f"; --resume continues from the checkpoint at step {steps}" if interrupted
                     else f"; model {stem}.zip"), flush=True)
        return TrainResult(stem.with_suffix(".zip"), run.dir, steps, round(wall, 2),
                           run.best_reward, run.best_step, run.solved, interrupted, run.evals)
    finally:
        vec_env.close()


class StoppedInUpdate(Exception):
    """SIGTERM or Ctrl-C arrived while the algorithm was updating (between two minibatches)."""


def _stop_between_minibatches(model, stop) -> list:
    """A hook before every optimizer step that ends the update when a signal has arrived, so a long update
    (many epochs, a large rollout) answers SIGTERM and Ctrl-C within one minibatch; it reads a flag and draws
    nothing. The interrupted update is thrown away: the run resumes from its last checkpoint."""
    def check(optimizer, args, kwargs):
        if stop.signal is not None:
            raise StoppedInUpdate

    hooks = []
    for owner in (model.policy, getattr(model.policy, "actor", None), getattr(model.policy, "critic", None),
                  getattr(model.policy, "q_net", None)):
        optimizer = getattr(owner, "optimizer", None) if owner is not None else None
        if optimizer is not None and hasattr(optimizer, "register_step_pre_hook"):
            hooks.append(optimizer.register_step_pre_hook(check))
    return hooks


def _read_csv(path: Path) -> list[dict]:
    import csv

    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _export(run: Run, stem: Path) -> None:
    """The final model: the best checkpoint (or the last when no episode ever finished) at ``stem.zip``."""
    src = run.ckpt_dir / ("best.zip" if (run.ckpt_dir / "best.zip").exists() else "last.zip")
    meta = json.loads(src.with_suffix(".json").read_text(encoding="utf-8"))
    state = json.loads((run.dir / "state.json").read_text(encoding="utf-8"))
    meta.update({"trained_steps": state["steps"], "trained_wall_s": state["wall_s"], "solved": state["solved"],
                 "run_dir": os.path.relpath(run.dir, stem.parent)})
    meta.pop("format", None), meta.pop("version", None)
    tmp = stem.parent / f".{stem.name}.tmp.zip"
    shutil.copyfile(src, tmp)
    os.replace(tmp, stem.with_suffix(".zip"))
    write_metadata(stem.with_suffix(".zip"), meta)
