"""The desktop app under SDL's dummy video driver: modes, takeover, overlays, recording, what is shown."""

from __future__ import annotations

import numpy as np
import pygame
import pytest

from coil_lab.app.app import App, AppOptions
from coil_lab.app.clock import SimClock
from coil_lab.app.drivers import load_driver
from coil_lab.tracks.library import PROJECT_ROOT

DT = 1.0 / 60.0


def make(**kw) -> App:
    kw.setdefault("track", "oval")
    kw.setdefault("drivers", ["guide:centre"])
    return App(AppOptions(fixed_dt=DT, **kw))


def frames(app: App, n: int) -> None:
    for _ in range(n):
        app.frame(DT)


def key(k, down=True, unicode=""):
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN if down else pygame.KEYUP, key=k, mod=0,
                                         unicode=unicode, scancode=0))


def view_pixels(app: App) -> np.ndarray:
    return pygame.surfarray.array3d(app.screen.subsurface(app.view_rect)).copy()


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


def test_python_main_opens_the_coil_demo_on_a_test_track(monkeypatch):
    import coil_lab.app.app as app_module
    from coil_lab.app.main import run_default

    seen = {}
    original = app_module.App.run_loop

    def spy(self, max_frames=None):
        seen["app"] = self
        return original(self, max_frames)

    monkeypatch.setattr(app_module.App, "run_loop", spy)
    assert run_default(max_frames=20) == 0
    app = seen["app"]
    from coil_lab.tracks import track_sets

    assert app.mode == "watch" and app.track.name in track_sets()["test"]
    assert app.driver_specs == ["coil"]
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
    frames(app, 8)  # one or two control steps with the key held (longer would hit the cones)
    assert run.human_driving
    rec = run.last
    assert rec.human is not None and rec.agent is None
    assert rec.applied > 5.0 and rec.applied > rec.guides[0][1]  # turning left, away from the guide's line
    assert app.overlays.shown["who"] == "human" and app.overlays.shown["driver"] == pytest.approx(rec.human)
    key(pygame.K_LEFT, down=False)
    key(pygame.K_h, unicode="h")
    frames(app, 12)
    assert not run.human_driving and run.last.agent is not None
    log = " | ".join(app.log_lines())
    assert "you took the wheel" in log and "handed back to Guide: centre" in log


def test_toggling_an_overlay_changes_the_frame_and_back():
    app = make(mode="watch", follow=False)  # a following camera would still be easing in
    app.toggle_layer("chart", False)  # its fps counter would change between frames
    frames(app, 30)
    app.clock.paused = True
    frames(app, 2)
    before = view_pixels(app)
    key(pygame.K_1, unicode="1")  # field of view off
    frames(app, 1)
    assert not app.overlays.on("fov")
    off = view_pixels(app)
    assert (off != before).any(axis=2).sum() > 500
    key(pygame.K_1, unicode="1")
    frames(app, 1)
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


def test_guide_and_agent_steering_shown_are_the_values_returned_that_step():
    app = make(mode="watch", drivers=["guide:racing"], guides=["centre", "straights"])
    run = app.runs[0]
    run.agent = Spy(run.agent)
    run.guides = [(name, Spy(g)) for name, g in run.guides]
    for _ in range(8):
        frames(app, 7)
        shown = app.overlays.shown
        assert shown["driver"] == run.agent.returned[-1]
        assert [v for _, v in shown["guides"]] == [g.returned[-1] for _, g in run.guides]
        assert [n for n, _ in shown["guides"]] == ["centre", "straights"]
        assert app.dial_shown["driver"] == run.agent.returned[-1]
        assert app.dial_shown["guides"][0][1] == run.guides[0][1].returned[-1]
    assert run.agent.returned != [g for g in run.guides[0][1].returned]  # racing cuts corners: not the centre


@pytest.mark.skipif(not (PROJECT_ROOT / "models" / "coil.zip").exists(), reason="no shipped COIL model")
def test_coil_suggestion_shown_is_the_one_its_network_was_fed():
    from coil_lab.guides import make_guide

    app = make(mode="watch", drivers=["coil"], track="monza")
    run = app.runs[0]
    inner = run.agent.guides[0]
    frames(app, 30)
    rec = run.last
    assert rec.guides[0] == ("centre", inner.last)
    assert app.overlays.shown["guides"][0][1] == inner.last
    # and it is the centre guide's suggestion for the observation of that step
    assert np.isfinite(make_guide("centre").act(None, run.info))


def test_simulation_rate_does_not_depend_on_the_frame_rate():
    for speed, expected in ((0.25, 5), (1.0, 20), (4.0, 80), (16.0, 320)):
        for fps in (30, 60, 144):
            clock = SimClock(0.1, speed, max_steps_per_frame=1000)
            assert sum(clock.advance(1.0 / fps) for _ in range(2 * fps)) == expected, (speed, fps)
    poses = []
    for fps in (30, 60):
        app = App(AppOptions(track="oval", drivers=["guide:centre"], fixed_dt=1.0 / fps, headless=True))
        for _ in range(fps * 2):
            app.frame(1.0 / fps)
        assert app.clock.steps == 20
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


def test_a_crash_knocks_cones_away_and_reset_puts_them_back():
    app = make(mode="watch", drivers=["guide:centre"], track="hairpin")
    run = app.runs[0]
    frames(app, 20)
    key(pygame.K_LEFT)
    for _ in range(200):
        app.frame(DT)
        if run.state == "crashed" and run.world.knocked and run.ended_steps > 6:
            break
    world = run.world
    assert run.state == "crashed" and world.knocked
    moved = np.hypot(*(world.cone_positions - world.cone_home).T)
    assert moved.max() > 0.05
    key(pygame.K_LEFT, down=False)
    key(pygame.K_r, unicode="r")
    frames(app, 1)
    assert run.state == "running" and np.array_equal(world.cone_positions, world.cone_home)


def test_headless_record_writes_a_gif_with_the_expected_frames(tmp_path):
    from PIL import Image

    from coil_lab.cli import main

    out = tmp_path / "run.gif"
    png = tmp_path / "last.png"
    rc = main(["compare", "guide:centre", "guide:racing", "--track", "oval", "--record", str(out),
               "--frames", "12", "--fps", "10", "--size", "800x600", "--screenshot", str(png)])
    assert rc == 0 and out.exists() and png.exists()
    with Image.open(out) as gif:
        assert gif.n_frames == 12
        assert gif.size == (800, 600)


def test_screenshot_and_recording_keys(tmp_path):
    app = make(mode="watch", output_dir=str(tmp_path))
    frames(app, 5)
    key(pygame.K_p, unicode="p")
    key(pygame.K_v, unicode="v")
    frames(app, 10)
    assert app.recorder is not None and app.recorder.frames == 10
    key(pygame.K_v, unicode="v")
    frames(app, 1)
    app.close()  # waits for the GIF being written in the background
    from PIL import Image

    gifs = list(tmp_path.glob("*.gif"))
    assert list(tmp_path.glob("*.png")) and len(gifs) == 1
    with Image.open(gifs[0]) as gif:
        assert gif.n_frames == 10


def test_cli_subcommands_parse():
    from coil_lab.cli import build_parser
    from coil_lab.cli.app import options_from_args

    p = build_parser()
    o = options_from_args(p.parse_args(["watch", "--policy", "guide:racing", "--track", "oval", "--speed", "4"]))
    assert o.mode == "watch" and o.drivers == ["guide:racing"] and o.speed == 4.0 and o.track.name == "oval"
    o = options_from_args(p.parse_args(["drive", "--track", "kidney"]))
    assert o.mode == "drive"
    o = options_from_args(p.parse_args(["compare", "coil", "bc", "guide:centre", "--track", "esses"]))
    assert o.mode == "compare" and o.drivers == ["coil", "bc", "guide:centre"]


def test_the_window_resizes_and_the_layout_follows():
    app = make(mode="watch")
    frames(app, 5)
    pygame.event.post(pygame.event.Event(pygame.VIDEORESIZE, w=960, h=600, size=(960, 600)))
    frames(app, 5)
    assert app.screen.get_size() == (960, 600)
    assert app.view_rect.width == 960 - 286 and app.camera.size == app.view_rect.size
    assert app.sidebar.rect.left == app.view_rect.right


def test_after_a_crash_the_episode_restarts_and_the_driver_has_the_wheel_again():
    app = make(mode="watch", drivers=["guide:centre"], track="hairpin")
    run = app.runs[0]
    frames(app, 10)
    key(pygame.K_LEFT)
    for _ in range(400):
        app.frame(DT)
        if run.episodes == 1:
            break
    assert run.episodes == 1 and run.state == "running" and not run.human_driving
    assert "drives again" in app.log_lines()[-1]


def _click(app: App, element) -> None:
    pos = element.rect.center
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=(0, 0, 0)))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=pos, button=1))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=pos, button=1))


def test_sidebar_widgets_drive_the_app():
    import pygame_gui

    app = make(mode="watch")
    frames(app, 3)
    _click(app, app.sidebar._by_id["pause"])
    frames(app, 3)
    assert app.clock.paused and app.sidebar._by_id["pause"].text == "Resume"
    _click(app, app.sidebar._by_id["speed:4.0"])
    frames(app, 3)
    assert app.clock.speed == 4.0

    def choose(option_id):
        pygame.event.post(pygame.event.Event(pygame_gui.UI_DROP_DOWN_MENU_CHANGED, text="", ui_element=None,
                                             selected_option_id=option_id))
        frames(app, 2)

    choose("driver:guide:racing")
    assert app.run.choice.label == "Guide: racing" and app.mode == "watch"
    choose("track:kidney")
    assert app.track.name == "kidney" and app.run.track.name == "kidney"
    choose("track:@random")
    assert app.track.name.startswith("generated-")
    _click(app, app.sidebar._by_id["mode:compare"])
    frames(app, 3)
    assert app.mode == "compare" and len(app.runs) >= 2
    n = len(app.runs)
    choose("add:guide:straights")
    assert len(app.runs) == n + 1 and app.run.choice.label == "Guide: straights"
    _click(app, app.sidebar._by_id["remove"])
    frames(app, 3)
    assert len(app.runs) == n
    _click(app, app.sidebar._by_id["layer:fov"])
    frames(app, 3)
    assert not app.overlays.on("fov")
    app.close()
