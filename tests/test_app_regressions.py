"""Regression tests for the app bugs a teacher hit in the first ten minutes (issue 11), each driving the real
window (SDL's dummy driver) with posted events and checking what it shows."""

from __future__ import annotations

import zipfile
from types import SimpleNamespace

import numpy as np
import pygame
import pygame_gui
import pytest

from tests.helpers.app_window import DT, click, frames, key, make, move_mouse, pixels, tap, until


@pytest.fixture(autouse=True)
def _settings_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))


def _expanded_list(menu):
    state = menu.menu_states["expanded"]
    return state.options_selection_list


def _pick(app, menu, text: str) -> None:
    """Open a drop-down with a click and click the option reading ``text``."""
    click(menu)
    frames(app, 2)
    options = _expanded_list(menu)
    if options.scroll_bar is not None:  # the last options are below the fold: scroll to them
        options.scroll_bar.set_scroll_from_start_percentage(1.0)
        frames(app, 3)
    button = next(i["button_element"] for i in options.item_list if i["text"] == text)
    click(button)
    frames(app, 4)  # click -> list selection -> menu changed -> the sidebar's action


def test_a_closed_dropdown_leaves_nothing_painted_over_the_sidebar():
    app = make(mode="watch")
    app.clock.paused = True
    frames(app, 3)
    move_mouse((5, 5))
    frames(app, 3)
    before = pixels(app, app.sidebar.rect)
    menu = app.sidebar._by_id["track"]
    click(menu)  # its list opens over the widgets below
    frames(app, 3)
    assert (pixels(app, app.sidebar.rect) != before).any(axis=2).sum() > 2000
    click((app.view_rect.centerx, app.view_rect.centery))  # clicking elsewhere closes it
    frames(app, 2)
    move_mouse((5, 5))
    frames(app, 3)
    assert np.array_equal(pixels(app, app.sidebar.rect), before)


@pytest.mark.slow
def test_a_tooltip_leaves_nothing_behind():
    app = make(mode="watch")
    app.clock.paused = True
    frames(app, 3)
    move_mouse((5, 5))
    frames(app, 3)
    before = pixels(app, app.sidebar.rect)
    move_mouse(app.sidebar._by_id["reset"].rect.center)
    frames(app, 120)  # long enough for the tool tip
    move_mouse((5, 5))
    frames(app, 5)
    assert np.array_equal(pixels(app, app.sidebar.rect), before)


@pytest.mark.slow
def test_after_a_crash_the_wheel_button_says_take_the_wheel_and_takes_it():
    app = make(mode="watch")
    run = app.run
    frames(app, 10)
    click(app.sidebar._by_id["wheel"])
    frames(app, 2)
    assert run.human_driving and app.sidebar._by_id["wheel"].text == "Hand back"
    key(pygame.K_LEFT)
    until(app, lambda: run.episodes == 1, 2000)
    key(pygame.K_LEFT, down=False)
    frames(app, 2)
    assert run.episodes == 1 and not run.human_driving
    assert app.sidebar._by_id["wheel"].text == "Take the wheel"
    click(app.sidebar._by_id["wheel"])
    frames(app, 2)
    assert run.human_driving  # the click took the wheel, as its label said


@pytest.mark.slow
def test_a_bad_track_file_keeps_the_track_menu_on_the_track_driven(tmp_path):
    bad = tmp_path / "broken.json"
    bad.write_text('{"format": "coil-lab-track", "version": 1, "left": [[0, 0]]}')
    app = make(mode="watch", track="summit")
    frames(app, 2)
    _pick(app, app.sidebar._by_id["track"], "Open file…")
    dialog = app.sidebar.file_dialog
    assert dialog is not None
    pygame.event.post(pygame.event.Event(pygame_gui.UI_FILE_DIALOG_PATH_PICKED, text=str(bad), ui_element=dialog))
    frames(app, 3)
    assert app.track.name == "summit"
    assert any("broken.json" in t[0] for t in app.toasts)
    assert app.sidebar._by_id["track"].selected_option[1] == "track:summit"


def _on_a_curve(app, run, limit=4000):
    return until(app, lambda: run.last is not None and abs(run.last.applied) > 12.0, limit)


@pytest.mark.slow
def test_taking_the_wheel_in_a_curve_keeps_the_agents_angle_until_you_steer():
    app = make(mode="watch", track="summit")
    run = app.run
    _on_a_curve(app, run)
    angle = run.last.applied
    assert abs(angle) > 12.0
    tap(app, pygame.K_h, "h", n=1)
    frames(app, 1)
    human = [r.human for r in list(run.history)[-2:]]
    assert run.human_driving and all(h is not None for h in human)
    assert human[0] == pytest.approx(angle, abs=1e-6)  # not 0°: the wheel starts where the agent had it
    frames(app, 20)
    assert run.last.human == pytest.approx(angle)  # no key: the wheel stays put
    key(pygame.K_LEFT)
    frames(app, 1)  # one step held: the wheel (back at 90°/s since issue 28) is not yet at the centre
    key(pygame.K_LEFT, down=False)
    frames(app, 1)
    held = run.last.human
    assert held > angle
    frames(app, 5)
    assert abs(run.last.human) < abs(held)  # once you steered, a released wheel returns towards the centre
    tap(app, pygame.K_LEFT, n=1)
    tap(app, pygame.K_DOWN, n=2)  # Down straightens it at once
    assert run.last.human == pytest.approx(0.0)


@pytest.mark.slow
def test_the_leaderboard_keeps_the_last_lap_after_a_finished_episode():
    app = make(mode="compare", drivers=["guide:centre", "guide:racing"], laps=1, track="lagoon")
    frames(app, 2)
    until(app, lambda: all(r.episodes >= 1 for r in app.runs), 400, steps_per_frame=60)
    frames(app, 2)
    rows = app.painter.shown["leaderboard"]
    assert all(r["laps"] >= 1 for r in rows)
    assert all(r["last"] is not None and r["last"] > 0 for r in rows)  # not blank after the episode restarted
    assert {r["name"] for r in rows} == {"Guide (centre)", "Guide (racing)"}


class FakeCoil:
    """A driver with a COIL observation layout (one centre guide) that steers as that guide does."""

    name = "fake coil"

    def __init__(self):
        from coil_lab.guides import guide_from_spec

        self.layout = SimpleNamespace(guides=["centre"])
        self.guide = guide_from_spec("centre")

    def reset(self):
        self.guide.reset()

    def act(self, obs, info):
        return float(self.guide.act(obs, info)) + 3.0


def test_at_step_0_the_observation_panel_shows_the_guide_value_the_needle_shows():
    app = make(mode="watch", track="harbour")
    run = app.run
    run.agent = FakeCoil()
    app.clock.paused = True
    frames(app, 1)
    assert run.total_steps == 0
    g = app.overlays.shown["guides"][0][1]
    assert abs(g) > 0.05  # the start is not dead straight here
    rows = app.painter.shown["observation"]
    guide_row = rows[-1]
    assert guide_row[0] == "21" and f"{g:+.1f}°" in guide_row[1]
    assert app.dial_shown["guides"][0][1] == g


def test_load_errors_name_the_file_or_guide_once(tmp_path):
    from coil_lab.app.driver_choices import load_driver

    note = load_driver("guide:nosuch").note
    assert note.count("nosuch") == 1 and "centre guide drives instead" in note
    model = tmp_path / "x.zip"
    with zipfile.ZipFile(model, "w") as z:
        z.writestr("data", "{}")
    note = load_driver(str(model)).note
    assert note is not None and note.count("x.zip") == 1 and "metadata" in note  # not "x.zip: x.zip: ..."
    note = load_driver("models/nothing-here.zip").note
    assert note.count("nothing-here.zip") == 1


def test_checked_overlay_boxes_draw_a_tick_not_a_missing_glyph():
    app = make(mode="watch")
    frames(app, 2)
    box = app.sidebar._by_id["layer:fov"]
    assert box.get_state()
    symbol = box.check_symbol
    font = box.font
    tick = pygame.surfarray.array2d(font.render_premul(symbol, (255, 255, 255)))
    missing = pygame.surfarray.array2d(font.render_premul("\U0010fffd", (255, 255, 255)))
    assert tick.shape != missing.shape or not np.array_equal(tick, missing)


def test_record_with_a_model_that_cannot_load_fails_and_writes_nothing(tmp_path, capsys):
    from coil_lab.cli import main

    out = tmp_path / "run.gif"
    rc = main(["watch", "--policy", str(tmp_path / "missing.zip"), "--track", "lagoon", "--record", str(out),
               "--frames", "5"])
    assert rc != 0 and not out.exists()
    err = capsys.readouterr().err
    assert "missing.zip" in err and "nothing recorded" in err


@pytest.mark.slow
def test_record_by_default_lasts_a_lap_and_says_so(tmp_path):
    from coil_lab.app.app import AppOptions
    from coil_lab.app.main import record, summary_line

    out = tmp_path / "lap.gif"
    summary = record(AppOptions(mode="watch", drivers=["guide:centre"], track="lagoon", size=(640, 480),
                                remember=False), out, fps=4)
    assert summary["laps"] == {"Guide (centre)": 1}
    line = summary_line(summary)
    assert "Guide (centre): 1 lap (" in line and "[0]" not in line
    assert out.exists()


def test_the_first_frame_reports_the_frame_rate_it_runs_at():
    app = make(mode="watch")
    app.frame(DT)
    msg = app.rates_text()
    assert msg.startswith("60 fps") and "steps/s" in msg and not msg.startswith("1 fps")
    assert " 0 steps/s" not in msg
