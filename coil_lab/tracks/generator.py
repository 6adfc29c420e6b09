"""A seeded generator of closed cone tracks.

A track is drawn as control points of a closed centre line around the origin
(radius varied per point, giving varied curvature), optionally with a hairpin
(one point pulled deep inside the loop) and a chicane (a lateral wiggle on the
longest straight); a periodic cubic spline goes through the points and cones
are placed either side. Drafts that break a track rule or turn tighter than
``min_radius`` are discarded and redrawn from the same random stream, so one
seed always gives one track.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coil_lab.tracks import geometry as geo
from coil_lab.tracks.model import Track, track_from_centre_line
from coil_lab.tracks.validate import TrackRules, check_track


@dataclass(frozen=True)
class GeneratorConfig:
    """Shape parameters of generated tracks (metres)."""

    width: float = 2.5
    cone_spacing: float = 1.6
    mean_radius: tuple[float, float] = (18.0, 30.0)
    control_points: tuple[int, int] = (9, 15)
    radius_jitter: float = 0.35
    hairpin_probability: float = 0.5
    chicane_probability: float = 0.5
    min_radius: float = 3.0  # tightest centre-line turn allowed
    max_attempts: int = 200


def _draft(rng: np.random.Generator, cfg: GeneratorConfig) -> tuple[np.ndarray, list[str]]:
    n = int(rng.integers(cfg.control_points[0], cfg.control_points[1] + 1))
    base = float(rng.uniform(*cfg.mean_radius))
    angles = np.sort((np.arange(n) + rng.uniform(-0.3, 0.3, n)) * (2 * math.pi / n))
    radii = base * (1.0 + rng.uniform(-cfg.radius_jitter, cfg.radius_jitter, n))
    # Smooth low-frequency shape on top: ovals, kidneys, triangles.
    for k in (2, 3):
        radii *= 1.0 + rng.uniform(0.0, 0.25) * np.cos(k * angles + rng.uniform(0, 2 * math.pi))
    features = []
    if rng.random() < cfg.hairpin_probability:
        i = int(rng.integers(n))
        radii[i] *= float(rng.uniform(0.3, 0.45))
        features.append("hairpin")
    pts = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    if rng.random() < cfg.chicane_probability:
        gaps = np.hypot(*(np.roll(pts, -1, axis=0) - pts).T)
        i = int(np.argmax(gaps))
        a, b = pts[i], pts[(i + 1) % n]
        d = (b - a) / np.linalg.norm(b - a)
        normal = np.array([-d[1], d[0]])
        amp = float(rng.uniform(1.5, 2.5))
        wiggle = [a + (b - a) * f + normal * amp * s for f, s in ((0.35, 1.0), (0.65, -1.0))]
        pts = np.vstack([pts[: i + 1], wiggle, pts[i + 1:]])
        features.append("chicane")
    if rng.random() < 0.5:
        pts = pts[::-1].copy()
        features.append("clockwise")
    else:
        features.append("counter-clockwise")
    start = int(rng.integers(len(pts)))
    return np.roll(pts, -start, axis=0), features


def generate_track(seed: int, config: GeneratorConfig = GeneratorConfig(), name: str | None = None) -> Track:
    """A valid closed track; the same ``seed`` always gives the same track."""
    rng = np.random.default_rng(seed)
    rules = TrackRules()
    for attempt in range(config.max_attempts):
        ctrl, features = _draft(rng, config)
        try:
            track = track_from_centre_line(
                name or f"generated-{seed}", ctrl, width=config.width, spacing=config.cone_spacing,
                description=f"generated with seed {seed}: {', '.join(features)}")
        except ValueError:
            continue
        centre = geo.resample_closed(track.centre_line, 1.0)
        tightest = 1.0 / max(np.abs(geo.curvature_closed(centre)).max(), 1e-9)
        if tightest < config.min_radius:
            continue
        if check_track(track, rules):
            continue
        track.metadata = {"generator": {"seed": int(seed), "attempt": attempt, "features": features}}
        return track
    raise RuntimeError(f"no valid track found for seed {seed} in {config.max_attempts} attempts")
