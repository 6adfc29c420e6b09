"""The reproduction sweep: plan the runs, schedule them on a backend, resume after any interruption."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from coil_lab.agents.runlock import RunLock
from coil_lab.experiments.config import SweepConfig
from coil_lab.experiments.manifest import DONE, FAILED, RUNNING, Manifest, RunSpec, check_result_file
from coil_lab.experiments.tasks import environment_versions, training_progress


def plan(cfg: SweepConfig) -> list[RunSpec]:
    """Every run of a sweep, with dependencies: demos -> BC; training per method and seed; evaluations."""
    runs = [
        RunSpec("demos", "demos", {"guide": "centre", "tracks": cfg.train_tracks, "laps": cfg.demo_laps,
                                   "world": cfg.world}),
        RunSpec("bc", "bc", {}, depends=("demos",)),
        # BC's error on unseen tracks (leave-one-track-out); added after folders were started: it joins
        # them on their next continue (no setting changed). Its params rebuild the demos if their file is gone.
        RunSpec("bc-tracks", "bc-tracks", {"guide": "centre", "tracks": cfg.train_tracks, "laps": cfg.demo_laps,
                                           "world": cfg.world}, depends=("demos",)),
    ]
    eval_sets = [("test", cfg.test_tracks)] + ([("train", cfg.train_tracks)] if cfg.eval_on_train else [])
    eval_params = {"trials": cfg.trials, "laps": cfg.laps, "world": cfg.world}
    methods = tuple(getattr(cfg, "methods", ("rl", "coil", "oil")))
    for split, tracks in eval_sets:
        runs.append(RunSpec(f"eval-guide-{split}", "eval",
                            {"driver": "guide", "policy": "guide:centre", "tracks": tracks, "split": split,
                             **eval_params}))
        if "oil" in methods:
            runs.append(RunSpec(f"eval-oil-{split}", "eval",
                                {"driver": "oil", "from_run": "bc", "tracks": tracks, "split": split, **eval_params},
                                depends=("bc",)))
    for method in (m for m in methods if m != "oil"):
        for seed in cfg.seed_list:
            train_id = f"train-{method}-s{seed}"
            if method == "dagger":  # the Random Forest retrained on the learner's states (coil_lab.agents.dagger)
                runs.append(RunSpec(train_id, "dagger", {
                    "label": method, "guide": cfg.guides[0], "steps": cfg.steps, "seed": seed,
                    "tracks": cfg.train_tracks, "world": cfg.world}, steps=cfg.steps))
                for split, tracks in eval_sets:
                    runs.append(RunSpec(f"eval-{method}-s{seed}-{split}", "eval",
                                        {"driver": method, "from_run": train_id, "seed": seed, "tracks": tracks,
                                         "split": split, **eval_params}, depends=(train_id,)))
                continue
            runs.append(RunSpec(train_id, "train", {
                "method": {"rl": "ppo"}.get(method, method),
                "label": method,
                "guides": list(cfg.guides) if method != "rl" else [],
                "steps": cfg.steps,
                "seed": seed,
                "preset": cfg.preset,
                "tracks": cfg.train_tracks,
                "checkpoint_every": cfg.checkpoint_every,
                "overrides": dict(cfg.ppo_overrides),
                "world": cfg.world,
            }, steps=cfg.steps))
            for split, tracks in eval_sets:
                runs.append(RunSpec(f"eval-{method}-s{seed}-{split}", "eval",
                                    {"driver": method, "from_run": train_id, "seed": seed, "tracks": tracks,
                                     "split": split, **eval_params}, depends=(train_id,)))
    return runs


class ProgressLine:
    """One status line for the whole sweep: runs done / running / left, steps/s, ETA."""

    def __init__(self, stream=sys.stderr) -> None:
        self.stream = stream
        self.t0 = time.monotonic()
        self.steps_done_at_start = None
        self.interactive = stream.isatty()
        self._last = 0.0

    def update(self, manifest: Manifest, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last < (1.0 if self.interactive else 30.0):
            return
        self._last = now
        counts = manifest.counts()
        total_steps = sum(r.steps for r in manifest.runs.values())
        done_steps = sum(_steps_done(manifest, r) for r in manifest.runs.values() if r.steps)
        if self.steps_done_at_start is None:
            self.steps_done_at_start = done_steps
        elapsed = max(now - self.t0, 1e-6)
        rate = (done_steps - self.steps_done_at_start) / elapsed
        left = total_steps - done_steps
        eta = f"{left / rate / 60:.1f} min" if rate > 0 else "?"
        line = (f"runs {counts[DONE]}/{len(manifest.runs)} done, {counts[RUNNING]} running, "
                f"{counts['pending']} left" + (f", {counts[FAILED]} failed" if counts[FAILED] else "")
                + f" | training {done_steps:,}/{total_steps:,} steps, {rate:,.0f} steps/s, ETA {eta}"
                + f" | {elapsed / 60:.1f} min")
        if self.interactive:
            self.stream.write("\r" + line.ljust(110)[:160])
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.interactive:
            self.stream.write("\n")


def _steps_done(manifest: Manifest, run: RunSpec) -> int:
    if manifest.state[run.id]["state"] == DONE:
        return run.steps

    return min(run.steps, training_progress(manifest.run_dir(run.id)))


def run_sweep(cfg: SweepConfig, out: str | Path, backend, progress: bool = True,
              stop_after: int | None = None, on_invalid=None) -> Manifest:
    """Run (or continue) every run of ``cfg`` in ``out`` on ``backend``; returns the final manifest.

    ``stop_after`` ends the sweep after that many runs have finished (for tests of resumption). The folder
    is locked while the sweep runs (``out/lock``, :mod:`coil_lab.agents.runlock`): a second sweep into it is
    refused with :class:`~coil_lab.agents.runlock.RunLocked` before it reads the manifest.

    A run whose ``result.json`` fails its check (:mod:`coil_lab.experiments.schema`) is not finished: it runs
    again, and ``on_invalid(run_id, reason)`` is called for it first.
    """
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    with RunLock(root, what="sweep"):  # one sweep writes a results folder: a second is refused, naming the first
        return _run_locked(cfg, root, backend, progress, stop_after, on_invalid)


def _run_locked(cfg: SweepConfig, root: Path, backend, progress: bool, stop_after: int | None,
                on_invalid=None) -> Manifest:
    manifest = Manifest(root, {**cfg.to_dict(), "versions": environment_versions()}, plan(cfg))
    for run_id, problem in sorted(manifest.invalid.items()):
        if on_invalid is not None:
            on_invalid(run_id, problem)
    line = ProgressLine() if progress else None
    running: dict = {}
    finished = 0
    try:
        while True:
            for spec in manifest.ready():
                if len(running) >= backend.workers:
                    break
                manifest.mark(spec.id, RUNNING, started=time.strftime("%Y-%m-%dT%H:%M:%S"))
                running[backend.submit(spec.to_dict(), str(root))] = spec
            if not running:
                break
            done, _ = backend.wait(list(running), timeout=1.0)
            for handle in done:
                spec = running.pop(handle)
                try:
                    backend.result(handle)
                    result, problem = check_result_file(manifest.run_dir(spec.id))
                    ok = result is not None
                    error = (f"the run wrote an invalid result.json ({problem})" if problem
                             else "the run ended without writing result.json")
                    manifest.mark(spec.id, DONE if ok else FAILED, finished=time.strftime("%Y-%m-%dT%H:%M:%S"),
                                  **({} if ok else {"error": error}))
                except Exception as exc:  # a failed run must not stop the others
                    manifest.mark(spec.id, FAILED, error=f"{type(exc).__name__}: {exc}")
                    manifest.block_dependents()
                finished += 1
            if line:
                line.update(manifest)
            if stop_after is not None and finished >= stop_after:
                break
    finally:
        if line:
            line.update(manifest, force=True)
            line.close()
        interrupted = bool(running)
        backend.shutdown(cancel=interrupted)
        if interrupted:
            for spec in running.values():
                manifest.state[spec.id]["state"] = "pending"
            manifest.save()
    return manifest
