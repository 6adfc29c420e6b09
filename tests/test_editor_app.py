"""The track editor window, driven by posted mouse and keyboard events under SDL_VIDEODRIVER=dummy."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pygame
import pygame_gui
import pytest

from coil_lab.tracks import export_fs_csv, import_fs_csv, load_track, load_track_json, tracks_dir, validate_track
from track_editor.app import EditorApp
from track_editor.document import LEFT, RIGHT
from track_editor.drive import test_drive

SHIPPED = tracks_dir()


@pytest.fixture(autouse=True)
def _settings_in_tmp(tmp_path, monkeypatch):
    """The settings file and the editors' file claims (coil_lab.ui.editor_claims) in a temporary folder."""
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))


@pytest.fixture
def tracks_copy(tmp_path, monkeypatch):
    """A private copy of the tracks folder, so nothing here can touch the shipped tracks."""
    root = tmp_path / "tracks"
    shutil.copytree(SHIPPED, root)
    monkeypatch.setenv("COIL_LAB_TRACKS", str(root))
    return root


@pytest.fixture
def app(tracks_copy):
    editor = EditorApp(size=(1200, 800))
    pygame.event.clear()
    editor.canvas.camera.scale = 12.0
    editor.step()
    yield editor
    pygame.display.quit()  # not pygame.quit(): the shared text layer keeps its fonts between tests


# ---------------------------------------------------------------------------- posting events
def px(app, world):
    return tuple(int(round(v)) for v in app.to_screen([world])[0])


def post(kind, **attrs):
    pygame.event.post(pygame.event.Event(kind, **attrs))


def click(app, world, button=1, shift=False):
    p = px(app, world)
    post(pygame.MOUSEMOTION, pos=p, rel=(0, 0), buttons=(0, 0, 0))
    post(pygame.MOUSEBUTTONDOWN, pos=p, button=button, shift=shift)
    post(pygame.MOUSEBUTTONUP, pos=p, button=button)
    app.step()


def drag(app, a, b, button=1, steps=4):
    pa, pb = px(app, a), px(app, b)
    post(pygame.MOUSEBUTTONDOWN, pos=pa, button=button)
    for k in range(1, steps + 1):
        p = (round(pa[0] + (pb[0] - pa[0]) * k / steps), round(pa[1] + (pb[1] - pa[1]) * k / steps))
        post(pygame.MOUSEMOTION, pos=p, rel=(0, 0), buttons=(1, 0, 0))
    post(pygame.MOUSEBUTTONUP, pos=pb, button=button)
    app.step()


def key(app, k, ctrl=False, shift=False):
    mod = (pygame.KMOD_CTRL if ctrl else 0) | (pygame.KMOD_SHIFT if shift else 0)
    post(pygame.KEYDOWN, key=k, mod=mod, unicode="", scancode=0)
    post(pygame.KEYUP, key=k, mod=mod, unicode="", scancode=0)
    app.step()


def press_button(app, button):
    """Click a pygame_gui button where it is drawn."""
    pos = button.rect.center
    post(pygame.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=(0, 0, 0))
    post(pygame.MOUSEBUTTONDOWN, pos=pos, button=1)
    post(pygame.MOUSEBUTTONUP, pos=pos, button=1)
    app.step()
    app.step()


def pick_file(app, path):
    """Answer the open file dialog as the user would by choosing ``path``."""
    assert app.dialogs.current is not None, "no file dialog is open"
    post(pygame_gui.UI_FILE_DIALOG_PATH_PICKED, text=str(path), ui_element=app.dialogs.current,
         ui_object_id="#file_dialog")
    app.step()


def draw_loop(app, n=10, rx=22.0, ry=15.0):
    key(app, pygame.K_c)
    for a in np.linspace(0, 2 * math.pi, n, endpoint=False):
        click(app, (rx * math.cos(a), ry * math.sin(a)))


# ---------------------------------------------------------------------------- tests
def test_draw_centre_line_save_validates_and_the_guide_laps(app, tracks_copy):
    draw_loop(app)
    assert len(app.doc.state.control_points) == 10
    assert app.doc.valid, app.doc.problems()
    key(app, pygame.K_s, ctrl=True)  # untitled: Save opens the save-as dialog
    pick_file(app, tracks_copy / "student.json")
    assert not app.doc.dirty
    track = load_track("student")  # saved into the tracks folder: the app's track list has it
    assert track.name == "student"
    validate_track(track)
    assert test_drive(track, laps=1).finished
    # And inside the editor: Space starts the drive, Space again runs it to the end.
    key(app, pygame.K_SPACE)
    assert app.driving
    for _ in range(5):
        app.step(0.2)
    key(app, pygame.K_SPACE)
    drive = app.testdrive.drive
    assert drive.done and drive.result.finished, drive.result.summary()
    assert "lapped" in app.status
    key(app, pygame.K_ESCAPE)
    assert app.testdrive.drive is None


def test_snap_and_slider_rebuild_the_cones(app):
    draw_loop(app)
    step = app.canvas.snap_step
    assert np.allclose(np.round(app.doc.state.control_points / step) * step, app.doc.state.control_points)
    n = len(app.doc.state.left)
    width = app.doc.state.width
    post(pygame_gui.UI_HORIZONTAL_SLIDER_MOVED, value=1.0, ui_element=app.panel.widgets["spacing"],
         ui_object_id="#spacing")
    app.step()
    assert app.doc.state.spacing == pytest.approx(1.0)
    assert len(app.doc.state.left) > n
    key(app, pygame.K_RIGHTBRACKET)
    assert app.doc.state.width == pytest.approx(width + 0.1)


def test_undo_redo_restore_exact_cone_positions(app):
    draw_loop(app)
    key(app, pygame.K_v)
    before = (np.array(app.doc.state.left), np.array(app.doc.state.right))
    cone = app.doc.state.left[5]
    drag(app, cone, cone + (1.5, 1.0))
    assert not np.allclose(app.doc.state.left[5], cone)
    moved = (np.array(app.doc.state.left), np.array(app.doc.state.right))
    drag(app, app.doc.state.control_points[4], app.doc.state.control_points[4] + (0, 2.0))  # rebuilds all cones
    key(app, pygame.K_z, ctrl=True)
    assert np.array_equal(app.doc.state.left, moved[0]) and np.array_equal(app.doc.state.right, moved[1])
    key(app, pygame.K_z, ctrl=True)
    assert np.array_equal(app.doc.state.left, before[0]) and np.array_equal(app.doc.state.right, before[1])
    key(app, pygame.K_y, ctrl=True)
    assert np.array_equal(app.doc.state.left, moved[0])
    key(app, pygame.K_z, ctrl=True, shift=True)  # Ctrl-Shift-Z redoes too
    assert not np.array_equal(app.doc.state.left, moved[0])


def test_invalid_edit_is_reported_with_its_reason(app):
    draw_loop(app)
    key(app, pygame.K_v)
    s = app.doc.state
    i = 8
    j = int(np.argmin(np.hypot(*(s.right - s.left[i]).T)))
    drag(app, s.left[i], s.right[j] * 0.75 + s.left[i] * 0.25)
    problems = app.doc.problems()
    assert [p.code for p in problems] == ["too_narrow", "too_narrow"]
    assert problems[0].location == f"left cone {i}"
    assert "narrow" in problems[0].message and "car" in problems[0].message
    assert np.allclose(problems[0].point, app.doc.state.left[i], atol=1e-3)
    # Space refuses to test-drive an invalid track and says why.
    key(app, pygame.K_SPACE)
    assert app.testdrive.drive is None and app.status_error and "fix the track first" in app.status
    # Clicking the problem in the panel centres the view on the spot and opens its details.
    app.step()
    rect, problem = app.panel.problem_rects[0]
    post(pygame.MOUSEBUTTONDOWN, pos=rect.center, button=1)
    post(pygame.MOUSEBUTTONUP, pos=rect.center, button=1)
    app.step()
    assert np.allclose(app.canvas.camera.centre, problem.point)
    assert app.callouts.is_open(problem)


def test_box_select_move_flip_and_delete(app, tracks_copy):
    assert app.open_path(str(tracks_copy / "oval.json"))
    app.step()
    key(app, pygame.K_v)
    s = app.doc.state
    lo, hi = s.left[:3].min(axis=0) - 1.0, s.left[:3].max(axis=0) + 1.0
    inside = [i for i, p in enumerate(s.left) if np.all((p >= lo) & (p <= hi))]
    inside_right = [i for i, p in enumerate(s.right) if np.all((p >= lo) & (p <= hi))]
    drag(app, (lo[0], hi[1]), (hi[0], lo[1]))
    assert len(inside) >= 3
    assert sorted(app.selection[LEFT]) == inside and sorted(app.selection[RIGHT]) == inside_right
    grab = s.left[inside[0]]
    drag(app, grab, grab + (0.5, 0.5))  # snap is on: the grabbed cone lands on the snap grid
    new = app.doc.state.left[inside[0]]
    step = app.canvas.snap_step
    assert np.allclose(np.round(new / step) * step, new) and np.hypot(*(new - grab - 0.5)) < 0.5
    delta = new - grab
    assert np.allclose(app.doc.state.left[inside], s.left[inside] + delta)
    assert np.allclose(app.doc.state.right[inside_right], s.right[inside_right] + delta)
    key(app, pygame.K_z, ctrl=True)
    key(app, pygame.K_s)  # snap off: the move is exactly the mouse's
    drag(app, grab, grab + (0.5, 0.5))
    assert np.allclose(app.doc.state.left[inside], s.left[inside] + 0.5, atol=0.1)
    key(app, pygame.K_z, ctrl=True)
    assert np.array_equal(app.doc.state.left, s.left)
    app.selection = {LEFT: {0}, RIGHT: set()}
    key(app, pygame.K_f)
    assert len(app.doc.state.left) == len(s.left) - 1 and len(app.doc.state.right) == len(s.right) + 1
    key(app, pygame.K_DELETE)
    assert len(app.doc.state.right) == len(s.right)
    # Left-cone tool: a click adds a blue cone; right-click deletes it again.
    key(app, pygame.K_l)
    app.canvas.camera.scale = 40.0  # zoomed in, a click between two cones lands on neither
    spot = (s.left[10] + s.left[11]) / 2 + (0.02, 0.0)
    app.canvas.camera.centre = spot.copy()
    click(app, spot)
    assert len(app.doc.state.left) == len(s.left)
    click(app, app.doc.state.left[10], button=3)
    assert len(app.doc.state.left) == len(s.left) - 1


def test_start_line_and_reverse_direction(app, tracks_copy):
    assert app.open_path(str(tracks_copy / "kidney.json"))
    app.step()
    direction = app.doc.state.to_track().direction
    key(app, pygame.K_d)
    assert app.doc.valid and app.doc.state.to_track().direction != direction
    key(app, pygame.K_t)
    target = app.doc.state.left[20]
    click(app, target)
    assert np.hypot(*(app.doc.state.start_position - target)) < 2.0
    assert app.doc.valid, app.doc.problems()
    # Dragging the start line's arrow against the driving direction turns the track round.
    direction = app.doc.state.to_track().direction
    start = app.doc.state.start_position.copy()
    h = app.doc.state.start_heading
    drag(app, start, start - 4.0 * np.array([math.cos(h), math.sin(h)]))
    assert app.doc.valid, app.doc.problems()
    assert app.doc.state.to_track().direction != direction
    assert math.cos(app.doc.state.start_heading - h) < -0.9
    key(app, pygame.K_z, ctrl=True)  # one undo step for the whole drag
    assert app.doc.state.to_track().direction == direction


def test_open_save_round_trip_and_shipped_tracks_need_confirmation(app, tracks_copy):
    path = tracks_copy / "monza.json"
    original = path.read_bytes()
    assert app.open_path(str(path))
    app.step()
    key(app, pygame.K_s, ctrl=True)  # a shipped track: asks first
    assert path.read_bytes() == original and isinstance(app.dialogs.current, pygame_gui.windows.UIConfirmationDialog)
    post(pygame_gui.UI_CONFIRMATION_DIALOG_CONFIRMED, ui_element=app.dialogs.current,
         ui_object_id="#confirmation_dialog")
    app.step()
    assert path.read_bytes() == original  # opened then saved: unchanged, byte for byte
    # Save as elsewhere: the same bytes.
    key(app, pygame.K_s, ctrl=True, shift=True)
    pick_file(app, tracks_copy / "monza_copy.json")
    assert (tracks_copy / "monza_copy.json").read_bytes() == original


def test_import_export_through_the_editor_match_the_library(app, tracks_copy, tmp_path):
    fs = tmp_path / "snake_fs.csv"
    export_fs_csv(load_track_json(tracks_copy / "snake.json"), fs)
    key(app, pygame.K_i, ctrl=True)
    pick_file(app, fs)
    ref = import_fs_csv(fs)
    assert np.array_equal(app.doc.state.left, ref.left) and np.array_equal(app.doc.state.right, ref.right)
    key(app, pygame.K_e, ctrl=True)
    pick_file(app, tmp_path / "out.csv")
    export_fs_csv(ref, tmp_path / "ref.csv")
    assert (tmp_path / "out.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()
    # The original CSV asks for its scale in a small window.
    orig = tmp_path / "orig.csv"
    rows = [",Cone_Type,Cone_X,Cone_Y"] + [f"{k},LEFT,{x:.3f},{-y:.3f}" for k, (x, y) in enumerate(ref.left)]
    rows += [f"{k},RIGHT,{x:.3f},{-y:.3f}" for k, (x, y) in enumerate(ref.right)]
    orig.write_text("\n".join(rows) + "\n")
    app.doc.mark_saved()
    press_button(app, app.panel.widgets["import_original"])
    pick_file(app, orig)
    entry, _ = app.dialogs.buttons["entry"]
    entry.set_text("0.5")
    press_button(app, app.dialogs.buttons["ok"][0])
    from coil_lab.tracks import import_original_csv

    ref2 = import_original_csv(orig, 0.5)
    assert np.array_equal(app.doc.state.left, ref2.left) and np.array_equal(app.doc.state.right, ref2.right)


def test_generate_new_and_unsaved_changes_prompt_on_quit(app):
    app.panel.widgets["seed"].set_text("5")
    key(app, pygame.K_g, ctrl=True)
    assert app.doc.valid and app.doc.state.has_centre_line
    assert "seed 5" in app.status
    drag(app, app.doc.state.control_points[0], app.doc.state.control_points[0] + (0.5, 0.5))
    assert app.doc.dirty
    post(pygame.QUIT)
    app.step()
    assert app.running and app.dialogs.prompt is not None  # asks instead of quitting
    press_button(app, app.dialogs.buttons["cancel"][0])
    assert app.running and app.dialogs.prompt is None
    post(pygame.QUIT)
    app.step()
    press_button(app, app.dialogs.buttons["discard"][0])
    assert not app.running


def type_text(app, widget, chars):
    """Click into a text field and type ``chars`` as the keyboard would (TEXTINPUT events)."""
    press_button(app, widget)
    assert widget.is_focused
    for ch in chars:
        post(pygame.TEXTINPUT, text=ch)
    app.step()


def test_ctrl_s_after_typing_in_the_name_field_saves_under_the_typed_name(app, tracks_copy):
    shutil.copy(tracks_copy / "oval.json", tracks_copy / "mine.json")
    assert app.open_path(str(tracks_copy / "mine.json"))
    app.step()
    name = app.panel.widgets["name"]
    type_text(app, name, "xyz")
    typed = name.get_text()
    assert name.is_focused and "xyz" in typed
    key(app, pygame.K_s, ctrl=True)  # still typing: Ctrl-S saves all the same
    assert not app.doc.dirty
    assert load_track_json(tracks_copy / "mine.json").name == typed
    # A new track: typing its name, then Ctrl-S opens "save as" on that name in your tracks.
    app.new()
    draw_loop(app)
    type_text(app, app.panel.widgets["name"], "_loop")
    key(app, pygame.K_s, ctrl=True)
    dialog = app.dialogs.current
    assert dialog is not None and str(dialog.current_file_path).endswith("untitled_loop.json")


def test_callouts_stay_on_the_canvas_in_plain_words_with_the_detail_one_click_away(app):
    draw_loop(app)
    key(app, pygame.K_v)
    s = app.doc.state
    for i in (2, 8):  # two narrow spots
        j = int(np.argmin(np.hypot(*(s.right - s.left[i]).T)))
        drag(app, s.left[i], s.right[j] * 0.8 + s.left[i] * 0.2)
        s = app.doc.state
    problems = app.doc.problems()
    assert len(problems) >= 2
    canvas = app.canvas.rect
    cam = app.canvas.camera
    for p in problems[:2]:
        # The problem's spot at the canvas's right, bottom and left edge, and far outside the view.
        for offset_px in ((canvas.width / 2 - 4, 0), (0, -(canvas.height / 2 - 4)), (-(canvas.width / 2 - 4), 0),
                          (3000, 2000)):
            cam.centre = np.asarray(p.point) - np.asarray(offset_px) / cam.scale * np.array([1, -1])
            app.step()
            boxes = [box for box, _ in app.callouts.boxes]
            assert boxes, "no callout drawn"
            for box in boxes:
                assert canvas.contains(box), (box, canvas)
            assert not any(a.colliderect(b) for k, a in enumerate(boxes) for b in boxes[k + 1:])
    # Plain words: no cone numbers, distances or validator jargon in the callout, all of them one click away.
    from track_editor.callouts import detail, plain

    for p in problems:
        title, sentence = plain(p)
        assert not any(ch.isdigit() for ch in title + sentence), (title, sentence)
        assert "segment" not in sentence and p.message not in sentence
    cam.centre = np.asarray(problems[0].point, dtype=float)
    app.step()
    box, problem = app.callouts.boxes[0]
    before = box.height
    post(pygame.MOUSEBUTTONDOWN, pos=box.center, button=1)
    post(pygame.MOUSEBUTTONUP, pos=box.center, button=1)
    app.step()
    app.step()
    assert app.callouts.is_open(problem)
    opened = next(b for b, p in app.callouts.boxes if p == problem)
    assert opened.height > before and canvas.contains(opened)
    assert problem.message in detail(problem)
    assert len(app.doc.state.left) == len(s.left)  # the click opened the detail; it did not edit the track


def _exact(app, colour) -> int:
    """How many pixels of the canvas are exactly ``colour`` (rings and box borders are drawn in it, unblended)."""
    pixels = pygame.surfarray.array3d(app.screen.subsurface(app.canvas.rect))
    return int(np.all(pixels == np.array(colour), axis=2).sum())


def test_a_valid_tracks_warnings_show_in_amber_and_block_nothing_while_errors_stay_red(app, tracks_copy):
    from track_editor.callouts import AMBER, RED, plain

    hairpins = Path(__file__).resolve().parent / "data" / "tracks" / "eufs-hairpins_long.csv"
    key(app, pygame.K_i, ctrl=True)
    dialog = app.dialogs.current
    pick_file(app, hairpins)
    dialog.kill()  # a posted pick leaves the window: it would cover the canvas
    app.step()
    assert app.doc.valid and app.doc.problems() == []
    warnings = app.doc.warnings()
    assert warnings[0].code == "tight_centre"
    # Amber callouts on the canvas, in plain words, no red; the panel lists them, clickable.
    shown = [p for _, p in app.callouts.boxes]
    assert shown and shown == warnings[:len(shown)] and all(p.severity == "warning" for p in shown)
    assert plain(shown[0])[0] == "Tight for the guide"
    assert _exact(app, AMBER) > 200 and _exact(app, RED) == 0
    box = app.callouts.boxes[0][0]
    border = pygame.surfarray.array3d(app.screen)[box.left + 6:box.right - 6, box.top]
    assert np.all(border == np.array(AMBER), axis=1).all()  # its border amber, not red
    rect, problem = app.panel.problem_rects[0]
    assert problem == warnings[0]
    post(pygame.MOUSEBUTTONDOWN, pos=rect.center, button=1)
    post(pygame.MOUSEBUTTONUP, pos=rect.center, button=1)
    app.step()
    assert np.allclose(app.canvas.camera.centre, problem.point) and app.callouts.is_open(problem)
    # Warnings block nothing: it saves without a note, and Space test-drives it (the centre guide then leaves
    # the track, as warned).
    key(app, pygame.K_s, ctrl=True)
    dialog = app.dialogs.current
    pick_file(app, tracks_copy / "hairpins.json")
    dialog.kill()
    assert (tracks_copy / "hairpins.json").exists() and not app.doc.dirty
    assert "saved" in app.status and "problem" not in app.status and not app.status_error
    key(app, pygame.K_SPACE)
    assert app.testdrive.drive is not None and "fix the track first" not in app.status
    key(app, pygame.K_SPACE)  # skip to the end
    assert app.testdrive.drive.done and not app.testdrive.drive.result.finished
    # An error is still red, with no amber, and still refuses the test-drive.
    s = app.doc.state
    i = 10
    j = int(np.argmin(np.hypot(*(s.right - s.left[i]).T)))
    app.doc.move_cones({LEFT: [i]}, s.right[j] * 0.8 + s.left[i] * 0.2 - s.left[i])
    app.canvas.camera.centre = np.array(app.doc.state.left[i])
    app.step()
    assert not app.doc.valid and app.doc.warnings() == []
    assert app.callouts.boxes and all(p.severity == "error" for _, p in app.callouts.boxes)
    assert _exact(app, RED) > 200 and _exact(app, AMBER) == 0
    key(app, pygame.K_SPACE)
    assert app.testdrive.drive is None and app.status_error and "fix the track first" in app.status
    # A clean shipped track warns of nothing.
    app.doc.mark_saved()
    assert app.open_path(str(tracks_copy / "lagoon.json"))
    app.step()
    assert app.doc.valid and app.doc.warnings() == [] and app.callouts.boxes == []
    assert _exact(app, AMBER) == 0 and _exact(app, RED) == 0


def test_a_saved_user_track_is_labelled_as_yours(app, tracks_copy):
    draw_loop(app)
    assert app.panel.provenance(app).startswith("not saved yet")
    key(app, pygame.K_s, ctrl=True)
    pick_file(app, tracks_copy / "student.json")
    assert app.panel.provenance(app) == "your track · student.json"
    assert "your track" in app.status and "shipped" not in app.status
    from coil_lab.tracks import track_sets

    for set_name, names in track_sets().items():
        assert app.open_path(str(tracks_copy / f"{names[0]}.json"))
        assert app.panel.provenance(app) == f"shipped ({set_name} set) · {names[0]}.json"


def test_file_dialogs_list_track_files_only(app, tracks_copy):
    (tracks_copy / "notes.txt").write_text("not a track\n")
    (tracks_copy / "data.csv").write_text("a,b\n1,2\n")
    export_fs_csv(load_track_json(tracks_copy / "oval.json"), tracks_copy / "oval_fs.csv")
    (tracks_copy / "orig.csv").write_text(",Cone_Type,Cone_X,Cone_Y\n0,LEFT,1,2\n")
    assert (tracks_copy / "build_shipped.py").exists() and (tracks_copy / "sets.json").exists()
    shipped = sorted(p.name for p in tracks_copy.glob("*.json") if p.name != "sets.json")
    key(app, pygame.K_o, ctrl=True)
    assert sorted(app.dialogs.current.listed_files()) == shipped
    app.dialogs.current.kill()
    app.step()
    key(app, pygame.K_i, ctrl=True)
    assert app.dialogs.current.listed_files() == ["oval_fs.csv"]
    app.dialogs.current.kill()
    app.step()
    key(app, pygame.K_i, ctrl=True, shift=True)
    assert app.dialogs.current.listed_files() == ["orig.csv"]


def test_watch_in_app_saves_the_track_and_opens_the_app_beside_the_editor(app, tracks_copy):
    draw_loop(app)
    app.driver_spec = "guide:racing"
    app.watch_extra_args = ["--frames", "2"]  # the app quits by itself after two frames
    key(app, pygame.K_w)
    process = app.app_process
    assert process is not None, app.status
    saved = tracks_copy / "untitled.json"
    assert saved.exists() and not app.doc.dirty and app.doc.path == str(saved)
    assert process.args[-6:] == ["--track", str(saved), "--policy", "guide:racing", "--frames", "2"]
    assert app.running  # the editor goes on while the app runs
    assert process.wait(timeout=120) == 0
    # Another unsaved track never overwrites the first one.
    app.new()
    draw_loop(app, rx=20.0)
    key(app, pygame.K_w)
    assert app.doc.path == str(tracks_copy / "untitled_2.json")
    app.app_process.wait(timeout=120)


def test_test_drive_shows_what_the_driver_sees(app):
    draw_loop(app)
    key(app, pygame.K_SPACE)
    for _ in range(10):
        app.step(0.1)
    assert app.driving
    run = app.testdrive.run_view()
    perception = run.info["perception"]
    assert perception.detected_set and len(perception.left.curve) > 1
    canvas = app.canvas.rect
    x, y, _ = app.testdrive.drive.pose
    cx, cy = app.to_screen([(x, y)])[0]
    near = pygame.Rect(0, 0, 260, 260)
    near.center = (int(cx), int(cy))
    near = near.clip(canvas)

    def pixels():
        app.draw()
        return pygame.surfarray.array3d(app.screen.subsurface(near)).astype(int)

    shown = pixels()
    assert app.testdrive.draw(app.canvas.surface(app.screen), app.canvas.camera)
    key(app, pygame.K_o)  # overlays off: the picture around the car changes
    assert not app.testdrive.overlays
    app.testdrive.speed = 0.0  # freeze the car for the comparison
    hidden = pixels()
    changed = np.any(shown != hidden, axis=2).mean()
    assert changed > 0.05, changed
    key(app, pygame.K_o)
    assert app.testdrive.overlays


def test_keymap_drives_the_keys_the_buttons_and_the_help(app):
    km = app.keymap
    for name, tool in app.tools.items():
        k = km[f"tool_{name}"].keys[0]
        key(app, k.code)
        assert app.tool is tool
    for action in app.panel.actions.values():  # every button runs an action of the keymap
        assert km[action].handler is not None
    press_button(app, app.panel.widgets["grid"])
    assert not app.canvas.grid
    key(app, km["grid"].keys[0].code)
    assert app.canvas.grid
    key(app, pygame.K_F1)
    assert app.show_help
    from track_editor.help import draw_help

    drawn = draw_help(app.screen, km)
    rows = [(section, keys, what) for section, items in km.sections() for keys, what in items]
    assert drawn == rows and any(section == "Mouse" for section, _, _ in rows)
    key(app, pygame.K_ESCAPE)
    assert not app.show_help
    # While a test-drive runs, editing keys do nothing; Esc stops the drive.
    draw_loop(app)
    key(app, pygame.K_SPACE)
    assert app.driving
    key(app, pygame.K_l)
    assert app.tool.name == "centre"
    key(app, pygame.K_ESCAPE)
    assert app.testdrive.drive is None


def test_docs_key_table_is_the_keymap():
    from pathlib import Path

    from track_editor.keys import markdown

    readme = (Path(__file__).resolve().parents[1] / "docs" / "editor.md").read_text(encoding="utf-8")
    assert markdown() in readme, "docs/editor.md's key table is not the keymap's: paste track_editor.keys.markdown()"


def test_screenshot_shows_the_cones_where_they_are(app, tmp_path):
    draw_loop(app)
    app.canvas.camera.scale = 30.0
    app.canvas.camera.centre = np.array(app.doc.state.left[3])
    out = tmp_path / "editor.png"
    app.screenshot(str(out))
    image = pygame.surfarray.array3d(pygame.image.load(str(out)))
    assert np.array_equal(image, pygame.surfarray.array3d(app.screen))
    from coil_lab.ui.palette import COLOURS

    start = app.doc.state.start_position
    checked = 0
    for side in (LEFT, RIGHT):
        for p in app.doc.state.side(side):
            x, y = app.to_screen([p])[0]
            if app.canvas.rect.inflate(-80, -80).collidepoint(x, y) and np.hypot(*(p - start)) > 3:
                # the cone's colour a little off its centre (the centre has a white tip)
                px_colour = image[int(round(x + 2)), int(round(y))]
                assert np.abs(px_colour - np.array(COLOURS[side])).max() < 40, (side, px_colour)
                checked += 1
    assert checked >= 10


def test_cli_editor_screenshot(tmp_path, tracks_copy):
    from coil_lab.cli import main

    out = tmp_path / "oval.png"
    assert main(["editor", "oval", "--screenshot", str(out), "--size", "1000x700"]) == 0
    assert pygame.image.load(str(out)).get_size() == (1000, 700)
