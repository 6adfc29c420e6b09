"""The editor's third pass: a UI scale shared with the app's settings file (crisp whole-number enlargement at
4K), its test-drive in the app's names, colours and clocks, a banner that leaves, Return in the save dialog."""

from __future__ import annotations

import shutil

import numpy as np
import pygame
import pygame_gui
import pytest

from coil_lab.tracks.library import PROJECT_ROOT
from coil_lab.ui import settings
from track_editor.app import EditorApp, editor_scale


@pytest.fixture(autouse=True)
def _private(tmp_path, monkeypatch):
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))
    tracks = tmp_path / "tracks"
    shutil.copytree(PROJECT_ROOT / "tracks", tracks)
    monkeypatch.setenv("COIL_LAB_TRACKS", str(tracks))
    yield
    pygame.display.quit()


def test_the_scale_comes_from_the_apps_setting_and_fits_the_window():
    assert editor_scale((1360, 860)) == 1 and editor_scale((3840, 2160)) == 3
    settings.save("app", {"ui_scale": 0.7})  # the app's Ctrl - serves the editor too
    assert editor_scale((3840, 2160)) == 2
    assert editor_scale((1920, 1080), 2.5) == 1  # never less than 1024 x 640 to draw in
    assert editor_scale((2560, 1440), 1.0) == 2


def _bright(surface, rect) -> int:
    px = pygame.surfarray.array3d(surface.subsurface(rect))
    return int((px.max(axis=2) > 150).sum())


def test_at_4k_everything_is_drawn_three_times_larger_and_clicks_land_where_they_are_drawn():
    app = EditorApp(size=(3840, 2160))
    app.step()
    assert app.ui == 3 and app.size == (1280, 720) and app.window.get_size() == (3840, 2160)
    small = EditorApp(size=(1280, 720), ui_scale=1.0)
    small.step()
    assert small.ui == 1
    frame = pygame.surfarray.array3d(small.screen).copy()
    app = EditorApp(size=(3840, 2160))
    app.step()
    big = pygame.surfarray.array3d(app.window)
    assert np.array_equal(big[::3, ::3], frame)  # the same picture, each pixel 3 x 3 (text 3 x taller)
    button = app.panel.widgets["help"].rect
    pos = (button.centerx * 3, button.centery * 3)  # where it is on the 4K screen
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=(0, 0, 0)))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=pos, button=1))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=pos, button=1))
    for _ in range(3):
        app.step()
    assert app.show_help


def test_the_test_drive_uses_the_apps_names_colours_and_paper_clock():
    import os

    from coil_lab.ui.palette import driver_colour

    app = EditorApp(os.path.join(os.environ["COIL_LAB_TRACKS"], "lagoon.json"), size=(1360, 860))
    app.step()
    app.start_drive()
    for _ in range(3):
        app.step(0.2)
    drive = app.testdrive.drive
    head, line, _ = app.testdrive.banner()
    assert head == "DRIVING" and line.startswith("Guide (centre): lap 1/1") and "(paper" in line
    green = driver_colour("guide", "centre")
    assert (pygame.surfarray.array3d(app.screen) == np.array(green)).all(axis=2).sum() > 20  # the guide's green car
    app.testdrive.finish()
    app.step()
    assert drive.result.finished and "Guide (centre) lapped" in drive.result.summary()
    assert "(paper " in drive.result.summary()
    assert app.testdrive.banner()[0] == "LAPPED"
    for _ in range(8):
        app.step(1.0)
    assert app.testdrive.banner() is None  # the banner goes; the status line keeps the result


def test_return_in_the_save_dialogs_name_field_saves(tmp_path):
    import os

    app = EditorApp(os.path.join(os.environ["COIL_LAB_TRACKS"], "lagoon.json"), size=(1360, 860))
    app.step()
    app.save_as_dialog()
    app.step()
    dialog = app.dialogs.current
    target = tmp_path / "mine.json"
    dialog.file_path_text_line.set_text(str(target))
    pygame.event.post(pygame.event.Event(pygame_gui.UI_TEXT_ENTRY_FINISHED, text=str(target),
                                         ui_element=dialog.file_path_text_line, ui_object_id=""))
    for _ in range(3):
        app.step()
    assert target.exists() and app.dialogs.current is None and "saved" in app.status


def test_ctrl_plus_in_the_editor_changes_the_shared_setting():
    app = EditorApp(size=(3840, 2160))
    app.step()
    assert app.ui == 3
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_MINUS, mod=pygame.KMOD_LCTRL, unicode="-",
                                         scancode=0))
    for _ in range(2):
        app.step()
    assert app.ui == 2 and app.size == (1920, 1080) and settings.load("app")["ui_scale"] < 1.0
    assert editor_scale((3840, 2160)) == 2  # the saved setting: the app and the next editor use it
