"""One training run's folder and bookkeeping: :class:`Run` (its files, its best checkpoints, the test-track
check), checking a resume against the run it continues (:func:`check_resume`), trimming a killed attempt's log
rows, and exporting the final model (:func:`export_final`). What the folder holds: :mod:`coil_lab.agents.training`.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from coil_lab.agents import methods
from coil_lab.agents.envs import make_policy_env
from coil_lab.agents.hyperparams import OFF_POLICY
from coil_lab.agents.modelfile import library_versions, model_stem, write_metadata
from coil_lab.agents.resume_state import load_resume_state, save_resume_state
from coil_lab.agents.train_config import OFF_POLICY_CHECKPOINT_EVERY, TrainConfig, run_identity
from coil_lab.env import ObservationLayout, check_layout
from coil_lab.fileio import atomic_output, atomic_write_text
from coil_lab.tracks import resolve_tracks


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
        path = self.ckpt_dir / f"{which}.zip"
        with atomic_output(path, ".tmp.zip") as tmp:
            self.model.save(str(tmp))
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
        from coil_lab.agents.callbacks import append_csv, drive_model  # noqa: PLC0415 - heavy: torch, stable_baselines3; heavy: SB3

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


def identity_differences(saved: dict, mine: dict) -> list[str]:
    names = {"seed": "seed", "algorithm": "algorithm", "method": "method", "guides": "guides",
             "observation_size": "observation layout", "action": "action layout", "config_sha256": "settings"}
    out = []
    for key, name in names.items():
        if key in saved and saved[key] != mine[key]:
            out.append(f"{name} {saved[key]!r}, this run's {mine[key]!r}" if key != "config_sha256"
                       else "settings (its config hash differs from this run's)")
    return out


def check_resume(run: Run, config: TrainConfig) -> dict:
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
        differ = identity_differences(saved_identity, run_identity(config, run.derived))
        if differ:
            raise ValueError(f"--resume: {resume_file} belongs to another run ({'; '.join(differ)}); nothing was "
                             "changed: put the run's own checkpoints back, or start afresh in another output")
    return state


def truncate_csv(path: Path, max_step: int) -> None:
    """Drop the rows of a log written after step ``max_step`` (by an attempt that was killed), atomically."""
    if not path.exists():
        return
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        rows = list(reader)
    if not rows:
        return
    header, body = rows[0], rows[1:]
    kept = [r for r in body if r and step_of(r[0]) <= max_step]
    if len(kept) == len(body):
        return
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(kept)
    atomic_write_text(path, buf.getvalue())


def step_of(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.inf


def read_csv(path: Path) -> list[dict]:
    """A log's rows as dicts (``[]`` when there is no file yet)."""
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def export_final(run: Run, stem: Path) -> None:
    """The final model: the best checkpoint (or the last when no episode ever finished) at ``stem.zip``."""
    src = run.ckpt_dir / ("best.zip" if (run.ckpt_dir / "best.zip").exists() else "last.zip")
    meta = json.loads(src.with_suffix(".json").read_text(encoding="utf-8"))
    state = json.loads((run.dir / "state.json").read_text(encoding="utf-8"))
    meta.update({"trained_steps": state["steps"], "trained_wall_s": state["wall_s"], "solved": state["solved"],
                 "run_dir": os.path.relpath(run.dir, stem.parent)})
    meta.pop("format", None), meta.pop("version", None)
    with atomic_output(stem.with_suffix(".zip"), ".tmp.zip") as tmp:
        shutil.copyfile(src, tmp)
    write_metadata(stem.with_suffix(".zip"), meta)
