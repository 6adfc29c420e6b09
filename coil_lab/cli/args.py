"""Argument types and output-path checks shared by the subcommands.

The argparse ``type=`` callables (``positive_int``, ``seed``, ``track_spec`` ...) live in
:mod:`coil_lab.argtypes`, which the app's own watch/drive/compare parser uses too; they are re-exported here.
:func:`check_output_file` and :func:`check_output_dir` are called by
each command before its work starts, so a read-only or impossible output
path is refused at once rather than after every trial or training step.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
from pathlib import Path

from coil_lab.agents import hyperparams
from coil_lab.agents.train_config import TrainConfig, in_range
from coil_lab.argtypes import MAX_SEED, fraction, nonnegative_int, positive_float, positive_int, seed, track_spec
from coil_lab.errors import UserError
from coil_lab.fileio import output_problem as _special  # a FIFO, a device, /dev/stdout: never replaced

__all__ = ["MAX_SEED", "OUTPUTS", "check_output_dir", "check_output_file", "check_outputs", "check_overrides",
           "check_train_args", "fraction", "nonnegative_int", "output_problem", "parse_overrides", "positive_float",
           "positive_int", "seed", "shown_path", "track_spec"]


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _writable_dir(directory: Path) -> str | None:
    """Why files cannot be created in ``directory`` (an existing path), or None when they can."""
    if not directory.is_dir():
        return f"{directory} is not a directory"
    try:
        fd, probe = tempfile.mkstemp(dir=directory, prefix=".coil-lab-write-test-")
    except OSError as exc:
        return f"cannot write in {directory} ({exc.strerror or exc})"
    os.close(fd)
    os.unlink(probe)
    return None


def output_problem(path, kind: str = "file") -> str | None:
    """Why ``path`` cannot be written as a ``kind`` (``"file"`` or ``"dir"``), or None when it can.

    Nothing is created: missing parent folders are fine when the nearest
    existing one is a writable directory (the writers create the rest).
    """
    try:
        return _output_problem(path, kind)
    except (OSError, ValueError) as exc:  # a name too long for the file system, a NUL byte
        return f"cannot use this path ({getattr(exc, 'strerror', None) or exc})"


def _output_problem(path, kind: str) -> str | None:
    if not str(path).strip():
        return "an empty path names no file or folder"
    if any(ord(c) < 32 or ord(c) == 127 for c in str(path)):
        return ("the path holds a newline or another control character (a pasting slip?); such a name breaks "
                "every log and listing that shows it: name the output without one")
    p = Path(path)
    longest = max((len(part.encode("utf-8", "surrogateescape")) for part in p.parts), default=0)
    if longest > 255:
        return f"a file or folder name is at most 255 bytes, and one here has {longest:,}"
    if kind == "file" and (p.exists() or p.is_symlink()):

        problem = _special(p)
        if problem:
            return problem
    if p.exists():
        if kind == "file" and p.is_dir():
            return f"{p} is a directory, not a file"
        if kind == "dir" and not p.is_dir():
            return f"{p} exists and is not a directory"
        if kind == "file":
            if not os.access(p, os.W_OK):
                return f"{p} is not writable"
            return _writable_dir(p.parent if str(p.parent) else Path("."))
        return _writable_dir(p)
    base = _nearest_existing(p.parent if kind == "file" else p)
    if not base.is_dir():
        return f"{base} is not a directory, so {p} cannot be created"
    return _writable_dir(base)


def shown_path(path) -> str:
    """``path`` as one line can show it: as it is, or quoted with escapes when it holds a control character."""
    text = str(path)
    text = ascii(text) if any(ord(c) < 32 or ord(c) == 127 for c in text) else text
    return text if len(text) <= 200 else text[:100] + "..." + text[-40:]


def check_output_file(path, what: str = "output") -> None:
    """Raise :class:`~coil_lab.cli.UserError` unless a file can be written at ``path``."""
    problem = output_problem(path, "file")
    if problem:
        raise UserError(" ".join(f"{what} {shown_path(path)}: {problem}".splitlines()))


def check_output_dir(path, what: str = "output folder") -> None:
    """Raise :class:`~coil_lab.cli.UserError` unless ``path`` is, or can be made, a writable directory."""
    problem = output_problem(path, "dir")
    if problem:
        raise UserError(" ".join(f"{what} {shown_path(path)}: {problem}".splitlines()))


# Every writing command's output paths, by command: (the parsed argument, "file" or "dir", the flag). The entry
# point checks them (check_outputs) before a command's own code runs, with the rules above: the ones train
# follows (check_train_args checks train's -o, whose files are the stem with their suffixes). A command may
# also check a path it derives (a default folder, a frame prefix's files) itself, before its work.
OUTPUTS: dict[str, tuple[tuple[str, str, str], ...]] = {
    "demos": (("output", "file", "-o"),),
    "eval": (("json", "file", "--json"),),
    "tracks": (("output", "file", "-o"),),  # generate, import and export
    "reproduce": (("out", "dir", "--out"),),
    "report": (("folder", "dir", "report folder"),),
    "study": (("out", "dir", "--out"),),
    "lesson": (("out", "dir", "--out"),),
    "learn": (("out", "dir", "--out"),),
    "leaderboard": (("csv", "file", "--csv"),),
    "editor": (("screenshot", "file", "--screenshot"),),
    "watch": (("record", "file", "--record"), ("screenshot", "file", "--screenshot")),
    "compare": (("record", "file", "--record"), ("screenshot", "file", "--screenshot")),
}


def check_outputs(args) -> None:
    """Raise a one-line :class:`~coil_lab.cli.UserError` unless every output path ``args``'s command names
    (:data:`OUTPUTS`) can be written; called before the command runs anything."""
    for dest, kind, flag in OUTPUTS.get(getattr(args, "command", None), ()):
        value = getattr(args, dest, None)
        if value is None:
            continue
        (check_output_file if kind == "file" else check_output_dir)(value, flag)


# ---------------------------------------------------------------------- train --set KEY=VALUE
def parse_overrides(items) -> dict:
    """``--set KEY=VALUE`` items as a dict; each value read as JSON when it is JSON, else as a string."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UserError(f"--set {item!r}: expected KEY=VALUE")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def check_overrides(overrides: dict, algo: str) -> dict:
    """``overrides`` (from ``--set``) checked against the one hyperparameter table training reads
    (:data:`coil_lab.agents.hyperparams.TABLE`); a one-line :class:`~coil_lab.cli.UserError` otherwise."""
    try:
        return hyperparams.check_overrides(overrides, algo)
    except hyperparams.HyperparameterError as exc:
        raise UserError(f"--set {exc}") from None


def check_train_args(args) -> None:
    """Every ``train`` argument in range, and the outputs writable, before anything is loaded or trained."""
    from coil_lab.agents.bc import MAX_TREES  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    def need(ok: bool, message: str) -> None:
        if not ok:
            raise UserError(message)

    need(in_range("seed", args.seed), f"--seed {args.seed}: a seed is an integer 0..{MAX_SEED}")
    if args.method == "bc":
        need(1 <= args.trees <= MAX_TREES, f"--trees {args.trees}: 1 to {MAX_TREES} trees (the most a BC model "
                                           "file may hold)")
        need(args.min_samples_leaf >= 1, f"--min-samples-leaf {args.min_samples_leaf}: at least 1")
        need(math.isfinite(args.test_fraction) and 0 <= args.test_fraction < 1,
             f"--test-fraction {args.test_fraction}: must be at least 0 and below 1")
    else:
        need(in_range("steps", args.steps),
             f"--steps {str(args.steps)[:20]}{'...' if len(str(args.steps)) > 20 else ''}: 1 to "
             f"{hyperparams.MAX_TRAIN_STEPS:,} ({hyperparams.TRAIN_STEPS_WHY})")
        try:
            hyperparams.check_n_envs(args.n_envs)  # the table the API checks n_envs with
        except hyperparams.HyperparameterError as exc:
            raise UserError(f"--n-envs {args.n_envs}: {str(exc).split(': ', 1)[1]}") from None
        need(in_range("checkpoint_every", args.checkpoint_every),
             f"--checkpoint-every {args.checkpoint_every}: 0 (every rollout) or more")
        need(in_range("best_window", args.best_window), f"--best-window {args.best_window}: at least 1")
        check_overrides(parse_overrides(args.set), args.algo)
        for flag, value in (("--tracks", args.tracks), ("--eval-tracks", args.eval_tracks)):
            if flag == "--eval-tracks" and value in ("none", ""):
                continue
            try:
                track_spec(value)
            except argparse.ArgumentTypeError as exc:
                raise UserError(f"{flag}: {exc}") from None
    if not str(args.output).strip() or Path(str(args.output).strip()).name in ("", ".", ".."):
        raise UserError(f"-o {args.output!r}: name the model, for example -o models/coil (an empty name would "
                        "train into '..run' and lose the model)")
    stem = Path(args.output)
    if stem.suffix in (".zip", ".skops", ".json"):
        stem = stem.with_suffix("")
    for suffix in ((".skops", ".json") if args.method in ("bc", "dagger") else (".zip", ".json")):
        check_output_file(str(stem) + suffix)
    if args.method not in ("bc", "dagger"):
        check_output_dir(str(stem) + ".run", "run folder")


def config_from_args(args):
    """The :class:`TrainConfig` of ``train``'s parsed arguments (``learn`` builds its learners' with it too)."""
    return TrainConfig(  # no --guides: none for RL, DEFAULT_GUIDE for a guided method (normalise decides)
        method=args.method, guides=tuple((args.guides or "").split(",")), steps=args.steps, seed=args.seed,
        n_envs=args.n_envs, preset=args.preset, algo=args.algo, tracks=args.tracks,
        eval_tracks=None if args.eval_tracks in ("none", "") else args.eval_tracks,
        checkpoint_every=args.checkpoint_every, best_window=args.best_window,
        stop_when_solved=args.stop_when_solved, overrides=parse_overrides(args.set), vec=args.vec)
