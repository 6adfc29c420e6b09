"""Behavioral Cloning's error on a track it never saw: leave-one-track-out over the demonstrations.

A random split of the demonstration pairs holds out steps whose neighbours
(a few centimetres along the same lap) are in the training set, so its MSE
says little about a new track. Here the Random Forest (the project's BC
settings, :func:`coil_lab.agents.bc.train_bc`'s defaults) is trained on every
other track's pairs and scored on the held-out track's, once per track.
"""

from __future__ import annotations

import inspect

import numpy as np

from coil_lab.agents.bc import train_bc


def bc_settings() -> dict:
    """The Random Forest settings ``train_bc`` uses by default (one source for both splits)."""
    params = inspect.signature(train_bc).parameters
    return {k: params[k].default for k in ("n_estimators", "min_samples_leaf", "max_depth", "seed")}


def leave_one_track_out(demos: dict, n_jobs: int = 1) -> dict:
    """Per track: the MSE (normalised action units) of a forest trained on the other tracks' pairs.

    Returns ``{"folds": [{"track", "pairs", "train_pairs", "mse", "mse_zero"}], "mse_mean"`` (the
    unweighted mean over tracks), ``"mse_pooled"`` (over all held-out pairs), ``"pairs", "settings"}``.
    Needs the ``track_index`` array :func:`coil_lab.agents.bc.collect_demos` writes and two tracks or more.
    """
    from sklearn.ensemble import RandomForestRegressor  # noqa: PLC0415 - heavy: sklearn

    if "track_index" not in demos:
        raise ValueError("the demonstrations name no track per pair (no 'track_index'); collect them again")
    X = np.asarray(demos["observations"], dtype=np.float32)
    y = np.asarray(demos["actions"], dtype=np.float64)
    tracks_of = np.asarray(demos["track_index"]).astype(np.int64)
    if len(tracks_of) != len(X):
        raise ValueError(f"the demonstrations have {len(X)} pairs but {len(tracks_of)} track indices")
    names = list((demos.get("meta") or {}).get("tracks") or [])
    present = sorted(int(i) for i in np.unique(tracks_of))
    if len(present) < 2:
        raise ValueError(f"leave-one-track-out needs demonstrations on 2 tracks or more, got {len(present)}")
    s = bc_settings()
    folds, sq_sum = [], 0.0
    for i in present:
        held = tracks_of == i
        forest = RandomForestRegressor(n_estimators=s["n_estimators"], min_samples_leaf=s["min_samples_leaf"],
                                       max_depth=s["max_depth"], random_state=s["seed"], n_jobs=n_jobs)
        forest.fit(X[~held], y[~held])
        err = (forest.predict(X[held]) - y[held]) ** 2
        sq_sum += float(err.sum())
        folds.append({"track": names[i] if i < len(names) else f"track {i}", "pairs": int(held.sum()),
                      "train_pairs": int((~held).sum()), "mse": float(err.mean()),
                      "mse_zero": float(np.mean(y[held] ** 2))})
    return {"folds": folds, "mse_mean": float(np.mean([f["mse"] for f in folds])),
            "mse_pooled": sq_sum / len(X), "pairs": int(len(X)), "settings": s}
