"""The track editor window, driven by posted mouse and keyboard events under SDL_VIDEODRIVER=dummy."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pygame
import pygame_gui
import pytest

from coil_lab.tracks import export_fs_csv, import_fs_csv, load_track, load_track_json, tracks_dir, validate_track
from track_editor.app import EditorApp
from track_editor.document import LEFT, RIGHT
from track_editor.drive import test_drive

SHIPPED = tracks_dir()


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
    editor.camera.scale = 12.0
    editor.step()
    yield editor
    pygame.quit()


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
    assert app._dialog is not None, "no file dialog is open"
    post(pygame_gui.UI_FILE_DIALOG_PATH_PICKED, text=str(path), ui_element=app._dialog,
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
    assert app.drive.done and app.drive.result.finished, app.drive.result.summary()
    assert "lapped" in app.status
    key(app, pygame.K_ESCAPE)
    assert app.drive is None


def test_snap_and_slider_rebuild_the_cones(app):
    draw_loop(app)
    assert np.allclose(app.doc.state.control_points % 0.5, 0) or np.allclose(
        (app.doc.state.control_points % 0.5) % 0.5, 0, atol=1e-9)
    n = len(app.doc.state.left)
    post(pygame_gui.UI_HORIZONTAL_SLIDER_MOVED, value=1.0, ui_element=app.widgets["spacing"],
         ui_object_id="#spacing")
    app.step()
    assert app.doc.state.spacing == pytest.approx(1.0)
    assert len(app.doc.state.left) > n
    key(app, pygame.K_RIGHTBRACKET)
    assert app.doc.state.width == pytest.approx(2.6)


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
    assert "narrower than the car" in problems[0].message
    assert np.allclose(problems[0].point, app.doc.state.left[i], atol=1e-3)
    # Space refuses to test-drive an invalid track and says why.
    key(app, pygame.K_SPACE)
    assert app.drive is None and app.status_error and "fix the track first" in app.status
    # Clicking the problem in the panel centres the view on the spot.
    app.step()
    rect, point = app._problem_rects[0]
    post(pygame.MOUSEBUTTONDOWN, pos=rect.center, button=1)
    post(pygame.MOUSEBUTTONUP, pos=rect.center, button=1)
    app.step()
    assert np.allclose(app.camera.centre, point)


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
    drag(app, grab, grab + (0.5, 0.5))  # snap is on: the grabbed cone lands on the 0.5 m grid
    new = app.doc.state.left[inside[0]]
    assert np.allclose(new % 0.5, 0) and np.hypot(*(new - grab - 0.5)) < 0.5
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
    app.camera.scale = 40.0  # zoomed in, a click between two cones lands on neither
    spot = (s.left[10] + s.left[11]) / 2 + (0.02, 0.0)
    app.camera.centre = spot.copy()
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
    assert path.read_bytes() == original and isinstance(app._dialog, pygame_gui.windows.UIConfirmationDialog)
    post(pygame_gui.UI_CONFIRMATION_DIALOG_CONFIRMED, ui_element=app._dialog, ui_object_id="#confirmation_dialog")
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
    press_button(app, app.widgets["import_original"])
    pick_file(app, orig)
    entry, _ = app._prompt_buttons["entry"]
    entry.set_text("0.5")
    press_button(app, app._prompt_buttons["ok"][0])
    from coil_lab.tracks import import_original_csv

    ref2 = import_original_csv(orig, 0.5)
    assert np.array_equal(app.doc.state.left, ref2.left) and np.array_equal(app.doc.state.right, ref2.right)


def test_generate_new_and_unsaved_changes_prompt_on_quit(app):
    app.widgets["seed"].set_text("5")
    key(app, pygame.K_g, ctrl=True)
    assert app.doc.valid and app.doc.state.has_centre_line
    assert "seed 5" in app.status
    drag(app, app.doc.state.control_points[0], app.doc.state.control_points[0] + (0.5, 0.5))
    assert app.doc.dirty
    post(pygame.QUIT)
    app.step()
    assert app.running and app._prompt is not None  # asks instead of quitting
    press_button(app, app._prompt_buttons["cancel"][0])
    assert app.running and app._prompt is None
    post(pygame.QUIT)
    app.step()
    press_button(app, app._prompt_buttons["discard"][0])
    assert not app.running


def test_help_overlay_lists_every_key(app):
    key(app, pygame.K_F1)
    assert app.show_help
    from track_editor.app import HELP, TOOLS

    keys = " ".join(k for _, rows in HELP for k, _ in rows)
    for _label, letter, _tip in TOOLS.values():
        assert letter.upper() in keys
    for needed in ("Ctrl-Z", "Ctrl-S", "Space", "G", "S", "F", "wheel", "right click"):
        assert needed in keys
    key(app, pygame.K_ESCAPE)
    assert not app.show_help


def test_screenshot(app, tmp_path):
    draw_loop(app)
    out = tmp_path / "editor.png"
    app.screenshot(str(out))
    image = pygame.image.load(str(out))
    assert image.get_size() == (1200, 800)
    _ = (RIGHT,)


def test_cli_editor_screenshot(tmp_path, tracks_copy):
    from coil_lab.cli import main

    out = tmp_path / "oval.png"
    assert main(["editor", "oval", "--screenshot", str(out), "--size", "1000x700"]) == 0
    assert pygame.image.load(str(out)).get_size() == (1000, 700)
