"""The app in a classroom: UI scale, panels that make room for the car at any size, the help's concept page
(and the pause behind it), one name and colour per driver, the editor link, the paper world's clock."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pygame
import pytest

from coil_lab.app.app import auto_scale
from coil_lab.tracks.library import PROJECT_ROOT
from coil_lab.ui import text
from coil_lab.ui.car import draw_car
from tests.helpers.app_window import frames, make, tap


@pytest.fixture(autouse=True)
def _settings_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))


@pytest.mark.slow
def test_ui_scale_from_the_option_keys_and_the_settings_file(tmp_path):
    app = make(size=(1920, 1080), ui_scale=1.2, remember=True)
    frames(app, 2)
    assert text.get_scale() == pytest.approx(auto_scale((1920, 1080)) * 1.2) and auto_scale((1920, 1080)) == 1.5
    width = app.sidebar.width
    tap(app, pygame.K_EQUALS, "=", mod=pygame.KMOD_LCTRL, n=2)
    assert app.ui_factor > 1.2 and app.sidebar.width > width
    saved = json.loads((tmp_path / "config" / "settings.json").read_text())["app"]["ui_scale"]
    assert saved == app.ui_factor
    app.close()
    again = make(size=(1920, 1080), remember=True)  # the next run remembers
    assert again.ui_factor == saved
    tap(again, pygame.K_0, "0", mod=pygame.KMOD_LCTRL)
    assert again.ui_factor == 1.0


def _car_box(app):
    run = app.run
    surf = pygame.Surface(app.view_rect.size)
    return draw_car(surf, app.camera, run.drawn_pose(app.clock.alpha), run.config.sim.car, 0.0, (255, 0, 0))


@pytest.mark.parametrize("size", [(1024, 600), (1280, 720), (1600, 900), (3840, 2160)])
@pytest.mark.parametrize("mode, drivers", [("watch", ["guide:centre"]),
                                           ("compare", ["guide:centre", "guide:racing", "guide:straights",
                                                        "guide:noisy:0.3:1"])])
@pytest.mark.slow
def test_no_panel_covers_the_car_or_the_road_just_ahead(size, mode, drivers):
    app = make(mode=mode, drivers=drivers, size=size, track="summit")
    frames(app, 90)
    plan = app.painter.plan
    box = _car_box(app)
    view = pygame.Rect((0, 0), app.view_rect.size)
    assert box is not None and view.contains(box)
    ahead = box.inflate(box.width, box.height)  # the car and about a car's length around it
    for rect in plan.taken():
        assert not rect.colliderect(ahead), (size, rect, box)
    # every panel is on screen and none overlaps another
    rects = plan.taken()
    for i, r in enumerate(rects):
        assert view.contains(r)
        assert r.collidelist(rects[i + 1:]) < 0
    if size[0] >= 1600:
        assert not plan.chips  # a big window folds nothing


def test_a_small_window_folds_panels_and_a_click_opens_one_again():
    app = make(mode="watch", size=(1024, 600))
    frames(app, 5)
    chips = dict(app.painter.plan.chips)
    assert chips  # something had to fold
    name, rect = next(iter(chips.items()))
    pos = (rect.centerx + app.view_rect.left, rect.centery + app.view_rect.top)
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=pos, button=1))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=pos, button=1))
    frames(app, 2)
    assert name in app.painter.plan.rects


@pytest.mark.slow
def test_help_pages_pause_the_simulation_and_explain_what_is_on_screen():
    app = make(mode="watch")
    frames(app, 10)
    steps = app.clock.steps
    tap(app, pygame.K_F1, n=10)
    assert app.help_visible and app.help_page == 0 and app.clock.steps == steps  # paused behind the help
    tap(app, pygame.K_F1, n=2)
    assert app.help_page == 1
    from coil_lab.app.concepts import concept_sections

    words = " ".join(t + " " + " ".join(p) for t, p in concept_sections(app.run))
    for needle in ("COIL", "Ω1", "Ω2", "stays 0 until", "Ω3", "Δ = A − G", "normalised", "21", "green"):
        assert needle in words, needle
    before = pygame.surfarray.array3d(app.screen.subsurface(app.view_rect)).copy()
    tap(app, pygame.K_RIGHT, n=2)  # Left / Right flip pages (and do not take the wheel)
    assert app.help_page == 0 and not app.run.human_driving
    assert (pygame.surfarray.array3d(app.screen.subsurface(app.view_rect)) != before).any()
    tap(app, pygame.K_ESCAPE, n=3)
    assert not app.help_visible and app.running and app.clock.steps > steps


def test_the_track_dialog_lists_track_files_only_and_pauses_the_app():
    app = make(mode="watch")
    frames(app, 3)
    app.sidebar.open_file("track")
    steps = app.clock.steps
    frames(app, 10)
    assert app.clock.steps == steps
    listed = app.sidebar.file_dialog.listed()
    assert "lagoon.json" in listed and "sets.json" not in listed and "build_shipped.py" not in listed
    assert all(n.endswith((".json", ".csv")) for n in listed if "." in n)


def test_the_observation_panel_switches_between_raw_and_normalised_numbers():
    app = make(mode="watch")
    frames(app, 20)
    raw = app.painter.shown["observation"]
    assert raw[0][0] == "1–2 | 11–12" and raw[4][0] == "9–10 | 19–20" and " m " in raw[0][1]
    tap(app, pygame.K_o, "o")
    norm = app.painter.shown["observation"]
    obs = app.run.decided_on.observation  # the step the dial shows: what its steering was chosen on (issue 28)
    assert norm[0][1] == f"{obs[0]:+.2f}  {obs[1]:+.2f}" and norm[0][2] == f"{obs[10]:+.2f}  {obs[11]:+.2f}"


@pytest.mark.slow
def test_one_name_and_one_colour_per_driver_and_green_only_for_guides():
    app = make(mode="compare", drivers=["coil", "ppo", "bc", "guide:centre", "guide:racing"])
    frames(app, 30)
    names = [r.choice.label for r in app.runs]
    colours = [r.colour for r in app.runs]
    assert len(set(names)) == len(names) and len(set(colours)) == len(colours)
    from coil_lab.ui.palette import GUIDE_COLOUR_BY_NAME, GUIDE_COLOURS

    greens = set(GUIDE_COLOURS) | set(GUIDE_COLOUR_BY_NAME.values())
    for r in app.runs:
        assert (r.colour in greens) == (r.choice.kind == "guide"), (r.choice.label, r.choice.kind)
    legend = app.painter._drivers(app)
    assert [n for n, _, _ in legend] == names
    shown = {row["name"] for row in app.painter.shown["leaderboard"]}
    assert shown == set(names)


def test_ghost_labels_never_overlap_each_other_or_a_panel():
    app = make(mode="compare", drivers=["guide:centre", "guide:racing", "guide:straights", "guide:noisy:0.3:1"],
               track="lagoon")
    frames(app, 15)  # all four cars still close together after the start
    labels = [r for _, r in app.painter.labels if r is not None]
    assert len(labels) >= 3
    for i, r in enumerate(labels):
        assert r.collidelist(labels[i + 1:]) < 0
        assert r.collidelist(app.painter.plan.taken()) < 0


def test_edit_this_track_opens_the_editor_on_its_file(tmp_path, monkeypatch):
    tracks = tmp_path / "tracks"
    shutil.copytree(PROJECT_ROOT / "tracks", tracks)
    monkeypatch.setenv("COIL_LAB_TRACKS", str(tracks))
    app = make(mode="watch", track="lagoon")
    started = []
    app.launch = started.append
    frames(app, 2)
    tap(app, pygame.K_e, "e")
    assert started and started[-1][-2:] == ["editor", str(tracks / "lagoon.json")]
    app.random_track()  # a generated track is saved first, as the user's
    frames(app, 2)
    app.edit_track()
    path = started[-1][-1]
    assert path.startswith(str(tracks)) and path.endswith(".json")
    from coil_lab.tracks import load_track

    assert load_track(path).name == app.track.name
    app.sync_ui(rebuild=True)
    frames(app, 1)
    from coil_lab.app.sidebar import track_menu

    labels = dict((v, t) for t, v in track_menu())
    assert labels[f"track:{app.track.name}"].endswith("(your track)")
    assert labels["track:lagoon"].endswith("(test)")


def test_the_paper_world_runs_at_its_rate_shows_its_clock_and_a_readable_car():
    app = make(mode="watch", track="lagoon")
    frames(app, 60)
    assert app.config.world == "paper" and app.clock.time_warp == 2.0
    assert app.run.world.time == pytest.approx(2.0, abs=0.05)  # 1 s of wall clock, 2 s simulated
    from coil_lab.app.hud import hud_rows

    lap = dict((label, value) for label, value, _ in hud_rows(app.run))["Lap time"]
    assert "(paper 1.00)" in lap
    box = _car_box(app)
    assert max(box.width, box.height) >= text.px(30)  # the 0.94 m car is never a speck
    car_px = app.config.sim.car.length * app.camera.scale
    assert car_px >= 25 and app.config.sensor.range * app.camera.scale < 0.8 * app.painter.plan.free.width * 2


def _count(app, colour) -> int:
    px = pygame.surfarray.array3d(app.screen.subsurface(app.view_rect))
    return int(np.all(px == np.array(colour), axis=2).sum())


@pytest.mark.slow
def test_the_listening_map_colours_the_path_and_sums_up_each_lap():
    from coil_lab.app.listening_map import diff_colour

    app = make(mode="watch", drivers=["guide:centre"], track="lagoon", laps=2)
    until_lap(app)
    lines = app.painter.listening.shown["lines"]
    assert lines[0] == "lap 1 within 2°: straights 100 % · corners 100 %"
    assert _count(app, diff_colour(0.0)) > 100  # the path behind the car, white: right on the guide
    summary = app.run.lap_listening[0]
    assert summary["within"] == 1.0 and summary["straights"]["steps"] > 0 and summary["corners"]["steps"] > 0


@pytest.mark.slow
def test_with_two_guides_the_path_takes_the_colour_of_the_one_followed():
    from coil_lab.ui.palette import guide_colour

    app = make(mode="watch", drivers=["guide:racing"], guides=["centre", "racing"], track="summit")
    frames(app, 400)
    assert app.run.lap_meter.summary()["closest"]["racing"] > 0.9
    assert _count(app, guide_colour(1)) > 100 and _count(app, guide_colour(1)) > 5 * _count(app, guide_colour(0))


def until_lap(app):
    from tests.helpers.app_window import until

    until(app, lambda: app.run.lap_listening, 400, steps_per_frame=60)
    frames(app, 2)


def test_drive_mode_starts_at_x1_and_watch_at_the_papers_rate():
    """A first-timer drives at x1 (at x2 a 0.4 s press of Left crashed the car 3 s later: issue 28)."""
    app = make(mode="drive", drivers=["human"], track="lagoon")
    assert app.clock.time_warp == 1.0
    app.set_mode("watch")
    assert app.clock.time_warp == 2.0  # the paper's rate in its world
    app.set_mode("drive")
    assert app.clock.time_warp == 1.0
    app.clock.set_time_warp(4.0)  # a speed the student chose stays
    app.set_mode("watch")
    assert app.clock.time_warp == 4.0
    app.close()


def test_watching_yourself_offers_no_hand_back():
    """Watch with driver "You" has nobody to hand the wheel back to: the button is off (issue 28, item 2)."""
    app = make(mode="watch", drivers=["human"], track="lagoon")
    frames(app, 3)
    button = app.sidebar._by_id["wheel"]
    assert app.run.choice.is_human and not button.is_enabled
    app.close()
    app = make(mode="watch", drivers=["guide:centre"], track="lagoon")
    frames(app, 3)
    assert app.sidebar._by_id["wheel"].is_enabled
    app.close()


@pytest.mark.parametrize("change", ["mode", "driver", "track"])
def test_a_change_that_would_lose_your_drive_asks_first(change):
    """Driving yourself, then a mode, driver or track change: the question comes up first (issue 28, item 2);
    Esc keeps the drive, Return makes the change."""
    app = make(mode="drive", drivers=["human"], track="lagoon")
    tap(app, pygame.K_UP, n=40)  # start driving: the wheel is yours for 40 frames
    assert app.run.human_steps > 0
    do = {"mode": lambda: app.set_mode("watch"), "driver": lambda: app.set_mode("compare"),
          "track": lambda: app.set_track("harbour")}[change]
    if change == "driver":  # in drive mode a driver change is a mode change; choose one from watch instead
        app.set_mode("watch")
        assert app.quit_question is not None and app.mode == "drive"
        tap(app, pygame.K_ESCAPE)
        do = lambda: app.set_driver("guide:racing")  # noqa: E731
    do()
    assert app.quit_question is not None and "your drive on lagoon" in app.quit_question[0]
    assert app.mode == "drive" and app.track.name == "lagoon" and app.run.human_steps > 0
    tap(app, pygame.K_ESCAPE)  # stay: nothing changed, the drive is still there
    assert app.quit_question is None and app.mode == "drive" and app.run.human_steps > 0
    do()
    tap(app, pygame.K_RETURN)  # yes: the change is made
    assert app.quit_question is None and app.running
    if change == "track":
        assert app.track.name == "harbour"
    else:
        assert app.mode == "watch"
    app.close()


def test_the_lesson_badge_goes_when_you_leave_the_lessons_setting():
    """ "Lesson 1" stayed on screen after the student switched to Watch (issue 28, item 2)."""
    app = make(mode="drive", drivers=["human"], track="lagoon", lesson=1)
    app.lessons.visible = False
    frames(app, 2)
    assert app.lessons.current == 1
    app.set_mode("watch")  # nothing driven yet: no question
    assert app.lessons.current is None and app.mode == "watch"
    app.close()


def test_the_lesson_panel_shows_readme_text_without_its_markdown_marks():
    """"*drive*" showed with its asterisks in the lesson panel (issue 28, item 7)."""
    from coil_lab.app.lesson_menu import LessonMenu, plain_markdown

    assert plain_markdown("You *drive*, the **guide** steers; run `lesson check 1` ([docs](x.md)); 2 * 3") == \
        "You drive, the guide steers; run lesson check 1 (docs); 2 * 3"
    menu = LessonMenu()
    menu.open(1)
    lines = [line[3] for line in menu._lines(900)]
    assert lines and not any("*" in line or "`" in line for line in lines)


def test_a_screenshot_alone_needs_no_display(tmp_path, monkeypatch, capsys):
    """`watch ... --screenshot out.png` without --record draws the window off-screen (it gave the generic
    no-display message: issue 28, item 7)."""
    from PIL import Image

    from coil_lab.cli import main

    monkeypatch.delenv("DISPLAY", raising=False)
    out = tmp_path / "shot.png"
    assert main(["watch", "--policy", "guide:centre", "--track", "lagoon", "--screenshot", str(out),
                 "--frames", "10"]) == 0
    assert "wrote" in capsys.readouterr().out
    with Image.open(out) as im:
        pixels = np.asarray(im.convert("RGB"))
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50  # the track, the car, the panels: a real frame
