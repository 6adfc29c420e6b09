"""Your own driving as the guide (issue 25, part 3): laps recorded in the app's Drive mode are demonstrations in the
``demos`` format, BC clones them, and the clone is a guide ``watch`` and ``learn`` accept; laps that are not whole
are refused in one line."""

from __future__ import annotations

import numpy as np
import pygame
import pytest

from coil_lab.agents.bc import load_demos
from coil_lab.agents.demo_recorder import DemoRecorder, DemoRefused
from coil_lab.app.driver_choices import guide_driver
from coil_lab.cli import main
from coil_lab.env import EnvConfig
from coil_lab.tracks import load_track
from tests.helpers.app_window import make, tap, until

pytestmark = pytest.mark.slow


@pytest.fixture(autouse=True)
def _settings_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.chdir(tmp_path)


class ScriptedHuman:
    """A person at the wheel who steers as the centre guide suggests, with a slow hand (a lag of one step)."""

    def __init__(self, human, hold_deg: float | None = None) -> None:
        self.human = human
        self.guide = guide_driver("centre")
        self.hold = hold_deg  # a wheel held at this angle instead (a crash)
        self.last = 0.0

    def act(self, obs, info=None) -> float:
        target = float(self.guide.act(obs, info)) if self.hold is None else self.hold
        steer, self.last = self.last, target
        self.human.steering = steer
        return steer

    def __getattr__(self, name):
        return getattr(self.human, name)


def _drive(app, human):
    app.run.human = human
    tap(app, pygame.K_k, "k")  # record (the car waits on the start line: from there)
    tap(app, pygame.K_UP)  # start driving
    assert app.my_laps.recorder is not None and app.my_laps.recorder.recording


def test_two_laps_driven_in_the_app_are_demonstrations_bc_clones_and_watch_and_learn_take(tmp_path):
    app = make(mode="drive", drivers=["human"], demos_out=str(tmp_path / "my-laps.npz"))
    try:
        _drive(app, ScriptedHuman(app.run.human))
        rec = app.my_laps.recorder
        assert until(app, lambda: rec.laps >= 2, limit=3000, steps_per_frame=40) < 3000
        assert "REC LAPS 2 done" in app.my_laps.badge()
        tap(app, pygame.K_k, "k")  # stop: at the next lap line
        assert rec.stop_at_line and app.my_laps.saved is None
        assert until(app, lambda: app.my_laps.saved is not None, limit=3000, steps_per_frame=40) < 3000
    finally:
        app.close()
    demos = load_demos(tmp_path / "my-laps.npz")
    assert demos["meta"]["guide"] == "human" and demos["meta"]["laps"] == 3
    assert demos["observations"].shape == (demos["meta"]["pairs"], 20) and len(demos["actions"]) > 500
    assert np.all(np.abs(demos["actions"]) <= 1.0)
    assert main(["train", "--method", "bc", "--demos", str(tmp_path / "my-laps.npz"), "-o", str(tmp_path / "me")]) == 0
    clone = f"bc:{tmp_path / 'me.skops'}"
    assert main(["watch", "--policy", clone, "--track", "lagoon", "--record", str(tmp_path / "me.gif"),
                 "--frames", "3"]) == 0
    assert main(["learn", "--headless", "--methods", "coil", "--guides", clone, "--steps", "2048",
                 "--eval-tracks", "none", "--out", str(tmp_path / "learn")]) == 0
    assert (tmp_path / "learn" / "coil.zip").exists()


def test_a_crashed_lap_is_refused_in_one_line_and_nothing_is_written(tmp_path):
    app = make(mode="drive", drivers=["human"], demos_out=str(tmp_path / "my-laps.npz"))
    try:
        _drive(app, ScriptedHuman(app.run.human, hold_deg=60.0))  # full left: off the road
        assert until(app, lambda: app.my_laps.recorder is None, limit=2000, steps_per_frame=20) < 2000
        messages = [t[0] for t in app.toasts]
        assert any(m.startswith("not saved: lap 1 was not finished") for m in messages), messages
        assert all("\n" not in m for m in messages)
    finally:
        app.close()
    assert not (tmp_path / "my-laps.npz").exists()


def test_the_recorder_refuses_too_few_and_unfinished_laps():
    track = load_track("lagoon")
    rec = DemoRecorder(track, EnvConfig())
    rec.start(0)
    for _ in range(5):
        rec.add(np.zeros(20), 1.0, 0)
    with pytest.raises(DemoRefused, match="the lap in progress is not finished"):
        rec.demos()
    rec.request_stop()
    rec.episode_over(None, 0, False)  # the time ran out before the line
    with pytest.raises(DemoRefused, match="lap 1 was not finished"):
        rec.demos()
    rec = DemoRecorder(track, EnvConfig())
    rec.start(0)
    rec.request_stop()  # stopped before a step: nothing at all
    with pytest.raises(DemoRefused, match="too few demonstrations"):
        rec.demos()
