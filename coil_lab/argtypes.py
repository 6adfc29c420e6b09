"""Argument types for argparse's ``type=``: a bad value becomes argparse's one-line usage error (exit code 2)
before anything runs.

In the lowest layer, so the command line (:mod:`coil_lab.cli.args` re-exports them) and the app's own
watch/drive/compare parser (:mod:`coil_lab.app.options`) share them.
"""

from __future__ import annotations

import argparse
import math

MAX_SEED = 2**32 - 1  # numpy's SeedSequence takes more, but gymnasium and SB3 seeds are 32-bit
MAX_COUNT = 10**12  # a count (steps, trials, laps, workers) beyond any run's; larger ones overflow a float


def _shown(text: str) -> str:
    text = str(text)
    return text if len(text) <= 30 else text[:27] + "..."


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:  # also a 5000-digit integer (Python's limit on converting text)
        raise argparse.ArgumentTypeError(f"{_shown(text)!r} is not an integer") from None


def _float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{_shown(text)!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{_shown(text)!r} is not a finite number")
    return value


def seed(text: str) -> int:
    """A seed: an integer 0 .. 2**32 - 1."""
    value = _int(text)
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"seed {_shown(text)} is not in 0..{MAX_SEED}")
    return value


def positive_int(text: str) -> int:
    value = _int(text)
    if not 1 <= value <= MAX_COUNT:
        raise argparse.ArgumentTypeError(f"{_shown(text)} must be at least 1 and at most 10^12")
    return value


def nonnegative_int(text: str) -> int:
    value = _int(text)
    if not 0 <= value <= MAX_COUNT:
        raise argparse.ArgumentTypeError(f"{_shown(text)} must be 0 or more and at most 10^12")
    return value


def positive_float(text: str) -> float:
    value = _float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text} must be above 0")
    return value


def fraction(text: str) -> float:
    """A number in [0, 1)."""
    value = _float(text)
    if not 0 <= value < 1:
        raise argparse.ArgumentTypeError(f"{text} must be at least 0 and below 1")
    return value


def track_spec(text: str) -> str:
    """A track spec that names at least one track (``,,,`` names none)."""
    if not [s for s in str(text).split(",") if s.strip()]:
        raise argparse.ArgumentTypeError(f"{text!r} names no track (a set: train, test, all; names or files, "
                                         "comma-separated)")
    return text
