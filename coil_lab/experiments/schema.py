"""A results folder is data from elsewhere: the schema every ``result.json``, ``eval.json`` and ``manifest.json``
is checked against when it is read.

Folders are merged by copying run folders from other machines, so a file may be truncated, hand-edited, written
by another version or simply wrong. Every field a reader uses is checked for its type, its finiteness and its
range before any table is built: :func:`result_problem` (a run's ``result.json``), :func:`eval_problem` (an
evaluation's ``eval.json``, read to give old results their trial seeds) and :func:`manifest_problem` (the sweep's
``manifest.json``) return the first problem in one line, ``"field: reason"`` (``trials[3].reward: not a finite
number (nan)``), or ``None`` when the file is sound.

A run whose ``result.json`` fails is *not finished*: the report leaves it out and says so, and ``reproduce``
runs it again. Kinds made by a study's own functions (``call:...``) are checked only for being an object with a
kind: their fields are the study's own.
"""

from __future__ import annotations

import math

from coil_lab.env.worlds import WORLDS
from coil_lab.experiments.config import INTS

# Ranges, each with its reason (the message gives the range; these say why it is the range).
REWARD_LIMIT = 1e6  # an episode's reward is a few hundred (finish +70, crash -100, 2.5 a cone); 1e6 is beyond any
LAP_LIMIT = 1e5  # seconds: a lap of the longest track at cruise speed takes minutes
STEP_LIMIT = 10**12  # a sweep trains at most 10**10 steps per run (coil_lab.experiments.config.INTS)
SEED_LIMIT = 2**64 - 1  # trial seeds are 64-bit (coil_lab.seeding); model seeds are 0..2**32 - 1
MSE_LIMIT = 4.0  # normalised actions lie in [-1, 1], so no squared error exceeds 4
SMOOTH_LIMIT = 1e6
CURVE_LIMIT = 100_000  # points of a learning curve: one per PPO iteration (the paper scale has 685)
TRIALS_LIMIT = 1_000_000

SWEEP_DRIVERS = ("guide", "oil", "rl", "coil", "bc-ppo", "jsrl", "residual", "dagger")
TRAINED = ("rl", "coil", "bc-ppo", "jsrl", "residual", "dagger")  # the drivers a training run's label names
SPLITS = ("test", "train")
STATES = ("pending", "running", "done", "failed", "blocked")


class Invalid(ValueError):
    """A field that fails its check: ``str()`` is ``"field: reason"``."""


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _kind_name(value) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "true/false", type(None): "null",
            int: "an integer", float: "a number"}.get(type(value), type(value).__name__)


def number(value, where: str, lo: float | None = None, hi: float | None = None, *, integer: bool = False,
           allow_none: bool = False, lo_open: bool = False):
    """``value`` if it is a finite number (an integer with ``integer``) in ``lo..hi``; :class:`Invalid` otherwise."""
    if value is None and allow_none:
        return value
    want = "an integer" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (integer and not isinstance(value, int)):
        raise Invalid(f"{where}: not {want} ({_kind_name(value)} {_show(value)})")
    if isinstance(value, float) and not math.isfinite(value):
        raise Invalid(f"{where}: not a finite number ({value})")
    if (lo is not None and (value <= lo if lo_open else value < lo)) or (hi is not None and value > hi):
        span = (f"{'above' if lo_open else 'at least'} {lo:g}" if hi is None else
                f"at least {lo:g} and at most {hi:g}" if lo is not None and not lo_open else
                f"above {lo:g} and at most {hi:g}" if lo is not None else f"at most {hi:g}")
        raise Invalid(f"{where}: {_show(value)} is out of range (must be {span})")
    return value


def text(value, where: str, choices: tuple[str, ...] | None = None, allow_none: bool = False) -> str | None:
    if value is None and allow_none:
        return value
    if not isinstance(value, str) or not value:
        raise Invalid(f"{where}: not a non-empty string ({_kind_name(value)} {_show(value)})")
    if choices is not None and value not in choices:
        raise Invalid(f"{where}: {_show(value)} is not one of {', '.join(choices)}")
    return value


def flag(value, where: str) -> bool:
    if not isinstance(value, bool):
        raise Invalid(f"{where}: not true or false ({_kind_name(value)} {_show(value)})")
    return value


def obj(value, where: str) -> dict:
    if not isinstance(value, dict):
        raise Invalid(f"{where}: not an object ({_kind_name(value)} {_show(value)})")
    return value


def items(value, where: str, limit: int = TRIALS_LIMIT) -> list:
    if not isinstance(value, list):
        raise Invalid(f"{where}: not a list ({_kind_name(value)} {_show(value)})")
    if len(value) > limit:
        raise Invalid(f"{where}: {len(value):,} entries, more than the {limit:,} a results file holds")
    return value


def required(data: dict, key: str, where: str = ""):
    if key not in data:
        raise Invalid(f"{where}{key}: missing")
    return data[key]


# ---------------------------------------------------------------------------- result.json, per kind
def _training(r: dict) -> None:
    text(required(r, "label"), "label", TRAINED)
    number(r.get("seed", 0), "seed", 0, SEED_LIMIT, integer=True)
    number(r.get("steps", 0), "steps", 0, STEP_LIMIT, integer=True)
    number(required(r, "max_avg_reward"), "max_avg_reward", -REWARD_LIMIT, REWARD_LIMIT, allow_none=True)
    number(r.get("first_success_step"), "first_success_step", 0, STEP_LIMIT, integer=True, allow_none=True)
    number(r.get("best_checkpoint_reward"), "best_checkpoint_reward", -REWARD_LIMIT, REWARD_LIMIT, allow_none=True)
    number(r.get("wall_s", 0.0), "wall_s", 0)
    t = items(r.get("curve_t", []), "curve_t", CURVE_LIMIT)
    y = items(r.get("curve_r", []), "curve_r", CURVE_LIMIT)
    if len(t) != len(y):
        raise Invalid(f"curve_r: {len(y)} points for the {len(t)} steps of curve_t (a curve is one reward a step)")
    last = -1
    for i, (step, reward) in enumerate(zip(t, y, strict=True)):
        number(step, f"curve_t[{i}]", 0, STEP_LIMIT)
        if step <= last:
            raise Invalid(f"curve_t[{i}]: {_show(step)} does not come after {_show(last)} (steps only grow)")
        last = step
        number(reward, f"curve_r[{i}]", -REWARD_LIMIT, REWARD_LIMIT)
    if "mse" in r:
        number(r["mse"], "mse", 0, MSE_LIMIT, allow_none=True)


def _trial(t, where: str) -> None:
    obj(t, where)
    text(required(t, "track", where + "."), where + ".track")
    flag(t.get("completed", False), where + ".completed")
    flag(t.get("crashed", False), where + ".crashed")
    for i, lap in enumerate(items(t.get("lap_times", []), where + ".lap_times", 10_000)):
        number(lap, f"{where}.lap_times[{i}]", 0, LAP_LIMIT, lo_open=True)
    number(t.get("smoothness"), where + ".smoothness", 0, SMOOTH_LIMIT, allow_none=True)
    number(required(t, "reward", where + "."), where + ".reward", -REWARD_LIMIT, REWARD_LIMIT)
    number(t.get("trial_seed"), where + ".trial_seed", 0, SEED_LIMIT, integer=True, allow_none=True)


def _eval(r: dict) -> None:
    text(required(r, "driver"), "driver", SWEEP_DRIVERS)
    text(required(r, "split"), "split", SPLITS)
    number(r.get("seed"), "seed", 0, SEED_LIMIT, integer=True, allow_none=True)
    trials = items(required(r, "trials"), "trials")
    if not trials:
        raise Invalid("trials: empty (an evaluation drives at least one trial)")
    for i, t in enumerate(trials):
        _trial(t, f"trials[{i}]")


def _bc(r: dict) -> None:
    number(required(r, "mse"), "mse", 0, MSE_LIMIT)
    number(r.get("mse_train", 0.0), "mse_train", 0, MSE_LIMIT)
    number(r.get("pairs"), "pairs", 0, STEP_LIMIT, integer=True, allow_none=True)


def _bc_tracks(r: dict) -> None:
    skipped = text(r.get("skipped"), "skipped", allow_none=True)
    folds = items(required(r, "folds"), "folds", 10_000)
    for i, f in enumerate(folds):
        where = f"folds[{i}]"
        obj(f, where)
        text(required(f, "track", where + "."), where + ".track")
        number(required(f, "pairs", where + "."), where + ".pairs", 0, STEP_LIMIT, integer=True)
        number(required(f, "mse", where + "."), where + ".mse", 0, MSE_LIMIT)
        number(required(f, "mse_zero", where + "."), where + ".mse_zero", 0, MSE_LIMIT)
    for key in ("mse_mean", "mse_pooled"):
        number(required(r, key), key, 0, MSE_LIMIT, allow_none=skipped is not None)
    if skipped is None and not folds:
        raise Invalid("folds: empty, and the split is not marked skipped")
    number(required(r, "pairs"), "pairs", 0, STEP_LIMIT, integer=True)
    flag(r.get("demos_rebuilt", False), "demos_rebuilt")


def _demos(r: dict) -> None:
    number(required(r, "pairs"), "pairs", 0, STEP_LIMIT, integer=True)


CHECKS = {"train": _training, "dagger": _training, "eval": _eval, "bc": _bc, "bc-tracks": _bc_tracks,
          "demos": _demos}


def check_result(data) -> None:
    """Raise :class:`Invalid` (``"field: reason"``) unless ``data`` is a sound run result."""
    obj(data, "the result")
    kind = required(data, "kind")
    if not isinstance(kind, str) or not (kind in CHECKS or kind.startswith("call:")):
        raise Invalid(f"kind: {_show(kind)} is not a run kind ({', '.join(CHECKS)} or a study's call:...)")
    text(data.get("id", "-"), "id")
    obj(data.get("params", {}), "params")
    if kind in CHECKS:
        CHECKS[kind](data)


def result_problem(data) -> str | None:
    """Why ``data`` is not a sound ``result.json`` (one line, ``"field: reason"``), or None."""
    try:
        check_result(data)
    except Invalid as exc:
        return str(exc)
    return None


# ---------------------------------------------------------------------------- eval.json (the trial seeds)
def eval_problem(data) -> str | None:
    """Why ``data`` is not an ``eval.json`` whose records give each trial's track and seed, or None."""
    try:
        obj(data, "the evaluation")
        for i, rec in enumerate(items(required(data, "records"), "records")):
            obj(rec, f"records[{i}]")
            text(required(rec, "track", f"records[{i}]."), f"records[{i}].track")
            number(required(rec, "seed", f"records[{i}]."), f"records[{i}].seed", 0, SEED_LIMIT, integer=True)
    except Invalid as exc:
        return str(exc)
    return None


# ---------------------------------------------------------------------------- manifest.json
# the settings a report reads from a sweep's config, each with its kind (coil_lab.experiments.config checks the
# rest when a sweep starts)
_CONFIG_INTS = ("seeds", "first_seed", "steps", "trials", "laps", "demo_laps", "curve_steps", "checkpoint_every")
_CONFIG_STRS = ("scale", "world", "preset", "train_tracks", "test_tracks")


def check_config(cfg, where: str = "config") -> None:
    obj(cfg, where)

    for key in _CONFIG_INTS:
        if key in cfg:
            lo, hi = INTS[key]
            number(cfg[key], f"{where}.{key}", lo, hi, integer=True)
    for key in _CONFIG_STRS:
        if key in cfg:
            text(cfg[key], f"{where}.{key}")
    if "world" in cfg:
        text(cfg["world"], f"{where}.world", tuple(WORLDS))
    if "guides" in cfg:
        for i, g in enumerate(items(cfg["guides"], f"{where}.guides", 64)):
            text(g, f"{where}.guides[{i}]")
    if "methods" in cfg:
        for i, m in enumerate(items(cfg["methods"], f"{where}.methods", 64)):
            text(m, f"{where}.methods[{i}]")
    if "eval_on_train" in cfg:
        flag(cfg["eval_on_train"], f"{where}.eval_on_train")
    if "versions" in cfg:
        for k, v in obj(cfg["versions"], f"{where}.versions").items():
            text(v, f"{where}.versions.{k}", allow_none=True)  # null: a library that is not installed
    if "ppo_overrides" in cfg:
        obj(cfg["ppo_overrides"], f"{where}.ppo_overrides")


def check_manifest(data, sweep: bool = True) -> None:
    """Raise :class:`Invalid` unless ``data`` is a sound ``manifest.json`` (``sweep``: a reproduction's, whose
    config the report reads; a study's config is the study's own and only has to be an object)."""
    obj(data, "the manifest")
    cfg = data.get("config", {})
    if sweep:
        check_config(cfg)
    else:
        obj(cfg, "config")
    ids = set()
    for i, run in enumerate(items(data.get("runs", []), "runs")):
        where = f"runs[{i}]"
        obj(run, where)
        ids.add(text(required(run, "id", where + "."), where + ".id"))
        text(run.get("kind", "-"), where + ".kind")  # a report needs only the ids; a sweep writes every field
        obj(run.get("params", {}), where + ".params")
        for j, d in enumerate(items(run.get("depends", []), where + ".depends", 1000)):
            text(d, f"{where}.depends[{j}]")
        number(run.get("steps", 0), where + ".steps", 0, STEP_LIMIT, integer=True)
    for run_id, entry in obj(data.get("state", {}), "state").items():
        obj(entry, f"state.{run_id}")
        text(entry.get("state", "pending"), f"state.{run_id}.state", STATES)
        number(entry.get("attempts", 0), f"state.{run_id}.attempts", 0, 10**9, integer=True)


def manifest_problem(data, sweep: bool = True) -> str | None:
    """Why ``data`` is not a sound ``manifest.json`` (one line), or None."""
    try:
        check_manifest(data, sweep)
    except Invalid as exc:
        return str(exc)
    return None
