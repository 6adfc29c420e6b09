"""The classroom's third pass: nothing lost to a stray key (Esc closes what is open first, a quit asks when
there is something to lose), the app's options on ``python main.py``, fullscreen, the real rate beside the
chosen one, holdable keyboard steering, one editor per file."""

from __future__ import annotations

import pygame
import pytest

from tests.helpers.app_window import click, frames, key, make, tap


@pytest.fixture(autouse=True)
def _settings_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))


def _expanded(menu) -> bool:
    return menu.current_state is menu.menu_states["expanded"]


def test_esc_closes_an_open_list_first_then_asks_and_a_second_esc_stays():
    app = make(mode="watch", drivers=["guide:racing"], track="summit", size=(1280, 720))
    frames(app, 3)
    menu = app.sidebar._by_id["track"]
    click(menu)
    frames(app, 3)
    assert _expanded(app.sidebar._by_id["track"])
    tap(app, pygame.K_ESCAPE, n=3)
    assert app.running and app.quit_question is None
    assert not any(_expanded(el) for el in app.sidebar.elements if hasattr(el, "menu_states"))
    tap(app, pygame.K_ESCAPE, n=2)  # nothing open: Esc asks, it never quits at once
    assert app.running and app.quit_question is not None and "quit_question" in app.painter.shown
    steps = app.clock.steps
    frames(app, 10)
    assert app.clock.steps == steps  # the simulation waits for the answer
    tap(app, pygame.K_LEFT, n=2)  # other keys do nothing while it is asked (no takeover)
    assert not app.run.human_driving and app.quit_question is not None
    tap(app, pygame.K_ESCAPE, n=2)
    assert app.running and app.quit_question is None
    frames(app, 5)
    assert app.clock.steps > steps
    tap(app, pygame.K_ESCAPE, n=1)
    tap(app, pygame.K_RETURN, n=1)
    assert not app.running
    app.close()


def test_esc_closes_the_file_dialog_even_with_its_text_field_focused():
    app = make(mode="watch")
    frames(app, 3)
    app.sidebar.open_file("track")
    frames(app, 3)
    app.manager.set_focus_set(app.sidebar.file_dialog.file_path_text_line)
    tap(app, pygame.K_ESCAPE, n=2)
    assert app.sidebar.file_dialog is None and app.running and app.quit_question is None
    app.close()


def test_q_quits_at_once_with_nothing_to_lose_and_asks_after_you_drove():
    app = make(mode="watch")
    frames(app, 5)
    tap(app, pygame.K_q, "q")
    assert not app.running
    app.close()

    app = make(mode="drive", drivers=["human"])
    frames(app, 2)
    key(pygame.K_UP)
    frames(app, 2)
    key(pygame.K_UP, down=False)
    frames(app, 60)
    assert app.run.human_steps > 0
    pygame.event.post(pygame.event.Event(pygame.QUIT))  # the window's close button asks too
    frames(app, 2)
    assert app.running and app.quit_question and "your drive" in app.quit_question[0]
    tap(app, pygame.K_n, "n")
    assert app.running and app.quit_question is None
    tap(app, pygame.K_q, "q")
    assert app.running and app.quit_question
    tap(app, pygame.K_q, "q")
    assert not app.running
    app.close()


def test_a_recording_in_progress_is_named_in_the_question(tmp_path):
    app = make(mode="watch", output_dir=str(tmp_path))
    frames(app, 2)
    tap(app, pygame.K_v, "v", n=5)
    assert app.recorder is not None
    tap(app, pygame.K_q, "q")
    assert app.running and "MP4 being recorded" in app.quit_question[0]
    tap(app, pygame.K_ESCAPE)
    tap(app, pygame.K_v, "v")  # stopped: written in the background, nothing to lose
    tap(app, pygame.K_q, "q")
    assert not app.running
    app.close()


@pytest.mark.slow
def test_python_main_takes_the_app_options_and_f11_toggles_fullscreen(monkeypatch):
    import coil_lab.app.app as app_module
    from coil_lab.cli import main

    seen = {}
    original = app_module.App.run_loop

    def spy(self, max_frames=None):
        seen["size"] = self.screen.get_size()
        seen["factor"] = self.ui_factor
        tap(self, pygame.K_F11, n=2)
        seen["full"] = (self.fullscreen, self.screen.get_size(), self.sidebar.rect.right)
        tap(self, pygame.K_F11, n=2)
        seen["back"] = (self.fullscreen, self.screen.get_size())
        return original(self, max_frames)

    monkeypatch.setattr(app_module.App, "run_loop", spy)
    assert main(["--ui-scale", "2", "--size", "1024x600", "--frames", "3"]) == 0
    assert seen["size"] == (1024, 600) and seen["factor"] == 2.0
    desktop = pygame.display.get_desktop_sizes()[0] if pygame.display.get_init() else (1024, 768)
    full, size, right = seen["full"]
    assert full and size == tuple(desktop) and right == size[0]  # the layout follows the new size
    assert seen["back"] == (False, (1024, 600))
    assert main(["--frames", "2"]) == 0  # no --size: a window that fits the screen (the dummy's 1024x768)
    assert seen["size"][0] <= 1024 * 0.96 and seen["size"][1] <= 768 * 0.9


def test_bad_app_options_on_python_main_are_one_line(capsys):
    from coil_lab.cli import main

    assert main(["--ui-scale", "9", "--frames", "1"]) == 2
    assert "--ui-scale 9: expected a factor from 0.6 to 2.5" in capsys.readouterr().err
    assert main(["--size", "big", "--frames", "1"]) == 2
    assert "--size 'big'" in capsys.readouterr().err


def test_fit_to_screen():
    from coil_lab.app.app import fit_to_screen

    assert fit_to_screen((1280, 720), (1024, 600)) == (983, 540)
    assert fit_to_screen((1280, 720), (3840, 2160)) == (1280, 720)
    assert fit_to_screen((1280, 720), (640, 480)) == (640, 480)


@pytest.mark.slow
@pytest.mark.parametrize("size, factor", [((1920, 1080), 2.0), ((1024, 600), 1.0), ((1024, 600), 2.0),
                                          ((3840, 2160), 1.0)])
def test_at_any_scale_the_sidebar_scrolls_to_its_last_widget_and_the_strip_does_not_overlap(size, factor):
    from coil_lab.app.app import max_scale
    from coil_lab.ui import text

    app = make(mode="watch", drivers=["guide:racing"], track="summit", size=size, ui_scale=factor)
    frames(app, 3)
    side = app.sidebar
    assert side.width <= 0.4 * size[0] + 1 and text.get_scale() <= max_scale(size) + 1e-9
    help_button = side._by_id["help"]
    if help_button.rect.bottom > size[1]:  # cut off: the wheel over the sidebar brings it into view
        click((side.rect.centerx, size[1] // 2), button=0)
        for _ in range(40):
            pygame.event.post(pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=-1, flipped=False))
        frames(app, 2)
        assert side.scroll == side.max_scroll > 0
    help_button = side._by_id["help"]
    assert 0 <= help_button.rect.top and help_button.rect.bottom <= size[1]
    # the strip's top row: the chart's title never runs into the rates, the dial's rows never into each other
    frames(app, 30)
    plan = app.painter.plan
    if plan.bottom is not None:
        rates, title = app.painter.shown["rates"], app.painter.chart.title
        chart_w = plan.bottom.width - text.px(170) - text.px(8)  # the dial's width and the gap
        assert text.width(title, 12, True) + text.width(rates, 11) + text.px(32) <= chart_w, (title, rates)


def test_the_dial_shows_every_guide_and_names_you_y_when_you_drive():
    app = make(mode="watch", drivers=["guide:centre"], guides=["centre", "racing"], track="summit")
    frames(app, 20)
    assert [n for n, _ in app.dial_shown["guides"]] == ["centre", "racing"]
    tap(app, pygame.K_t, "t", n=5)  # T takes the wheel (a tap of Left no longer does: issue 28)
    assert app.run.human_driving and app.dial_shown["driver"] is not None and "delta" in app.dial_shown
    app.close()


@pytest.mark.slow
def test_the_rates_say_when_the_simulation_falls_behind_the_chosen_speed():
    app = make(mode="watch")
    for _ in range(40):  # frames of 0.4 s: more than a frame may owe, so the simulation runs slower than ×2
        app.frame(0.4)
    assert app.clock_behind() and app.real_speed() < 1.8
    assert "real ×" in app.rates_text() and "can't keep up" in app.rates_text()
    assert "real ×" in app.painter.shown["rates"]
    fast = make(mode="watch")
    for _ in range(60):
        fast.frame(1 / 60)
    assert not fast.clock_behind() and "real" not in fast.rates_text()


def _drive(app):
    frames(app, 2)
    tap(app, pygame.K_UP, n=30)  # drive mode waits for the first key
    return app.run


@pytest.mark.slow
def test_keyboard_steering_a_student_can_hold():
    app = make(mode="drive", drivers=["human"], track="summit", time_warp=2.0)  # x2: 60 steps a second
    run = _drive(app)
    assert app.clock.time_warp == 2.0 and run.last.human == 0.0
    tap(app, pygame.K_LEFT, n=1)  # a tap (down and up in one frame) still turns the wheel
    assert run.last.human >= 1.5  # its 5°, less one step of the return (90°/s since issue 28)
    frames(app, 30)  # and then the wheel comes back to the centre
    assert run.last.human == pytest.approx(0.0)
    key(pygame.K_LEFT)
    frames(app, 9)  # a hold of 0.15 s: a small correction, not 30 degrees
    short = run.last.human
    assert 5.0 <= short <= 18.0, short
    frames(app, 60)  # a hold of 1.15 s (2.3 simulated): full lock (40°/s at most since issue 28)
    assert run.last.human == pytest.approx(run.config.sim.car.max_steer_deg)
    key(pygame.K_LEFT, down=False)
    frames(app, 10)
    half = run.human.steering
    assert 0.0 < half < 80.0  # returning smoothly, not snapping
    frames(app, 120)
    assert run.human.steering == pytest.approx(0.0)
    app.close()


@pytest.fixture
def other_editor(tmp_path):
    """A live process that claims a copy of lagoon.json, as a second editor window would."""
    import json
    import subprocess
    import sys

    from coil_lab.tracks.library import PROJECT_ROOT
    from coil_lab.ui import editor_claims as locks

    path = tmp_path / "lagoon.json"
    path.write_bytes((PROJECT_ROOT / "tracks" / "lagoon.json").read_bytes())
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    claim = locks._claim_file(path)
    claim.parent.mkdir(parents=True, exist_ok=True)
    claim.write_text(json.dumps({"pid": proc.pid, "path": str(path)}))
    yield path, proc.pid
    proc.kill()
    proc.wait()


def test_e_refuses_a_second_editor_on_a_file_already_open(other_editor):
    path, pid = other_editor
    app = make(mode="watch", track=str(path))
    started = []
    app.launch = started.append
    frames(app, 2)
    tap(app, pygame.K_e, "e")
    assert not started and any(f"process {pid}" in t[0] and "already open" in t[0] for t in app.toasts)


def test_e_twice_from_one_app_starts_one_editor(tmp_path, monkeypatch):
    import subprocess

    from coil_lab.tracks.library import PROJECT_ROOT

    path = tmp_path / "summit.json"
    path.write_bytes((PROJECT_ROOT / "tracks" / "summit.json").read_bytes())
    started = []

    class Running:
        def __init__(self, cmd):
            started.append(cmd)

        def poll(self):
            return None

    monkeypatch.setattr(subprocess, "Popen", Running)
    app = make(mode="watch", track=str(path))
    frames(app, 2)
    tap(app, pygame.K_e, "e")
    tap(app, pygame.K_e, "e")
    assert len(started) == 1 and any("already open in the track editor" in t[0] for t in app.toasts)


def test_an_editor_will_not_open_or_save_over_a_file_another_editor_has_open(other_editor, tmp_path):
    from coil_lab.ui import editor_claims as locks
    from track_editor.app import EditorApp

    path, pid = other_editor
    editor = EditorApp(size=(1200, 800))
    assert not editor.open_path(str(path)) and editor.status_error and f"process {pid}" in editor.status
    assert not editor.save_to(str(path)) and "not saved" in editor.status
    mine = tmp_path / "mine.json"
    mine.write_bytes(path.read_bytes())
    assert editor.open_path(str(mine))
    editor.step()
    assert locks.holder(mine) is None and locks._claim_file(mine).exists()  # claimed, by this process
    editor.release_claims()
    assert not locks._claim_file(mine).exists()
    pygame.display.quit()


def test_the_lesson_menu_shows_a_lessons_steps_runs_them_and_checks_the_exercise():
    import sys

    app = make(mode="watch", track="lagoon")
    frames(app, 2)
    tap(app, pygame.K_F3, n=2)
    menu = app.lessons
    assert menu.visible and menu.lesson is None and "lesson_menu" in app.painter.shown
    steps = app.clock.steps
    tap(app, pygame.K_3, "3", n=2)  # lesson 3: its goals and steps from its README
    assert menu.lesson == 3 and menu.commands()[0] == (1, ["lesson", "3"])
    assert app.clock.steps == steps  # the app waits while the menu is open
    tap(app, pygame.K_RETURN, n=3)  # step 1 sets the app up as `lesson 3` opens it: three guides on harbour
    assert not menu.visible and app.mode == "compare" and app.track.name == "harbour"
    assert [r.choice.label for r in app.runs] == ["Guide (centre)", "Guide (racing)", "Guide (straights)"]
    assert menu.current == 3 and any("lesson 3" in t[0] for t in app.toasts)
    frames(app, 5)
    assert app.clock.steps > steps
    menu.command_for = lambda argv: [sys.executable, "-c", f"print('ran', {' '.join(argv)!r})"]
    tap(app, pygame.K_F3, n=2)
    assert menu.visible and menu.lesson == 3
    tap(app, pygame.K_DOWN, n=1)
    assert menu.commands()[menu.choice][1] == ["lesson", "3", "--headless"]
    tap(app, pygame.K_RETURN, n=1)  # a headless step runs beside the app, its output in the panel
    assert menu.job.wait(60) == 0
    frames(app, 2)
    assert menu.job.lines == ["ran lesson 3 --headless"] and menu.visible
    tap(app, pygame.K_c, "c", n=1)  # C: the exercise's check
    assert menu.job.wait(60) == 0 and menu.job.argv == ["lesson", "check", "3"]
    tap(app, pygame.K_ESCAPE, n=1)
    tap(app, pygame.K_ESCAPE, n=1)
    assert not menu.visible and app.running and app.quit_question is None
    app.close()


def test_a_command_the_app_cannot_run_says_why_and_changes_nothing():
    app = make(mode="watch", track="lagoon")
    frames(app, 2)
    before = (app.mode, app.track.name, [r.choice.label for r in app.runs])
    for argv, why in ((["tracks", "list"], "invalid choice: 'tracks'"), (["watch", "--laps", "x"], "'x' is not an integer"),
                      (["watch", "--bogus"], "unrecognized arguments: --bogus")):
        assert app.apply_command(argv) is False
        assert why in app.toasts[-1][0] and app.toasts[-1][0].startswith(f"python main.py {' '.join(argv)}: ")
    assert (app.mode, app.track.name, [r.choice.label for r in app.runs]) == before
    assert app.apply_command(["compare", "guide:centre", "guide:racing", "--track", "summit"])
    assert app.mode == "compare" and app.track.name == "summit" and len(app.runs) == 2
    app.close()


def test_lesson_n_opens_the_app_with_its_menu(monkeypatch):
    import coil_lab.app.app as app_module
    from coil_lab.cli import main

    seen = {}
    original = app_module.App.run_loop

    def spy(self, max_frames=None):
        seen["menu"] = (self.lessons.visible, self.lessons.lesson, self.mode, self.track.name)
        return original(self, 2)

    monkeypatch.setattr(app_module.App, "run_loop", spy)
    assert main(["lesson", "3", "--app"]) == 0
    assert seen["menu"] == (True, 3, "compare", "harbour")


@pytest.mark.parametrize("page", [0, 1])
def test_the_help_fits_its_page_at_ui_scale_2_in_a_1080p_window(page):
    from coil_lab.app import helpscreen
    from coil_lab.ui import text

    app = make(mode="watch", drivers=["guide:racing"], size=(1920, 1080), ui_scale=2.0)
    frames(app, 2)
    scale = text.get_scale()
    app.help_visible, app.help_page = True, page
    frames(app, 2)
    assert text.get_scale() == scale  # drawn smaller, and the app's scale left as it was
    factor = helpscreen.last_factor
    assert factor < 1.0  # this page does not fit at scale 2.69 in a 1150-pixel view
    text.set_scale(scale * factor)
    try:
        assert helpscreen._page_fits(page, app.keymap, app.run, pygame.Rect((0, 0), app.view_rect.size))
    finally:
        text.set_scale(scale)
    app.close()
