"""Who has the wheel, and what steers it: the keys, a gamepad's stick and the mouse, each frame (issue 28).

* **Taking the wheel is deliberate.** While a driver drives (Watch, Compare), a steering key or the stick
  takes the wheel only once held :data:`TAKEOVER_HOLD_S` (wall seconds), or at once with T or H; a tap of an
  arrow or A / D only says how (the HUD says it too: "hold Left / Right or press T to drive").
* **The mouse steers** once ``M`` turns mouse steering on: the pointer's distance left or right of the
  middle of the road view is the wheel (full lock at the ends of the bar drawn across it: :data:`MOUSE_FULL_LOCK`
  of the free view's width, between the panels, from the middle), so a touchpad steers without a click. It steers only while the pointer is over the view; a left click there
  starts the car in Drive mode, and the left drag no longer pans (the wheel still zooms).
* **The sensitivity** (``,`` / ``.``, saved) multiplies every way of steering (:mod:`coil_lab.app.human`).
* **Laps go to whoever drove them** (:func:`credit_laps`): a lap you drove all of is yours and may go on the
  class leaderboard (:mod:`coil_lab.app.class_board`); one the driver drove part of is shared, and never is.
"""

from __future__ import annotations

from coil_lab.app.class_board import SHARED, YOURS, Board, student_name
from coil_lab.app.human import key_input, stick_input
from coil_lab.ui.palette import COLOURS

TAKEOVER_HOLD_S = 0.5
MOUSE_FULL_LOCK = 0.45  # of the free view's width (between the panels), from its middle
MOUSE_DEADZONE = 0.03  # of full lock: straight ahead


class _HeldKeys:
    """``pressed[k]`` for the keys the app saw go down and not yet up (posted events included)."""

    def __init__(self, held) -> None:
        self.held = held

    def __getitem__(self, key) -> bool:
        return key in self.held


def mouse_input(app) -> float | None:
    """−1 … +1 from the pointer's place over the view (left positive), None when it is not over the view."""
    pos = getattr(app, "mouse_pos", None)
    rect = app.view_rect
    if pos is None or not rect.collidepoint(pos):
        return None
    middle, half = _gauge(app)
    x = (pos[0] - rect.left - middle) / half
    x = max(-1.0, min(1.0, x))
    return 0.0 if abs(x) < MOUSE_DEADZONE else -x


def _gauge(app) -> tuple[int, int]:
    """(the middle, the distance to full lock) of mouse steering, in view pixels."""
    from coil_lab.ui import text  # noqa: PLC0415 - heavy: pygame

    free = app.painter.plan.free
    width = free.width if free.width else app.view_rect.width
    middle = free.centerx if free.width else app.view_rect.width // 2
    return middle, max(text.px(80), int(MOUSE_FULL_LOCK * width))


def human_input(app) -> None:
    """This frame's input to the focused car's human driver, and a takeover once it is deliberate."""
    run = app.run
    left, right = app.keymap.codes("steer_left"), app.keymap.codes("steer_right")
    value = key_input(_HeldKeys(app.held), left, right)
    stick = None
    for js in app.joysticks.values():
        stick = stick_input(js)
        if stick is not None:
            break
    if stick is None:
        app.stick_since = None
    elif app.stick_since is None:
        app.stick_since = app.t
    mouse = mouse_input(app) if app.mouse_steering else None
    run.human.sensitivity = app.steer_sensitivity
    if not run.human_driving:
        since = [app.held_since[k] for k in (*left, *right) if k in app.held_since and k in app.held]
        key_hold = bool(since) and app.t - min(since) >= TAKEOVER_HOLD_S
        stick_hold = app.stick_since is not None and app.t - app.stick_since >= TAKEOVER_HOLD_S
        if key_hold or stick_hold:
            run.take_wheel()
            app.toast(f"you have the wheel: H hands it back to {run.choice.label}", COLOURS["human"])
    if stick is not None and run.human_driving:
        run.waiting = False
    run.human.set_input(value, stick if stick is not None else mouse)


def credit_laps(app) -> None:
    """Each lap just completed: yours on the class leaderboard (when the app keeps settings), a shared one
    said to be shared."""
    for run in app.runs:
        new, run.new_laps = run.new_laps, []
        for record in new:
            if record["driver"] == YOURS:
                _on_board(app, run, record)
            elif record["driver"] == SHARED and not run.choice.is_human:
                app.toast(f"lap {record['time']:.2f} s shared with {run.choice.label} (it drove part of it): "
                          "a lap is yours when you drive all of it", COLOURS["muted"], 6.0)


def board(app) -> Board | None:
    """The class leaderboard, loaded once (None when the app keeps no settings: tests, recordings)."""
    if not app.options.remember:
        return None
    if app.class_board is None:
        app.class_board = Board()
        if app.class_board.problem:
            app.toast(app.class_board.problem, COLOURS["warn"], 10.0)
    return app.class_board


def _on_board(app, run, record) -> None:
    b = board(app)
    if b is None:
        return
    try:
        place = b.add(record["track"], student_name(), record["time"])
    except OSError as exc:
        app.toast(f"cannot save the class leaderboard {b.path}: {exc.strerror or exc}", COLOURS["bad"], 8.0)
        return
    if place is not None:
        app.toast(f"your lap {record['time']:.2f} s is number {place} on the class leaderboard of "
                  f"{record['track']}", COLOURS["good"], 6.0)


def drive_summary(app) -> str | None:
    """The line the terminal gets when the app closes after you drove: whose laps they were, your best, the
    crashes of laps you drove, the class leaderboard place (None when you never had the wheel)."""
    from coil_lab.app.quitting import lap_credit  # noqa: PLC0415 - heavy: pygame

    parts = []
    for run in app.runs:
        if not run.human_steps:
            continue
        mine = [r["time"] for r in run.lap_records if r["result"] == "lap" and r["driver"] == YOURS]
        crashes = sum(1 for r in run.lap_records if r["result"] != "lap" and r["your_steps"])
        text = f"your drive on {run.track.name}: {lap_credit(run)}"
        if mine:
            text += f", your best {min(mine):.2f} s"
        text += f", {crashes} crash{'es' if crashes != 1 else ''}"
        b = app.class_board
        place = b.rank(run.track.name, student_name()) if b is not None else None
        if place is not None:
            text += f"; number {place} on the class leaderboard ({b.path})"
        parts.append(text)
    return "; ".join(parts) or None


def draw_mouse_gauge(app, view) -> None:
    """While mouse steering is on: a bar across the top of the free view, the middle (straight) marked, full
    lock at its ends, and where the pointer steers now (so a student sees where "straight" is)."""
    if not app.mouse_steering:
        return
    import pygame  # noqa: PLC0415 - heavy: pygame

    from coil_lab.ui import text  # noqa: PLC0415 - heavy: pygame

    free = app.painter.plan.free
    middle, half = _gauge(app)
    y = free.top + text.px(72)  # below the badges at the top, clear of the toasts at the bottom
    colour = COLOURS["human"]
    pygame.draw.line(view, COLOURS["muted"], (middle - half, y), (middle + half, y), max(1, text.px(2)))
    for x in (middle - half, middle, middle + half):
        pygame.draw.line(view, COLOURS["muted"], (x, y - text.px(6)), (x, y + text.px(6)), max(1, text.px(2)))
    value = mouse_input(app)
    if value is not None:
        x = int(middle - value * half)
        pygame.draw.circle(view, colour, (x, y), text.px(6))
    text.blit(view, "mouse steering (M turns it off)", (middle, y + text.px(10)), 12, colour, anchor="midtop")
