"""Helpers for the app's tests: a window under SDL's dummy driver, driven frame by frame with posted events."""

from __future__ import annotations

import numpy as np
import pygame

from coil_lab.app.app import App, AppOptions

DT = 1.0 / 60.0


def make(**kw) -> App:
    kw.setdefault("track", "lagoon")
    kw.setdefault("drivers", ["guide:centre"])
    kw.setdefault("remember", False)
    return App(AppOptions(fixed_dt=DT, **kw))


def frames(app: App, n: int) -> None:
    for _ in range(n):
        app.frame(DT)


def key(k, down=True, unicode="", mod=0):
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN if down else pygame.KEYUP, key=k, mod=mod,
                                         unicode=unicode, scancode=0))


def tap(app: App, k, unicode="", mod=0, n: int = 1) -> None:
    key(k, unicode=unicode, mod=mod)
    key(k, down=False, mod=mod)
    frames(app, n)


def view_pixels(app: App) -> np.ndarray:
    return pygame.surfarray.array3d(app.screen.subsurface(app.view_rect)).copy()


def pixels(app: App, rect) -> np.ndarray:
    return pygame.surfarray.array3d(app.screen.subsurface(pygame.Rect(rect))).copy()


def click(element_or_pos, button: int = 1) -> None:
    pos = element_or_pos if isinstance(element_or_pos, tuple) else element_or_pos.rect.center
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=(0, 0, 0)))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=pos, button=button))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=pos, button=button))


def move_mouse(pos) -> None:
    pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=(0, 0, 0)))


def choose(app: App, option_id: str, n: int = 2) -> None:
    import pygame_gui

    pygame.event.post(pygame.event.Event(pygame_gui.UI_DROP_DOWN_MENU_CHANGED, text="", ui_element=None,
                                         selected_option_id=option_id))
    frames(app, n)


def until(app: App, condition, limit: int = 3000, steps_per_frame: int | None = None) -> int:
    """Frames until ``condition()`` holds (at most ``limit``); returns how many ran."""
    for i in range(limit):
        if condition():
            return i
        if steps_per_frame:
            app.simulate(steps_per_frame)
        app.frame(DT)
    return limit
