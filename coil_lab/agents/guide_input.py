"""Guide ablation at test time: what a COIL model's guide inputs hold, replaced (``eval --guide-input``).

A COIL network reads each guide's suggestion / the steering limit as extra
inputs. To ask "does it use the guide?" the evaluation replaces exactly those
inputs, and nothing else (the boundary samples, the car, the track are as
they were), by one of:

* ``real`` — the guide's own suggestion (no change);
* ``zero`` — 0 (straight ahead), every step;
* ``flip`` — the suggestion with its sign flipped (left becomes right);
* ``noise:SIGMA`` — the suggestion plus Gaussian noise of SIGMA degrees, fresh each step;
* ``random`` — a uniform random angle within the steering limit, fresh each step;
* ``offset:DEG`` — the suggestion plus DEG degrees.

The result is clipped to the steering limit, as the real input is. The
random ones draw from a generator seeded per trial
(``derive_seed(trial_seed, "guide-input")``), so a run is reproducible.
"""

from __future__ import annotations

import math

import numpy as np

KINDS = ("real", "zero", "flip", "noise", "random", "offset")
SYNTAX = "real, zero, flip, noise:SIGMA, random or offset:DEG"


class GuideInput:
    """One replacement of the guide inputs: ``transform(normalised inputs)`` → what the network is given."""

    def __init__(self, kind: str, value: float = 0.0) -> None:
        self.kind = kind
        self.value = float(value)
        self._rng = np.random.default_rng(0)

    @property
    def spec(self) -> str:
        return f"{self.kind}:{self.value:g}" if self.kind in ("noise", "offset") else self.kind

    @property
    def words(self) -> str:
        """What it does, in words (the table's first column)."""
        return {"real": "the real suggestion", "zero": "zero (straight ahead)", "flip": "sign flipped",
                "noise": f"noise, σ = {self.value:g}°", "random": "uniform random",
                "offset": f"offset {self.value:+g}°"}[self.kind]

    def seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def __call__(self, normalised, max_steer_deg: float) -> np.ndarray:
        g = np.asarray(normalised, dtype=np.float64)
        if self.kind == "real":
            out = g
        elif self.kind == "zero":
            out = np.zeros_like(g)
        elif self.kind == "flip":
            out = -g
        elif self.kind == "noise":
            out = g + self._rng.normal(0.0, self.value, size=g.shape) / max_steer_deg
        elif self.kind == "random":
            out = self._rng.uniform(-1.0, 1.0, size=g.shape)
        else:  # offset
            out = g + self.value / max_steer_deg
        return np.clip(out, -1.0, 1.0).astype(np.float32)


def parse_guide_input(text: str) -> GuideInput:
    """``"noise:5"`` → a :class:`GuideInput`; a one-line ``ValueError`` naming the value otherwise."""
    raw = str(text).strip()
    kind, _, arg = raw.partition(":")
    kind = kind.strip().lower()
    if kind not in KINDS:
        raise ValueError(f"--guide-input {raw!r}: unknown; use {SYNTAX}")
    if kind in ("noise", "offset"):
        name = "SIGMA" if kind == "noise" else "DEG"
        try:
            value = float(arg)
        except ValueError:
            raise ValueError(f"--guide-input {raw!r}: {kind} needs a number of degrees, {kind}:{name}") from None
        if not math.isfinite(value) or (kind == "noise" and value <= 0) or abs(value) > 360:
            raise ValueError(f"--guide-input {raw!r}: {name} must be a finite number of degrees"
                             + (" > 0" if kind == "noise" else "") + " within ±360")
        return GuideInput(kind, value)
    if arg:
        raise ValueError(f"--guide-input {raw!r}: {kind} takes no value")
    return GuideInput(kind)


def parse_guide_inputs(text: str) -> list[GuideInput]:
    """A comma-separated list (``"real,zero,flip"``), each once, in the order given."""
    items = [t for t in str(text).split(",") if t.strip()]
    if not items:
        raise ValueError(f"--guide-input {text!r}: empty; use a comma-separated list of {SYNTAX}")
    out, seen = [], set()
    for t in items:
        g = parse_guide_input(t)
        if g.spec in seen:
            raise ValueError(f"--guide-input {text!r}: {g.spec} is named twice")
        seen.add(g.spec)
        out.append(g)
    return out
