"""The environment stacks that training, evaluation and loaded models share.

``CoilLab/ConeTrack-v1`` → (COIL) :class:`GuideObservation` with the guides →
:class:`NormalizedSteering` ([-1, 1]) or :class:`DiscreteSteering` (DQN) →
:class:`DropInfo` (training only: an episode's last info keeps only what the training logs read, the others
are empty) →
SB3 ``Monitor`` (training only: episode statistics) → :class:`Resumable`
(training only: what an exact resume needs of each environment).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import select
import signal
import sys
import threading
import time

import gymnasium as gym
import numpy as np

from coil_lab.agents.hyperparams import check_n_envs
from coil_lab.env import ConeTrackEnv, DiscreteSteering, DropInfo, EnvConfig, GuideObservation, NormalizedSteering

# What training reads of an episode's last info (the episode log: coil_lab.agents.callbacks, and the Monitor's
# episode record); the rest, and every other step's info, is dropped before SB3 copies the info every step
# (deepcopy in DummyVecEnv, pickling between SubprocVecEnv workers and the learner).
TRAINING_INFO = ("track", "laps", "crash", "is_success", "time")
# ... and of every step: where the car is and how it steers (learn's practising view; two small values)
TRAINING_STEP_INFO = ("pose", "steering_deg")


def make_policy_env(tracks="train", guides=(), config: EnvConfig | dict | None = None, discrete: int | None = None,
                    training: bool = False, render_mode: str | None = None, wrap=None):
    """One environment as a policy of this layout sees it (observation with guides, normalised steering).

    ``wrap``: a callable applied between the guide observation and the steering (the way a method other
    than COIL uses its guide: :mod:`coil_lab.agents.methods`)."""
    env = ConeTrackEnv(tracks=tracks, config=config, render_mode=render_mode)
    if guides:
        env = GuideObservation(env, list(guides))
    if wrap is not None:
        env = wrap(env)
    env = DiscreteSteering(env, discrete) if discrete else NormalizedSteering(env)
    if training:
        from stable_baselines3.common.monitor import Monitor  # noqa: PLC0415 - heavy: stable_baselines3

        env = Monitor(DropInfo(env, keep=TRAINING_INFO + TRAINING_STEP_INFO, at_end_only=True,
                               step_keys=TRAINING_STEP_INFO), info_keywords=TRAINING_INFO)
        env = Resumable(env)
    return env


_PLAIN = (bool, int, float, str, bytes, type(None))


def _generators(env) -> dict:
    """Every ``numpy.random.Generator`` of an environment stack, by path: each wrapper's attributes and
    (two levels down) the COIL Lab objects they hold — the env's ``np_random``, each guide's generator.

    SB3's ``Monitor`` is passed over: it holds no generator, only its episode records, lists that grow by one
    entry an episode (walking them at every reset made a long run's resets cost more and more)."""
    from stable_baselines3.common.monitor import Monitor  # noqa: PLC0415 - heavy: stable_baselines3

    found: dict = {}

    def visit(obj, path, depth):
        if isinstance(obj, np.random.Generator):
            found[path] = obj
        elif depth > 0 and isinstance(obj, (list, tuple)):
            for i, x in enumerate(obj):
                if not isinstance(x, _PLAIN):
                    visit(x, path + (i,), depth - 1)
        elif depth > 0 and type(obj).__module__.startswith("coil_lab") and hasattr(obj, "__dict__"):
            for k, v in vars(obj).items():
                if k != "env":
                    visit(v, path + (k,), depth - 1)

    layer, index = env, 0
    while layer is not None:
        if not isinstance(layer, Monitor):
            for k, v in vars(layer).items():
                if k != "env":
                    visit(v, (index, k), 2)
        layer, index = getattr(layer, "env", None), index + 1
    return found


def _set_path(env, path, value) -> None:
    layer = env
    for _ in range(path[0]):
        layer = layer.env
    obj = layer
    for key in path[1:-1]:
        obj = obj[key] if isinstance(key, int) else getattr(obj, key)
    last = path[-1]
    if isinstance(last, int):
        obj[last] = value
    else:
        setattr(obj, last, value)


def _generator_from(state: dict) -> np.random.Generator:
    bit = getattr(np.random, state["bit_generator"])()
    bit.state = state
    return np.random.Generator(bit)


class Resumable(gym.Wrapper):
    """Keeps what it takes to rebuild this environment's current episode exactly: the state of every random
    generator as the episode started, the own state of any wrapper that keeps one across episodes (JSRL's
    curriculum: ``wrapper_state``), the reset's arguments and the actions since.

    :meth:`resume_state` (JSON-friendly) → :meth:`restore` on a fresh environment of the same settings: it
    sets the generators, resets with the same arguments and replays the actions. The simulator is
    deterministic, so the episode is where it was, bit for bit; the returned observation shows it.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._start: dict = {"generators": [], "reset": {}}
        self._actions: list = []

    def reset(self, **kwargs):
        self._start = {"generators": [[list(p), g.bit_generator.state] for p, g in _generators(self.env).items()],
                       "reset": {k: v for k, v in kwargs.items() if v is not None},
                       "wrappers": [[i, layer.wrapper_state()] for i, layer in _stateful_layers(self.env)]}
        self._actions = []
        return self.env.reset(**kwargs)

    def step(self, action):
        self._actions.append(np.array(action, copy=True))
        return self.env.step(action)

    def resume_state(self) -> dict:
        actions = np.asarray(self._actions) if self._actions else np.zeros((0,))
        return {**self._start, "actions": actions.tolist(), "action_dtype": str(actions.dtype)}

    def restore(self, state: dict):
        """Rebuild the saved episode on this (fresh) environment; returns its current observation."""
        for path, gen_state in state["generators"]:
            _set_path(self.env, tuple(path), _generator_from(gen_state))
        layers = dict(_stateful_layers(self.env))
        for index, wrapper_state in state.get("wrappers", []):  # a wrapper's own state (a curriculum), as it started
            if index not in layers:
                raise RuntimeError(f"resume: layer {index} of the saved environment kept a state this one has no "
                                   "place for (the environment is not the one saved)")
            layers[index].load_wrapper_state(wrapper_state)
        obs, _info = self.reset(**state["reset"])
        self._start = {"generators": state["generators"], "reset": state["reset"], "wrappers": state.get("wrappers", [])}
        for action in np.asarray(state["actions"], dtype=state["action_dtype"]):
            obs, _r, terminated, truncated, _info = self.step(action)
            if terminated or truncated:
                raise RuntimeError("resume: the replayed episode ended early (the environment is not the one saved)")
        return obs


def _stateful_layers(env) -> list:
    """(index, layer) of each layer under ``env`` (0 = ``env``) that keeps a state of its own across episodes
    (``wrapper_state()`` → JSON-friendly, ``load_wrapper_state(state)``): JSRL's curriculum."""
    found, layer, index = [], env, 0
    while layer is not None:
        if callable(getattr(type(layer), "wrapper_state", None)):
            found.append((index, layer))
        layer, index = getattr(layer, "env", None), index + 1
    return found


def exit_with_parent(trainer_pid: int | None = None) -> None:
    """Make this (worker) process die when its parent does, so a SIGKILLed trainer leaves no workers behind.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` for the process that started this one. Elsewhere (or when prctl
    is unavailable) a daemon thread polls the parent's pid once a second and exits when it changes.

    ``trainer_pid``: the process whose death must end this one when it is not the parent (a worker started by
    ``forkserver`` is the fork server's child, not the trainer's): a daemon thread waits for it to end (a pidfd
    on Linux, else a poll every half second) and exits.
    """
    parent = os.getppid()
    if trainer_pid is not None and trainer_pid != parent:
        _watch_process(int(trainer_pid))
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(1, signal.SIGKILL, 0, 0, 0) == 0:  # 1 = PR_SET_PDEATHSIG
                if os.getppid() != parent:  # the parent died before prctl took effect
                    os._exit(1)
                return
        except (OSError, AttributeError):  # pragma: no cover - fall back to the watchdog
            pass

    def watch() -> None:  # pragma: no cover - non-Linux
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - a pid now another user's: not the trainer any more
        return False
    return True


def _watch_process(pid: int) -> None:
    """Exit this process (``os._exit``) as soon as process ``pid`` ends (at once if it has already)."""
    fd = None
    if hasattr(os, "pidfd_open"):
        try:
            fd = os.pidfd_open(pid)
        except ProcessLookupError:
            os._exit(1)
        except OSError:  # pragma: no cover - a kernel without pidfd: poll instead
            fd = None
    if fd is None and not _alive(pid):
        os._exit(1)

    def watch() -> None:
        if fd is not None:
            select.select([fd], [], [])  # readable once the process has ended
            os._exit(1)

        while _alive(pid):  # pragma: no cover - no pidfd
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-trainer", daemon=True).start()


class EnvFactory:
    """A picklable ``() -> env`` for ``SubprocVecEnv``; workers ignore Ctrl-C so the trainer can checkpoint."""

    def __init__(self, tracks, guides, config_dict: dict, discrete: int | None, subprocess: bool,
                 wrap=None) -> None:
        self.wrap = wrap
        self.tracks = tracks
        self.guides = list(guides)
        self.config_dict = config_dict
        self.discrete = discrete
        self.subprocess = subprocess
        self.trainer_pid = os.getpid()  # made in the trainer: its workers end when it does

    def __call__(self):
        if self.subprocess:
            exit_with_parent(getattr(self, "trainer_pid", None))
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                import torch  # noqa: PLC0415 - optional: may be missing

                torch.set_num_threads(1)
            except ImportError:  # pragma: no cover
                pass
        return make_policy_env(self.tracks, self.guides, self.config_dict, self.discrete, training=True, wrap=self.wrap)


def make_vec_env(n_envs: int, tracks, guides, config: EnvConfig, discrete: int | None = None, vec: str = "auto",
                 wrap=None):
    """``n_envs`` training environments: ``SubprocVecEnv`` when ``vec="subproc"`` (or auto with n_envs > 1).

    ``n_envs`` is checked first (1..64, :func:`coil_lab.agents.hyperparams.check_n_envs`: a one-line
    ``ValueError``). When not every worker starts (a process limit, a worker that fails while it builds its
    environment), those that did are stopped before the one-line ``ValueError`` is raised; each worker also
    ends when the trainer does (:func:`exit_with_parent`)."""
    from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: PLC0415 - heavy: stable_baselines3

    if vec not in ("auto", "dummy", "subproc"):
        raise ValueError(f"vec must be auto, dummy or subproc, got {vec!r}")
    check_n_envs(n_envs)
    use_sub = vec == "subproc" or (vec == "auto" and n_envs > 1)
    fns = [EnvFactory(tracks, guides, config.to_dict(), discrete, use_sub, wrap) for _ in range(n_envs)]
    if use_sub:
        return start_workers(fns)
    return DummyVecEnv(fns)


def start_workers(fns: list, start_method: str | None = None):
    """A ``SubprocVecEnv`` of ``fns``, or, when not all of its workers start, none left running: the ones
    that did are killed and reaped, and a one-line ``ValueError`` says how many started."""
    from stable_baselines3.common.vec_env import SubprocVecEnv  # noqa: PLC0415 - heavy: stable_baselines3

    class Workers(SubprocVecEnv):
        def __init__(self, env_fns, method):
            try:
                super().__init__(env_fns, start_method=method)
            except BaseException:
                self._stop_started()
                raise

        def _stop_started(self) -> None:
            for process in getattr(self, "processes", []):
                if process.is_alive():
                    process.kill()
                process.join(timeout=5)
            for remote in list(getattr(self, "remotes", ())) + list(getattr(self, "work_remotes", ())):
                try:
                    remote.close()
                except OSError:  # pragma: no cover - already closed
                    pass

    try:
        return Workers(fns, start_method or safe_start_method())
    except (OSError, EOFError, RuntimeError) as exc:  # OSError: fork's EAGAIN under a process limit
        reason = " ".join(str(getattr(exc, "strerror", None) or exc).split())[:160] or type(exc).__name__
        raise ValueError(f"could not start the {len(fns)} environment workers ({reason}); those that started "
                         "were stopped: use fewer environments (--n-envs)") from None


def safe_start_method() -> str:
    """``forkserver`` where there is one (Linux, macOS), else ``spawn``; never plain ``fork``.

    Forking a process that already runs threads (torch's, pygame's, a GIF
    writer's) can leave the child waiting forever on a lock another thread
    held: a trainer or an evaluation started from the app or after other work
    hung that way. A fork server forks from a clean, single-threaded process.
    """
    return "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
