"""Turning pygame events into what the app does: keys through the keymap, the mouse, resizing, gamepads.

One handler per event type (:data:`HANDLERS`); keys are looked up in the
app's :class:`~coil_lab.ui.keymap.KeyMap`, so there is no chain of key tests
here. Widgets (pygame_gui) see every event first; a click or wheel they use
goes no further.
"""

from __future__ import annotations

import pygame

from coil_lab.app.quitting import QUIT_KEYS, STAY_KEYS


def handle_event(app, event) -> None:
    if app.manager is not None:
        consumed = app.manager.process_events(event)
        action = app.sidebar.handle(event)
        if action is not None:
            app.do(*action)
        if consumed and event.type in (pygame.MOUSEBUTTONDOWN, pygame.MOUSEWHEEL):
            return
    handler = HANDLERS.get(event.type)
    if handler is not None:
        handler(app, event)


def _quit(app, event) -> None:
    app.quit()


def _resize(app, event) -> None:
    size = (max(640, event.w), max(480, event.h))
    surf = pygame.display.get_surface()
    if surf is not None and app.fullscreen:  # full screen keeps its size (F11 goes back to the window)
        size = surf.get_size()
    elif surf is None or surf.get_size() != size:
        surf = pygame.display.set_mode(size, pygame.RESIZABLE)
    app.screen = surf
    app.layout()


def _focus_lost(app, event) -> None:
    app.held.clear()
    app.held_since.clear()


def _text_entry_focused(app) -> bool:
    if app.manager is None:
        return False
    focus = app.manager.get_focus_set()
    return any(type(el).__name__.startswith("UITextEntry") for el in (focus or ()))


def _key_down(app, event) -> None:
    if app.quit_question is not None:  # the question takes every key until answered
        change = getattr(app, "pending_change", None)
        if change is not None and event.key in (pygame.K_RETURN, pygame.K_KP_ENTER, pygame.K_y):
            app.confirm_change()  # yes: the change the question was about (not a quit)
        elif change is None and event.key in QUIT_KEYS:
            app.running = False
        elif event.key in STAY_KEYS:
            app.quit_question = None
            app.pending_change = None
            app.sync_ui(rebuild=True)
        return
    if app.lessons.visible:  # the lesson menu takes the keys while it is open
        app.lessons.key(app, event)
        return
    if event.key == pygame.K_ESCAPE:  # Esc closes what is open, even from a text field
        app.escape()
        app.sync_ui()
        return
    if _text_entry_focused(app):
        return
    app.held.add(event.key)
    app.held_since.setdefault(event.key, app.t)
    if app.keymap.dispatch(event):
        app.sync_ui()


def _key_up(app, event) -> None:
    app.held.discard(event.key)
    app.held_since.pop(event.key, None)


def _mouse_down(app, event) -> None:
    if event.button != 1 or not app.view_rect.collidepoint(event.pos):
        return
    local = (event.pos[0] - app.view_rect.left, event.pos[1] - app.view_rect.top)
    chip = app.painter.chip_at(local)
    if chip is not None:
        app.painter.pins.add(chip)
        return
    if app.mouse_steering:  # the pointer steers (M): a click starts Drive mode's car, a drag does not pan
        app.start_driving()
        return
    app.dragging = True


def _mouse_up(app, event) -> None:
    if event.button == 1:
        app.dragging = False


def _mouse_move(app, event) -> None:
    app.mouse_pos = event.pos
    if app.dragging:
        dx, dy = event.rel
        if dx or dy:
            app.camera.pan_pixels(dx, dy)
            app.sync_ui()


def _wheel(app, event) -> None:
    pos = getattr(app, "mouse_pos", None) or pygame.mouse.get_pos()  # the last motion seen (posted ones too)
    side = app.sidebar
    if side is not None and side.visible and side.rect.collidepoint(pos):
        if side.scroll_by(-event.y * side.width // 6):
            app.sync_ui(rebuild=True)
        return
    if app.view_rect.collidepoint(pos):
        app._user_zoomed = True
        app.camera.zoom(1.15 ** event.y, about=(pos[0] - app.view_rect.left, pos[1] - app.view_rect.top))


def _joy_added(app, event) -> None:
    try:
        js = pygame.joystick.Joystick(event.device_index)
        app.joysticks[js.get_instance_id()] = js
        app.toast(f"gamepad connected: {js.get_name()}")
    except pygame.error:
        pass


def _joy_removed(app, event) -> None:
    app.joysticks.pop(getattr(event, "instance_id", None), None)


def _joy_button(app, event) -> None:
    if event.button == 0:
        app.take_or_hand_back()


HANDLERS = {
    pygame.QUIT: _quit,
    pygame.VIDEORESIZE: _resize,
    pygame.KEYDOWN: _key_down,
    pygame.KEYUP: _key_up,
    pygame.MOUSEBUTTONDOWN: _mouse_down,
    pygame.MOUSEBUTTONUP: _mouse_up,
    pygame.MOUSEMOTION: _mouse_move,
    pygame.MOUSEWHEEL: _wheel,
    pygame.JOYBUTTONDOWN: _joy_button,
}
for _name, _fn in (("WINDOWFOCUSLOST", _focus_lost), ("JOYDEVICEADDED", _joy_added),
                   ("JOYDEVICEREMOVED", _joy_removed)):
    if hasattr(pygame, _name):
        HANDLERS[getattr(pygame, _name)] = _fn
