"""A seeded generator of closed cone tracks of the paper's kind.

A track is drawn as control points of a closed centre line around the origin
(radius varied per point, giving varied curvature), optionally with a hairpin
(one point pulled deep inside the loop) and a chicane (a lateral wiggle on the
longest straight); a periodic cubic spline goes through the points, the width
varies smoothly along the lap, and cones are placed either side. The defaults
(:data:`PAPER_KIND`) match the original simulator's tracks as measured from
its public files: 65–140 m long, a mean width of 2.1–2.8 m that narrows to
1.55–2.2 m, corner radii down to about 2.5 m, cones about 1.65 m apart, both
directions. :data:`CLASSIC_KIND` gives the classic world's tracks (2.5 m
constant width, 135–230 m). Drafts that break a track rule, leave those
ranges, or turn tighter than ``min_radius`` are discarded and redrawn from the
same random stream, so one seed always gives one track.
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

    width: tuple[float, float] = (2.1, 2.8)  # mean width range
    width_variation: float = 0.35  # the width swings by up to this fraction of the mean around the lap
    min_width: float = 1.55
    cone_spacing: float = 1.65
    mean_radius: tuple[float, float] = (8.0, 17.0)
    control_points: tuple[int, int] = (8, 13)
    radius_jitter: float = 0.35
    hairpin_probability: float = 0.4
    chicane_probability: float = 0.4
    min_radius: float = 2.5  # tightest centre-line turn allowed (the paper car's tightest circle is 2.03)
    length: tuple[float, float] = (65.0, 140.0)
    max_attempts: int = 400


PAPER_KIND = GeneratorConfig()
CLASSIC_KIND = GeneratorConfig(width=(2.5, 2.5), width_variation=0.0, min_width=2.4, cone_spacing=1.6,
                               mean_radius=(18.0, 30.0), control_points=(9, 15), hairpin_probability=0.5,
                               chicane_probability=0.5, min_radius=3.0, length=(0.0, math.inf))
KINDS = {"paper": PAPER_KIND, "classic": CLASSIC_KIND}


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
        amp = float(rng.uniform(0.08, 0.14)) * float(np.linalg.norm(b - a))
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


def _width_profile(rng: np.random.Generator, cfg: GeneratorConfig):
    """A smooth periodic width along the lap: the mean plus two low harmonics."""
    mean = float(rng.uniform(*cfg.width))
    amps = rng.uniform(0.0, cfg.width_variation, 2) * mean / 2
    phases = rng.uniform(0.0, 2 * math.pi, 2)
    freqs = rng.integers(1, 4, 2)

    def width(frac):
        frac = np.asarray(frac, dtype=float)
        w = np.full_like(frac, mean)
        for a, p, f in zip(amps, phases, freqs, strict=False):
            w = w + a * np.cos(2 * math.pi * f * frac + p)
        return np.maximum(w, cfg.min_width)

    return width, mean


def generate_track(seed: int, config: GeneratorConfig = PAPER_KIND, name: str | None = None,
                   rules: TrackRules | None = None) -> Track:
    """A valid closed track; the same ``seed`` always gives the same track."""
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise ValueError(f"seed must be a whole number >= 0, got {seed!r}")
    rng = np.random.default_rng(seed)
    rules = rules or TrackRules()
    for attempt in range(config.max_attempts):
        ctrl, features = _draft(rng, config)
        width, mean_width = _width_profile(rng, config)
        try:
            track = track_from_centre_line(
                name or f"generated-{seed}", ctrl, width=width, spacing=config.cone_spacing,
                description=f"generated with seed {seed}: {', '.join(features)}")
        except ValueError:
            continue
        if not config.length[0] <= track.length <= config.length[1]:
            continue
        centre = geo.resample_closed(track.centre_line, 1.0)
        tightest = 1.0 / max(np.abs(geo.curvature_closed(centre)).max(), 1e-9)
        if tightest < config.min_radius:
            continue
        if check_track(track, rules):
            continue
        track.metadata = {"generator": {"seed": int(seed), "attempt": attempt, "features": features,
                                        "mean_width": round(mean_width, 3)}}
        return track
    raise RuntimeError(f"no valid track found for seed {seed} in {config.max_attempts} attempts")
