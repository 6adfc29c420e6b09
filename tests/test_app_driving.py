"""Driving made for a first-timer, and a student's work never lost (issue 28), in the real window (SDL's dummy
driver) with posted events: a scripted human laps lagoon at Drive mode's ×1, at ×2 and in lesson 1; the
steering sensitivity; mouse steering; Watch takes the wheel only on a hold or T; laps credited to who drove
them; the class leaderboard and the CSV export; R and a car added or removed ask before losing anything."""

from __future__ import annotations

import csv
import json

import pygame
import pytest

from coil_lab.app.app import App, AppOptions
from coil_lab.app.class_board import Board, board_path
from tests.helpers.app_window import frames, key, make, move_mouse, tap
from tests.helpers.scripted_human import ScriptedHuman

FRAME = 1.0 / 30.0  # the driving tests' frame: 30 fps (the simulation owes the same steps as at 60)


@pytest.fixture(autouse=True)
def _settings_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setenv("COIL_LAB_STUDENT", "ana")


def _driving_app(**kw) -> App:
    kw.setdefault("size", (800, 500))
    kw.setdefault("remember", False)
    return App(AppOptions(fixed_dt=FRAME, **kw))


def _lap(app, human) -> None:
    run = app.run
    human.drive(app, 200.0 / app.clock.time_warp, until=lambda: run.laps_total >= 1 or run.crashes, dt=FRAME)
    assert run.crashes == 0, f"crashed ({run.crash}) at {run.info['lap_progress']:.0%} of the lap, " \
                             f"x{app.clock.time_warp:g}, {human.presses} key presses"
    assert run.laps_total == 1 and run.your_laps == 1 and 60 < run.last_lap < 90
    assert human.presses > 10  # it drove with the keys: nothing else steered


@pytest.mark.slow
@pytest.mark.parametrize("setup", ["drive", "drive x2", "lesson 1"])
def test_a_scripted_human_laps_lagoon_without_a_crash(setup):
    """Five key decisions a second from the dial's G and A, acting on what it saw one look (0.2 s) ago: the
    reaction a careful first-timer has. At the old wheel (it came back to the centre at 30°/s) this human
    crashed at x2, as the issue's tester did; it laps at x1, x2 and in lesson 1's setting."""
    if setup == "lesson 1":
        from coil_lab.app.options import parse_command
        from coil_lab.lessons.catalog import get_lesson

        o = parse_command(get_lesson(1).app_command())
        app = _driving_app(mode=o.mode, drivers=o.drivers, track=o.track, laps=o.laps, time_warp=o.time_warp,
                           lesson=1)
        app.lessons.visible = False  # the student reads the lesson, closes it (F3) and drives
    else:
        app = _driving_app(mode="drive", drivers=["human"], track="lagoon",
                           time_warp=2.0 if setup == "drive x2" else None)
    assert app.clock.time_warp == (2.0 if setup == "drive x2" else 1.0)
    assert app.run.track.name == "lagoon" and app.steer_sensitivity == 1.0
    _lap(app, ScriptedHuman(decisions_per_s=5.0, delay_s=0.2))
    app.close()


def test_steering_sensitivity_keys_are_saved_and_turn_the_wheel_less(tmp_path):
    app = make(mode="drive", drivers=["human"], remember=True)
    tap(app, pygame.K_PERIOD, ".")
    assert app.steer_sensitivity == 1.2 and any("sensitivity ×1.2" in t[0] for t in app.toasts)
    for _ in range(4):
        tap(app, pygame.K_COMMA, ",")
    assert app.steer_sensitivity == 0.5
    saved = json.loads((tmp_path / "config" / "settings.json").read_text())["app"]["steer_sensitivity"]
    assert saved == 0.5
    app.close()

    def held_left(sensitivity) -> float:
        a = make(mode="drive", drivers=["human"], remember=True)
        assert a.steer_sensitivity == sensitivity  # what the last run saved
        key(pygame.K_LEFT)
        frames(a, 30)  # half a second held
        angle = a.run.world.steering_deg
        from coil_lab.app.hud import _status

        assert f"steer ×{sensitivity:g}" in _status(a.run, a.clock)[0]  # the HUD says it
        a.close()
        return angle

    soft = held_left(0.5)
    from coil_lab.ui import settings

    settings.save("app", {"steer_sensitivity": 1.0})
    full = held_left(1.0)
    assert 0 < soft < 0.6 * full, (soft, full)


def test_a_broken_sensitivity_in_the_settings_file_is_one_line_and_the_default(tmp_path):
    from coil_lab.ui import settings

    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "settings.json").write_text('{"app": {"steer_sensitivity": "fast"}}')
    app = make(mode="drive", drivers=["human"], remember=True)
    assert app.steer_sensitivity == 1.0
    problems = settings.take_problems()
    assert any("steer_sensitivity = 'fast' is not a number from 0.35 to 2" in p for p in problems)
    app.close()


def _view_middle(app) -> tuple[int, int]:
    free = app.painter.plan.free
    return app.view_rect.left + free.centerx, app.view_rect.top + free.centery


def test_mouse_steering_follows_the_pointer_and_keeps_clicks_and_the_camera():
    app = make(mode="drive", drivers=["human"], size=(1280, 720))
    frames(app, 2)
    x, y = _view_middle(app)
    tap(app, pygame.K_m, "m")
    assert app.mouse_steering
    move_mouse((x, y))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=(x, y), button=1))  # a click starts
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=(x, y), button=1))
    frames(app, 2)
    assert not app.run.waiting and not app.dragging
    move_mouse((x + int(0.2 * app.view_rect.width), y))  # right of the middle: steer right
    frames(app, 6)
    right = app.run.world.steering_deg
    assert right < -30
    move_mouse((x - int(0.5 * app.view_rect.width), y))  # far left: full lock left
    frames(app, 3)
    assert app.run.world.steering_deg == pytest.approx(app.run.config.sim.car.max_steer_deg)
    move_mouse((x + 3, y))  # the middle: straight
    frames(app, 3)
    assert app.run.world.steering_deg == 0.0
    # a drag in mouse steering does not pan; with it off (M) it pans as before
    cam = app.camera.center if hasattr(app.camera, "center") else None
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=(x, y), button=1))
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=(x + 40, y), rel=(40, 0), buttons=(1, 0, 0)))
    frames(app, 1)
    assert not app.dragging and app.camera.follow
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=(x + 40, y), button=1))
    tap(app, pygame.K_m, "m")
    assert not app.mouse_steering
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=(x, y), button=1))
    frames(app, 1)
    assert app.dragging
    del cam
    # the pointer over the sidebar steers nothing: its widgets are used as before
    app.mouse_steering = True
    move_mouse((app.screen.get_width() - 20, y))
    frames(app, 2)
    assert app.run.human.analog is None
    app.close()


def test_watch_takes_the_wheel_on_a_hold_or_t_never_on_a_tap():
    """A tap of an arrow in Watch took the wheel and the lap crashed 7 s later (issue 28): now a tap only
    says how, a hold of half a second or T takes it, and the HUD says so."""
    from coil_lab.app.hud import _status

    app = make(mode="watch", drivers=["guide:centre"])
    frames(app, 5)
    assert _status(app.run, app.clock)[0] == "hold Left / Right or press T to drive"
    for k in (pygame.K_LEFT, pygame.K_RIGHT, pygame.K_a, pygame.K_d):
        tap(app, k, n=20)  # an accidental tap, then a third of a second
        assert not app.run.human_driving, pygame.key.name(k)
    assert any("hold Left / Right" in t[0] and "press T" in t[0] for t in app.toasts)
    key(pygame.K_LEFT)  # a hold: 0.2 s is not yet deliberate, 0.6 s is
    frames(app, 12)
    assert not app.run.human_driving
    frames(app, 24)
    assert app.run.human_driving and app.run.human.input == 1.0
    key(pygame.K_LEFT, down=False)
    tap(app, pygame.K_h, "h")  # H hands it back
    assert not app.run.human_driving
    tap(app, pygame.K_t, "t")  # T takes it at once
    assert app.run.human_driving and "press T" not in _status(app.run, app.clock)[0]
    app.close()


def _follow_the_guide(app, steps: int) -> None:
    """Steps of the focused car with its human steering as the centre guide says (a stick's input, so the test
    needs no minute-long scripted lap: this is about whose lap it is, not about driving)."""
    run = app.run
    for _ in range(steps):
        if not run.running:
            break
        g = run.current_suggestions[0][1]
        run.human.set_input(0.0, analog=g / run.config.sim.car.max_steer_deg)
        app.simulate(1)


def test_laps_are_credited_to_whoever_drove_them_and_the_class_board_keeps_yours(tmp_path, capsys):
    app = make(mode="watch", drivers=["guide:centre"], remember=True, laps=3)
    frames(app, 2)
    run = app.run
    tap(app, pygame.K_t, "t")  # take the wheel for a while in lap 1, then hand it back
    _follow_the_guide(app, 200)
    tap(app, pygame.K_h, "h")
    app.simulate(3000)
    frames(app, 2)
    assert run.lap_records[0]["driver"] == "shared" and run.laps_total >= 1
    assert run.your_laps == 0 and run.shared_laps == 1
    assert run.best_lap is not None and run.own_best != run.lap_records[0]["time"]  # not the driver's best
    assert any("shared with Guide (centre)" in msg for _, msg in run.log)
    tap(app, pygame.K_q, "q")  # the quit question: no lap is yours ("your drive ... 1 lap" was the fault)
    assert "0 laps yours, 1 shared with Guide (centre)" in " ".join(app.quit_question)
    tap(app, pygame.K_ESCAPE)
    assert not Board().tracks  # a shared lap never goes on the class leaderboard
    app.close()

    app = make(mode="drive", drivers=["human"], remember=True)
    frames(app, 2)
    tap(app, pygame.K_UP)
    _follow_the_guide(app, 3000)
    frames(app, 2)
    run = app.run
    assert run.your_laps >= 1 and run.lap_records[0]["driver"] == "you"
    board = Board()
    assert board.best("lagoon")[0]["name"] == "ana" and board.best("lagoon")[0]["time"] == pytest.approx(
        min(r["time"] for r in run.lap_records if r["result"] == "lap"), abs=1e-3)
    assert any("number 1 on the class leaderboard of lagoon" in t[0] for t in app.toasts)
    assert "class" in app.painter.plan.rects  # Drive mode shows the class's best laps
    path = app.export_drives(tmp_path / "out" / "drives.csv")  # X, to a chosen path
    rows = list(csv.DictReader(path.open()))
    assert rows[0]["student"] == "ana" and rows[0]["driver"] == "you" and rows[0]["result"] == "lap"
    assert float(rows[0]["lap_time_s"]) == pytest.approx(run.lap_records[0]["time"], abs=1e-3)
    assert float(rows[0]["omega1"]) > 0 and {"omega2", "omega3", "reward"} <= set(rows[0])
    app.close()
    out = capsys.readouterr().out  # the terminal's summary as the window closes
    assert "your drive on lagoon: 1 lap yours, your best" in out and "number 1 on the class leaderboard" in out


def test_x_exports_your_drives_with_their_crashes_into_the_recordings_folder(tmp_path):
    app = make(mode="drive", drivers=["human"], output_dir=str(tmp_path / "rec"))
    tap(app, pygame.K_x, "x")
    assert any("no drive of yours" in t[0] for t in app.toasts)
    tap(app, pygame.K_UP)
    run = app.run
    while run.running:  # full lock left into the cones
        run.human.set_input(1.0)
        app.simulate(1)
    tap(app, pygame.K_x, "x")
    files = list((tmp_path / "rec").glob("drives-ana-*.csv"))
    assert len(files) == 1 and not list((tmp_path / "rec").glob(".*"))  # written whole (no temporary left)
    rows = list(csv.DictReader(files[0].open()))
    assert rows[-1]["result"].startswith("crash: ") and rows[-1]["lap"] == "1"
    app.close()


def test_the_class_leaderboard_file_is_checked_and_cleared_by_the_teacher(tmp_path, capsys, monkeypatch):
    from coil_lab.cli import main

    path = board_path()
    path.parent.mkdir(parents=True)
    path.write_text("{not json")
    b = Board()
    assert b.problem and "\n" not in b.problem and "cannot read it" in b.problem and not b.tracks
    b.add("lagoon", "ana", 70.5)  # the broken file is kept aside, the new board written
    assert (path.parent / "leaderboard.json.bad").read_text() == "{not json"
    data = json.loads(path.read_text())
    data["tracks"]["lagoon"] += [{"name": "bo", "time": 66.25}, {"name": "x" * 99, "time": 1.0},
                                 {"name": "cy", "time": "fast"}, {"name": "dee", "time": 80.0}]
    path.write_text(json.dumps(data))
    b = Board()
    assert [e["name"] for e in b.best("lagoon")] == ["bo", "ana", "dee"] and "2 entries left out" in b.problem
    assert b.add("lagoon", "ana", 75.0) is None and b.add("lagoon", "ana", 60.0) == 1  # only a better lap
    data = json.loads(path.read_text())
    data["tracks"]["harbour"] = {"name": "eve"}  # hand-edited wrong
    path.write_text(json.dumps(data))

    assert main(["leaderboard"]) == 0
    out = capsys.readouterr()
    assert "1. ana" in out.out and "60.00 s" in out.out and out.err.count("\n") == 1  # one line on the bad file
    assert main(["leaderboard", "--csv", str(tmp_path / "board.csv")]) == 0
    assert (tmp_path / "board.csv").read_text().splitlines()[1].startswith("lagoon,1,ana,60.000")
    monkeypatch.setattr("sys.stdin", open("/dev/null"))  # no terminal: --clear needs --yes
    assert main(["leaderboard", "--clear"]) == 2 and Board().laps == 3
    assert "--yes" in capsys.readouterr().err
    assert main(["leaderboard", "--clear", "--yes"]) == 0 and Board().laps == 0 and Board().problem is None
    open_in_app = Board()  # a board an app loaded before the teacher cleared it: its next lap keeps the clear
    Board().add("lagoon", "bo", 65.0)
    assert main(["leaderboard", "--clear", "--yes"]) == 0
    open_in_app.add("harbour", "ana", 130.0)
    assert Board().tracks == {"harbour": [Board().tracks["harbour"][0]]} and Board().laps == 1


def test_r_asks_before_ending_a_recording_of_your_laps_and_adding_a_car_before_losing_your_drive():
    app = make(mode="drive", drivers=["human"])
    tap(app, pygame.K_UP)
    tap(app, pygame.K_k, "k", n=30)  # recording your laps from the start line
    assert app.my_laps.loss()
    tap(app, pygame.K_r, "r")
    assert app.quit_question is not None and "your laps being recorded" in app.quit_question[0]
    tap(app, pygame.K_ESCAPE)
    assert app.my_laps.recorder is not None and app.run.world.time > 0  # kept, not reset
    tap(app, pygame.K_r, "r")
    tap(app, pygame.K_RETURN)  # yes: the recording goes, the car is back at the start
    assert app.my_laps.recorder is None and app.run.demo is None and app.run.world.time == 0.0
    app.close()

    app = make(mode="compare", drivers=["guide:centre", "guide:racing"])
    frames(app, 2)
    tap(app, pygame.K_t, "t", n=20)
    assert app.run.human_steps > 0
    app.add_car("guide:straights")
    assert app.quit_question is not None and len(app.runs) == 2
    tap(app, pygame.K_RETURN)
    assert len(app.runs) == 3
    app.close()
