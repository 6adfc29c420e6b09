"""Issue 28, the app: a window that fits the screen with the text following it (and the editor's CLI taking the
app's window options), and item 7's small faults — the observation panel's number 21 and the dial's G are
one step's value, the dial's decimal point never vanishes, the HUD fits at UI scale 0.6, and a lesson
command's output keeps its table's heading."""

from __future__ import annotations

import pygame
import pytest

from coil_lab.app.app import App, AppOptions
from coil_lab.app.loading import auto_scale, fitting_size
from coil_lab.ui import text


def test_the_window_fits_the_screen_and_the_text_follows_it():
    assert fitting_size((1920, 1080)) == (1632, 918)
    assert fitting_size((3840, 2160)) == (3264, 1836)
    assert fitting_size((1024, 600)) == (983, 540)  # a netbook: all it can hold, room left for its panels
    assert fitting_size((1366, 768)) == (1280, 691)
    assert fitting_size((1920, 1080), size=(3000, 2000)) == (1843, 972)  # a --size larger than the screen
    assert auto_scale(fitting_size((3840, 2160))) == pytest.approx(2.55)
    assert auto_scale(fitting_size((1920, 1080))) == pytest.approx(1.275)


def test_the_app_opens_at_the_fitting_size_with_its_scale(tmp_path, monkeypatch):
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path))
    pygame.display.init()
    desktop = pygame.display.get_desktop_sizes()[0]
    app = App(AppOptions(drivers=["guide:centre"], fit_screen=True, remember=False))
    try:
        assert app.screen.get_size() == fitting_size(desktop)
        assert text.get_scale() == pytest.approx(min(auto_scale(fitting_size(desktop)),
                                                     app.ui_scale_for(app.screen.get_size())))
    finally:
        app.close()
    app = App(AppOptions(drivers=["guide:centre"], fit_screen=True, ui_scale=0.8, remember=False))
    try:  # an explicit --ui-scale still wins: it multiplies the screen's scale
        assert text.get_scale() == pytest.approx(app.ui_scale_for(app.screen.get_size()))
        assert app.ui_factor == 0.8
    finally:
        app.close()


def test_the_editor_takes_the_apps_window_options(tmp_path, monkeypatch, capsys):
    from coil_lab.cli import main

    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path))
    out = tmp_path / "e.png"
    assert main(["editor", "oval", "--size", "300x200", "--screenshot", str(out)]) == 2
    assert "--size '300x200': the app needs at least 640x480" in capsys.readouterr().err
    assert main(["editor", "oval", "--ui-scale", "9", "--screenshot", str(out)]) == 2
    assert "--ui-scale 9: expected a factor from 0.6 to 2.5" in capsys.readouterr().err
    assert main(["editor", "oval", "--size", "2200x1400", "--ui-scale", "2", "--screenshot", str(out)]) == 0
    assert pygame.image.load(str(out)).get_size() == (2200, 1400)


@pytest.fixture
def coil_app(tmp_path, monkeypatch):
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path))
    made = []

    def make(size=(1280, 720), ui_scale=None):
        app = App(AppOptions(drivers=["coil"], track="lagoon", size=size, ui_scale=ui_scale, remember=False,
                             fixed_dt=1 / 30, headless=True))
        made.append(app)
        return app

    yield make
    for app in made:
        app.close()


def test_observation_number_21_and_the_dials_g_are_the_same_steps(coil_app):
    from coil_lab.app.observation import observation_rows

    app = coil_app()
    assert app.run.choice.kind == "coil", app.notes
    for _ in range(45):
        app.frame(1 / 30)
        guide_row = observation_rows(app.run, False)[-1][1]  # "guide centre: +12.3°"
        g = app.dial_shown["guides"][0][1]
        assert guide_row.endswith(f"{g:+.1f}°"), (guide_row, g)
        # and the rows above it are that step's observation: the one the driver's steering was chosen on
        assert app.run.decided_on is not None and app.run.decided_on is not app.run.info["perception"]


@pytest.mark.parametrize("size, decimals", [((800, 500), False), ((1920, 1080), True)])
def test_the_dials_values_never_lose_their_decimal_point(coil_app, size, decimals):
    app = coil_app(size)
    for _ in range(30):
        app.frame(1 / 30)
    labels = app.dial_shown["labels"]
    assert labels and all(label.endswith("°") for label in labels)
    assert all(("." in label) == decimals for label in labels), labels  # whole degrees where a point vanishes


def test_the_hud_fits_its_card_at_ui_scale_06(coil_app):
    from coil_lab.app import hud

    app = coil_app(ui_scale=0.6)
    assert text.get_scale() == pytest.approx(0.6)
    app.run.episode_return, app.run.step_reward = 104.0, -0.011
    room = hud.hud_width() - 2 * text.px(12) - text.px(96)
    for _, value, _ in hud.hud_rows(app.run):
        shown, size = hud.fitted(value, room)
        assert text.width(shown, size, True) <= room, (value, shown)
    shown, _ = hud.fitted("step -0.011   episode +104.0", room)
    assert "episode +104.0" in shown
    surf = pygame.Surface((600, 400))
    surf.fill((0, 0, 0))
    rect = hud.draw_hud(surf, (0, 0), app.run, app.clock)
    edge = pygame.Rect(rect.right, 0, 600 - rect.right, rect.height)  # nothing drawn right of the card
    assert pygame.mask.from_threshold(surf.subsurface(edge), (0, 0, 0), (1, 1, 1, 255)).count() == \
        edge.width * edge.height


def test_a_lesson_commands_output_keeps_its_tables_heading():
    from coil_lab.app.lesson_menu import tail_with_heading

    out = ["Lesson 2: What the car sees", "", "Its observation, 20 numbers:",
           *[f"   left_r{i} = -0.5{i}  (1.50 m)" for i in range(1, 11)], "", "Figure: x.png", "finished in 1 s"]
    shown = tail_with_heading(out, 9)
    assert len(shown) == 9 and shown[0] == "Its observation, 20 numbers:" and shown[-1] == "finished in 1 s"
    assert shown[1:] == out[-8:]
    assert tail_with_heading(out, 40) == out
    assert tail_with_heading(out, 2) == out[-2:]  # the tail is not in a table: as it was
