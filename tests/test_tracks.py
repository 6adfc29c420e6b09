import json
import math
import re

import numpy as np
import pytest

from coil_lab.tracks import (
    TrackError,
    check_track,
    export_fs_csv,
    generate_track,
    import_fs_csv,
    import_original_csv,
    load_track,
    load_track_json,
    save_track_json,
    track_from_centre_line,
    track_names,
    track_sets,
    validate_track,
)
from coil_lab.tracks.io import track_to_dict


@pytest.mark.slow
def test_ten_shipped_paper_tracks_seven_train_three_test_of_the_originals_kind():
    sets = track_sets()
    assert len(sets["train"]) == 7 and len(sets["test"]) == 3
    assert not set(sets["train"]) & set(sets["test"])
    for name in sets["train"] + sets["test"]:
        track = load_track(name)
        assert check_track(track) == [], name
        s = track.summary()
        assert 65 <= s["length_m"] <= 140, name  # the original's tracks: 65-140 long
        assert 2.05 < s["width_mean_m"] < 2.85, name  # mean width 2.1-2.8
        assert 1.5 < s["width_min_m"] < s["width_mean_m"] - 0.1, name  # the width varies, down to 1.55-2.2
        assert 1.5 < s["cone_spacing_mean_m"] < 1.9, name  # cones about 1.65 apart
        assert s["min_turn_radius_m"] < 3.4 or name == "lagoon", name  # tight corners
    test_lengths = [load_track(n).length for n in sets["test"]]
    assert 90 < np.mean(test_lengths) < 110  # the original's test tracks average about 100


def test_classic_tracks_are_kept_as_their_own_sets():
    sets = track_sets()
    assert len(sets["classic-train"]) == 7 and len(sets["classic-test"]) == 3
    assert "oval" in sets["classic-train"] and "monza" in sets["classic-test"]
    from coil_lab.tracks import resolve_tracks

    assert [t.name for t in resolve_tracks("all")] == sets["train"] + sets["test"]
    assert [t.name for t in resolve_tracks("classic")] == sets["classic-train"] + sets["classic-test"]


def test_shipped_tracks_have_different_shapes_and_both_directions():
    tracks = [load_track(n) for n in track_names()[:10]]
    lengths = sorted(round(t.length) for t in tracks)
    assert len(set(lengths)) >= 8
    assert {t.direction for t in tracks} == {"clockwise", "counter-clockwise"}


def _square_track(**kw):
    pts = [(-20, -20), (0, -22), (20, -20), (22, 0), (20, 20), (0, 22), (-20, 20), (-22, 0)]
    return track_from_centre_line("square", np.array(pts, float), **kw)


def _write(tmp_path, data, name="t.json"):
    p = tmp_path / name
    p.write_text(json.dumps(data))
    return p


def test_json_round_trip(tmp_path):
    t = load_track("kidney")
    save_track_json(t, tmp_path / "k.json")
    back = load_track_json(tmp_path / "k.json")
    assert np.allclose(back.left, t.left, atol=1e-6) and np.allclose(back.right, t.right, atol=1e-6)
    assert back.start_heading == pytest.approx(t.start_heading, abs=1e-7)
    assert track_to_dict(back) == track_to_dict(load_track_json(tmp_path / "k.json"))


def test_fs_round_trip(tmp_path):
    t = load_track("monza")
    export_fs_csv(t, tmp_path / "m.csv")
    text = (tmp_path / "m.csv").read_text().splitlines()
    assert text[0] == "tag,x,y"
    assert sum(line.startswith("big_orange") for line in text) == 2
    back = import_fs_csv(tmp_path / "m.csv")
    assert np.allclose(back.left, t.left, atol=1e-5)
    assert np.allclose(back.right, t.right, atol=1e-5)
    assert np.allclose(back.start_position, t.start_position, atol=1e-5)
    assert math.isclose(back.start_heading, t.start_heading, abs_tol=1e-5)
    assert check_track(back) == []


def test_fs_import_orders_shuffled_cones_and_keeps_blue_on_the_left(tmp_path):
    t = load_track("oval")
    export_fs_csv(t, tmp_path / "o.csv")
    lines = (tmp_path / "o.csv").read_text().splitlines()
    rng = np.random.default_rng(3)
    body = lines[1:]
    rng.shuffle(body)
    (tmp_path / "s.csv").write_text("\n".join([lines[0]] + body) + "\n")
    back = import_fs_csv(tmp_path / "s.csv")
    assert check_track(back) == []
    assert math.isclose(back.length, t.length, rel_tol=1e-3)
    assert {tuple(p) for p in np.round(back.left, 4)} == {tuple(p) for p in np.round(t.left, 4)}


def test_original_csv_import_scales_and_flips_y(tmp_path):
    t = _square_track()
    # Write it as the original simulator would: its units (scale 0.5 m/unit), y down, start at (7, 10).
    scale = 0.5
    shift = np.array([7.0, -10.0]) * scale - t.start_position
    rows = [",Cone_Type,Cone_X,Cone_Y"]
    k = 0
    for side, pts in (("LEFT", t.left), ("RIGHT", t.right)):
        for x, y in pts + shift:
            rows.append(f"{k},{side},{x / scale:.6f},{-y / scale:.6f}")
            k += 1
    (tmp_path / "orig.csv").write_text("\n".join(rows) + "\n")
    back = import_original_csv(tmp_path / "orig.csv", scale=scale)
    assert np.allclose(back.left, t.left + shift, atol=1e-5)
    assert np.allclose(back.start_position, (3.5, -5.0))
    assert back.start_heading == 0.0


@pytest.mark.parametrize("row,expected", [
    ("0,MIDDLE,1,2", "unknown Cone_Type 'MIDDLE'"),
    ("0,LEFT,abc,2", "row 2 Cone_X: 'abc' is not a number"),
])
def test_original_csv_errors_name_the_row(tmp_path, row, expected):
    p = tmp_path / "bad.csv"
    p.write_text(",Cone_Type,Cone_X,Cone_Y\n" + row + "\n")
    with pytest.raises(TrackError) as err:
        import_original_csv(p, scale=1.0)
    assert expected in str(err.value) and str(p) in str(err.value)


def test_fs_errors_unknown_tag_and_non_numeric(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("tag,x,y\nblue,1,2\npurple,3,4\n")
    with pytest.raises(TrackError, match=r"row 3: unknown tag 'purple'"):
        import_fs_csv(p)
    p.write_text("tag,x,y\nblue,1,2\nyellow,3,four\n")
    with pytest.raises(TrackError, match=r"row 3 y: 'four' is not a number"):
        import_fs_csv(p)


def test_json_errors_name_file_and_field(tmp_path):
    good = track_to_dict(load_track("oval"))
    bad = dict(good, version=2)
    with pytest.raises(TrackError, match=r"t.json: version: file version 2 is not supported"):
        load_track_json(_write(tmp_path, bad))
    bad = dict(good)
    bad["left"] = [list(p) for p in good["left"]]
    bad["left"][5] = ["x", 1]
    with pytest.raises(TrackError, match=r"left cone 5 x: 'x' is not a number"):
        load_track_json(_write(tmp_path, bad))
    (tmp_path / "broken.json").write_text("{ not json")
    with pytest.raises(TrackError, match=r"broken.json: line 1 column 3: not valid JSON"):
        load_track_json(tmp_path / "broken.json")


def _codes(track):
    return {p.code for p in check_track(track)}


def test_validation_too_few_cones():
    t = _square_track()
    bad = t.copy(left=t.left[:4])
    problems = check_track(bad)
    assert problems[0].code == "too_few_cones" and "left side has 4 cones" in problems[0].message


def test_validation_side_does_not_close():
    t = _square_track()
    bad = t.copy(right=t.right[: len(t.right) - 8])
    assert "not_closed" in _codes(bad)
    msg = [p for p in check_track(bad) if p.code == "not_closed"][0].message
    assert "right side does not close" in msg


def test_validation_too_sparse():
    t = _square_track()
    bad = t.copy(left=np.delete(t.left, [10, 11], axis=0))
    problems = [p for p in check_track(bad) if p.code == "too_sparse"]
    assert problems and "left cones 9 and 10" in problems[0].message


def test_validation_crossing_boundaries():
    t = _square_track()
    left = t.left.copy()
    left[10] = t.right[10] + (t.right[10] - t.left[10])  # pull one left cone across the right boundary
    assert "crossing" in _codes(t.copy(left=left))


def test_validation_narrower_than_car():
    t = _square_track(width=0.7)
    problems = [p for p in check_track(t) if p.code == "too_narrow"]
    assert problems and "too narrow for the car" in problems[0].message and "0.80 m" in problems[0].message
    # the classic world's 1 m wide car needs more: the rule follows the car
    from coil_lab.env.track_rules import world_track_rules

    classic = world_track_rules("classic")
    assert check_track(_square_track(width=1.2)) == []
    assert "too_narrow" in {p.code for p in check_track(_square_track(width=1.2), classic)}


def test_validation_corner_too_tight_for_the_cars_turning_circle():
    from coil_lab.env.track_rules import world_track_rules

    # a square loop with one corner pulled into a 1 m radius kink
    pts = [(-15, -15), (0, -15), (15, -15), (15, 0), (15, 15), (0, 15), (-15, 15), (-15, 0)]
    round_ = track_from_centre_line("round", np.array(pts, float), width=1.6, spacing=0.8)
    assert check_track(round_) == []
    kink = [(-15, -15), (0, -15), (15, -15), (15, 0), (15, 15), (1.5, 15), (0.0, 13.5), (-1.5, 15), (-15, 15),
            (-15, 0)]
    tight = track_from_centre_line("kink", np.array(kink, float), width=1.6, spacing=0.8)
    problems = check_track(tight)
    assert problems[0].code == "too_tight"
    assert "tightest circle has a radius of 2.03 m" in problems[0].message
    # the classic car (rear axle, L = 1.4: a 0.25 m circle) takes it
    classic = world_track_rules("classic")
    assert "too_tight" not in {p.code for p in check_track(tight, classic)}


def test_validation_needs_two_cones_of_each_side_in_view_everywhere():
    t = _square_track(spacing=1.6)
    assert check_track(t) == []
    # thin the left side to every third cone on one stretch: gaps the sensor cannot bridge
    keep = [i for i in range(len(t.left)) if not (20 <= i <= 34) or i % 5 == 0]
    sparse = t.copy(left=t.left[keep])
    codes = [p.code for p in check_track(sparse)]
    assert "too_sparse" in codes or "unseen" in codes


def test_validation_is_fast_up_to_the_cone_limit_and_refuses_beyond_it():
    import time

    from coil_lab.tracks.sanity import MAX_CONES_PER_SIDE

    pts = [(-20, -20), (0, -22), (20, -20), (22, 0), (20, 20), (0, 22), (-20, 20), (-22, 0)]
    big = track_from_centre_line("big", np.array(pts, float) * 9, width=2.4, spacing=0.75)
    assert 1500 < len(big.left) <= MAX_CONES_PER_SIDE
    start = time.process_time()
    assert check_track(big) == []
    assert time.process_time() - start < 10  # all-pairs distances took minutes and gigabytes at 10k cones
    huge = track_from_centre_line("huge", np.array(pts, float) * 30, width=2.4, spacing=0.75)
    problems = check_track(huge)
    assert [p.code for p in problems] == ["not_sane"] and str(MAX_CONES_PER_SIDE) in problems[0].message


def test_validation_wrong_side_and_error_names_file(tmp_path):
    t = load_track("oval")
    swapped = t.copy(left=t.right, right=t.left, source=str(tmp_path / "x.json"))
    assert "wrong_side" in _codes(swapped)
    with pytest.raises(TrackError, match=r"x.json: (left|right) cone \d+"):
        validate_track(swapped)


@pytest.mark.slow
def test_generator_is_seeded_and_valid_and_of_the_papers_kind():
    a, b, c = generate_track(11), generate_track(11), generate_track(12)
    assert np.array_equal(a.left, b.left)
    assert not (len(a.left) == len(c.left) and np.allclose(a.left, c.left))
    tracks = [generate_track(s) for s in range(12)]
    for t in tracks:
        assert check_track(t) == []
        s = t.summary()
        assert 65 <= s["length_m"] <= 140 and 1.5 <= s["width_min_m"] and s["width_mean_m"] <= 2.85
    features = " ".join(t.description for t in tracks + [generate_track(s) for s in (30, 34)])
    for word in ("hairpin", "chicane", "clockwise", "counter-clockwise"):
        assert word in features
    with pytest.raises(ValueError, match="seed"):
        generate_track(-1)


def test_atomic_write_gives_the_permissions_open_would(tmp_path):
    import os

    from coil_lab.fileio import atomic_write_text

    atomic_write_text(tmp_path / "a.txt", "x")
    with open(tmp_path / "b.txt", "w") as fh:
        fh.write("x")
    assert os.stat(tmp_path / "a.txt").st_mode == os.stat(tmp_path / "b.txt").st_mode


def _original_csv(path):
    """A track in the original simulator's CSV: its units, y down, the car starting at (7, 10) facing +x."""
    pts = [(7, -10), (20, -10), (30, -14), (32, -24), (24, -32), (10, -33), (-2, -28), (-4, -17)]
    t = track_from_centre_line("orig", np.array(pts, float), width=2.3, spacing=1.65)
    rows = [",Cone_Type,Cone_X,Cone_Y"]
    for i, (kind, (x, y)) in enumerate([("LEFT", p) for p in t.left] + [("RIGHT", p) for p in t.right]):
        rows.append(f"{i},{kind},{x},{-y}")
    path.write_text("\n".join(rows) + "\n")
    return t


@pytest.mark.slow
def test_original_csv_imports_without_flags_in_the_originals_units(tmp_path):
    import subprocess
    import sys

    made = _original_csv(tmp_path / "MAP_x.csv")
    out = tmp_path / "x.json"
    run = subprocess.run([sys.executable, "main.py", "tracks", "import", str(tmp_path / "MAP_x.csv"), "-o", str(out)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    track = load_track_json(out)
    np.testing.assert_allclose(track.left, made.left, atol=1e-6)  # scale 1: the original's units are metres
    assert tuple(track.start_position) == (7.0, -10.0) and track.start_heading == 0.0
    from coil_lab.tracks import read_track_file

    assert np.allclose(read_track_file(tmp_path / "MAP_x.csv").left, made.left)


def _fs_csv(path, spacing=4.5, width=3.2):
    """A Formula Student file as the common drawing tools write it: cones 4-5 m apart, 3 m+ wide, any order."""
    pts = [(0, 0), (25, 0), (45, 5), (55, 20), (50, 35), (35, 38), (25, 30), (15, 36), (0, 40), (-15, 32), (-20, 15),
           (-12, 4)]
    t = track_from_centre_line("fs", np.array(pts, float), width=width, spacing=spacing)
    h = np.array([math.cos(t.start_heading), math.sin(t.start_heading)])
    n = np.array([-h[1], h[0]])
    cones = [("blue", p) for p in t.left] + [("yellow", p) for p in t.right]
    cones += [("big_orange", t.start_position + n * 2.1), ("big_orange", t.start_position - n * 2.1)]
    rows = ["tag,x,y"] + [f"{tag},{p[0]:.3f},{p[1]:.3f}" for tag, p in
                          (cones[i] for i in np.random.default_rng(3).permutation(len(cones)))]
    path.write_text("\n".join(rows) + "\n")
    return t


@pytest.mark.slow
def test_formula_student_file_imports_without_flags_densified_and_drives(tmp_path):
    import subprocess
    import sys

    from coil_lab.guides import make_guide
    from tests.helpers import make_env, run_episode

    made = _fs_csv(tmp_path / "fs.csv")
    assert made.cone_spacing().mean() > 4.0
    out = tmp_path / "fs.json"
    run = subprocess.run([sys.executable, "main.py", "tracks", "import", str(tmp_path / "fs.csv"), "-o", str(out)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    track = load_track_json(out)
    assert track.cone_spacing().max() <= 1.65 + 1e-6
    assert track.metadata["densified"]["original_left"] == len(made.left)
    # every cone of the file is kept
    for p in made.left:
        assert np.hypot(*(track.left - p).T).min() < 1e-3
    env = make_env(tracks=[track], laps=1)
    _, _, info, _ = run_episode(env, make_guide("centre"))
    assert info["is_success"]
    # without densifying, the sparse file is refused in one line that says why
    run = subprocess.run([sys.executable, "main.py", "tracks", "import", str(tmp_path / "fs.csv"), "--densify", "0",
                          "-o", str(tmp_path / "raw.json")], capture_output=True, text=True)
    assert run.returncode != 0 and "cones too far apart" in run.stderr and len(run.stderr.strip().splitlines()) == 1


# ---------------------------------------------------------------------------- real files and their properties
DATA = __import__("pathlib").Path(__file__).resolve().parent / "data" / "tracks"
REAL_FILES = sorted(p.name for p in DATA.glob("*.csv"))


def _cli(*argv):
    """``python main.py ARGV`` in this process: (exit code, stdout, stderr)."""
    import contextlib
    import io

    from coil_lab.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(list(argv))
        except SystemExit as exc:  # argparse
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("name", REAL_FILES)
def test_every_real_and_synthetic_file_is_valid_with_no_flags(name):
    from coil_lab.tracks import read_track_file

    track = read_track_file(DATA / name)
    assert check_track(track) == [], name


def test_the_data_folder_holds_original_and_fs_files_with_a_readme():
    assert {"orig-MAP_3.csv", "orig-MAP_test3.csv", "eufs-small_track.csv", "fsds-track_droneport.csv",
            "orig-thin-corner.csv", "fs-closing-repeat.csv", "fs-hairpin-file-order.csv"} <= set(REAL_FILES)
    assert set(GUIDE_CANNOT) <= set(REAL_FILES)
    readme = (DATA / "README.md").read_text(encoding="utf-8")
    for name in REAL_FILES:
        assert name in readme, name  # each file says where it came from


# Files that import (and a car can drive: validation's corner rule) but the centre guide does not lap: it follows
# the centre line, and these turn tighter than the paper car's 2.03 m circle there for longer than its lookahead.
GUIDE_CANNOT = {
    "eufs-hairpins_long.csv": "3 m wide hairpins round a 0.3 m inside apex: the centre line turns with a 1.4-1.8 m "
                              "radius for 2.5-3.5 m; a wider line fits the car, the centre guide leaves the track at "
                              "the first one",
}


@pytest.mark.slow
@pytest.mark.parametrize("name", REAL_FILES)
def test_every_real_and_synthetic_file_imports_with_no_flags_and_the_centre_guide_laps_it_or_was_warned(tmp_path,
                                                                                                        name):
    """Each file imports with no flags (warnings only); the centre guide laps it, or the import warned, naming the
    stretch, that the centre line turns tighter than the car can — and the guide leaves the track there."""
    from coil_lab.agents.rollout import rollout
    from coil_lab.env import ConeTrackEnv
    from coil_lab.guides import make_guide

    out = tmp_path / "t.json"
    rc, stdout, stderr = _cli("tracks", "import", str(DATA / name), "-o", str(out))
    assert rc == 0, stderr
    assert all(line.startswith("warning: ") for line in stderr.splitlines()), stderr
    stretches = [tuple(float(v) for v in m) for m in
                 re.findall(r"tighter than the car along its centre line from ([\d.]+) to ([\d.]+) m", stderr)]
    track = load_track_json(out)
    ep = rollout(ConeTrackEnv(tracks=[track], laps=3), make_guide("centre"), seed=0)
    if name not in GUIDE_CANNOT:
        assert not stretches, stderr
        assert ep.info["laps"] == 3 and not ep.info["crash"], (name, ep.info["crash"])
        return
    assert stretches, f"{name}: no warning of a centre line tighter than the car"
    first, last = stretches[0]
    assert ep.info["crash"] and ep.info["laps"] == 0  # ...and it is right: the guide leaves at the first one
    assert first <= ep.info["distance"] <= last + 2.0, (ep.info["distance"], stretches)  # within its lookahead


def test_a_thin_view_is_a_warning_naming_the_cone_and_the_distance_along_the_lap():
    from coil_lab.tracks import inspect_track, read_track_file, track_warnings

    track = read_track_file(DATA / "orig-thin-corner.csv")
    errors, warnings = inspect_track(track)
    assert errors == [] and check_track(track) == []
    assert warnings and {w.code for w in warnings} == {"thin_view"} and all(w.severity == "warning" for w in warnings)
    w = warnings[0]
    assert re.fullmatch(r"right cone \d+", w.location)
    assert re.search(r"\d+\.\d m along the lap", w.message) and "sees only 1 right cone" in w.message
    assert track_warnings(track) == warnings
    rc, stdout, stderr = _cli("tracks", "validate", str(DATA / "orig-thin-corner.csv"))
    assert rc == 0 and "valid" in stdout and f"{len(warnings)} warnings" in stdout
    lines = stderr.strip().splitlines()
    assert len(lines) == len(warnings) and all(line.startswith("warning: ") and "along the lap" in line
                                               for line in lines)


def test_nothing_in_view_is_still_refused():
    t = _square_track(spacing=1.6)
    # both sides thinned on one stretch: from there the sensor sees neither boundary
    keep_l = [i for i in range(len(t.left)) if not (20 <= i <= 27) or i in (20, 27)]
    keep_r = [i for i in range(len(t.right)) if not (20 <= i <= 27) or i in (20, 27)]
    problems = check_track(t.copy(left=t.left[keep_l], right=t.right[keep_r]))
    assert {p.code for p in problems} & {"too_sparse", "unseen"}


def test_a_closing_repeat_is_dropped_and_the_files_order_is_kept():
    from coil_lab.tracks import read_track_file

    track = read_track_file(DATA / "fs-closing-repeat.csv")
    assert check_track(track) == []
    dropped = track.metadata["repeated_cones_dropped"]
    assert len(dropped["left"]) == 1 and len(dropped["right"]) == 1
    assert track.metadata["cone_order"] == {"left": "file", "right": "file"}


def test_a_clean_file_order_is_kept_where_a_nearest_neighbour_walk_would_scramble_it():
    from coil_lab.tracks.io import _chain, clean_loop, read_track_file

    rows = [line.split(",") for line in (DATA / "fs-hairpin-file-order.csv").read_text().splitlines()[1:]]
    blue = np.array([(float(x), float(y)) for tag, x, y in rows if tag == "blue"])
    assert clean_loop(blue)
    walked = _chain(blue, 0)
    forward, backward = walked, np.vstack([walked[:1], walked[1:][::-1]])
    assert not (np.allclose(forward, blue) or np.allclose(backward, blue))  # the walk jumps across the hairpin
    track = read_track_file(DATA / "fs-hairpin-file-order.csv")
    assert track.metadata["cone_order"]["left"] == "file" and check_track(track) == []
    # densifying never reorders: the file's cones come in the file's (cyclic) order, possibly reversed
    idx = [int(np.argmin(np.hypot(*(track.left - p).T))) for p in blue]
    steps = np.diff(idx + idx[:1]) % len(track.left)
    assert np.all(steps < len(track.left) / 4) or np.all((-steps) % len(track.left) < len(track.left) / 4)


def test_fsds_headerless_and_eufs_seven_column_files_are_read():
    from coil_lab.tracks import read_track_file
    from coil_lab.tracks.io import track_file_kind

    eufs = read_track_file(DATA / "eufs-small_track.csv")
    assert tuple(eufs.start_position) == (-13.0, 10.3) and eufs.start_heading == 0.0  # its car_start row
    assert track_file_kind(DATA / "fsds-track_droneport.csv") == "fs"
    fsds = read_track_file(DATA / "fsds-track_droneport.csv")
    assert check_track(fsds) == [] and fsds.metadata["densified"]["original_left"] > 50


# ---------------------------------------------------------------------------- a start a car can use
def _start_shifted(track, metres):
    h = np.array([math.cos(track.start_heading), math.sin(track.start_heading)])
    return track.start_position + np.array([-h[1], h[0]]) * metres


def test_a_start_too_near_a_boundary_is_refused_in_one_line():
    from coil_lab.tracks import geometry as geo

    t = load_track("lagoon")
    gap = geo.distance_to_closed_polyline(t.start_position[None], t.left)[0]
    problems = check_track(t.copy(start_position=_start_shifted(t, gap - 0.15)))
    assert [p.code for p in problems] == ["start_off_track"]
    assert "0.15 m from the left boundary" in problems[0].message and "\n" not in problems[0].message
    assert check_track(t.copy(start_position=_start_shifted(t, gap - 0.4))) == []


@pytest.mark.parametrize("turn", [70, 85, -70])
def test_a_start_heading_turned_off_the_track_is_refused(turn):
    t = load_track("lagoon")
    problems = check_track(t.copy(start_heading=t.start_heading + math.radians(turn)))
    assert [p.code for p in problems] == ["start_heading"]
    assert f"{abs(turn)}° off the track's direction" in problems[0].message
    assert check_track(t.copy(start_heading=t.start_heading + math.radians(30))) == []


def test_a_boundary_traced_three_times_is_refused():
    t = load_track("lagoon")
    triple = t.copy(left=np.vstack([t.left] * 3), right=np.vstack([t.right] * 3))
    problems = check_track(triple)
    assert problems and problems[0].code == "wound" and "winds round 3 times" in problems[0].message
    with pytest.raises(TrackError, match="winds round 3 times"):
        validate_track(triple)


@pytest.mark.slow
def test_every_shipped_track_passes_the_start_rules_of_its_world():
    from coil_lab.env.track_rules import world_track_rules

    sets = track_sets()
    for world, names in (("paper", sets["train"] + sets["test"]),
                         ("classic", sets["classic-train"] + sets["classic-test"])):
        for name in names:
            assert check_track(load_track(name), world_track_rules(world)) == [], (world, name)


# ---------------------------------------------------------------------------- hostile sizes and names
@pytest.mark.parametrize("value", ["1e-7", "1e-300", "-1", "nan", "0.1", "1e9"])
def test_densify_out_of_range_is_refused_in_one_line(tmp_path, value):
    _fs_csv(tmp_path / "fs.csv")
    rc, _, stderr = _cli("tracks", "import", str(tmp_path / "fs.csv"), "--densify", value, "-o",
                         str(tmp_path / "o.json"))
    assert rc == 2 and "densify spacing must be 0" in stderr and len(stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o.json").exists()


def test_fs_import_checks_the_cone_limit_before_densifying(tmp_path):
    import time

    ang = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    rows = ["tag,x,y"]
    for r, tag in ((50_000, "blue"), (49_990, "yellow")):  # 2,000 cones a side, 157 m apart: a 107 KB file
        rows += [f"{tag},{r * np.cos(a):.3f},{r * np.sin(a):.3f}" for a in ang]
    (tmp_path / "big.csv").write_text("\n".join(rows) + "\n")
    start = time.process_time()
    with pytest.raises(TrackError, match=r"densifying to 1.65 m would give the left side \d+ cones; .* at most 2000"):
        import_fs_csv(tmp_path / "big.csv")
    assert time.process_time() - start < 5  # it took 25 s and 1 GB when the cones were made first


@pytest.mark.parametrize("name", ["../../x", "/tmp/x", "a/b", "a\\b", "..", ".hidden", "=HYPERLINK(1)", "+1", "@x",
                                  "", " ", "a" * 101, "tab\there"])
def test_track_names_that_would_be_paths_or_formulas_are_refused(tmp_path, name):
    from coil_lab.tracks import safe_name

    with pytest.raises(TrackError):
        safe_name(name)
    rc, _, stderr = _cli("tracks", "generate", "--seed", "3", "--name", name, "-o", str(tmp_path / "g.json"))
    assert rc == 2 and stderr.startswith("error: --name:") and len(stderr.strip().splitlines()) == 1
    assert not (tmp_path / "g.json").exists()


def test_ordinary_names_are_safe():
    from coil_lab.tracks import safe_name

    for name in ["kidney", "generated-7", "my track 2", "café", "MAP_test1"] + track_names():
        assert safe_name(name) == name


def test_densify_falls_back_to_straight_lines_where_the_spline_would_cross_the_other_side():
    from coil_lab.tracks import Track
    from coil_lab.tracks import geometry as geo
    from coil_lab.tracks.densify import densify

    inner = np.array([(-9.0, -9.0), (9.0, -9.0), (9.0, 9.0), (-9.0, 9.0)])  # a spline through 4 corners is ~round
    outer = geo.resample_closed(np.array([(-10.6, -10.6), (10.6, -10.6), (10.6, 10.6), (-10.6, 10.6)]), 1.0)
    track = Track("square", inner, outer, (0.0, -9.8), 0.0)
    out = densify(track, 1.65)
    assert out.metadata["densified"]["straight"] == ["left"]
    a0, a1 = geo.closed_segments(out.left)
    b0, b1 = geo.closed_segments(out.right)
    assert not len(geo.segment_intersections_near(a0, a1, b0, b1)[0])
    for corner in inner:  # the file's cones kept, in order, with the added ones between them
        assert np.hypot(*(out.left - corner).T).min() < 1e-9
    assert geo.closed_length(out.left) == pytest.approx(72.0)


@pytest.mark.slow
def test_a_file_of_cones_in_no_order_is_refused_quickly(tmp_path):
    import time

    rng = np.random.default_rng(0)
    rows = ["tag,x,y"]
    for tag in ("blue", "yellow"):  # 2,000 cones a side scattered over 200 x 200 m: no order a walk can find
        rows += [f"{tag},{x:.3f},{y:.3f}" for x, y in rng.uniform(-100, 100, (2000, 2))]
    (tmp_path / "scatter.csv").write_text("\n".join(rows) + "\n")
    start = time.process_time()
    with pytest.raises(TrackError):
        validate_track(import_fs_csv(tmp_path / "scatter.csv"))
    assert time.process_time() - start < 10  # a crossing count over every pair of such segments took 10 s a side


def test_crossing_search_matches_the_all_pairs_test_with_long_segments_among_short_ones():
    from coil_lab.tracks import geometry as geo

    rng = np.random.default_rng(5)
    for trial in range(60):
        a = np.cumsum(rng.normal(0, 1, (int(rng.integers(4, 40)), 2)), axis=0)
        a[rng.integers(0, len(a))] += rng.normal(0, 15, 2)  # one jump across
        b = rng.uniform(-10, 10, (int(rng.integers(3, 30)), 2))
        for p, q in ((a, b), (a, a)):
            p0, p1 = geo.closed_segments(p)
            q0, q1 = geo.closed_segments(q)
            assert set(zip(*geo.segment_intersections_near(p0, p1, q0, q1), strict=True)) == set(
                zip(*geo.segment_intersections(p0, p1, q0, q1), strict=True)), trial
