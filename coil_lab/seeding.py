"""One way to turn a seed into more seeds: ``numpy.random.SeedSequence``.

Wherever COIL Lab needs a seed for a part of something seeded (trial ``k`` of
track ``i`` of an evaluation, guide ``i`` of an observation wrapper, the
driver of an episode, episode ``n`` of the app), it asks
:func:`derive_seed` with the parent seed and a few keys naming the part::

    derive_seed(seed, "trial", track_index, trial)
    derive_seed(reset_seed, "guide", i)

The keys are mixed by ``SeedSequence`` (strings through a fixed hash, so the
result is the same on every machine and Python), so children of one seed are
independent streams, and children of different keys never collide the way
``seed * 1009 + i`` recipes can (seed 0 guide 1009 = seed 1 guide 0).
``None`` stays ``None`` (unseeded) throughout.
"""

from __future__ import annotations

import hashlib

import numpy as np

__all__ = ["seed_sequence", "derive_seed", "make_rng"]


def _key(value) -> int:
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if isinstance(value, (int, np.integer)):
        if value < 0:
            raise ValueError(f"seeds and seed keys must be >= 0, got {value}")
        return int(value)
    if isinstance(value, str):
        return int.from_bytes(hashlib.blake2b(value.encode("utf-8"), digest_size=8).digest(), "little")
    raise TypeError(f"a seed key must be an int or a str, got {type(value).__name__}")


def seed_sequence(seed: int, *keys) -> np.random.SeedSequence:
    """The ``SeedSequence`` of ``seed`` and ``keys`` (ints >= 0 or strings)."""
    return np.random.SeedSequence([_key(seed), *(_key(k) for k in keys)])


def derive_seed(seed: int | None, *keys) -> int | None:
    """A seed in [0, 2**63) for the part of ``seed`` that ``keys`` name; ``None`` for ``None``."""
    if seed is None:
        return None
    state = seed_sequence(seed, *keys).generate_state(1, np.uint64)
    return int(state[0]) >> 1


def make_rng(seed: int | None, *keys) -> np.random.Generator:
    """A ``numpy.random.Generator`` for the part ``keys`` of ``seed`` (unseeded for ``None``)."""
    if seed is None:
        return np.random.default_rng()
    return np.random.default_rng(seed_sequence(seed, *keys))
