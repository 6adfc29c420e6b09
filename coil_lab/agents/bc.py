"""Behavioral Cloning (the paper's OIL): demonstrations, a Random Forest, and the BC driver.

1. :func:`collect_demos` — a guide drives ``laps`` laps of each track; every
   step's (observation, guide action) pair is kept (paper: 3 laps of each of
   the 7 training tracks). :func:`save_demos` / :func:`load_demos` store them
   as ``.npz`` with their metadata.
2. :func:`train_bc` — scikit-learn ``RandomForestRegressor`` from the 20
   observations to the guide's steering in normalised units (degrees / 80),
   held-out MSE on a random ``test_fraction`` of the pairs (paper: 0.01489).
   Saved with skops (``.skops``, not pickle: loading a shared file cannot run
   code) and a metadata ``.json`` beside it.
3. :class:`BCDriver` — the model as a driver, and as a guide (``bc:PATH``):
   the paper's answer to a *non-present* guide is to learn it first and give
   COIL the learned one.

Predicting one sample with scikit-learn costs milliseconds (its per-call
overhead), too slow for a guide queried at every training step; the driver
walks the fitted trees itself with numpy (:class:`ForestWalker`), which gives
the same numbers in tens of microseconds.
"""

from __future__ import annotations

import dataclasses
import dataclasses as dc
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coil_lab.agents import ziplimits
from coil_lab.agents.modelfile import (
    ModelFileError,
    box_action,
    layout_of,
    library_versions,
    model_stem,
    read_metadata,
    to_degrees,
    write_metadata,
)
from coil_lab.agents.rollout import rollout
from coil_lab.env import ConeTrackEnv
from coil_lab.env.config import EnvConfig
from coil_lab.env.wrappers import ObservationLayout
from coil_lab.fileio import atomic_output, atomic_write_bytes, open_regular
from coil_lab.guides import DEFAULT_GUIDE, guide_from_spec
from coil_lab.seeding import derive_seed

SKOPS_TRUSTED = ["sklearn.tree._tree.Tree"]
MAX_SKOPS_BYTES = 256 * 2**20  # the file, and all its members decompressed together
MAX_SKOPS_MEMBERS = 4096  # skops writes 3 arrays a tree: 76 members for the shipped 25 trees
MAX_SCHEMA_BYTES = 16 * 2**20  # schema.json: 385 KB for the shipped 25 trees (15 KB a tree)
MAX_TREES = 1000
MAX_NODES = 4_000_000  # all trees together (the shipped forests: 32,573 and 14,861 nodes in 25 trees)
MAX_TREE_DEPTH = 256  # levels in one tree (the shipped forests' deepest: 22 and 25)
MAX_DEMOS_BYTES = 512 * 2**20  # a demonstrations .npz, decompressed (the paper's: under 2 MB)


def _one_line(exc: BaseException, limit: int = 160) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text[:limit]}" if text else type(exc).__name__


def check_forest(forest, n_inputs: int, file) -> None:
    """Raise :class:`ModelFileError` unless ``forest`` is a fitted single-output forest over ``n_inputs`` numbers
    whose every tree :class:`ForestWalker` can walk (so prediction can neither index out of range nor loop)."""
    from sklearn.tree import DecisionTreeRegressor  # noqa: PLC0415 - heavy: sklearn
    from sklearn.tree._tree import Tree  # noqa: PLC0415 - heavy: sklearn

    def bad(message: str) -> ModelFileError:
        return ModelFileError(f"{file}: {message}")

    trees = getattr(forest, "estimators_", None)
    if not isinstance(trees, list) or not 1 <= len(trees) <= MAX_TREES:
        raise bad(f"the forest must hold 1..{MAX_TREES} fitted trees")
    n_in = getattr(forest, "n_features_in_", None)
    if n_in != n_inputs:
        raise bad(f"the forest takes {n_in!r} inputs, but its metadata's observation layout has {n_inputs}")
    if getattr(forest, "n_outputs_", 1) != 1:
        raise bad("the forest predicts more than one output; a BC model predicts the steering only")
    nodes = 0
    for k, est in enumerate(trees):
        if not isinstance(est, DecisionTreeRegressor) or not isinstance(getattr(est, "tree_", None), Tree):
            raise bad(f"tree {k} is a {type(est).__name__}, not a fitted DecisionTreeRegressor")
        t = est.tree_
        n = int(t.node_count)
        if n > MAX_NODES:
            raise bad(f"tree {k} holds {n:,} nodes; COIL Lab reads at most {MAX_NODES:,}")
        try:
            left, right = np.asarray(t.children_left), np.asarray(t.children_right)
            feature, threshold = np.asarray(t.feature), np.asarray(t.threshold)
            value = np.asarray(t.value)
        except Exception as exc:  # noqa: BLE001
            raise bad(f"tree {k} cannot be read ({_one_line(exc)})") from None
        if n < 1 or value.shape[:2] != (n, 1) or value.shape[2:] not in ((1,),) or left.shape != (n,):
            raise bad(f"tree {k} has inconsistent node arrays")
        internal = left >= 0
        idx = np.arange(n)
        if (np.any((right >= 0) != internal) or np.any(left[internal] <= idx[internal])
                or np.any(right[internal] <= idx[internal]) or np.any(left >= n) or np.any(right >= n)):
            raise bad(f"tree {k}'s children do not form a tree (a child before its parent or out of range)")
        if np.any((feature[internal] < 0) | (feature[internal] >= n_inputs)):
            raise bad(f"tree {k} splits on an input beyond the {n_inputs} the model takes")
        if not np.all(np.isfinite(threshold[internal])) or not np.all(np.isfinite(value)):
            raise bad(f"tree {k} holds NaN or infinite thresholds or values")
        nodes += n
        if nodes > MAX_NODES:
            raise bad(f"the forest holds more than {MAX_NODES:,} nodes; COIL Lab reads at most that many")
        depth = tree_depth(left, right, internal)
        if depth is None:
            raise bad(f"tree {k}'s nodes do not form one tree (a node with two parents, or one never reached)")
        if depth > MAX_TREE_DEPTH:
            raise bad(f"tree {k} is more than {MAX_TREE_DEPTH} levels deep; COIL Lab walks trees of at most {MAX_TREE_DEPTH}")
        if int(t.max_depth) != depth:
            raise bad(f"tree {k} claims max_depth {int(t.max_depth)}, but its nodes are {depth} levels deep")


def tree_depth(left: np.ndarray, right: np.ndarray, internal: np.ndarray) -> int | None:
    """How many levels below the root the deepest leaf is, or None unless every node but the root has
    exactly one parent (so the nodes form one tree). Level by level, with no recursion: a tree two
    million levels deep costs two million numpy steps here and is refused by the caller's depth cap."""
    n = len(left)
    parents = np.bincount(np.concatenate([left[internal], right[internal]]), minlength=n)
    if parents[0] != 0 or np.any(parents[1:] != 1):
        return None
    depth, frontier = 0, np.zeros(1, dtype=np.int64)
    while True:
        frontier = frontier[internal[frontier]]
        if len(frontier) == 0:
            return depth
        depth += 1
        if depth > MAX_TREE_DEPTH:
            return depth
        frontier = np.concatenate([left[frontier], right[frontier]])


# ---------------------------------------------------------------------- demonstrations
def collect_demos(guide=DEFAULT_GUIDE, tracks="train", laps: int = 3, seed: int = 0, config=None) -> dict:
    """The guide drives ``laps`` laps of each track; returns arrays of every step's (observation, action) pair.

    Keys: ``observations`` (N, 20) float32, ``actions`` (N,) normalised to
    [-1, 1], ``actions_deg`` (N,), ``track_index`` (N,) into ``tracks``, and
    ``episodes`` (one dict per track: steps, laps, crash).
    """
    cfg = EnvConfig.coerce(config)
    cfg = dc.replace(cfg, laps=int(laps))
    max_steer = cfg.sim.car.max_steer_deg
    env = ConeTrackEnv(tracks=tracks, config=cfg)
    spec = guide if isinstance(guide, str) else getattr(guide, "name", "guide")
    obs_rows, act_rows, track_rows, episodes = [], [], [], []
    for i, track in enumerate(env.tracks):
        driver = guide_from_spec(guide) if isinstance(guide, str) else guide
        ep = rollout(env, driver, seed=derive_seed(seed, "track", i), options={"track": track.name}, record=True)
        obs_rows.extend(ep.observations)
        act_rows.extend(float(a) for a in ep.actions)
        track_rows.extend([i] * ep.steps)
        steps, info = ep.steps, ep.info
        episodes.append({"track": track.name, "steps": steps, "laps": info["laps"], "crash": info["crash"]})
    actions_deg = np.asarray(act_rows, dtype=np.float64)
    return {
        "observations": np.asarray(obs_rows, dtype=np.float32),
        "actions": (np.clip(actions_deg, -max_steer, max_steer) / max_steer).astype(np.float32),
        "actions_deg": actions_deg.astype(np.float32),
        "track_index": np.asarray(track_rows, dtype=np.int16),
        "meta": {"guide": spec, "tracks": [t.name for t in env.tracks], "laps": int(laps), "seed": int(seed),
                 "max_steer_deg": max_steer, "env_config": cfg.to_dict(), "episodes": episodes,
                 "pairs": len(act_rows), "versions": library_versions()},
    }


def save_demos(path, demos: dict) -> Path:
    """Write demonstrations as ``.npz`` (metadata as JSON inside), atomically."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_suffix(".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k: v for k, v in demos.items() if k != "meta"}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, meta=np.array(json.dumps(demos["meta"], default=str)), **arrays)
    atomic_write_bytes(path, buffer.getvalue())
    return path


def load_demos(path) -> dict:
    """Read :func:`save_demos` output; errors name the file and the missing part."""
    try:
        with open_regular(path) as fh:  # a FIFO or a device is refused, without blocking
            with ziplimits.open_zip(fh, 64, 64 * 1024) as zf:
                ziplimits.check_members(zf, {}, MAX_DEMOS_BYTES, MAX_DEMOS_BYTES)
            fh.seek(0)
            with np.load(fh, allow_pickle=False) as data:
                out = {k: data[k] for k in data.files}
    except OSError as exc:
        raise ModelFileError(f"{path}: cannot read demonstrations ({exc.strerror or exc})") from None
    except Exception as exc:  # noqa: BLE001 - not a zip, limits, damaged arrays: one line whatever it is
        raise ModelFileError(f"{path}: cannot read demonstrations ({_one_line(exc)})") from None
    for key in ("observations", "actions", "meta"):
        if key not in out:
            raise ModelFileError(f"{path}: not a COIL Lab demonstrations file (no {key!r})")
    try:
        out["meta"] = json.loads(str(out["meta"]))
    except (ValueError, RecursionError) as exc:
        raise ModelFileError(f"{path}: its metadata is not JSON ({_one_line(exc)})") from None
    if not isinstance(out["meta"], dict):
        raise ModelFileError(f"{path}: its metadata is not a JSON object")
    return out


# ---------------------------------------------------------------------- the model
class ForestWalker:
    """Single-sample prediction of a fitted ``RandomForestRegressor`` by walking its trees with numpy.

    All trees' nodes lie in one flat array each (children as indices into it), so memory is the forest's
    node count, not trees x the largest tree; a walk is as many numpy steps as the deepest tree is deep.
    """

    def __init__(self, forest) -> None:
        trees = [e.tree_ for e in forest.estimators_]
        counts = np.array([t.node_count for t in trees], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
        total = int(counts.sum())
        self.left = np.full(total, -1, dtype=np.int64)
        self.right = np.full(total, -1, dtype=np.int64)
        self.feature = np.zeros(total, dtype=np.int64)
        self.threshold = np.zeros(total, dtype=np.float64)
        self.value = np.zeros(total, dtype=np.float64)
        for t, start, c in zip(trees, offsets, counts, strict=True):
            end = start + c
            left, right = np.asarray(t.children_left), np.asarray(t.children_right)
            inner = left >= 0
            self.left[start:end] = np.where(inner, left + start, -1)
            self.right[start:end] = np.where(inner, right + start, -1)
            self.feature[start:end] = np.maximum(t.feature, 0)
            self.threshold[start:end] = t.threshold
            self.value[start:end] = t.value[:, 0, 0]
        self.roots = offsets
        self.depth = max(int(t.max_depth) for t in trees)  # checked against the nodes by check_forest

    def predict_one(self, x: np.ndarray) -> float:
        x = np.asarray(x, dtype=np.float32).reshape(-1).astype(np.float64)
        node = self.roots.copy()
        for _ in range(self.depth):
            left = self.left[node]
            leaf = left < 0
            if leaf.all():
                break
            go_left = x[self.feature[node]] <= self.threshold[node]
            node = np.where(leaf, node, np.where(go_left, left, self.right[node]))
        return float(self.value[node].mean())


class BCDriver:
    """A Behavioral Cloning model as a driver (and a guide): observation → normalised steering → degrees."""

    def __init__(self, forest, meta: dict, path: str | Path = "bc") -> None:
        self.forest = forest
        self.meta = meta
        self.path = Path(path)
        self.name = meta.get("name_override") or f"bc:{path}"
        self.action_meta = meta["action"]
        self._walker = ForestWalker(forest)

    @classmethod
    def load(cls, path) -> BCDriver:
        """Load a ``.skops`` model (extension optional) and its metadata; only tree types are trusted.

        skops builds only the types it is told to trust (here the forest's own:
        ``RandomForestRegressor``, ``DecisionTreeRegressor``, their ``Tree`` and
        numpy arrays); anything else is refused before loading. The forest is
        then checked against its metadata: one output, as many inputs as the
        observation layout, node arrays that form trees (children after their
        parent, features in range, finite thresholds and values). Every failure
        is a one-line :class:`ModelFileError`.
        """
        import skops.io as sio  # noqa: PLC0415 - heavy: skops

        stem = model_stem(path)
        file = stem.with_suffix(".skops")
        if not file.exists():
            raise ModelFileError(f"{path}: no such BC model file ({file})")
        check_skops_archive(file)
        try:
            untrusted = [t for t in sio.get_untrusted_types(file=str(file)) if t not in SKOPS_TRUSTED]
        except Exception as exc:  # noqa: BLE001 - not a skops file at all: zip, JSON or schema errors
            raise ModelFileError(f"{file}: not a readable skops file ({_one_line(exc)})") from None
        if untrusted:
            raise ModelFileError(f"{file}: refusing to load types not expected in a Random Forest: {untrusted}")
        try:
            forest = sio.load(str(file), trusted=SKOPS_TRUSTED)
        except Exception as exc:  # noqa: BLE001 - a damaged or lying file; skops raises many kinds
            raise ModelFileError(f"{file}: cannot load the forest ({_one_line(exc)})") from None
        from sklearn.ensemble import RandomForestRegressor  # noqa: PLC0415 - heavy: sklearn

        if not isinstance(forest, RandomForestRegressor):
            raise ModelFileError(f"{file}: holds a {type(forest).__name__}, not a RandomForestRegressor")
        meta = read_metadata(file)
        if meta["algorithm"] != "RandomForest":
            raise ModelFileError(f"{file}: its metadata says algorithm {meta['algorithm']!r}, not RandomForest")

        check_forest(forest, layout_of(meta).size, file)
        return cls(forest, meta, file)

    def reset(self) -> None:
        pass

    def predict_normalised(self, observation) -> float:
        return self._walker.predict_one(observation)

    def act(self, observation, info) -> float:
        return to_degrees(self.action_meta, self.predict_normalised(observation))


def check_skops_archive(file) -> None:
    """A ``.skops`` file as skops will read it, bounded first: a regular file within
    :data:`MAX_SKOPS_BYTES`, a directory of at most :data:`MAX_SKOPS_MEMBERS` entries, ``schema.json``
    within :data:`MAX_SCHEMA_BYTES` and every member together within :data:`MAX_SKOPS_BYTES` once
    decompressed (skops reads members through :mod:`zipfile`, which stops at the declared sizes)."""
    try:
        fh = open_regular(file)
    except OSError as exc:
        raise ModelFileError(f"{file}: cannot read the BC model file ({exc.strerror or exc})") from None
    with fh:
        size = os.fstat(fh.fileno()).st_size
        if size > MAX_SKOPS_BYTES:
            raise ModelFileError(f"{file}: {size / 2**20:.0f} MiB; a BC model file is read up to "
                                 f"{MAX_SKOPS_BYTES // 2**20} MiB")
        try:
            with ziplimits.open_zip(fh, MAX_SKOPS_MEMBERS, MAX_SKOPS_MEMBERS * 1024) as zf:
                if "schema.json" not in zf.namelist():
                    raise ModelFileError(f"{file}: not a skops file (no schema.json)")
                ziplimits.check_members(zf, {"schema.json": MAX_SCHEMA_BYTES}, MAX_SKOPS_BYTES, MAX_SKOPS_BYTES)
        except ModelFileError:
            raise
        except ziplimits.ZipLimitError as exc:
            raise ModelFileError(f"{file}: refusing the BC model file: {exc}") from None
        except Exception as exc:  # noqa: BLE001 - not a zip, a damaged directory
            raise ModelFileError(f"{file}: not a readable skops file ({_one_line(exc)})") from None


@dataclass
class BCResult:
    model_path: Path
    pairs: int
    train_pairs: int
    test_pairs: int
    mse_test: float  # held-out mean squared error, normalised action units
    mse_train: float
    mse_zero: float  # the held-out MSE of always predicting 0 (how much there is to learn)
    mse_test_deg: float

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["model_path"] = str(self.model_path)
        return d


def train_bc(demos, out="models/bc", n_estimators: int = 25, min_samples_leaf: int = 10, max_depth: int | None = None,
             test_fraction: float = 0.2, seed: int = 0, n_jobs: int = 1, command: str | None = None) -> BCResult:
    """Fit the Random Forest on demonstrations (a path or a :func:`collect_demos` dict) and save it.

    The pairs are split at random: ``test_fraction`` held out for the MSE.
    ``out`` without extension: writes ``out.skops`` and ``out.json``.
    """
    import skops.io as sio  # noqa: PLC0415 - heavy: skops
    from sklearn.ensemble import RandomForestRegressor  # noqa: PLC0415 - heavy: sklearn

    source = str(demos) if not isinstance(demos, dict) else "(in memory)"
    data = load_demos(demos) if not isinstance(demos, dict) else demos
    X = np.asarray(data["observations"], dtype=np.float32)
    y = np.asarray(data["actions"], dtype=np.float64)
    if len(X) < 10:
        raise ValueError(f"{source}: only {len(X)} demonstration pairs; need at least 10")
    if not 1 <= int(n_estimators) <= MAX_TREES:
        raise ValueError(f"{n_estimators} trees: COIL Lab reads forests of 1..{MAX_TREES} trees")
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(X))
    n_test = max(1, int(round(test_fraction * len(X)))) if test_fraction > 0 else 0
    test, train = order[:n_test], order[n_test:]
    forest = RandomForestRegressor(n_estimators=n_estimators, min_samples_leaf=min_samples_leaf, max_depth=max_depth,
                                   random_state=seed, n_jobs=n_jobs)
    forest.fit(X[train], y[train])
    try:  # a forest COIL Lab could not load again is refused before anything is written
        check_forest(forest, X.shape[1], "the fitted forest")
    except ModelFileError as exc:
        raise ValueError(f"{exc}: use fewer trees (--trees) or a larger --min-samples-leaf") from None
    mse_train = float(np.mean((forest.predict(X[train]) - y[train]) ** 2))
    if n_test:
        mse_test = float(np.mean((forest.predict(X[test]) - y[test]) ** 2))
        mse_zero = float(np.mean(y[test] ** 2))
    else:
        mse_test = mse_zero = float("nan")
    forest.n_jobs = 1
    meta = data["meta"]  # older demo files name no limit: their world's car's
    max_steer = float(meta.get("max_steer_deg") or EnvConfig.coerce(meta.get("env_config")).sim.car.max_steer_deg)
    stem = model_stem(out)
    stem.parent.mkdir(parents=True, exist_ok=True)
    file = stem.with_suffix(".skops")
    with atomic_output(file, ".tmp.skops") as tmp:
        sio.dump(forest, tmp)

    write_metadata(file, {
        "name": stem.name, "method": "bc", "algorithm": "RandomForest",
        "observation": ObservationLayout(X.shape[1], ()).to_dict(), "action": box_action(max_steer),
        "hyperparameters": {"n_estimators": n_estimators, "min_samples_leaf": min_samples_leaf,
                            "max_depth": max_depth, "test_fraction": test_fraction},
        "seed": int(seed), "demos": {"file": source, "guide": data["meta"].get("guide"),
                                     "tracks": data["meta"].get("tracks"), "laps": data["meta"].get("laps"),
                                     "pairs": int(len(X))},
        "metrics": {"mse_test": mse_test, "mse_train": mse_train, "mse_zero": mse_zero,
                    "mse_test_deg": mse_test * max_steer ** 2, "train_pairs": int(len(train)),
                    "test_pairs": int(n_test)},
        "env": {"tracks": data["meta"].get("tracks"), "config": data["meta"].get("env_config")},
        "versions": library_versions(), "command": command,
    })
    return BCResult(file, int(len(X)), int(len(train)), int(n_test), mse_test, mse_train, mse_zero,
                    mse_test * max_steer ** 2)
