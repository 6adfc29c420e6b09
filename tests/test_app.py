"""The desktop app under SDL's dummy video driver: modes, takeover, overlays, recording, what is shown."""

from __future__ import annotations

import numpy as np
import pygame
import pytest

from coil_lab.app.app import App, AppOptions
from coil_lab.app.clock import SimClock
from coil_lab.app.driver_choices import load_driver
from coil_lab.tracks.library import PROJECT_ROOT
from tests.helpers.app_window import frames, key, make, tap, until, view_pixels


@pytest.fixture(autouse=True)
def _settings_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))


@pytest.mark.parametrize("mode, drivers", [("watch", ["guide:centre"]), ("drive", ["human"]),
                                           ("compare", ["guide:centre", "guide:racing", "guide:straights"])])
def test_each_mode_runs_frames_and_quits_cleanly(mode, drivers):
    app = make(mode=mode, drivers=drivers)
    frames(app, 40)
    assert app.frames == 40
    assert len(app.runs) == (len(drivers) if mode == "compare" else 1)
    if mode != "drive":  # a human-only car waits for the first key
        assert all(r.total_steps > 0 for r in app.runs)
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    assert app.run_loop(max_frames=500) == 0
    assert not app.running and app.frames < 500
    assert not pygame.display.get_init()


def test_python_main_opens_the_coil_demo_on_a_test_track_of_its_world(monkeypatch):
    import coil_lab.app.app as app_module
    from coil_lab.app.main import run_default
    from coil_lab.env.worlds import WORLD_TRACKS
    from coil_lab.tracks import track_sets

    seen = {}
    original = app_module.App.run_loop

    def spy(self, max_frames=None):
        seen["app"] = self
        return original(self, max_frames)

    monkeypatch.setattr(app_module.App, "run_loop", spy)
    assert run_default(max_frames=20) == 0
    app = seen["app"]
    assert app.mode == "watch" and app.driver_specs == ["coil"]
    assert app.track.name in track_sets()[WORLD_TRACKS[app.config.world][1]]
    run = app.runs[0]
    assert run.total_steps > 0 and run.last.guides and run.last.guides[0][0] == "centre"
    if (PROJECT_ROOT / "models" / "coil.zip").exists():
        assert run.choice.note is None and run.choice.label == "COIL"


def test_without_a_display_it_says_so_and_how_to_run_headless(monkeypatch, capsys):
    from coil_lab.app import main as app_main

    for var in ("SDL_VIDEODRIVER", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setattr(app_main.sys, "platform", "linux")
    assert app_main.run_default() == 1
    err = capsys.readouterr().err
    assert "no display found" in err and "--record" in err and "xvfb-run" in err


def test_steering_keys_take_the_wheel_and_h_hands_it_back():
    app = make(mode="watch", drivers=["guide:centre"])
    run = app.runs[0]
    frames(app, 30)
    assert not run.human_driving and run.last.agent is not None and run.last.human is None
    key(pygame.K_LEFT)
    frames(app, 20)  # a third of a second: not yet deliberate (a tap or a short press never takes it: issue 28)
    assert not run.human_driving
    frames(app, 20)  # held over half a second: you have the wheel
    assert run.human_driving
    rec = run.last
    assert rec.human is not None and rec.agent is None
    assert rec.applied > rec.guides[0][1] + 5.0  # turning left, away from the guide's line
    assert app.overlays.shown["who"] == "human" and app.overlays.shown["driver"] == pytest.approx(rec.human)
    key(pygame.K_LEFT, down=False)
    tap(app, pygame.K_h, "h", n=6)
    assert not run.human_driving and run.last.agent is not None
    log = " | ".join(app.log_lines())
    assert "you took the wheel" in log and "handed back to Guide (centre)" in log


def test_toggling_an_overlay_changes_the_frame_and_back():
    app = make(mode="watch", follow=False)
    app.toggle_layer("chart", False)  # its fps counter would change between frames
    frames(app, 30)
    app.clock.paused = True
    frames(app, 2)
    before = view_pixels(app)
    tap(app, pygame.K_1, "1")  # field of view off
    assert not app.overlays.on("fov")
    off = view_pixels(app)
    assert (off != before).any(axis=2).sum() > 500
    tap(app, pygame.K_1, "1")
    assert np.array_equal(view_pixels(app), before)


class Spy:
    """Wraps a driver or guide and keeps what it returned."""

    def __init__(self, inner):
        self.inner = inner
        self.name = getattr(inner, "name", "spy")
        self.returned = []

    def reset(self):
        self.inner.reset()

    def act(self, obs, info):
        value = float(self.inner.act(obs, info))
        self.returned.append(value)
        return value


def test_guide_and_agent_steering_shown_are_the_values_of_the_same_decision():
    app = make(mode="watch", drivers=["guide:racing"], guides=["centre", "straights"])
    run = app.runs[0]
    run.agent = Spy(run.agent)
    run.guides = [(name, Spy(g)) for name, g in run.guides]
    for _ in range(8):
        frames(app, 7)
        shown = app.overlays.shown
        rec = run.last
        # A is what the driver returned; G is what each guide said of the observation A was chosen on
        # (each guide is asked once per observation: its latest answer is for the observation now shown)
        assert shown["driver"] == run.agent.returned[-1] == rec.agent
        assert [v for _, v in shown["guides"]] == [g.returned[-2] for _, g in run.guides]
        assert [n for n, _ in shown["guides"]] == ["centre", "straights"]
        assert app.dial_shown["driver"] == run.agent.returned[-1]
        assert app.dial_shown["guides"][0][1] == run.guides[0][1].returned[-2]
        assert [v for _, v in run.current_suggestions] == [g.returned[-1] for _, g in run.guides]
    assert run.agent.returned != run.guides[0][1].returned[:len(run.agent.returned)]  # racing cuts corners


@pytest.mark.skipif(not (PROJECT_ROOT / "models" / "coil.zip").exists(), reason="no shipped COIL model")
def test_coil_suggestion_shown_is_the_one_its_network_was_fed():
    app = make(mode="watch", drivers=["coil"], track=None)
    run = app.runs[0]
    if run.choice.note:
        pytest.skip(f"the shipped COIL model cannot drive here: {run.choice.note}")
    inner = run.agent.guides[0]
    frames(app, 30)
    assert run.last.guides[0] == ("centre", inner.last)
    assert app.overlays.shown["guides"][0][1] == inner.last


def test_simulation_rate_does_not_depend_on_the_frame_rate():
    for speed, expected in ((0.25, 5), (1.0, 20), (4.0, 80), (16.0, 320)):
        for fps in (30, 60, 144):
            clock = SimClock(0.1, speed, max_steps_per_frame=1000)
            assert sum(clock.advance(1.0 / fps) for _ in range(2 * fps)) == expected, (speed, fps)
    poses = []
    for fps in (30, 60):
        app = App(AppOptions(track="lagoon", drivers=["guide:centre"], fixed_dt=1.0 / fps, headless=True,
                             remember=False))
        for _ in range(fps * 2):
            app.frame(1.0 / fps)
        # the paper's rate: simulated time runs at twice the wall clock, in 1/30 s control steps
        assert app.clock.time_warp == 2.0 and app.clock.steps == round(2 * 2 / app.config.sim.control_dt)
        poses.append(app.runs[0].world.pose)
        app.close()
    assert poses[0] == poses[1]  # same steps, same physics, bit for bit


def test_missing_model_falls_back_to_the_centre_guide_with_a_note():
    choice = load_driver("models/no-such-model.zip")
    assert choice.driver is not None and choice.note and "no-such-model.zip" in choice.note
    app = make(mode="watch", drivers=["models/no-such-model.zip"])
    frames(app, 10)
    assert app.notes and app.runs[0].total_steps > 0
    assert any("no-such-model" in t[0] for t in app.toasts)


def _crash(app, run, limit=600):
    key(pygame.K_LEFT)
    return until(app, lambda: run.state == "crashed" and run.world.knocked and run.ended_steps > 6, limit)


def test_a_crash_knocks_cones_away_and_reset_puts_them_back():
    app = make(mode="watch", drivers=["guide:centre"], track="lagoon")
    run = app.runs[0]
    frames(app, 20)
    _crash(app, run)
    world = run.world
    assert run.state == "crashed" and world.knocked
    moved = np.hypot(*(world.cone_positions - world.cone_home).T)
    assert moved.max() > 0  # pymunk moved the touched cone
    key(pygame.K_LEFT, down=False)
    tap(app, pygame.K_r, "r")
    assert run.state == "running" and np.array_equal(world.cone_positions, world.cone_home)


def test_headless_record_writes_a_gif_with_the_expected_frames(tmp_path):
    from PIL import Image

    from coil_lab.cli import main

    out = tmp_path / "run.gif"
    png = tmp_path / "last.png"
    rc = main(["compare", "guide:centre", "guide:racing", "--track", "lagoon", "--record", str(out),
               "--frames", "12", "--fps", "10", "--size", "800x600", "--screenshot", str(png)])
    assert rc == 0 and out.exists() and png.exists()
    with Image.open(out) as gif:
        assert gif.n_frames == 12
        assert gif.size == (800, 600)


def test_screenshot_and_recording_keys(tmp_path):
    app = make(mode="watch", output_dir=str(tmp_path))
    frames(app, 5)
    tap(app, pygame.K_p, "p", n=0)
    tap(app, pygame.K_v, "v", n=10)  # V: a video, an MP4 where ffmpeg is installed (it is, by requirements.txt)
    assert app.recorder is not None and app.recorder.kind == "mp4" and app.recorder.frames == 10
    tap(app, pygame.K_v, "v")
    tap(app, pygame.K_v, "V", mod=pygame.KMOD_LSHIFT, n=10)  # Shift+V: a GIF
    assert app.recorder is not None and app.recorder.kind == "gif" and app.recorder.frames == 10
    tap(app, pygame.K_v, "V", mod=pygame.KMOD_LSHIFT)
    app.close()  # waits for the files being written in the background
    from PIL import Image

    gifs, mp4s = list(tmp_path.glob("*.gif")), list(tmp_path.glob("*.mp4"))
    assert list(tmp_path.glob("*.png")) and len(gifs) == 1 and len(mp4s) == 1 and mp4s[0].stat().st_size > 1000
    with Image.open(gifs[0]) as gif:
        assert gif.n_frames == 10


def test_cli_subcommands_parse():
    from coil_lab.cli import build_parser
    from coil_lab.cli.app import options_from_args

    p = build_parser()
    o = options_from_args(p.parse_args(["watch", "--policy", "guide:racing", "--track", "lagoon", "--speed", "4"]))
    assert o.mode == "watch" and o.drivers == ["guide:racing"] and o.time_warp == 4.0 and o.track.name == "lagoon"
    o = options_from_args(p.parse_args(["drive", "--track", "summit", "--ui-scale", "1.5"]))
    assert o.mode == "drive" and o.time_warp is None and o.ui_scale == 1.5
    o = options_from_args(p.parse_args(["compare", "coil", "bc", "guide:centre", "--track", "harbour"]))
    assert o.mode == "compare" and o.drivers == ["coil", "bc", "guide:centre"]


def test_the_window_resizes_and_the_layout_follows():
    app = make(mode="watch")
    frames(app, 5)
    pygame.event.post(pygame.event.Event(pygame.VIDEORESIZE, w=960, h=600, size=(960, 600)))
    frames(app, 5)
    assert app.screen.get_size() == (960, 600)
    assert app.view_rect.width == 960 - app.sidebar.width and app.camera.size == app.view_rect.size
    assert app.sidebar.rect.left == app.view_rect.right


def test_after_a_crash_the_episode_restarts_and_the_driver_has_the_wheel_again():
    app = make(mode="watch", drivers=["guide:centre"])
    run = app.runs[0]
    frames(app, 10)
    key(pygame.K_LEFT)
    until(app, lambda: run.episodes == 1, 1500)
    assert run.episodes == 1 and run.state == "running" and not run.human_driving
    assert "drives again" in app.log_lines()[-1]


def test_sidebar_widgets_drive_the_app():
    from tests.helpers.app_window import choose, click

    app = make(mode="watch")
    frames(app, 3)
    click(app.sidebar._by_id["pause"])
    frames(app, 3)
    assert app.clock.paused and app.sidebar._by_id["pause"].text == "Resume"
    click(app.sidebar._by_id["speed:4.0"])
    frames(app, 3)
    assert app.clock.time_warp == 4.0
    choose(app, "driver:guide:racing")
    assert app.run.choice.label == "Guide (racing)" and app.mode == "watch"
    choose(app, "track:summit")
    assert app.track.name == "summit" and app.run.track.name == "summit"
    choose(app, "track:@random")
    assert app.track.name.startswith("generated-")
    click(app.sidebar._by_id["mode:compare"])
    frames(app, 3)
    assert app.mode == "compare" and len(app.runs) >= 2
    n = len(app.runs)
    choose(app, "add:guide:straights")
    assert len(app.runs) == n + 1 and app.run.choice.label == "Guide (straights)"
    click(app.sidebar._by_id["remove"])
    frames(app, 3)
    assert len(app.runs) == n
    click(app.sidebar._by_id["layer:fov"])
    frames(app, 3)
    assert not app.overlays.on("fov")
    app.close()
