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

import dataclasses
import json
import math
import signal
import sys
from pathlib import Path

from coil_lab.agents import methods
from coil_lab.agents.envs import make_vec_env
from coil_lab.agents.hyperparams import PRESETS, hyperparameters, sb3_kwargs
from coil_lab.agents.model_driver import algorithm_class
from coil_lab.agents.modelfile import model_stem
from coil_lab.agents.offpolicy_state import restore_replay
from coil_lab.agents.resume_state import restore_resume_state
from coil_lab.agents.run_folder import Run, TrainResult, check_resume, export_final, read_csv, truncate_csv
from coil_lab.agents.runlock import RunLock
from coil_lab.agents.train_config import DEFAULTS, TrainConfig, normalise
from coil_lab.env import EnvConfig
from coil_lab.fileio import atomic_write_text

# The Python API's names, importable from here as the docs show them (each is defined where its subject is).
__all__ = ["DEFAULTS", "PRESETS", "TrainConfig", "TrainResult", "hyperparameters", "normalise", "train",
           "train_ppo"]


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


def train(config: TrainConfig, out="runs/coil", resume: bool = False, *, progress: bool = True,
          tensorboard: bool = True, command: str | None = None, callbacks=()) -> TrainResult:
    """Train as ``config`` says, into ``out`` (see :func:`train_ppo` for what the settings mean).

    ``callbacks``: more SB3 callbacks, run after the run's own; one with a ``bind(run)`` method gets the
    :class:`Run` first. They must only read (``learn``'s :class:`~coil_lab.agents.learner.LivePublisher`):
    a callback that draws a random number or changes the model changes the run.

    The run folder is locked first (:mod:`coil_lab.agents.runlock`): a second training into it refuses
    with :class:`~coil_lab.agents.runlock.RunLocked` before it touches anything.
    """
    with RunLock(Path(str(model_stem(out)) + ".run")):
        return _train(config, out, resume, progress=progress, tensorboard=tensorboard, command=command,
                      callbacks=callbacks)


def _train(config: TrainConfig, out="runs/coil", resume: bool = False, *, progress: bool = True,
           tensorboard: bool = True, command: str | None = None, callbacks=()) -> TrainResult:
    """:func:`train`'s work, with the run folder's lock held: prepare the folder, build the model, restore it on
    a resume, learn, and finish (the last checkpoint, the exported model).

    Resume is exact: checkpoints are written at rollout boundaries with the random generators and each
    environment's episode, so an interrupted and resumed run gives the numbers of an uninterrupted one
    (docs/guarantees.md says what differs: wall-clock times and TensorBoard's event files).
    """
    import torch  # noqa: PLC0415 - heavy: torch; heavy: loaded when a run starts, not when the CLI is

    from coil_lab.agents.callbacks import RunCallback, StopFlag  # noqa: PLC0415 - heavy: torch, stable_baselines3; heavy: SB3

    config, derived = normalise(config)
    run = Run(model_stem(out), config, derived, progress=progress, command=command or " ".join(sys.argv))
    state = _prepare_folder(run, config, resume)
    torch.set_num_threads(max(1, int(config.threads)))
    vec_env = make_vec_env(config.n_envs, config.tracks, methods.observation_guides(config.method, config.guides),
                           EnvConfig.from_dict(config.env_config), config.discrete, config.vec,
                           wrap=methods.training_wrap(config.method, config.guides))
    try:
        model = _build_model(run, vec_env, tensorboard, fresh=state is None)
        stop = StopFlag()
        run.stop_flag = stop
        callback = RunCallback(run, stop)
        for extra in callbacks:
            if hasattr(extra, "bind"):
                extra.bind(run)
        if state is not None:
            _restore(run, model, callback, state)
        start = int(model.num_timesteps)
        remaining = int(config.steps) - start
        _learn(model, stop, callback, list(callbacks), remaining, fresh=state is None)
        return _finish(run, callback, remaining)
    finally:
        vec_env.close()


def _prepare_folder(run: Run, config: TrainConfig, resume: bool) -> dict | None:
    """Check the folder (a resume against its run; a fresh run against an existing one), restore the run's
    bookkeeping from the resume file, trim or clear the logs and write ``config.json``. Returns the resume
    file's contents (``None`` for a fresh run). Nothing is touched before the checks pass."""
    state = None
    if resume:
        state = check_resume(run, config)
    elif run.dir.exists() and ((run.ckpt_dir / "last.zip").exists() or (run.ckpt_dir / "last.resume.pt").exists()):
        raise FileExistsError(f"{run.dir} already holds a run; pass resume=True (--resume) to continue it "
                              "or choose another output")
    run.dir.mkdir(parents=True, exist_ok=True)
    if state is not None:
        resumed_at = int(state["meta"]["steps"])
        for log in ("episodes.csv", "evals.csv", "iterations.csv"):  # the killed attempt's rows after the checkpoint go
            truncate_csv(run.dir / log, resumed_at)
        rs = state["meta"]["run"]
        run.best_reward = rs["best_reward"] if rs.get("best_reward") is not None else -math.inf
        if rs.get("best_iteration_reward") is not None:  # (a resume file of an older COIL Lab has none)
            run.best_iteration_reward = float(rs["best_iteration_reward"])
            run.best_iteration_step = rs.get("best_iteration_step")
        run.best_step, run.solved = rs.get("best_step"), rs.get("solved")
        run.wall_offset = float(state["meta"]["wall_s"])
        run.best_policy = state["best_policy"] or None
        run.evals = read_csv(run.dir / "evals.csv")
    else:
        for stale in ("episodes.csv", "evals.csv", "iterations.csv", "state.json"):
            (run.dir / stale).unlink(missing_ok=True)
    atomic_write_text(run.dir / "config.json", json.dumps(run.file_config(), indent=1, default=str) + "\n")
    return state


def _build_model(run: Run, vec_env, tensorboard: bool, fresh: bool):
    """The SB3 model of the run's algorithm and hyperparameters on ``vec_env``; a fresh run's gets its method's
    preparation (BC pre-training: ``pretrain.json``), a resumed one has it in its checkpoint already."""
    from coil_lab.agents.squashed import policy_for  # noqa: PLC0415 - heavy: torch, stable_baselines3; heavy: SB3's policies

    config, hp = run.config, run.derived["hyperparameters"]
    model = algorithm_class(config.algo)(
        policy_for(hp.get("policy_kwargs")), vec_env, seed=int(config.seed), device="cpu",
        tensorboard_log=str(run.dir / "tb") if tensorboard else None, verbose=0, **sb3_kwargs(hp))
    run.model = model
    if fresh:
        prepared = methods.before_learning(model, config)
        if prepared is not None:
            atomic_write_text(run.dir / "pretrain.json", json.dumps(prepared, indent=1) + "\n")
    return model


def _restore(run: Run, model, callback, state: dict) -> None:
    """Put the model and the run's callback where the resume file says (a warning where it cannot be exact)."""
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
              f"the resumed {run.config.algo} run refills it from this step (not bit-identical to an "
              "uninterrupted run)", file=sys.stderr)


def _learn(model, stop, callback, callbacks: list, remaining: int, fresh: bool) -> None:
    """``model.learn`` for the ``remaining`` steps, ending between two minibatches on SIGTERM / Ctrl-C."""
    import torch  # noqa: PLC0415 - heavy: torch; heavy: loaded when a run starts

    validate = torch.distributions.Distribution._validate_args
    # torch re-checks every action distribution's parameters at each step (a few % of PPO's time); the
    # numbers are the same without it, and a NaN action is still refused by the environment.
    torch.distributions.Distribution.set_default_validate_args(False)
    hooks = _stop_between_minibatches(model, stop)
    try:
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=[callback, *callbacks] if callbacks else callback,
                        reset_num_timesteps=fresh, tb_log_name=callback.run.config.method, progress_bar=False)
    except StoppedInUpdate:  # SIGTERM / Ctrl-C inside an update: the run is where its last checkpoint is
        callback.stopped_by = signal.Signals(stop.signal).name
        callback.stopped_early = True
    finally:
        for hook in hooks:
            hook.remove()
        torch.distributions.Distribution.set_default_validate_args(validate)
        stop.restore()


def _finish(run: Run, callback, remaining: int) -> TrainResult:
    """The last checkpoint at the run's end, the exported model (unless interrupted), the closing line."""
    model, stem = run.model, run.stem
    wall = callback.wall_s() if remaining > 0 else run.wall_offset
    interrupted = callback.stopped_by if remaining > 0 else None
    if not callback.stopped_early or remaining <= 0:
        run.save_last(wall, callback)  # a rollout boundary: the end of the run
    steps = int(model.num_timesteps)
    if remaining > 0 and callback.stopped_early:  # the run is where its last checkpoint is
        steps = int(callback.checkpoint_steps)
    if interrupted is None:
        export_final(run, stem)
    if run.progress:
        where = "interrupted" if interrupted else "finished"
        print(f"{where} at step {model.num_timesteps} after {wall / 60:.1f} min; best average episode "
              f"reward {run.best_reward:.1f} at step {run.best_step}"
              + (f"; --resume continues from the checkpoint at step {steps}" if interrupted
                 else f"; model {stem}.zip"), flush=True)
    return TrainResult(stem.with_suffix(".zip"), run.dir, steps, round(wall, 2),
                       run.best_reward, run.best_step, run.solved, interrupted, run.evals)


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
