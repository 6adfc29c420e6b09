"""A learner: one training run in its own process that shows itself as it learns (``python main.py learn``).

:func:`learner_main` runs :func:`coil_lab.agents.training.train` — the very
code path of ``python main.py train``, with the same settings — and adds one
callback, :class:`LivePublisher`, which only reads: it consumes no random
draw and changes no state of the run, so the run's ``episodes.csv`` and final
model are bit-identical to ``train``'s (``tests/test_learn.py``). It sends
messages to its client (the app) on a queue:

* ``("start", meta)``: the model's metadata (what a driver needs to rebuild the
  policy: layout, action, hyperparameters) and the settings;
* ``("weights", {...})`` after every update: the policy's actor weights
  (float32 numpy arrays, about 25 kB for 2×64), the update number, the steps it
  trained on, σ in degrees, steps per second; the client keeps the newest;
* ``("iteration", row)``: the update's row of ``iterations.csv`` (mean
  training-episode reward of the rollout, PPO's diagnostics);
* ``("episode", {...})`` each finished training episode: its step, reward,
  laps, success; every 5th update also the poses and the sampled steering of
  one whole episode of environment 0 (what the learner is *practising*);
* ``("saved", path)``, ``("paused", bool)``, ``("done", summary)`` or
  ``("error", one line)``.

A :class:`multiprocessing.Queue` never blocks the learner: ``put`` hands the
message to the queue's feeder thread. Commands come back on a second queue,
polled once per step without waiting: ``pause``, ``resume``, ``save`` (the
current weights to ``OUT/<name>-step<N>.zip``, with metadata, now),
``stop`` (the run ends at once with what it has: the best checkpoint is
exported, and ``--resume`` can continue it later).

The learner runs at a lower priority than its client (``nice`` 1) and stops
when its parent dies (Linux: ``PR_SET_PDEATHSIG``; elsewhere a thread that
watches the parent's pid), so no learner outlives the app.
"""

from __future__ import annotations

import csv
import ctypes
import multiprocessing
import os
import queue
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from coil_lab.agents.modelfile import write_metadata
from coil_lab.agents.training import TrainConfig, train
from coil_lab.fileio import atomic_output

# The learner's priority below its client's: 1 step of nice. The window wakes for a few ms each frame and gets
# the CPU at once (the scheduler favours a task that sleeps); a larger nice would hand a learner's share to any
# other busy process instead (at nice 10, a learner gets a tenth of what a nice-0 CPU hog beside it gets).
NICE = 1
PRACTICE_EVERY = 5  # updates between two practising episodes sent


def _actor_weights(policy) -> dict:
    """The policy's tensors a deterministic driver needs (the actor's layers and log-std), as float32 numpy."""
    out = {}
    for name, tensor in policy.state_dict().items():
        if name.startswith(("mlp_extractor.policy_net", "action_net", "log_std", "pi_features_extractor",
                            "features_extractor")):
            out[name] = tensor.detach().cpu().numpy().astype(np.float32, copy=True)
    return out


class LivePublisher(BaseCallback):
    """The learner's window onto its run (see the module docstring); reads the run, never changes it."""

    def __init__(self, outbox, inbox, name: str) -> None:
        super().__init__()
        self.outbox = outbox
        self.inbox = inbox
        self.name = name
        self.run = None  # the trainer's Run, bound by train() (bind)
        self.paused = False
        self._updates_sent = -1
        self._t0 = time.perf_counter()
        self._steps0 = 0
        self._sent_rows = 0
        self._practice: list | None = []  # env 0's episode being recorded: (x, y, heading, steering_deg)
        self._practice_due = False  # record env 0's next episode

    def bind(self, run) -> None:
        self.run = run

    def send(self, kind: str, data) -> None:
        try:
            self.outbox.put_nowait((kind, data))
        except (queue.Full, OSError, ValueError):  # a client that is gone: the run goes on regardless
            pass

    # ------------------------------------------------------------------ SB3's events
    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()
        self._steps0 = self.num_timesteps
        run = self.run
        meta = run.metadata(int(self.num_timesteps), "live", 0.0)
        self.send("start", {"meta": meta, "target_steps": run.target_steps, "name": self.name,
                            "n_steps": int(getattr(self.model, "n_steps", 1)) * int(self.model.n_envs),
                            "run_dir": str(run.dir)})
        self._publish()

    def _on_step(self) -> bool:
        self._commands()
        while self.paused and not self._stopping():
            time.sleep(0.05)
            self._commands()
        infos = self.locals.get("infos") or []
        dones = self.locals.get("dones")
        if infos:
            info = infos[0]
            if self._practice is not None and "pose" in info:
                x, y, h = info["pose"]
                self._practice.append((float(x), float(y), float(h), float(info.get("steering_deg", 0.0))))
            if dones is not None and dones[0]:
                if self._practice:
                    self.send("practice", {"track": info.get("track"), "path": self._practice,
                                           "step": int(self.num_timesteps), "crash": info.get("crash"),
                                           "laps": info.get("laps")})
                self._practice = [] if self._practice_due else None
                self._practice_due = False
        if dones is not None:
            for i, done in enumerate(dones):
                if done and "episode" in infos[i]:
                    ep = infos[i]["episode"]
                    self.send("episode", {"step": int(self.num_timesteps), "reward": float(ep["r"]),
                                          "length": int(ep["l"]), "laps": infos[i].get("laps"),
                                          "success": bool(infos[i].get("is_success"))})
        return True

    def _on_rollout_start(self) -> None:
        self._publish()

    def _on_training_end(self) -> None:
        self._publish()

    # ------------------------------------------------------------------ helpers
    def _stopping(self) -> bool:
        flag = getattr(self.run, "stop_flag", None)
        return bool(self.run.should_stop or (flag is not None and flag.signal is not None))

    def _publish(self) -> None:
        """After an update (or at the start): the newest weights, and the update's iterations.csv row."""
        n_steps = int(getattr(self.model, "n_steps", 1)) * int(self.model.n_envs)
        update = int(self.num_timesteps) // max(1, n_steps)
        if update == self._updates_sent:
            return
        self._updates_sent = update
        policy = self.model.policy
        log_std = getattr(policy, "log_std", None)
        max_steer = float(self.run.derived["action"].get("high_deg", 80.0))
        sigma = float(np.exp(log_std.detach().cpu().numpy()).mean()) * max_steer if log_std is not None else None
        elapsed = max(time.perf_counter() - self._t0, 1e-9)
        self.send("weights", {"update": update, "steps": int(self.num_timesteps), "weights": _actor_weights(policy),
                              "sigma_deg": sigma, "steps_per_s": (self.num_timesteps - self._steps0) / elapsed,
                              "wall_s": elapsed})
        if update % PRACTICE_EVERY == 0:
            self._practice_due = True
        self._rows_out()

    def _rows_out(self) -> None:
        """The rows of iterations.csv written since the last look (the file the run keeps)."""
        path = Path(self.run.dir) / "iterations.csv"
        if not path.exists():
            return
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        for row in rows[self._sent_rows:]:
            self.send("iteration", row)
        self._sent_rows = len(rows)

    def _commands(self) -> None:
        while True:
            try:
                command = self.inbox.get_nowait()
            except (queue.Empty, OSError, ValueError, EOFError):
                return
            if command == "pause":
                self.paused = True
                self.send("paused", True)
            elif command == "resume":
                self.paused = False
                self.send("paused", False)
            elif command == "stop":
                self.paused = False
                self.run.should_stop = True
            elif command == "save":
                self.send("saved", str(self.save_now()))

    def save_now(self) -> Path:
        """The current weights as a model file beside the run: ``OUT/<name>-step<N>.zip`` (+ metadata)."""
        steps = int(self.num_timesteps)
        stem = Path(str(self.run.stem) + f"-step{steps}")
        with atomic_output(stem.with_suffix(".zip"), ".tmp.zip") as tmp:
            self.model.save(str(tmp))
        write_metadata(stem.with_suffix(".zip"), self.run.metadata(steps, f"step{steps}", 0.0))
        return stem.with_suffix(".zip")


def _die_with_parent(parent: int) -> None:
    """SIGTERM this process when its parent dies (then the run stops at its next step, checkpointed)."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        if libc.prctl(1, int(signal.SIGTERM), 0, 0, 0) == 0:  # PR_SET_PDEATHSIG
            if os.getppid() != parent:  # it died before the call
                os.kill(os.getpid(), signal.SIGTERM)
            return
    except (OSError, AttributeError):
        pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def learner_main(config: dict, out: str, outbox, inbox, name: str, parent: int, command: str | None = None) -> None:
    """The learner process: ``train(TrainConfig.from_dict(config), out)`` with a :class:`LivePublisher`."""
    _die_with_parent(parent)
    try:
        os.nice(NICE)
    except OSError:
        pass
    publisher = LivePublisher(outbox, inbox, name)
    try:
        result = train(TrainConfig.from_dict(config), out, False, progress=False, command=command,
                       callbacks=[publisher])
        publisher.send("done", {"model": str(result.model_path), "steps": int(result.steps),
                                "interrupted": result.interrupted, "wall_s": float(result.wall_s),
                                "best_reward": result.best_reward if np.isfinite(result.best_reward) else None})
    except BaseException as exc:  # noqa: BLE001 - one line to the client, whatever went wrong
        text = " ".join(str(exc).split()) or type(exc).__name__
        publisher.send("error", f"{type(exc).__name__}: {text}"[:300])
        outbox.close()
        outbox.join_thread()
        sys.exit(1)
    outbox.close()
    outbox.join_thread()


# ---------------------------------------------------------------------- the client's side
class LearnerHandle:
    """A learner process seen from its client: start it, read what it sent (:meth:`poll`), command it, end it.

    What it keeps: the newest weights message (newest wins: older ones are dropped unread), every update's
    iteration row, the training episodes (step, reward, success), the first 3-lap episode's step, the newest
    practising episode, and the learner's state: ``starting``, ``training``, ``paused``, ``done``, ``stopped``
    or ``failed`` (with ``error``, one line).
    """

    def __init__(self, spec: dict, context=None) -> None:
        self.spec = spec
        self.name = spec["name"]
        self._ctx = context or multiprocessing.get_context("spawn")
        self.outbox = self._ctx.Queue()
        self.inbox = self._ctx.Queue()
        self.process = None
        self.state = "starting"
        self.error: str | None = None
        self.meta: dict | None = None
        self.target_steps = int(spec["config"].get("steps", 0))
        self.weights: dict | None = None  # the newest weights message
        self.weights_received = 0
        self.updates_seen: list[int] = []  # the update of every weights message taken (tests: >= 2 updates)
        self.iterations: list[dict] = []
        self.episodes: list[dict] = []
        self.first_success: int | None = None
        self.practice: dict | None = None
        self.result: dict | None = None
        self.saved: list[str] = []
        self.steps = 0
        self.steps_per_s = 0.0
        self.sigma_deg: float | None = None
        self._fresh_weights = False

    def start(self) -> None:
        s = self.spec
        self.process = self._ctx.Process(target=learner_main, name=f"learner-{self.name}",
                                         args=(s["config"], s["out"], self.outbox, self.inbox, self.name,
                                               os.getpid(), s.get("command")))
        self.process.start()

    # ------------------------------------------------------------------ messages
    def poll(self, limit: int = 200) -> bool:
        """Take what the learner sent (at most ``limit`` messages); True when new weights arrived."""
        fresh = False
        for _ in range(limit):
            try:
                kind, data = self.outbox.get_nowait()
            except (queue.Empty, OSError, ValueError, EOFError):
                break
            fresh |= self._take(kind, data)
        if self.process is not None and not self.process.is_alive() and self.state in ("starting", "training",
                                                                                       "paused"):
            self._drain()
            if self.state in ("starting", "training", "paused"):  # it died without a word (killed, out of memory)
                code = self.process.exitcode
                how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                self.state, self.error = "failed", f"the learner process ended ({how})"
        return fresh

    def _drain(self) -> None:
        while True:
            try:
                kind, data = self.outbox.get(timeout=0.2)
            except (queue.Empty, OSError, ValueError, EOFError):
                return
            self._take(kind, data)

    def _take(self, kind: str, data) -> bool:
        if kind == "start":
            self.meta = data["meta"]
            self.target_steps = int(data["target_steps"])
            self.state = "training"
        elif kind == "weights":
            self.weights = data
            self.weights_received += 1
            self.updates_seen.append(int(data["update"]))
            self.steps = int(data["steps"])
            self.steps_per_s = float(data["steps_per_s"])
            self.sigma_deg = data.get("sigma_deg")
            return True
        elif kind == "iteration":
            self.iterations.append(data)
        elif kind == "episode":
            self.episodes.append(data)
            self.steps = max(self.steps, int(data["step"]))
            if data["success"] and self.first_success is None:
                self.first_success = int(data["step"])
        elif kind == "practice":
            self.practice = data
        elif kind == "paused":
            self.state = "paused" if data else "training"
        elif kind == "saved":
            self.saved.append(str(data))
        elif kind == "done":
            self.result = data
            self.state = "stopped" if data.get("interrupted") else "done"
        elif kind == "error":
            self.state, self.error = "failed", str(data)
        return False

    # ------------------------------------------------------------------ commands
    @property
    def alive(self) -> bool:
        return self.process is not None and self.process.is_alive()

    @property
    def finished(self) -> bool:
        return self.state in ("done", "stopped", "failed")

    def command(self, what: str) -> None:
        if self.alive:
            try:
                self.inbox.put_nowait(what)
            except (OSError, ValueError):
                pass

    def curve(self) -> tuple[list[int], list[float]]:
        """The live Figure 6: (steps, mean training-episode reward) of each update in which an episode ended."""
        t, r = [], []
        for row in self.iterations:
            if row.get("mean_reward") not in ("", None):
                t.append(int(row["step"]))
                r.append(float(row["mean_reward"]))
        return t, r

    def end(self, timeout: float = 10.0) -> None:
        """Stop the process: SIGTERM (the run checkpoints and can be resumed), then SIGKILL after ``timeout``."""
        p = self.process
        if p is None:
            return
        if p.is_alive():
            p.terminate()
            p.join(timeout)
            if p.is_alive():
                p.kill()
                p.join(2.0)
        self.poll()
        for q in (self.outbox, self.inbox):
            q.cancel_join_thread()
            q.close()


def run_headless(specs: list[dict], print_every_s: float = 5.0) -> int:
    """``learn --headless``: the learners without a window, their progress on the terminal; 0 when all finished."""
    handles = [LearnerHandle(s) for s in specs]
    stop = {"signal": None}

    def on_signal(signum, frame):
        stop["signal"] = signum

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        for h in handles:
            h.start()
        last = 0.0
        while not all(h.finished for h in handles) and stop["signal"] is None:
            for h in handles:
                h.poll()
            now = time.monotonic()
            if now - last >= print_every_s:
                last = now
                print("  ".join(_progress_line(h) for h in handles), flush=True)
            time.sleep(0.1)
    finally:
        for h in handles:
            h.end()
        for sig, handler in old.items():
            signal.signal(sig, handler)
    for h in handles:
        print(_progress_line(h) + (f": {h.error}" if h.error else "")
              + (f"; model {h.result['model']}" if h.result and not h.result.get("interrupted") else ""))
    return 0 if all(h.state == "done" for h in handles) else 1


def _progress_line(h: LearnerHandle) -> str:
    first = f", first 3-lap episode at step {h.first_success:,}" if h.first_success else ""
    return f"{h.name}: {h.state} {h.steps:,}/{h.target_steps:,} steps ({h.steps_per_s:.0f}/s){first}"
