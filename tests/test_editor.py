"""The track editor's model (no window): edits, undo/redo, validation, files, generate, test-drive."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from coil_lab.tracks import (
    export_fs_csv,
    generate_track,
    import_fs_csv,
    import_original_csv,
    inspect_track,
    load_track_json,
    read_track_file,
    tracks_dir,
    validate_track,
)
from track_editor import files
from track_editor.document import LEFT, RIGHT, Document, EditorState, cones_in_rect
from track_editor.drive import test_drive


def loop_points(n=10, rx=22.0, ry=15.0):
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return np.column_stack([rx * np.cos(a), ry * np.sin(a)])


def drawn(n=10) -> Document:
    doc = Document()
    for p in loop_points(n):
        doc.add_control_point(p)
    return doc


def shipped_names():
    import json

    sets = json.loads((tracks_dir() / "sets.json").read_text())
    return [n for names in sets.values() for n in names]


def test_centre_line_gives_a_valid_track_the_guide_laps():
    doc = drawn()
    assert doc.valid, doc.problems()
    track = validate_track(doc.state.to_track())
    assert abs(np.hypot(*(track.left[0] - track.right[0])) - doc.state.width) < 0.3
    result = test_drive(track, laps=1)
    assert result.finished, result.summary()
    from coil_lab.env import EnvConfig

    cruise = track.length / EnvConfig().sim.speed  # a lap at the world's cruise speed
    assert result.lap_times and 0.9 * cruise < result.lap_times[0] < 1.3 * cruise


def test_too_few_control_points_is_reported():
    doc = Document()
    doc.add_control_point((0, 0))
    doc.add_control_point((10, 0))
    assert doc.problems()[0].code == "centre_line"
    assert "at least 3" in doc.problems()[0].message
    doc.add_control_point((5, 8))
    assert doc.state.cone_count > 0


def test_undo_redo_restores_exact_positions():
    doc = drawn()
    first = doc.state
    left0, right0 = np.array(first.left), np.array(first.right)
    doc.move_control_point(3, (5.0, 25.0), merge=("drag", 1))
    doc.move_control_point(3, (6.0, 26.0), merge=("drag", 1))  # one drag = one undo step
    doc.end_gesture()
    moved = doc.state
    doc.set_width(3.0)
    doc.move_cones({LEFT: [0, 1], RIGHT: [5]}, (0.3, -0.2))
    doc.delete_cones({RIGHT: [2]})
    after = np.array(doc.state.right)
    for _ in range(4):
        doc.undo()
    assert doc.state is first
    assert np.array_equal(doc.state.left, left0) and np.array_equal(doc.state.right, right0)
    doc.redo()
    assert doc.state is moved
    for _ in range(3):
        doc.redo()
    assert np.array_equal(doc.state.right, after)
    assert doc.redo() is None


def test_dirty_follows_undo_back_to_the_saved_state(tmp_path):
    doc = drawn()
    files.save_json(doc, tmp_path / "t.json")
    assert not doc.dirty
    doc.move_cones({LEFT: [0]}, (0.1, 0.0))
    assert doc.dirty
    doc.undo()
    assert not doc.dirty


def test_invalid_edits_report_the_right_reason():
    doc = drawn()
    # A left cone dragged onto the right boundary: too narrow for the car, at that cone.
    i = 10
    target = doc.state.right[np.argmin(np.hypot(*(doc.state.right - doc.state.left[i]).T))]
    doc.move_cones({LEFT: [i]}, target - doc.state.left[i])
    codes = {p.code for p in doc.problems()}
    assert codes & {"too_narrow", "crossing"}
    doc.undo()
    assert doc.valid
    # Deleting a run of cones leaves a gap too large for the spline.
    doc.delete_cones({RIGHT: [7, 8, 9, 10]})
    p = doc.problems()[0]
    assert p.code == "too_sparse" and p.location == "right cone 6"
    doc.undo()
    # Start line heading reversed without swapping sides: the sides are on the wrong hands.
    doc.set_start(doc.state.start_position, doc.state.start_heading + math.pi)
    assert doc.problems()[0].code == "wrong_side"


def test_reverse_direction_keeps_the_track_valid():
    for doc in (drawn(), Document(EditorState.from_track(load_track_json(tracks_dir() / "kidney.json")))):
        before = doc.state.to_track().direction
        doc.reverse_direction()
        assert doc.valid, doc.problems()
        assert doc.state.to_track().direction != before


def test_add_flip_delete_and_box_select_cones():
    doc = Document(EditorState.from_track(load_track_json(tracks_dir() / "oval.json")))
    n_left, n_right = len(doc.state.left), len(doc.state.right)
    mid = (doc.state.left[3] + doc.state.left[4]) / 2
    i = doc.add_cone(LEFT, mid)
    assert i == 4 and len(doc.state.left) == n_left + 1
    assert np.allclose(doc.state.left[4], mid)
    sel = doc.flip_cones({LEFT: [4]})
    assert len(doc.state.left) == n_left and len(doc.state.right) == n_right + 1
    assert np.allclose(doc.state.right[sel[RIGHT][0]], mid)
    lo, hi = doc.state.left[0] - 0.01, doc.state.left[0] + 0.01
    assert cones_in_rect(doc.state, hi, lo) == {LEFT: [0], RIGHT: []}


def test_open_save_round_trips_every_shipped_track_unchanged(tmp_path):
    for name in shipped_names():
        src = tracks_dir() / f"{name}.json"
        doc = files.open_json(src)
        out = files.save_json(doc, tmp_path / f"{name}.json")
        assert out.read_bytes() == src.read_bytes(), name


def test_saved_centre_line_comes_back_editable(tmp_path):
    doc = drawn()
    doc.set_name("student-loop")
    path = files.save_json(doc, tmp_path / "loop.json")
    again = files.open_json(path)
    assert np.allclose(again.state.control_points, doc.state.control_points)
    assert np.array_equal(again.state.left, np.round(doc.state.left, 6))
    again.move_control_point(0, (23.0, 0.0))
    assert again.valid
    files.save_json(again, path)
    assert load_track_json(path).name == "student-loop"


def test_import_export_match_the_library_converters(tmp_path):
    track = load_track_json(tracks_dir() / "hairpin.json")
    fs = tmp_path / "hairpin_fs.csv"
    export_fs_csv(track, fs)
    doc = files.import_fs(fs)
    ref = import_fs_csv(fs)
    assert np.array_equal(doc.state.left, ref.left) and np.array_equal(doc.state.right, ref.right)
    assert doc.path is None and doc.state.start_heading == ref.start_heading
    ours, theirs = tmp_path / "ours.csv", tmp_path / "theirs.csv"
    files.export_fs(doc, ours)
    export_fs_csv(ref, theirs)
    assert ours.read_bytes() == theirs.read_bytes()
    # The paper's original CSV: y down, its own units, its car starting at (7, 10) (moved there).
    orig = tmp_path / "orig.csv"
    shift = np.array([7.0 * 2, -10.0 * 2]) - track.start_position
    rows = [",Cone_Type,Cone_X,Cone_Y"]
    rows += [f"{k},LEFT,{x / 2:.4f},{-y / 2:.4f}" for k, (x, y) in enumerate(track.left + shift)]
    rows += [f"{k},RIGHT,{x / 2:.4f},{-y / 2:.4f}" for k, (x, y) in enumerate(track.right + shift, len(track.left))]
    orig.write_text("\n".join(rows) + "\n")
    doc = files.import_original(orig, 2.0)
    ref = import_original_csv(orig, 2.0)
    assert np.array_equal(doc.state.left, ref.left) and np.array_equal(doc.state.right, ref.right)
    assert np.array_equal(doc.state.start_position, ref.start_position)


def test_generate_matches_the_seeded_generator_and_stays_editable():
    state = files.generated_state(7)
    ref = generate_track(7)
    assert np.array_equal(state.left, ref.left) and np.array_equal(state.right, ref.right)
    assert len(state.control_points) >= 9
    doc = Document(state)
    doc.set_spacing(1.2)
    assert len(doc.state.left) > len(ref.left)
    assert files.generated_state(7).same_geometry(state)


def test_shipped_tracks_are_recognised(tmp_path):
    assert files.is_shipped(tracks_dir() / "oval.json")
    assert not files.is_shipped(tmp_path / "oval.json")
    assert files.default_save_path("my track!").name == "my_track_.json"


def test_test_drive_reports_a_crash_and_where():
    doc = drawn()
    assert doc.valid
    track = doc.state.to_track()
    result = test_drive(track, driver_spec="guide:random", laps=1)  # a driver that steers at random crashes
    assert result.crash in ("cone", "off_track") and not result.finished
    assert result.crash_point is not None and "at (" in result.summary()
    # It crashed where the track is: between the two cone lines' extremes, near the start's side of the loop.
    near = np.hypot(*(np.vstack([track.left, track.right]) - result.crash_point).T).min()
    assert near < track.widths.max() + 1.0
    bad = test_drive(track, driver_spec="guide:nope")
    assert bad.error and "nope" in bad.error


@pytest.fixture
def tracks_copy(tmp_path, monkeypatch):
    root = tmp_path / "tracks"
    shutil.copytree(tracks_dir(), root)
    monkeypatch.setenv("COIL_LAB_TRACKS", str(root))
    return root


HAIRPINS = Path(__file__).resolve().parent / "data" / "tracks" / "eufs-hairpins_long.csv"  # centre line tighter


def test_a_valid_tracks_warnings_come_from_the_same_cached_pass_and_leave_it_valid(monkeypatch):
    import track_editor.document as document

    calls = []

    def counted(track, rules=None):
        calls.append(track.name)
        return inspect_track(track, rules)

    monkeypatch.setattr(document, "inspect_track", counted)
    doc = Document(EditorState.from_track(read_track_file(HAIRPINS)))
    for _ in range(3):  # a frame asks for both, many times: one validation per state
        assert doc.valid and doc.problems() == []
        warnings = doc.warnings()
    assert len(calls) == 1
    assert "tight_centre" in {w.code for w in warnings} and all(w.severity == "warning" for w in warnings)
    assert warnings == inspect_track(read_track_file(HAIRPINS))[1]
    # An edit validates again, once; a track with errors has no warnings (its errors come first).
    i = 10
    target = doc.state.right[np.argmin(np.hypot(*(doc.state.right - doc.state.left[i]).T))]
    doc.move_cones({LEFT: [i]}, target - doc.state.left[i])
    assert doc.problems() and doc.warnings() == [] and not doc.valid and len(calls) == 2
    doc.undo()
    assert doc.valid and doc.warnings() == warnings and len(calls) == 3
    # A clean shipped track, and a freshly drawn one, warn of nothing.
    assert Document(EditorState.from_track(load_track_json(tracks_dir() / "lagoon.json"))).warnings() == []
    assert drawn().warnings() == []


def test_warnings_have_plain_words_without_numbers():
    from track_editor.callouts import AMBER, RED, colour, plain

    warnings = inspect_track(read_track_file(HAIRPINS))[1]
    assert {w.code for w in warnings} == {"tight_centre", "thin_view", "other_stretch"}  # a hairpin's far leg
    for w in warnings:
        title, sentence = plain(w)
        assert title and sentence and not any(ch.isdigit() for ch in title + sentence), (title, sentence)
        assert w.message not in sentence and colour(w) == AMBER != RED
    tight = next(w for w in warnings if w.code == "tight_centre")
    assert plain(tight)[0] == "Tight for the guide" and "centre guide" in plain(tight)[1]
    thin = next(w for w in warnings if w.code == "thin_view")
    assert plain(thin)[0] == "Few cones in view" and f"{thin.location.split()[0]} (" in plain(thin)[1]
    other = next(w for w in warnings if w.code == "other_stretch")
    assert plain(other)[0] == "Another stretch in view" and f"{other.location.split()[0]} (" in plain(other)[1]
