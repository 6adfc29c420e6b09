"""One window per job (issue 28): the editor's W reuses the app it opened (sending it the track) instead of
starting a second app process, and the app takes what is sent (coil_lab.app.handoff)."""

from __future__ import annotations

import json
import shutil
import sys

import pygame
import pytest

from coil_lab.app import handoff
from coil_lab.tracks import tracks_dir
from tests.test_editor_app import draw_loop, key
from track_editor.app import EditorApp


@pytest.fixture
def editor(tmp_path, monkeypatch):
    root = tmp_path / "tracks"
    shutil.copytree(tracks_dir(), root)
    monkeypatch.setenv("COIL_LAB_TRACKS", str(root))
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))
    app = EditorApp(size=(1200, 800))
    pygame.event.clear()
    app.canvas.camera.scale = 12.0
    app.step()
    # a real process in the app's place (a real app takes ~5 s to load torch); the editor cannot tell
    app.app_command = lambda path: [sys.executable, "-c", "import time; time.sleep(120)", str(path)]
    yield app, root
    if app.app_process is not None:
        app.app_process.kill()
        app.app_process.wait()
    pygame.display.quit()


def test_w_twice_starts_one_app_and_sends_it_a_changed_track(editor):
    app, root = editor
    draw_loop(app)
    key(app, pygame.K_w)
    first = app.app_process
    assert first is not None and first.poll() is None, app.status
    channel = app.app_channel
    key(app, pygame.K_w)  # the same track, unchanged: nothing to send, no second process
    assert app.app_process is first and "already open" in app.status and str(first.pid) in app.status
    assert not channel.exists()
    app.new()
    draw_loop(app, rx=20.0)
    key(app, pygame.K_w)  # another track: saved, then sent to the open app
    assert app.app_process is first, "a second app process was started"
    assert app.doc.path == str(root / "untitled_2.json")
    assert json.loads(channel.read_text()) == {"track": str(root / "untitled_2.json")}
    assert "sent untitled_2.json" in app.status
    first.kill()
    first.wait()
    key(app, pygame.K_w)  # that app was closed: W opens a new one
    assert app.app_process is not first and app.app_process.poll() is None
    assert app.app_channel != channel


def test_the_app_opens_a_track_sent_to_it_and_takes_the_request(tmp_path, monkeypatch):
    from coil_lab.app.app import App, AppOptions

    channel = tmp_path / "handoff.json"
    monkeypatch.setenv(handoff.ENV, str(channel))
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))
    app = App(AppOptions(drivers=["guide:centre"], track="lagoon", size=(1024, 600), remember=False))
    try:
        for _ in range(16):
            app.frame(1 / 30)
        assert app.track.name == "lagoon"
        handoff.send(channel, tracks_dir() / "brook.json")
        for _ in range(16):
            app.frame(1 / 30)
        assert app.track.name == "brook" and not channel.exists()
        assert any("sent brook.json" in t[0] for t in app.toasts), app.toasts
    finally:
        app.close()
