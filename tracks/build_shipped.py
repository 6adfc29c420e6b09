"""Rebuild the shipped tracks: the paper world's 10 (7 train, 3 test) and the classic world's 10.

    python tracks/build_shipped.py

**Paper world** (sets ``train`` and ``test``): tracks of the original
simulator's kind, drawn by the seeded generator (:mod:`coil_lab.tracks.generator`,
``PAPER_KIND``) from the seeds listed in ``PAPER``: 69–136 m long (the test
tracks average 102 m, the original's about 100), widths varying along each
track (1.6–2.8 m), corner radii down to 2.5 m, cones 1.65 m apart, both
directions, some with a hairpin or a chicane.

**Classic world** (sets ``classic-train`` and ``classic-test``): COIL Lab's
first tracks, each a closed centre line (control points, metres) turned into
cones 2.5 m apart across and about 1.6 m apart along each side.

The script validates every track (with its world's rules) and writes
``tracks/NAME.json`` and ``tracks/sets.json``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from coil_lab.env.track_rules import world_track_rules
from coil_lab.tracks import save_track_json, track_from_centre_line, validate_track
from coil_lab.tracks.generator import PAPER_KIND, generate_track

HERE = Path(__file__).resolve().parent


def polar(radius_fn, n: int = 36, phase: float = 0.0) -> np.ndarray:
    phi = np.linspace(0, 2 * math.pi, n, endpoint=False) + phase
    r = radius_fn(phi)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])


def stadium(length: float, radius: float, n_side: int = 6, n_arc: int = 6) -> np.ndarray:
    pts = []
    for x in np.linspace(-length / 2, length / 2, n_side, endpoint=False):
        pts.append((x, -radius))
    for a in np.linspace(-math.pi / 2, math.pi / 2, n_arc, endpoint=False):
        pts.append((length / 2 + radius * math.cos(a), radius * math.sin(a)))
    for x in np.linspace(length / 2, -length / 2, n_side, endpoint=False):
        pts.append((x, radius))
    for a in np.linspace(math.pi / 2, 3 * math.pi / 2, n_arc, endpoint=False):
        pts.append((-length / 2 + radius * math.cos(a), radius * math.sin(a)))
    return np.array(pts)


def snake() -> np.ndarray:
    """A rectangle-ish loop whose bottom straight is a run of S-bends."""
    bottom = [(x, -14 + 3.2 * math.sin(x / 4.5)) for x in np.linspace(-28, 28, 15)]
    right = [(34 + 6 * math.cos(a), 6 * math.sin(a) - 8) for a in np.linspace(-math.pi / 2, math.pi / 2, 5)][1:-1]
    top = [(x, 10.0) for x in np.linspace(30, -30, 7)]
    left = [(-34 - 6 * math.cos(a), -6 * math.sin(a) - 2) for a in np.linspace(-math.pi / 2, math.pi / 2, 5)][1:-1]
    pts = np.array(bottom + right + top + left)
    return pts


def hairpin() -> np.ndarray:
    """A long loop that folds back on itself: a narrow hairpin bay on one side."""
    outer = stadium(40, 16, n_side=7, n_arc=7)
    # Pull the middle of the top straight down into a deep, narrow bay.
    bay = []
    for p in outer:
        x, y = p
        if y > 0:
            depth = 17.0 * math.exp(-(x / 6.5) ** 2)
            y = y - depth
        bay.append((x, y))
    return np.array(bay)


def lshape() -> np.ndarray:
    pts = [(-20, -20), (0, -20), (20, -20), (30, -14), (32, 0), (30, 8), (16, 10), (8, 14), (6, 26), (0, 34),
           (-14, 34), (-22, 28), (-24, 10), (-26, -8)]
    return np.array(pts, dtype=float)


def chicanes() -> np.ndarray:
    """A stadium with a chicane on each straight."""
    pts = []
    for x in np.linspace(-30, 30, 13):
        y = -15 + (2.6 if -6 < x < 2 else 0.0)
        pts.append((x, y))
    for a in np.linspace(-math.pi / 2, math.pi / 2, 7)[1:-1]:
        pts.append((30 + 15 * math.cos(a), 15 * math.sin(a)))
    for x in np.linspace(30, -30, 13):
        y = 15 - (2.6 if -2 < x < 10 else 0.0)
        pts.append((x, y))
    for a in np.linspace(math.pi / 2, 3 * math.pi / 2, 7)[1:-1]:
        pts.append((-30 + 15 * math.cos(a), 15 * math.sin(a)))
    return np.array(pts)


def esses() -> np.ndarray:
    """A wide loop whose far side wanders left and right."""
    top = [(x, 12 + 4.0 * math.sin(x / 6.0 + 0.5)) for x in np.linspace(32, -32, 17)]
    left = [(-38 - 8 * math.cos(a), 8 * math.sin(a) - 0) for a in np.linspace(math.pi / 2, -math.pi / 2, 5)][1:-1]
    bottom = [(x, -12.0) for x in np.linspace(-32, 32, 9)]
    right = [(38 + 8 * math.cos(a), 8 * math.sin(a)) for a in np.linspace(-math.pi / 2, math.pi / 2, 5)][1:-1]
    return np.array(top + left + bottom + right)


def monza() -> np.ndarray:
    """Long straights joined by tight corners and one sharp chicane."""
    pts = [(-40, -12), (-20, -12), (0, -12), (5, -12), (12, -9.8), (19, -12), (26, -12), (40, -12), (47, -8),
           (48, 0), (44, 8), (30, 12), (10, 12), (0, 16), (-10, 20), (-30, 20), (-44, 16), (-48, 6), (-47, -6)]
    return np.array(pts, dtype=float)


PAPER = {
    # name: (generator seed, set, description)
    "brook": (14, "train", "a short, narrow loop of sweeping bends"),
    "delta": (9, "train", "a short clockwise loop with a tight corner"),
    "fjord": (5, "train", "a long loop with a chicane on its longest straight"),
    "heron": (20, "train", "the longest training track: clockwise, narrowing to 1.6 m, with a chicane"),
    "quarry": (34, "train", "a hairpin pulled deep into the loop"),
    "willow": (16, "train", "a long clockwise loop with the tightest corner of the set"),
    "maple": (2, "train", "a long loop that narrows to 1.75 m"),
    "lagoon": (25, "test", "the shortest track: a wide, rounded loop"),
    "summit": (37, "test", "a clockwise loop of mixed corners, narrowing to 1.85 m"),
    "harbour": (28, "test", "the longest track: long sweeping bends"),
}

CLASSIC = {
    # name: (centre line, set, reverse (clockwise), description)
    "oval": (lambda: stadium(36, 14), "train", False, "a stadium oval: two straights, two constant-radius turns"),
    "kidney": (lambda: polar(lambda p: 22 * (1 - 0.38 * np.exp(-((p - math.pi / 2) / 0.55) ** 2)) * (1 + 0.15 * np.cos(p))),
               "train", True, "a kidney bean: one side bends inwards"),
    "hairpin": (hairpin, "train", False, "a long loop folded into a deep hairpin bay"),
    "snake": (snake, "train", True, "a run of S-bends on one straight"),
    "triangle": (lambda: polar(lambda p: 24 * (1 + 0.16 * np.cos(3 * p))), "train", False,
                 "a rounded triangle: three long sweeping corners"),
    "lshape": (lshape, "train", True, "an L-shaped circuit with right-angle corners"),
    "chicanes": (chicanes, "train", False, "a stadium with a chicane on each straight"),
    "clover": (lambda: polar(lambda p: 24 * (1 + 0.28 * np.cos(3 * p + 0.4))), "test", True,
               "three lobes: alternating bends in both directions"),
    "esses": (esses, "test", False, "a wide loop whose far side wanders left and right"),
    "monza": (monza, "test", True, "long straights, tight corners and a sharp chicane"),
}


def _report(track, which: str) -> None:
    s = track.summary()
    print(f"{track.name:10s} {which:13s} length {s['length_m']:6.1f} m  width {s['width_min_m']:.2f}-"
          f"{s['width_mean_m']:.2f} m  cones {track.cone_count:4d}  min radius {s['min_turn_radius_m']:5.2f} m  "
          f"{s['direction']}")


def build() -> dict[str, list[str]]:
    sets: dict[str, list[str]] = {"train": [], "test": [], "classic-train": [], "classic-test": []}
    paper_rules = world_track_rules("paper")
    for name, (seed, which, description) in PAPER.items():
        track = generate_track(seed, PAPER_KIND, name=name, rules=paper_rules)
        track.description = description
        track.metadata = {"set": which, "world": "paper", "built_by": "tracks/build_shipped.py",
                          **track.metadata}
        validate_track(track, paper_rules)
        save_track_json(track, HERE / f"{name}.json")
        sets[which].append(name)
        _report(track, which)
    classic_rules = world_track_rules("classic")
    for name, (make, which, reverse, description) in CLASSIC.items():
        centre = np.asarray(make(), dtype=float)
        if reverse:
            centre = centre[::-1].copy()
        track = track_from_centre_line(name, centre, width=2.5, spacing=1.6, description=description)
        track.metadata = {"set": f"classic-{which}", "world": "classic", "built_by": "tracks/build_shipped.py"}
        validate_track(track, classic_rules)
        save_track_json(track, HERE / f"{name}.json")
        sets[f"classic-{which}"].append(name)
        _report(track, f"classic-{which}")
    (HERE / "sets.json").write_text(json.dumps(sets, indent=1) + "\n", encoding="utf-8")
    return sets


if __name__ == "__main__":
    build()
