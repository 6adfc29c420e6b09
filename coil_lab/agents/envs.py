"""The environment stacks that training, evaluation and loaded models share.

``CoilLab/ConeTrack-v1`` → (COIL) :class:`GuideObservation` with the guides →
:class:`NormalizedSteering` ([-1, 1]) or :class:`DiscreteSteering` (DQN) →
:class:`DropInfo` (training only: no perception objects between processes) →
SB3 ``Monitor`` (training only: episode statistics).
"""

from __future__ import annotations

import os
import signal
import sys

from coil_lab.env import ConeTrackEnv, DiscreteSteering, DropInfo, EnvConfig, GuideObservation, NormalizedSteering


# What training does not read: kept out of the per-step messages between SubprocVecEnv workers and the learner.
TRAINING_DROPS = ("perception", "reward_terms", "lap_times", "guide_actions", "guide_names", "episode_return",
                  "lap_progress", "progress", "distance", "steering_deg")


def make_policy_env(tracks="train", guides=(), config: EnvConfig | dict | None = None, discrete: int | None = None,
                    training: bool = False, render_mode: str | None = None):
    """One environment as a policy of this layout sees it (observation with guides, normalised steering)."""
    env = ConeTrackEnv(tracks=tracks, config=config, render_mode=render_mode)
    if guides:
        env = GuideObservation(env, list(guides))
    env = DiscreteSteering(env, discrete) if discrete else NormalizedSteering(env)
    if training:
        from stable_baselines3.common.monitor import Monitor

        env = Monitor(DropInfo(env, TRAINING_DROPS), info_keywords=("track", "laps", "crash", "is_success", "time"))
    return env


def exit_with_parent() -> None:
    """Make this (worker) process die when its parent does, so a SIGKILLed trainer leaves no workers behind.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``. Elsewhere (or when prctl is
    unavailable) a daemon thread polls the parent's pid once a second and
    exits when it changes.
    """
    parent = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(1, signal.SIGKILL, 0, 0, 0) == 0:  # 1 = PR_SET_PDEATHSIG
                if os.getppid() != parent:  # the parent died before prctl took effect
                    os._exit(1)
                return
        except (OSError, AttributeError):  # pragma: no cover - fall back to the watchdog
            pass
    import threading
    import time

    def watch() -> None:  # pragma: no cover - non-Linux
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


class EnvFactory:
    """A picklable ``() -> env`` for ``SubprocVecEnv``; workers ignore Ctrl-C so the trainer can checkpoint."""

    def __init__(self, tracks, guides, config_dict: dict, discrete: int | None, subprocess: bool) -> None:
        self.tracks = tracks
        self.guides = list(guides)
        self.config_dict = config_dict
        self.discrete = discrete
        self.subprocess = subprocess

    def __call__(self):
        if self.subprocess:
            exit_with_parent()
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                import torch

                torch.set_num_threads(1)
            except ImportError:  # pragma: no cover
                pass
        return make_policy_env(self.tracks, self.guides, self.config_dict, self.discrete, training=True)


def make_vec_env(n_envs: int, tracks, guides, config: EnvConfig, discrete: int | None = None, vec: str = "auto"):
    """``n_envs`` training environments: ``SubprocVecEnv`` when ``vec="subproc"`` (or auto with n_envs > 1)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if vec not in ("auto", "dummy", "subproc"):
        raise ValueError(f"vec must be auto, dummy or subproc, got {vec!r}")
    use_sub = vec == "subproc" or (vec == "auto" and n_envs > 1)
    fns = [EnvFactory(tracks, guides, config.to_dict(), discrete, use_sub) for _ in range(n_envs)]
    if use_sub:
        return SubprocVecEnv(fns, start_method="fork" if _can_fork() else "spawn")
    return DummyVecEnv(fns)


def _can_fork() -> bool:
    import multiprocessing

    return "fork" in multiprocessing.get_all_start_methods()
