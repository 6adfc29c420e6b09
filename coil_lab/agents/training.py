"""PPO (RL) and COIL training: ``train_ppo(...)`` — the Python API behind ``python main.py train``.

A run writes everything to one place. With ``out="models/coil"``:

``models/coil.zip`` + ``models/coil.json``
    the final model: the checkpoint with the highest average training
    episode reward (what the paper tests), with its metadata.
``models/coil.run/``
    ``config.json`` (the run's settings, checked on ``resume``),
    ``state.json`` (steps, wall time, best reward and step, solved),
    ``episodes.csv`` (one row per training episode), ``evals.csv`` (each new
    best checkpoint driven round the test tracks), ``tb/`` (TensorBoard),
    ``checkpoints/last.zip`` and ``checkpoints/best.zip`` (each with metadata).

``resume=True`` continues from ``checkpoints/last.zip`` with the step count,
best reward and wall time intact. SIGTERM and Ctrl-C write that checkpoint
and return (``result.interrupted``).

Presets (``PRESETS``) — both use the paper's network: actor and critic MLPs of
2×64, tanh, Adam. Both train in normalised steering ([-1, 1] = ±80°).

* ``paper``: learning rate 1e-5 (paper §3.1) and SB3's PPO defaults for the
  rest (n_steps 2048, batch 64, 10 epochs, γ 0.99, λ 0.95, clip 0.2,
  initial log-std 0).
* ``fast``: tuned so COIL laps the test tracks within minutes on 2 cores
  (see the README's "Presets" section for how): learning rate 3e-4,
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
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from coil_lab.agents.modelfile import box_action, library_versions, model_stem, write_metadata
from coil_lab.env import EnvConfig, ObservationLayout, check_layout

METHODS = ("ppo", "coil")

PRESETS: dict[str, dict] = {
    "paper": {
        "learning_rate": 1e-5, "n_steps": 2048, "batch_size": 64, "n_epochs": 10, "gamma": 0.99,
        "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.0,
        "policy_kwargs": {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "activation_fn": "tanh",
                          "log_std_init": 0.0},
    },
    "fast": {
        "learning_rate": 3e-4, "n_steps": 1024, "batch_size": 256, "n_epochs": 10, "gamma": 0.99,
        "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.0,
        "policy_kwargs": {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "activation_fn": "tanh",
                          "log_std_init": -1.6},
    },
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
        hp = copy.deepcopy(PRESETS[preset])
    elif algo in OTHER_ALGOS:
        hp = copy.deepcopy(OTHER_ALGOS[algo])
        hp["learning_rate"] = PRESETS[preset]["learning_rate"]
    else:
        raise ValueError(f"unknown algorithm {algo!r}; known: ppo, {', '.join(OTHER_ALGOS)}")
    for k, v in (overrides or {}).items():
        if k in ("log_std_init", "net_arch", "activation_fn"):
            hp.setdefault("policy_kwargs", {})[k] = v
        else:
            hp[k] = v
    return hp


def _sb3_kwargs(hp: dict) -> dict:
    import torch

    kw = copy.deepcopy(hp)
    pk = kw.get("policy_kwargs", {})
    if isinstance(pk.get("activation_fn"), str):
        pk["activation_fn"] = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[pk["activation_fn"]]
    return kw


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

    def __init__(self, out, config: dict, target_steps: int) -> None:
        self.stem = model_stem(out)
        self.dir = Path(str(self.stem) + ".run")
        self.ckpt_dir = self.dir / "checkpoints"
        self.config = config
        self.target_steps = target_steps
        self.checkpoint_every = int(config["checkpoint_every"])
        self.best_window = int(config["best_window"])
        self.best_min_episodes = int(config.get("best_min_episodes", 1))
        self.eval_tracks = config.get("eval_tracks")
        self.eval_laps = int(config["eval_laps"])
        self.eval_gap = int(config.get("eval_gap", 0))
        self.stop_when_solved = bool(config.get("stop_when_solved"))
        self.progress = bool(config.get("progress", True))
        self.print_every_s = float(config.get("print_every_s", 30.0))
        self.best_reward = -math.inf
        self.best_step: int | None = None
        self.solved: dict | None = None
        self.wall_offset = 0.0
        self.should_stop = False
        self.model = None
        self.evals: list[dict] = []
        self._eval_env = None

    # ------------------------------------------------------------------ state
    def state(self, steps: int, wall_s: float) -> dict:
        return {"steps": steps, "wall_s": round(wall_s, 2), "best_reward": self.best_reward
                if math.isfinite(self.best_reward) else None, "best_step": self.best_step, "solved": self.solved}

    def load_state(self) -> dict:
        data = json.loads((self.dir / "state.json").read_text(encoding="utf-8"))
        self.best_reward = data["best_reward"] if data.get("best_reward") is not None else -math.inf
        self.best_step = data.get("best_step")
        self.solved = data.get("solved")
        self.wall_offset = float(data.get("wall_s", 0.0))
        return data

    def write_state(self, steps: int, wall_s: float) -> None:
        from coil_lab.tracks.io import atomic_write_text

        atomic_write_text(self.dir / "state.json", json.dumps(self.state(steps, wall_s), indent=1) + "\n")

    def metadata(self, steps: int, checkpoint: str, wall_s: float) -> dict:
        c = self.config
        return {
            "name": c["name"], "method": c["method"], "algorithm": c["algo"].upper(),
            "observation": ObservationLayout(20, tuple(c["guides"])).to_dict(),
            "action": c["action"], "preset": c["preset"], "hyperparameters": c["hyperparameters"],
            "seed": c["seed"], "steps": steps, "checkpoint": checkpoint, "wall_s": round(wall_s, 2),
            "best_reward": self.best_reward if math.isfinite(self.best_reward) else None,
            "best_step": self.best_step, "n_envs": c["n_envs"],
            "env": {"tracks": c["tracks"], "config": c["env_config"]},
            "versions": library_versions(), "command": c.get("command"),
        }

    def save_checkpoint(self, which: str, wall_s: float) -> Path:
        """``checkpoints/{which}.zip`` + metadata + state, each written atomically."""
        self.ckpt_dir.mkdir(parents=True, exist_ok=True)
        path = self.ckpt_dir / f"{which}.zip"
        tmp = self.ckpt_dir / f".{which}.tmp.zip"
        self.model.save(str(tmp))
        os.replace(tmp, path)
        steps = int(self.model.num_timesteps)
        write_metadata(path, self.metadata(steps, which, wall_s))
        self.write_state(steps, wall_s)
        return path

    # ------------------------------------------------------------------ test-track check
    def evaluate_best(self, model, step: int, wall_s: float) -> dict:
        """Drive the best checkpoint round each eval track (deterministic); log to ``evals.csv``."""
        from coil_lab.agents.callbacks import append_csv, drive_model
        from coil_lab.agents.envs import make_policy_env
        from coil_lab.tracks import resolve_tracks

        c = self.config
        if self._eval_env is None:
            cfg = dict(c["env_config"], laps=self.eval_laps)
            self._eval_env = make_policy_env(self.eval_tracks, c["guides"], cfg, c.get("discrete"))
        if self.best_step != step:  # the in-memory weights moved on since the best was saved
            from coil_lab.agents.drivers import algorithm_class

            model = algorithm_class(c["algo"]).load(str(self.ckpt_dir / "best.zip"), device="cpu")
        t0 = time.perf_counter()
        outcomes = [drive_model(model, self._eval_env, t.name) for t in resolve_tracks(self.eval_tracks)]
        row = {"step": step, "wall_s": round(wall_s, 2), "best_step": self.best_step,
               "best_reward": round(self.best_reward, 3), "eval_s": round(time.perf_counter() - t0, 2),
               "all_complete": int(all(o["success"] for o in outcomes))}
        for o in outcomes:
            row[f"{o['track']}_laps"] = o["laps"]
            row[f"{o['track']}_reward"] = round(o["reward"], 1)
        fields = list(row)
        append_csv(self.dir / "evals.csv", fields, [row])
        self.evals.append(row)
        if row["all_complete"] and self.solved is None:
            self.solved = {"step": step, "wall_s": round(wall_s, 2), "best_step": self.best_step}
            if self.progress:
                print(f"best checkpoint (step {self.best_step}) completes {self.eval_laps} laps of every test "
                      f"track: step {step}, {wall_s / 60:.1f} min", flush=True)
        return row


def _guides_for(method: str, guides) -> list[str]:
    guides = [g.strip() for g in (guides.split(",") if isinstance(guides, str) else (guides or [])) if g.strip()]
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; training methods: {', '.join(METHODS)} (and bc)")
    if method == "coil":
        return guides or ["centre"]
    if guides:
        raise ValueError(f"method ppo trains without a guide (RL); got guides {guides} — use --method coil")
    return []


def train_ppo(
    method: str = "coil",
    guides=("centre",),
    steps: int = 200_000,
    seed: int = 0,
    n_envs: int = 1,
    preset: str = "fast",
    out="runs/coil",
    resume: bool = False,
    *,
    algo: str = "ppo",
    tracks="train",
    eval_tracks: str | None = "test",
    eval_laps: int = 3,
    eval_gap: int = 0,
    checkpoint_every: int = 10_000,
    best_window: int = 10,
    stop_when_solved: bool = False,
    env_config: EnvConfig | dict | None = None,
    overrides: dict | None = None,
    discrete: int | None = None,
    vec: str = "auto",
    threads: int = 1,
    progress: bool = True,
    tensorboard: bool = True,
    command: str | None = None,
) -> TrainResult:
    """Train PPO without a guide (``method="ppo"``, the paper's RL) or with guides (``"coil"``).

    ``guides``: guide specs (a list or comma string; COIL's default ``centre``),
    appended to the observation in that order. ``steps``: total environment
    steps (a resumed run trains up to the same total). ``n_envs`` environments
    (``SubprocVecEnv`` when > 1, or ``vec="dummy"``). ``preset``: ``"fast"`` or
    ``"paper"`` (``PRESETS``); ``overrides`` replace single hyperparameters.
    ``out``: the model path without extension (``models/coil`` →
    ``models/coil.zip``, ``.json``, ``models/coil.run/``). ``resume``: continue
    ``out``'s run from its last checkpoint (its settings must match).
    ``algo``: ``ppo`` (default), ``a2c``, ``sac``, ``td3`` or ``dqn``
    (``discrete`` steering choices, default 9). ``eval_tracks``: where each new
    best checkpoint is checked (``None``: never); ``stop_when_solved`` stops
    the run once it completes ``eval_laps`` laps of all of them.
    ``best_window``: the best checkpoint is judged by the mean reward of the
    last this-many finished training episodes.

    Returns a :class:`TrainResult`. Raises ``ValueError`` (bad settings) and
    :class:`~coil_lab.env.LayoutMismatch` (resume with other guides).
    """
    import torch

    from coil_lab.agents.callbacks import RunCallback, StopFlag
    from coil_lab.agents.drivers import algorithm_class
    from coil_lab.agents.envs import make_vec_env

    algo = algo.lower()
    guide_list = _guides_for(method, guides)
    from coil_lab.guides import guide_from_spec
    from coil_lab.tracks import resolve_tracks

    for spec in guide_list:  # fail here, with the spec's message, not inside a worker process
        guide_from_spec(spec)
    resolve_tracks(tracks)
    if eval_tracks:
        resolve_tracks(eval_tracks)
    if steps < 1 or n_envs < 1:
        raise ValueError(f"steps and n_envs must be >= 1 (got steps={steps}, n_envs={n_envs})")
    if algo == "dqn":
        discrete = discrete or 9
    elif discrete:
        raise ValueError("discrete steering is for --algo dqn only")
    hp = hyperparameters(algo, preset, overrides)
    if isinstance(env_config, dict):
        env_config = EnvConfig.from_dict(env_config)
    env_config = env_config or EnvConfig()
    max_steer = env_config.sim.car.max_steer_deg
    if discrete:
        import numpy as np

        action = {"kind": "discrete", "values_deg": np.linspace(-max_steer, max_steer, discrete).tolist()}
    else:
        action = box_action(-max_steer, max_steer)
    stem = model_stem(out)
    config = {
        "name": stem.name, "method": method, "algo": algo, "guides": guide_list, "preset": preset,
        "hyperparameters": hp, "seed": int(seed), "n_envs": int(n_envs), "tracks": tracks,
        "eval_tracks": eval_tracks, "eval_laps": int(eval_laps), "eval_gap": int(eval_gap),
        "checkpoint_every": int(checkpoint_every), "best_window": int(best_window),
        "stop_when_solved": bool(stop_when_solved), "env_config": env_config.to_dict(), "discrete": discrete,
        "action": action, "command": command or " ".join(sys.argv), "progress": progress,
    }
    run = Run(stem, config, int(steps))
    last = run.ckpt_dir / "last.zip"
    if resume:
        if not last.exists():
            raise FileNotFoundError(f"--resume: {run.dir} has no checkpoint (checkpoints/last.zip) to resume from")
        saved = json.loads((run.dir / "config.json").read_text(encoding="utf-8"))
        check_layout(ObservationLayout(20, tuple(saved["guides"])), ObservationLayout(20, tuple(guide_list)),
                     what=f"the run in {run.dir}")
        for key in ("method", "algo", "preset", "hyperparameters", "discrete"):
            if saved.get(key) != config[key]:
                raise ValueError(f"--resume: the run in {run.dir} has {key} {saved.get(key)!r}, "
                                 f"this command asks for {config[key]!r}")
        run.load_state()
    elif run.dir.exists() and last.exists():
        raise FileExistsError(f"{run.dir} already holds a run; pass resume=True (--resume) to continue it "
                              "or choose another output")
    run.dir.mkdir(parents=True, exist_ok=True)
    if not resume:
        for stale in ("episodes.csv", "evals.csv", "state.json"):
            (run.dir / stale).unlink(missing_ok=True)
    from coil_lab.tracks.io import atomic_write_text

    atomic_write_text(run.dir / "config.json", json.dumps(config, indent=1, default=str) + "\n")

    torch.set_num_threads(max(1, int(threads)))
    vec_env = make_vec_env(n_envs, tracks, guide_list, env_config, discrete, vec)
    cls = algorithm_class(algo)
    tb = str(run.dir / "tb") if tensorboard else None
    try:
        if resume:
            model = cls.load(str(last), env=vec_env, device="cpu", tensorboard_log=tb)
            model.set_random_seed(int(seed) + int(model.num_timesteps))
        else:
            model = cls("MlpPolicy", vec_env, seed=int(seed), device="cpu", tensorboard_log=tb, verbose=0,
                        **_sb3_kwargs(hp))
        run.model = model
        stop = StopFlag()
        callback = RunCallback(run, stop)
        remaining = int(steps) - int(model.num_timesteps)
        try:
            if remaining > 0:
                model.learn(total_timesteps=remaining, callback=callback, reset_num_timesteps=not resume,
                            tb_log_name=method, progress_bar=False)
        finally:
            stop.restore()
        wall = callback.wall_s() if remaining > 0 else run.wall_offset
        run.save_checkpoint("last", wall)
        interrupted = callback.stopped_by if remaining > 0 else None
        if interrupted is None:
            _export(run, stem)
        if progress:
            where = "interrupted" if interrupted else "finished"
            print(f"{where} at step {model.num_timesteps} after {wall / 60:.1f} min; best average episode "
                  f"reward {run.best_reward:.1f} at step {run.best_step}"
                  + ("; resume with --resume" if interrupted else f"; model {stem}.zip"), flush=True)
        return TrainResult(stem.with_suffix(".zip"), run.dir, int(model.num_timesteps), round(wall, 2),
                           run.best_reward, run.best_step, run.solved, interrupted, run.evals)
    finally:
        vec_env.close()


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
