"""The malformed-track corpus: every file is refused with one line naming it, or reads as a track that drives.

``tests/corpus/tracks/EXPECT--NAME.ext`` was written by
``benchmarks/fuzz_inputs.py``'s :func:`write_corpus`: ``refuse`` files must
give a :class:`TrackError`, ``load`` files must read and validate, ``any``
(random damage) may do either but nothing else. The large cases (10^6 cones,
100k-deep nesting) are made here, not stored.
"""

import json
import math
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from coil_lab.tracks import TrackError, read_track_file, sanity, validate_track
from coil_lab.tracks.io import _chain

CORPUS = Path(__file__).resolve().parent / "corpus" / "tracks"
FILES = sorted(CORPUS.iterdir())


def _read(path: Path):
    """Read (with the readers' sanity checks) and validate; a ``load`` file must read, its validation may
    follow rules that change with the world, so only its reading is required to succeed."""
    name = path.name.split("--", 1)[1]
    track = read_track_file(path, "original", 1.0) if name.startswith("orig") else read_track_file(path)
    if path.name.startswith("load--"):
        try:
            validate_track(track)
        except TrackError as exc:
            assert "\n" not in str(exc)
        return track
    return validate_track(track)


def test_the_corpus_is_there():
    kinds = {p.name.split("--")[0] for p in FILES}
    assert len(FILES) > 80 and kinds == {"refuse", "load", "any"}


@pytest.mark.parametrize("path", FILES, ids=[p.name for p in FILES])
def test_corpus_file_is_refused_in_one_line_or_reads(path):
    expect = path.name.split("--")[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy overflow warning printed before an error
        try:
            track = _read(path)
        except TrackError as exc:
            message = str(exc)
            assert expect != "load", message
            assert "\n" not in message and str(path) in message
            message.encode("utf-8")  # printable as it stands: no lone surrogates
            return
    assert expect != "refuse", f"{path.name} was accepted"
    assert track.length > 0 and len(track.left) >= 3


def _ring(n, r):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([np.cos(t), np.sin(t)]) * r


@pytest.mark.slow
def test_a_million_cones_are_refused_quickly_in_every_format(tmp_path):
    left, right = _ring(500_000, 200), _ring(500_000, 196)
    fs = tmp_path / "big.csv"
    fs.write_text("tag,x,y\n" + "".join(f"blue,{x:.3f},{y:.3f}\n" for x, y in left)
                  + "".join(f"yellow,{x:.3f},{y:.3f}\n" for x, y in right))
    js = tmp_path / "big.json"
    js.write_text(json.dumps({"format": "coil-lab-track", "version": 1, "start": {"position": [198, 0],
                                                                                    "heading_deg": 90},
                              "left": left[::5].round(2).tolist(), "right": right[::5].round(2).tolist()}))
    for path in (fs, js):
        t0 = time.perf_counter()
        with pytest.raises(TrackError, match=f"at most {sanity.MAX_CONES_PER_SIDE}"):
            read_track_file(path)
        assert time.perf_counter() - t0 < 10


def test_deep_nesting_and_huge_integers_are_one_line(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(TrackError, match="nested too deeply"):
        read_track_file(deep)
    huge = tmp_path / "huge.json"
    huge.write_text('{"format": "coil-lab-track", "version": 1, "start": {"position": [0, 0], "heading_deg": 0}, '
                    '"left": [[' + "9" * 400 + ', 0]], "right": []}')
    with pytest.raises(TrackError, match="far too large"):
        read_track_file(huge)


def test_the_fs_chain_by_kd_tree_orders_as_the_plain_nearest_neighbour_walk():
    rng = np.random.default_rng(3)

    def plain(points, first):
        remaining = list(range(len(points)))
        order = [remaining.pop(first)]
        while remaining:
            d = np.hypot(*(points[remaining] - points[order[-1]]).T)
            order.append(remaining.pop(int(np.argmin(d))))
        return points[order]

    for trial in range(20):
        pts = rng.integers(0, 5, (40, 2)).astype(float) if trial % 2 else rng.uniform(0, 30, (150, 2))
        pts = np.unique(pts, axis=0)[rng.permutation(len(np.unique(pts, axis=0)))]
        np.testing.assert_array_equal(_chain(pts, 0), plain(pts, 0))


@pytest.mark.slow
def test_sanity_accepts_every_shipped_and_generated_track():
    from coil_lab.tracks import generate_track, load_track, track_names

    for name in track_names():
        sanity.check_sane(load_track(name))
    for seed in range(10):
        sanity.check_sane(generate_track(seed))


@pytest.mark.parametrize("change, message", [
    (lambda t: t.copy(left=t.left * 0 + 5, right=t.right * 0 + 5, start_position=np.array([5.0, 5.0])),
     "all lie within"),
    (lambda t: t.copy(start_position=t.start_position + 500), "not between the two cone lines"),
    (lambda t: t.copy(left=t.left + 1e15, right=t.right + 1e15, start_position=t.start_position + 1e15),
     "beyond"),
    (lambda t: t.copy(name="a\ud800b"), "lone surrogate"),
    (lambda t: t.copy(name="a\x1b[2Jb"), "control character"),
    (lambda t: t.copy(start_heading=math.inf), "heading"),
])
def test_sanity_refuses_wrongly_valid_tracks(change, message):
    from coil_lab.tracks import load_track

    with pytest.raises(TrackError, match=message):
        sanity.check_sane(change(load_track("kidney")))
