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

import json
import platform
from pathlib import Path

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
    if p.suffix in MODEL_SUFFIXES and p.is_file():
        return p
    stem = model_stem(p)
    for suffix in MODEL_SUFFIXES:
        candidate = stem.with_suffix(suffix)
        if candidate.is_file():
            return candidate
    raise ModelFileError(f"{path}: no such model file (looked for {stem}.zip and {stem}.skops)")


def publish(tmp, path) -> None:
    """Move a finished temporary file into place with the permissions ``open()`` would have given it."""
    import os

    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)
    os.replace(tmp, path)


def library_versions() -> dict:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for dist in ("numpy", "torch", "stable-baselines3", "scikit-learn", "gymnasium", "skops", "pymunk", "coil-lab"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = None
    return out


def box_action(low_deg: float = -80.0, high_deg: float = 80.0) -> dict:
    """Action metadata of a model that outputs normalised steering in [-1, 1]."""
    return {"kind": "box", "low": -1.0, "high": 1.0, "low_deg": float(low_deg), "high_deg": float(high_deg)}


def to_degrees(action_meta: dict, output) -> float:
    """A model's raw output -> steering in degrees, as its metadata says."""
    import numpy as np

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
    from coil_lab.tracks.io import atomic_write_text

    data = {"format": FORMAT, "version": VERSION, **meta}
    path = metadata_path(model_path)
    atomic_write_text(path, json.dumps(data, indent=1, sort_keys=False, default=_jsonable) + "\n")
    return path


def _jsonable(value):
    import numpy as np

    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (set, tuple)):
        return list(value)
    return str(value)


def read_metadata(model_path) -> dict:
    """The metadata beside a model file; errors name the file and what is wrong."""
    path = metadata_path(model_path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ModelFileError(f"{model_path}: its metadata file {path} is missing (a COIL Lab model is the "
                             "model file plus a .json of the same name beside it)") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise ModelFileError(f"{path}: cannot read model metadata ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ModelFileError(f"{path}: not COIL Lab model metadata (format is not {FORMAT!r})")
    if int(data.get("version", 0)) > VERSION:
        raise ModelFileError(f"{path}: metadata version {data.get('version')} is newer than this COIL Lab "
                             f"reads ({VERSION})")
    for key in ("method", "algorithm", "observation", "action"):
        if key not in data:
            raise ModelFileError(f"{path}: model metadata has no {key!r}")
    return data


def layout_of(meta: dict):
    from coil_lab.env.wrappers import ObservationLayout

    return ObservationLayout.from_dict(meta["observation"])
