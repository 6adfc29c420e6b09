"""The editor, fourth pass (issue 28): it opens at a size fitting the screen with F11 full screen, a centre line
too small for its cones is called that, and the status line says what a drag did. In the real window under
SDL_VIDEODRIVER=dummy (its screen is 1024×768), with posted events as tests/test_editor_app.py does."""

from __future__ import annotations

import math

import numpy as np
import pygame
import pytest

from tests.test_editor_app import click, drag, draw_loop, key, px  # the same posted-event helpers
from track_editor import callouts
from track_editor.app import EditorApp, editor_scale, fitting_size
from track_editor.panel import PANEL_W


@pytest.fixture(autouse=True)
def _settings_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))


@pytest.fixture
def fitted():
    """The editor as `python main.py editor` opens it: no size given."""
    editor = EditorApp()
    pygame.event.clear()
    editor.step()
    yield editor
    pygame.display.quit()


@pytest.fixture
def app():
    editor = EditorApp(size=(1200, 800))
    pygame.event.clear()
    editor.canvas.camera.scale = 12.0
    editor.step()
    yield editor
    pygame.display.quit()


def test_the_window_fits_the_screen_and_a_4k_screen_draws_it_twice_as_big():
    assert fitting_size((1920, 1080)) == (1632, 918)
    assert fitting_size((3840, 2160)) == (3264, 1836)
    assert fitting_size((1024, 600)) == (900, 552)  # never larger than a small screen
    assert editor_scale(fitting_size((3840, 2160)), 1.0) == 2  # sharp at 4K from the start, not once resized
    assert editor_scale((3840, 2160), 1.0) == 3  # and ×3 full screen


def test_with_no_size_the_editor_opens_at_the_size_fitting_its_screen(fitted):
    screen = pygame.display.get_desktop_sizes()[0]
    assert fitted.window.get_size() == fitting_size(screen) != (1360, 860)
    w, h = fitted.window.get_size()
    assert w <= screen[0] and h <= screen[1]
    assert fitted.canvas.rect.width == fitted.size[0] - PANEL_W


def test_f11_goes_full_screen_and_back_to_the_window(app):
    screen = pygame.display.get_desktop_sizes()[0]
    key(app, pygame.K_F11)
    assert app.fullscreen and app.window.get_size() == tuple(screen)
    assert app.canvas.rect.width == app.size[0] - PANEL_W  # laid out again for the new size
    assert "full screen" in app.status
    post_resize = pygame.event.Event(pygame.VIDEORESIZE, size=(700, 500), w=700, h=500)
    pygame.event.post(post_resize)
    app.step()
    assert app.window.get_size() == tuple(screen)  # full screen keeps the screen's size
    key(app, pygame.K_F11)
    assert not app.fullscreen and app.window.get_size() == (1200, 800)


def test_the_key_table_names_f11():
    from track_editor.keys import markdown

    assert "F11" in markdown() and "full screen" in markdown()


def test_a_centre_line_too_small_for_its_cones_says_the_loop_is_too_small(app):
    draw_loop(app, n=6, rx=2.6, ry=2.0)
    problems = app.doc.problems()
    assert problems and problems[0].code == "loop_too_small", [p.code for p in problems]
    for p in problems:
        title, sentence = callouts.plain(p)
        assert "draw a centre line" not in sentence, sentence  # it is drawn
    title, sentence = callouts.plain(problems[0])
    assert title == "Loop too small"
    got, wanted = (float(v) for v in __import__("re").findall(r"(\d+(?:\.\d+)?) m round", sentence))
    assert wanted > got > 10  # how big it is, and how big it should be
    app.step()
    assert any(p.code == "loop_too_small" for _, p in app.callouts.boxes)  # and that is what the canvas shows
    # the advice holds: a loop as big as it says has its cones
    s = app.doc.state
    scale = wanted / got * 1.05
    for i, p in enumerate(np.array(s.control_points)):
        app.doc.move_control_point(i, p * scale)
    assert all(p.code != "loop_too_small" and p.code != "too_few_cones" for p in app.doc.problems())


def test_cones_without_a_centre_line_still_ask_for_more_cones(app):
    key(app, pygame.K_l)
    for x in (0.0, 2.0):
        click(app, (x, 3.0))
    codes = [p.code for p in app.doc.problems()]
    assert "too_few_cones" in codes and "loop_too_small" not in codes
    title, sentence = callouts.plain(next(p for p in app.doc.problems() if p.code == "too_few_cones"))
    assert title == "Not enough cones" and "draw a centre line" in sentence


def test_the_status_line_says_what_a_drag_did_and_how_the_track_is_now(app):
    draw_loop(app)  # a valid loop, 22 m by 15 m
    assert app.doc.valid
    before = app.status
    assert "control point" in before and "added" in before
    ctrl = np.array(app.doc.state.control_points)
    key(app, pygame.K_c)
    drag(app, tuple(ctrl[0]), tuple(ctrl[0] + [2.0, 0.0]))
    assert app.status != before
    assert app.status.startswith("move control point 0: the track is valid"), app.status
    assert not app.status_error
    # a drag that breaks the track says so, in the callout's words
    drag(app, tuple(app.doc.state.control_points[3]), (5.0, -12.0))  # across the loop: the edges cross
    assert app.doc.problems()
    title, _ = callouts.plain(app.doc.problems()[0])
    assert app.status.startswith("move control point 3: " + title.lower()), app.status
    assert app.status_error
    # moving cones with the select tool: the same
    key(app, pygame.K_z, ctrl=True)
    key(app, pygame.K_v)
    cone = tuple(app.doc.state.left[2])
    click(app, cone)
    drag(app, cone, (cone[0] + 0.3, cone[1]))
    assert app.status.startswith("move 1 cone: "), app.status


def test_a_drag_shows_its_progress_while_it_lasts(app):
    draw_loop(app)
    ctrl = np.array(app.doc.state.control_points)
    key(app, pygame.K_c)
    pa, pb = px(app, tuple(ctrl[1])), px(app, tuple(ctrl[1] + [1.5, 1.5]))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=pa, button=1))
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=pb, rel=(0, 0), buttons=(1, 0, 0)))
    app.step()
    assert app.status == "moving control point 1"
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=pb, button=1))
    app.step()
    assert app.status.startswith("move control point 1:")
    assert math.isfinite(app.doc.state.control_points[1][0])
