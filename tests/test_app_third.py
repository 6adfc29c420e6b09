"""The classroom's third pass: nothing lost to a stray key (Esc closes what is open first, a quit asks when
there is something to lose), the app's options on ``python main.py``, fullscreen, the real rate beside the
chosen one, holdable keyboard steering, one editor per file."""

from __future__ import annotations

import pygame
import pytest

from tests.test_app_support import click, frames, key, make, tap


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
    assert app.running and "GIF being recorded" in app.quit_question[0]
    tap(app, pygame.K_ESCAPE)
    tap(app, pygame.K_v, "v")  # stopped: written in the background, nothing to lose
    tap(app, pygame.K_q, "q")
    assert not app.running
    app.close()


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
