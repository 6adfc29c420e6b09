"""Write the synthetic track files of this folder (run from the repository root; deterministic).

    python tests/data/tracks/make_synthetic.py

Each has one property that real files have and that the importer must handle
(see README.md here):

* ``orig-thin-corner.csv``: an original-simulator CSV (its units, y down, the
  car starting at (7, 10) facing +x) whose inside boundary is thinned at two
  corners to cones 3.3 m apart, so the sensor sees only one cone of that side
  there; the centre guide laps it.
* ``fs-closing-repeat.csv``: a Formula Student ``tag,x,y`` file, cones in
  driving order, each side closed by repeating its first cone as its last.
* ``fs-hairpin-file-order.csv``: a Formula Student file whose cones, in the
  file's order, form a clean loop with a narrow hairpin; a nearest-neighbour
  walk jumps across the hairpin's two legs (its inside cones are 4.5 m apart
  along the boundary and less than that across it), so the file's order must
  be kept.
* ``orig-synth-kite.csv``, ``orig-synth-peanut.csv``, ``orig-synth-long.csv``,
  ``orig-synth-chicane.csv``: original-simulator CSVs of loops of the paper's
  proportions (``PAPER_LOOPS``), two clockwise, two counter-clockwise: with the
  six ``orig-*`` files, the 10 paper-format tracks of the observation digests.

It also writes four tracks no car can start on into ``tests/corpus/tracks/``
(each must be refused in one line, ``tests/test_fuzz_tracks.py``): lagoon with
its start 0.15 m from the left boundary, with its start heading turned 70° and
85°, and with both boundaries traced three times.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from coil_lab.tracks import geometry as geo
from coil_lab.tracks import load_track, save_track_json, track_from_centre_line

HERE = Path(__file__).resolve().parent
CORPUS = HERE.parents[1] / "corpus" / "tracks"


def _fs_rows(track, markers_half: float) -> list[str]:
    h = np.array([math.cos(track.start_heading), math.sin(track.start_heading)])
    n = np.array([-h[1], h[0]])
    rows = ["tag,x,y"]
    rows += [f"blue,{x:.4f},{y:.4f}" for x, y in track.left]
    rows += [f"yellow,{x:.4f},{y:.4f}" for x, y in track.right]
    for p in (track.start_position + n * markers_half, track.start_position - n * markers_half):
        rows.append(f"big_orange,{p[0]:.4f},{p[1]:.4f}")
    return rows


def thin_corner() -> list[str]:
    # the original's frame, flipped to y up: start at (7, -10) facing +x, a loop of about 100 units
    pts = [(7, -10), (20, -10), (28, -13), (30, -20), (26, -26), (17, -24), (10, -28), (2, -27), (-3, -20),
           (-2, -13)]
    t = track_from_centre_line("thin", np.array(pts, float), width=2.4, spacing=1.65)
    out = {}
    for side in ("left", "right"):
        cones = getattr(t, side)
        # the inside of a corner is the side nearer the centre line's centre of curvature: thin the side with
        # fewer cones (the inside of most corners) at two corners, to every second cone
        out[side] = cones
    inner = "left" if len(t.left) < len(t.right) else "right"
    cones = out[inner]
    curv = np.abs(_curvature(cones))
    keep = np.ones(len(cones), dtype=bool)
    for k in np.argsort(-curv)[:2]:
        for j in range(k - 3, k + 4):
            if (j - k) % 2:
                keep[j % len(cones)] = False
    out[inner] = cones[keep]
    rows = [",Cone_Type,Cone_X,Cone_Y"]
    i = 0
    for kind, side in (("LEFT", "left"), ("RIGHT", "right")):
        for x, y in out[side]:
            rows.append(f"{i},{kind},{x:.5f},{-y:.5f}")
            i += 1
    return rows


# More tracks in the original simulator's own format, for the observation digests (tests/observation_digests.py):
# loops of the paper's proportions (65-140 units, 2.2-2.8 wide, cones 1.65 apart, corner radii of 3 and more), each
# starting at the original's (7, 10) facing +x; two turn clockwise and two counter-clockwise, so the inside of the
# loop is the left side on two and the right side on two, as among the original's own files.
PAPER_LOOPS = {  # name: (centre line in the original's frame flipped to y up, from the start; width)
    "orig-synth-kite.csv": ([(7, -10), (20, -10), (32, -8), (38, 0), (34, 10), (22, 14), (10, 12), (0, 6), (-4, -2),
                             (-1, -8)], 2.4),
    "orig-synth-peanut.csv": ([(7, -10), (18, -10), (28, -13), (34, -20), (32, -28), (24, -32), (16, -28), (8, -30),
                               (0, -34), (-7, -28), (-8, -18), (-3, -12)], 2.6),
    "orig-synth-long.csv": ([(7, -10), (25, -10), (40, -9), (47, -3), (45, 5), (35, 8), (25, 5), (15, 8), (5, 8),
                             (-3, 4), (-5, -4), (0, -9)], 2.2),
    "orig-synth-chicane.csv": ([(7, -10), (16, -10), (24, -12), (30, -10), (36, -13), (40, -20), (36, -27),
                                (26, -28), (16, -24), (6, -28), (-2, -25), (-5, -17), (-1, -11)], 2.8),
}


def paper_loop(name: str) -> list[str]:
    pts, width = PAPER_LOOPS[name]
    t = track_from_centre_line("paper", np.array(pts, float), width=width, spacing=1.65)
    rows = [",Cone_Type,Cone_X,Cone_Y"]
    i = 0
    for kind, cones in (("LEFT", t.left), ("RIGHT", t.right)):
        for x, y in cones:
            rows.append(f"{i},{kind},{x:.5f},{-y:.5f}")
            i += 1
    return rows


def _curvature(points: np.ndarray) -> np.ndarray:
    prev, nxt = np.roll(points, 1, axis=0), np.roll(points, -1, axis=0)
    a, b = points - prev, nxt - points
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return 2 * cross / np.maximum(np.hypot(*a.T) * np.hypot(*b.T) * np.hypot(*(nxt - prev).T), 1e-12)


def closing_repeat() -> list[str]:
    pts = [(0, 0), (25, 0), (45, 5), (55, 20), (50, 35), (35, 38), (25, 30), (15, 36), (0, 40), (-15, 32),
           (-20, 15), (-12, 4)]
    t = track_from_centre_line("fs", np.array(pts, float), width=3.2, spacing=4.5)
    t = t.copy(left=np.vstack([t.left, t.left[:1]]), right=np.vstack([t.right, t.right[:1]]))
    return _fs_rows(t, 2.1)


def hairpin_file_order() -> list[str]:
    pts = [(0, 0), (20, 0), (40, 0), (48, 6), (40, 12), (20, 12), (15.6, 14), (15.6, 26), (11.8, 33), (8.0, 26),
           (8.0, 14), (0, 12), (-8, 6)]
    t = track_from_centre_line("hairpin", np.array(pts, float), width=3.2, spacing=4.5)
    # start the file's lists part way round, as a drawing tool that starts anywhere would
    t = t.copy(left=np.roll(t.left, -7, axis=0), right=np.roll(t.right, -9, axis=0))
    return _fs_rows(t, 2.1)


def unstartable() -> dict:
    t = load_track("lagoon")
    h = np.array([math.cos(t.start_heading), math.sin(t.start_heading)])
    gap = float(geo.distance_to_closed_polyline(t.start_position[None], t.left)[0])
    near = t.start_position + np.array([-h[1], h[0]]) * (gap - 0.15)
    return {
        "refuse--json-start-0.15m-from-boundary.json": t.copy(start_position=near),
        "refuse--json-start-heading-70deg.json": t.copy(start_heading=t.start_heading + math.radians(70)),
        "refuse--json-start-heading-85deg.json": t.copy(start_heading=t.start_heading + math.radians(85)),
        "refuse--json-boundary-traced-3-times.json": t.copy(left=np.vstack([t.left] * 3),
                                                            right=np.vstack([t.right] * 3)),
    }


def main() -> None:
    for name, rows in (("orig-thin-corner.csv", thin_corner()), ("fs-closing-repeat.csv", closing_repeat()),
                       ("fs-hairpin-file-order.csv", hairpin_file_order()),
                       *((name, paper_loop(name)) for name in PAPER_LOOPS)):
        (HERE / name).write_text("\n".join(rows) + "\n", encoding="utf-8")
        print(f"wrote {name}: {len(rows) - 1} rows")
    for name, track in unstartable().items():
        track.name, track.metadata = name.split("--")[1].rsplit(".", 1)[0], {}
        save_track_json(track, CORPUS / name)
        print(f"wrote {CORPUS.name}/{name}")


if __name__ == "__main__":
    main()
