"""Training callbacks: episode log, checkpoints, the best checkpoint, test-track checks, progress, signals.

All of them are pieces of one :class:`RunCallback`, so the order of events in
a run is in one place:

* every rollout start (a rollout boundary: the policy just updated, no
  step of the next rollout taken): the checkpoint ``checkpoints/last.zip`` +
  ``last.resume.pt`` (every rollout, or every ``checkpoint_every`` steps).
  Checkpoints are only ever written at boundaries, so a resume is exact.
* every step: finished episodes → ``episodes.csv`` (step, wall time, env,
  track, reward, length, laps, crash, success, sim time); stop when SIGTERM
  or Ctrl-C arrived (the run then resumes from the last boundary: at most
  one rollout is redone).
* every update of an on-policy algorithm (PPO, A2C): one row of PPO's own
  diagnostics in ``iterations.csv`` (:mod:`coil_lab.agents.iterations`),
  written at the next rollout start, before the checkpoint there.
* every rollout end: the mean reward of the episodes that ended in the
  rollout (one PPO iteration, the paper's model selection); when it beats
  the best so far, ``checkpoints/best-iteration.zip`` is written (on-policy only).
* every rollout end: the average reward of the last ``best_window`` finished
  training episodes; when it beats the best so far, ``checkpoints/best.zip``
  is written and (``eval_tracks``) the model is driven deterministically round
  each test track for ``eval_laps`` laps → ``evals.csv``. The first time it
  completes every test track is recorded as ``solved`` (step and wall time).
"""

from __future__ import annotations

import csv
import math
import signal
import sys
import time
from collections import deque
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from tqdm import tqdm

from coil_lab.agents.hyperparams import ON_POLICY
from coil_lab.agents.iterations import ITERATION_FIELDS, IterationLog
from coil_lab.agents.rollout import ModelPolicy, rollout
from coil_lab.fileio import csv_cell

EPISODE_FIELDS = ["step", "wall_s", "env", "track", "reward", "length", "laps", "crash", "success", "sim_time"]


def append_csv(path: Path, fields: list[str], rows: list[dict]) -> None:
    """Append rows (header first when the file is new); flushed so a killed run keeps its log. Text
    cells that start like a spreadsheet formula (a track named ``=cmd``) are escaped (:func:`csv_cell`)."""
    new = not path.exists() or path.stat().st_size == 0
    with open(path, "a", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        if new:
            w.writeheader()
        w.writerows({k: csv_cell(v) for k, v in row.items()} for row in rows)


def drive_model(model, env, track: str, deterministic: bool = True) -> dict:
    """One episode (reset seed 0) of an in-memory model on ``track`` of a policy env; its outcome."""
    ep = rollout(env, ModelPolicy(model, deterministic), seed=0, options={"track": track})
    info = ep.info
    return {"track": track, "laps": int(info["laps"]), "crash": info["crash"],
            "success": bool(info["is_success"]), "reward": float(ep.reward)}


class StopFlag:
    """Turns SIGTERM and SIGINT into a flag the training loop polls (restored by :meth:`restore`)."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self._old = {}
        for sig in (signal.SIGTERM, signal.SIGINT):
            try:
                self._old[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread: no signal handling
                pass

    def _handle(self, signum, frame) -> None:
        if self.signal is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt  # a second Ctrl-C stops at once
        self.signal = signum

    def restore(self) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


class RunCallback(BaseCallback):
    """The run's bookkeeping (see the module docstring). ``run`` is the trainer's :class:`~coil_lab.agents.run_folder.Run`."""

    def __init__(self, run, stop: StopFlag | None = None) -> None:
        super().__init__()
        self.run = run
        self.stop = stop
        self.recent = deque(maxlen=run.best_window)
        self.new_episodes = 0
        self._rows: list[dict] = []
        self._last_ckpt = None
        self._t0 = time.perf_counter()
        self._start_steps = None
        self._bar = None
        self._last_print = 0.0
        self._pending_eval = False
        self._last_eval_step = -math.inf
        self.stopped_by: str | None = None
        self.stopped_early = False  # learning stopped inside a rollout (a signal, or stop_when_solved)
        self.checkpoint_steps: int | None = None  # the step of the latest checkpoints/last

        on_policy = run.config.algo in ON_POLICY
        self.iterations = IterationLog(float(run.derived["action"].get("high_deg", 1.0))) if on_policy else None

    def resume_state(self) -> dict:
        """What this callback carries from one rollout to the next (saved in each checkpoint)."""
        return {"recent": list(self.recent), "pending_eval": self._pending_eval,
                "last_eval_step": self._last_eval_step if math.isfinite(self._last_eval_step) else None}

    def load_resume_state(self, data: dict) -> None:
        self.recent.extend(float(r) for r in data.get("recent", []))
        self._pending_eval = bool(data.get("pending_eval", False))
        last = data.get("last_eval_step")
        self._last_eval_step = -math.inf if last is None else float(last)

    # ------------------------------------------------------------------ helpers
    def wall_s(self) -> float:
        return self.run.wall_offset + (time.perf_counter() - self._t0)

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()
        self._start_steps = self.num_timesteps
        self._last_ckpt = self.num_timesteps if self.num_timesteps > 0 else None  # a fresh run: step 0 too
        self.checkpoint_steps = self.num_timesteps
        if self.run.progress:
            self._bar = tqdm(total=self.run.target_steps, initial=self.num_timesteps, unit="step",
                             dynamic_ncols=True, mininterval=1.0, disable=not sys.stderr.isatty())

    def _on_step(self) -> bool:
        dones = self.locals.get("dones")
        infos = self.locals.get("infos")
        if dones is not None:
            for i, done in enumerate(dones):
                if done and "episode" in infos[i]:
                    info = infos[i]
                    ep = info["episode"]
                    self.recent.append(float(ep["r"]))
                    if self.iterations is not None:
                        self.iterations.episode(float(ep["r"]))
                    self.new_episodes += 1
                    self._rows.append({
                        "step": self.num_timesteps, "wall_s": round(self.wall_s(), 2), "env": i,
                        "track": info.get("track"), "reward": round(float(ep["r"]), 3), "length": int(ep["l"]),
                        "laps": info.get("laps"), "crash": info.get("crash") or "",
                        "success": int(bool(info.get("is_success"))), "sim_time": round(float(info.get("time", 0)), 2),
                    })
        if len(self._rows) >= 50:
            self.flush()
        self._progress()
        if self.stop is not None and self.stop.signal is not None:
            self.stopped_by = signal.Signals(self.stop.signal).name
            self.stopped_early = True
            return False
        if self.run.should_stop:
            self.stopped_early = True
            return False
        return True

    def _on_rollout_start(self) -> None:
        """A rollout boundary: write ``checkpoints/last`` when it is due."""
        steps = self.num_timesteps
        self._log_iteration()
        if self._last_ckpt is None or (steps > self._last_ckpt
                                       and steps - self._last_ckpt >= self.run.checkpoint_every):
            self._last_ckpt = steps
            self.flush()
            self.run.save_last(self.wall_s(), self)
            self.checkpoint_steps = steps

    def _progress(self) -> None:
        """The progress bar or line: once a second at most (this runs every step; nothing is computed between)."""
        if not self.run.progress:
            return
        bar = self._bar is not None and not self._bar.disable
        if bar:
            self._bar.n = self.num_timesteps
        now = time.perf_counter()
        if now - self._last_print <= (1.0 if bar else self.run.print_every_s):
            return
        self._last_print = now
        done = self.num_timesteps - (self._start_steps or 0)
        elapsed = max(now - self._t0, 1e-9)
        mean = float(np.mean(self.recent)) if self.recent else float("nan")
        if bar:
            self._bar.set_postfix_str(f"{done / elapsed:.0f} steps/s, mean reward {mean:.1f}, "
                                      f"best {self.run.best_reward:.1f}", refresh=False)
            self._bar.refresh()
        else:
            print(f"step {self.num_timesteps}/{self.run.target_steps}  {done / elapsed:.0f} steps/s  "
                  f"mean reward (last {len(self.recent)}) {mean:.1f}  best {self.run.best_reward:.1f}  "
                  f"wall {self.wall_s() / 60:.1f} min", flush=True)

    def _log_iteration(self) -> None:
        if self.iterations is not None:
            self.iterations.rollout_start(self.model, self.wall_s())

    def _on_rollout_end(self) -> None:
        run = self.run
        self.flush()
        if self.iterations is not None:
            mean = self.iterations.rollout_end(self.model, self.num_timesteps)
            if mean is not None and mean > run.best_iteration_reward:
                run.best_iteration_reward = mean
                run.best_iteration_step = self.num_timesteps
                run.save_model("best-iteration", self.wall_s())
        if self.new_episodes and len(self.recent) >= min(run.best_window, run.best_min_episodes):
            mean = float(np.mean(self.recent))
            self.logger.record("coil_lab/mean_reward_window", mean)
            if mean > run.best_reward:
                run.best_reward = mean
                run.best_step = self.num_timesteps
                run.save_best(self.wall_s())
                self._pending_eval = True
        self.new_episodes = 0
        if (self._pending_eval and run.eval_tracks
                and self.num_timesteps - self._last_eval_step >= run.eval_gap):
            self._pending_eval = False
            self._last_eval_step = self.num_timesteps
            run.evaluate_best(self.model, self.num_timesteps, self.wall_s())
            if run.solved is not None and run.stop_when_solved:
                run.should_stop = True

    def flush(self) -> None:
        if self._rows:
            append_csv(self.run.dir / "episodes.csv", EPISODE_FIELDS, self._rows)
            self._rows = []
        if self.iterations is not None and self.iterations.rows:
            append_csv(self.run.dir / "iterations.csv", ITERATION_FIELDS, self.iterations.take())

    def _on_training_end(self) -> None:
        self._log_iteration()
        self.flush()
        if self._bar is not None:
            self._bar.close()
