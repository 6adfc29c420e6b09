"""Model files and the metadata beside them.

A trained driver is a model file — an SB3 ``.zip`` or a Behavioral Cloning
``.skops`` — with a JSON file of the same name beside it
(``models/coil.zip`` + ``models/coil.json``). The metadata says everything
needed to use the model correctly without knowing how it was trained:

``format``/``version``
    ``"coil-lab-model"``, 1.
``method``
    ``"bc"``, ``"ppo"`` (RL without a guide) or ``"coil"`` (PPO with guides).
``algorithm``
    ``"RandomForest"``, ``"PPO"``, ``"A2C"``, ``"SAC"``, ``"TD3"`` or ``"DQN"``.
``observation``
    the :class:`~coil_lab.env.wrappers.ObservationLayout`: ``base_size`` (20),
    ``guides`` (spec strings, in observation order) and ``size``.
``action``
    how the model's output becomes degrees: ``{"kind": "box", "low": -1,
    "high": 1, "low_deg": -80, "high_deg": 80}`` (an output a in [low, high]
    maps linearly onto [low_deg, high_deg]) or ``{"kind": "discrete",
    "values_deg": [...]}``.
``env``
    the environment config (:meth:`EnvConfig.to_dict`) and ``tracks``.
``seed``, ``steps``, ``preset``, ``hyperparameters``, ``checkpoint``
    how it was trained; ``steps`` is the step count of the saved weights.
``versions``
    Python, numpy, torch, stable-baselines3, scikit-learn, gymnasium, coil-lab.
"""

from __future__ import annotations

import importlib.metadata as md
import json
import math
import platform
from pathlib import Path

import numpy as np

from coil_lab.env.config import EnvConfig
from coil_lab.env.worlds import world_mismatch
from coil_lab.env.wrappers import ObservationLayout
from coil_lab.fileio import atomic_write_text, is_regular, kind_of, read_limited
from coil_lab.fileio import publish as publish_file

FORMAT = "coil-lab-model"
VERSION = 1
MODEL_SUFFIXES = (".zip", ".skops")


class ModelFileError(ValueError):
    """A model file or its metadata is missing or unreadable; the message names the file."""


def model_stem(path) -> Path:
    """``models/coil``, ``models/coil.zip`` or ``models/coil.json`` -> ``models/coil``."""
    p = Path(path)
    return p.with_suffix("") if p.suffix in MODEL_SUFFIXES + (".json",) else p


def metadata_path(model_path) -> Path:
    return model_stem(model_path).with_suffix(".json")


def find_model(path) -> Path:
    """The model file for a path with or without its extension; a clear error when there is none."""
    p = Path(path)
    stem = model_stem(p)
    for candidate in ([p] if p.suffix in MODEL_SUFFIXES else []) + [stem.with_suffix(s) for s in MODEL_SUFFIXES]:
        if is_regular(candidate):
            return candidate
        if candidate.exists():  # a FIFO, a device, a directory: say so rather than "no such file"
            raise ModelFileError(f"{candidate}: a model file must be a regular file, and this is a "
                                 f"{kind_of(candidate.stat().st_mode)}")
    raise ModelFileError(f"{path}: no such model file (looked for {stem}.zip and {stem}.skops)")


def publish(tmp, path) -> None:
    """Move a finished temporary file into place with the permissions ``open()`` would have given it
    (:func:`coil_lab.fileio.publish`: only a regular file, or nothing, at ``path`` is replaced)."""
    publish_file(tmp, path)


def library_versions() -> dict:
    out = {"python": platform.python_version()}
    for dist in ("numpy", "torch", "stable-baselines3", "scikit-learn", "gymnasium", "skops", "pymunk", "coil-lab"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = None
    return out


def box_action(max_steer_deg: float) -> dict:
    """Action metadata of a model that outputs normalised steering in [-1, 1] = ±``max_steer_deg``
    (the car's steering limit, from the environment's config)."""
    return {"kind": "box", "low": -1.0, "high": 1.0, "low_deg": -float(max_steer_deg),
            "high_deg": float(max_steer_deg)}


def to_degrees(action_meta: dict, output) -> float:
    """A model's raw output -> steering in degrees, as its metadata says."""
    kind = action_meta.get("kind")
    if kind == "box":
        lo, hi = float(action_meta["low"]), float(action_meta["high"])
        a = float(np.clip(float(np.asarray(output, dtype=np.float64).reshape(-1)[0]), lo, hi))
        dlo, dhi = float(action_meta["low_deg"]), float(action_meta["high_deg"])
        return dlo + (a - lo) * (dhi - dlo) / (hi - lo)
    if kind == "discrete":
        return float(action_meta["values_deg"][int(np.asarray(output).reshape(-1)[0])])
    raise ModelFileError(f"unknown action kind {kind!r} in model metadata")


def write_metadata(model_path, meta: dict) -> Path:
    """Write ``meta`` (format and version added) atomically beside ``model_path``."""
    data = {"format": FORMAT, "version": VERSION, **meta}
    path = metadata_path(model_path)
    atomic_write_text(path, json.dumps(data, indent=1, sort_keys=False, default=_jsonable) + "\n")
    return path


def _jsonable(value):
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (set, tuple)):
        return list(value)
    return str(value)


MAX_METADATA_BYTES = 4 * 2**20
METHODS = ("bc", "ppo", "coil")
SB3_ALGORITHMS = ("PPO", "A2C", "SAC", "TD3", "DQN")
MAX_GUIDES = 16
MAX_OBSERVATION = 4096
MAX_DISCRETE = 1024
MAX_STEER_DEG = 180.0


class _TooLarge(Exception):
    pass


def read_metadata(model_path) -> dict:
    """The metadata beside a model file, validated (:func:`validate_metadata`); errors name the file and what is wrong."""
    path = metadata_path(model_path)
    try:
        blob = read_limited(path, MAX_METADATA_BYTES)  # a regular file only: never /dev/zero or a FIFO
        if len(blob) > MAX_METADATA_BYTES:
            raise _TooLarge
        data = json.loads(blob.decode("utf-8"))
    except _TooLarge:
        raise ModelFileError(f"{path}: model metadata is over {MAX_METADATA_BYTES} bytes; at most "
                             f"{MAX_METADATA_BYTES} are read") from None
    except FileNotFoundError:
        raise ModelFileError(f"{model_path}: its metadata file {path} is missing (a COIL Lab model is the "
                             "model file plus a .json of the same name beside it)") from None
    except (OSError, ValueError, RecursionError) as exc:  # JSONDecodeError, UnicodeDecodeError, huge integers
        detail = exc.strerror if isinstance(exc, OSError) and exc.strerror else " ".join(str(exc).split())[:160]
        raise ModelFileError(f"{path}: cannot read model metadata ({type(exc).__name__}: {detail})") from None
    validate_metadata(data, path)
    return data


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def validate_metadata(data, path) -> None:
    """Raise :class:`ModelFileError` (one line) unless ``data`` is metadata a model can be used with safely.

    Checks the types and ranges of everything a driver reads: ``format``,
    ``version``, ``method`` and ``algorithm`` (and that they agree), the
    observation layout (sizes, guide specs as strings), the action (a finite
    range with low < high, or a list of finite steering angles), ``name``.
    """
    def bad(message: str) -> ModelFileError:
        return ModelFileError(f"{path}: model metadata: {message}")

    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ModelFileError(f"{path}: not COIL Lab model metadata (format is not {FORMAT!r})")
    version = data.get("version", 0)
    if not _is_int(version) or not 1 <= version:
        raise bad(f"version {str(version)[:40]!r} is not a positive integer")
    if version > VERSION:
        raise ModelFileError(f"{path}: metadata version {str(version)[:40]} is newer than this COIL Lab reads "
                             f"({VERSION})")
    for key in ("method", "algorithm", "observation", "action"):
        if key not in data:
            raise ModelFileError(f"{path}: model metadata has no {key!r}")
    method, algorithm = data["method"], data["algorithm"]
    if method not in METHODS:
        raise bad(f"method {method!r} is not one of {', '.join(METHODS)}")
    if algorithm not in SB3_ALGORITHMS + ("RandomForest",):
        raise bad(f"algorithm {algorithm!r} is not one of RandomForest, {', '.join(SB3_ALGORITHMS)}")
    if (method == "bc") != (algorithm == "RandomForest"):
        raise bad(f"method {method!r} does not go with algorithm {algorithm!r} (bc is a RandomForest; "
                  "ppo and coil are SB3 algorithms)")
    if "name" in data and data["name"] is not None and not isinstance(data["name"], str):
        raise bad("name must be a string")
    _check_observation(data["observation"], method, bad)
    _check_action(data["action"], algorithm, bad)
    for key in ("hyperparameters", "env"):
        if key in data and data[key] is not None and not isinstance(data[key], dict):
            raise bad(f"{key} must be an object")
    env = data.get("env") or {}
    if "config" in env and env["config"] is not None and not isinstance(env["config"], dict):
        raise bad("env.config must be an object")
    trained_config(data, f"{path}: model metadata")  # every physical and sensor setting in its range


def _check_observation(obs, method: str, bad) -> None:
    """The metadata's observation layout (:func:`validate_metadata`; ``bad(message)`` makes its error)."""
    if not isinstance(obs, dict):
        raise bad("observation must be an object {base_size, guides, size}")
    base = obs.get("base_size", 20)
    if not _is_int(base) or not 1 <= base <= MAX_OBSERVATION:
        raise bad(f"observation.base_size {base!r} is not an integer 1..{MAX_OBSERVATION}")
    guides = obs.get("guides", [])
    if not isinstance(guides, list) or len(guides) > MAX_GUIDES:
        raise bad(f"observation.guides must be a list of at most {MAX_GUIDES} guide specs")
    for g in guides:
        if not isinstance(g, str) or not g.strip() or len(g) > 1000 or not g.isprintable():
            raise bad(f"observation.guides holds {g!r}, not a guide spec")
    if "size" in obs and obs["size"] != base + len(guides):
        raise bad(f"observation.size {obs['size']!r} is not base_size + guides = {base + len(guides)}")
    if method == "coil" and not guides:
        raise bad("a coil model needs at least one guide in observation.guides")
    if method != "coil" and guides:
        raise bad(f"a {method} model takes no guide suggestions, but observation.guides lists {guides}")


def _check_action(action, algorithm: str, bad) -> None:
    """The metadata's action: a finite steering range, or DQN's list of angles (:func:`validate_metadata`)."""
    if not isinstance(action, dict):
        raise bad("action must be an object")
    kind = action.get("kind")
    if kind == "box":
        for key in ("low", "high", "low_deg", "high_deg"):
            if not _is_number(action.get(key)):
                raise bad(f"action.{key} {action.get(key)!r} is not a finite number")
        if not action["low"] < action["high"]:
            raise bad(f"action range low {action['low']!r} must be below high {action['high']!r}")
        if not action["low_deg"] < action["high_deg"]:
            raise bad(f"action range low_deg {action['low_deg']!r} must be below high_deg {action['high_deg']!r}")
        if max(abs(action["low_deg"]), abs(action["high_deg"])) > MAX_STEER_DEG:
            raise bad(f"steering range {action['low_deg']!r}..{action['high_deg']!r} degrees is beyond "
                      f"±{MAX_STEER_DEG:g}")
    elif kind == "discrete":
        values = action.get("values_deg")
        if not isinstance(values, list) or not 1 <= len(values) <= MAX_DISCRETE:
            raise bad(f"action.values_deg must be a list of 1..{MAX_DISCRETE} steering angles")
        if not all(_is_number(v) and abs(v) <= MAX_STEER_DEG for v in values):
            raise bad(f"action.values_deg must hold finite angles within ±{MAX_STEER_DEG:g} degrees")
        if algorithm != "DQN":
            raise bad(f"a discrete action is for DQN models, not {algorithm}")
    else:
        raise bad(f"action.kind {kind!r} is not 'box' or 'discrete'")
    if algorithm == "DQN" and kind != "discrete":
        raise bad("a DQN model needs a discrete action (values_deg)")


def trained_config(meta: dict, what: str = "the model") -> EnvConfig | None:
    """The world a model was trained in: its metadata's ``env.config`` read by the strict loader
    (:meth:`EnvConfig.from_dict`: older files without a ``world`` are read as the world they were),
    or None when the metadata holds none. Every consumer (eval, the app, the robot, the lessons) asks
    here, and :func:`validate_metadata` calls it, so a setting out of its range (``sim.ground_damping
    = -0.5``, ``sensor.spline_resolution = 1e8``) is refused in one :class:`ModelFileError` line
    before anything is built."""
    saved = (meta.get("env") or {}).get("config") if isinstance(meta, dict) else None
    if saved is None:
        return None
    try:
        return EnvConfig.from_dict(saved)
    except ValueError as exc:
        raise ModelFileError(f"{what}: env.config: {exc}") from None


def check_world(meta: dict, target, what: str = "the model") -> None:
    """Refuse a model trained in another world than ``target``'s (car, dynamics or sensor differ).

    ``target`` is an :class:`EnvConfig` or an environment (its ``unwrapped.config``). Uses
    :func:`coil_lab.env.worlds.world_mismatch` on :func:`trained_config` and the target's config;
    metadata without an ``env.config`` (or an environment without a config) is accepted. Raises
    :class:`ModelFileError` naming both worlds.
    """
    config = target if isinstance(target, EnvConfig) else getattr(getattr(target, "unwrapped", target), "config",
                                                                    None)
    trained = trained_config(meta, what)
    if trained is None or config is None:
        return
    problem = world_mismatch(trained, config)
    if problem:
        raise ModelFileError(f"{what}: {problem}")


def layout_of(meta: dict):
    return ObservationLayout.from_dict(meta["observation"])
