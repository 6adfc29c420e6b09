"""PPO's diagnostics over training, drawn: σ, the clipped share, approx KL and explained variance per update.

Every on-policy training run writes ``iterations.csv`` (:mod:`coil_lab.agents.iterations`).
:func:`read_iterations` reads one; :func:`mean_over_runs` puts several runs
(seeds) on one grid of steps; :func:`draw` makes the four-panel figure that
reports show beside Figure 6 (a panel per diagnostic, a line per group:
a method, or a method under a variant).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from coil_lab.fileio import atomic_output

PANELS = (("sigma_deg", "σ (° of steering)", 1.0), ("clipped_share", "sampled actions clipped (%)", 100.0),
          ("approx_kl", "approx KL", 1.0), ("explained_variance", "explained variance", 1.0))


def read_iterations(path) -> dict[str, list]:
    """``{"step": [...], column: [...]}`` of an ``iterations.csv`` (None where a cell is empty); {} when missing."""
    out: dict[str, list] = {}
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            for row in csv.DictReader(fh):
                for k, v in row.items():
                    try:
                        out.setdefault(k, []).append(float(v) if v not in ("", None) else None)
                    except ValueError:
                        out.setdefault(k, []).append(None)
    except FileNotFoundError:
        return {}
    return out


def mean_over_runs(runs: list[dict], key: str, points: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """The mean of ``key`` over ``runs`` (each a :func:`read_iterations` dict) on a common grid of steps, up
    to the step every run reached; empty arrays when no run has the column."""
    series = []
    for r in runs:
        t = np.asarray(r.get("step") or [], dtype=float)
        v = np.asarray([np.nan if x is None else x for x in r.get(key) or []], dtype=float)
        ok = np.isfinite(v)
        if len(t) == len(v) and ok.sum() >= 2:
            series.append((t[ok], v[ok]))
    if not series:
        return np.zeros(0), np.zeros(0)
    end = min(t[-1] for t, _ in series)
    start = max(t[0] for t, _ in series)
    if end <= start:
        return np.zeros(0), np.zeros(0)
    grid = np.linspace(start, end, points)
    return grid, np.mean([np.interp(grid, t, v) for t, v in series], axis=0)


def draw(path: Path, groups: dict[str, list[dict]], title: str) -> str | None:
    """The four-panel figure at ``path`` (PNG) for ``groups`` (label -> runs); its file name, None without data."""
    curves = {label: {k: mean_over_runs(runs, k) for k, _, _ in PANELS} for label, runs in groups.items()}
    if not any(len(c[k][0]) for c in curves.values() for k, _, _ in PANELS):
        return None
    import matplotlib  # noqa: PLC0415 - heavy: matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - heavy: matplotlib

    fig, axes = plt.subplots(2, 2, figsize=(9, 5.5), dpi=100, sharex=True)
    for ax, (key, label, scale) in zip(axes.flat, PANELS, strict=True):
        for name, c in curves.items():
            t, v = c[key]
            if len(t):
                ax.plot(t, v * scale, label=name, linewidth=1.2)
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("environment steps")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    with atomic_output(path, ".tmp.png") as tmp:
        fig.savefig(tmp, metadata={"Software": None})
    plt.close(fig)
    return path.name
