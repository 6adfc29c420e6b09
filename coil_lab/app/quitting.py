"""Leaving the app without losing anything: what a quit would lose, and the question it asks first.

Esc closes what is open first (an open list, a file dialog, the help, the
lesson panel); with nothing open it asks before quitting. Q and the
window's close button quit at once when nothing would be lost and ask
otherwise. What would be lost (:func:`losses`): a recording not yet
written, a drive of yours (its laps, lap times and the event log), a
generated track never saved. While the question is up the simulation
waits; Return, Q or Y quits, Esc or N stays.
"""

from __future__ import annotations

import pygame

from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS

QUIT_KEYS = (pygame.K_RETURN, pygame.K_KP_ENTER, pygame.K_q, pygame.K_y)
STAY_KEYS = (pygame.K_ESCAPE, pygame.K_n)


def losses(app) -> list[str]:
    """One line per thing a quit now would lose (empty: nothing)."""
    out = []
    rec = app.recorder
    if rec is not None:
        out.append(f"the {rec.kind.upper()} being recorded ({rec.frames / rec.fps:.1f} s, not yet written)")
    return out + drive_losses(app) + _other_losses(app)


def drive_losses(app) -> list[str]:
    """What a mode, driver, track or lesson change would lose: your drive and the laps being recorded (a
    recording of the view goes on across those changes)."""
    out = []
    for run in app.runs:
        if run.human_steps:
            seconds = run.human_steps * run.config.sim.control_dt
            out.append(f"your drive on {run.track.name} ({seconds:.0f} s at the wheel, {lap_credit(run)}) "
                       "and its event log")
            break
    laps = app.my_laps.loss() if hasattr(app, "my_laps") else None
    if laps:
        out.append(laps)
    return out


def lap_credit(run) -> str:
    """Whose laps they were: "2 laps yours, 1 shared with COIL" (a lap is yours when you drove all of it,
    shared when the driver drove part; the driver's own laps are not yours at all)."""
    yours, shared = run.your_laps, run.shared_laps
    out = f"{yours} lap{'s' if yours != 1 else ''} yours"
    if shared:
        out += f", {shared} shared with {run.choice.label}"
    return out


def forget_drive(app) -> None:
    """The student said yes to losing their drive: nothing of it is kept for the next question."""
    for run in app.runs:
        run.human_steps = 0
    if hasattr(app, "my_laps"):
        app.my_laps.recorder = None


def _other_losses(app) -> list[str]:
    out = []
    job = app.lessons.job
    if job is not None and job.code is None:
        out.append(f"`python main.py {' '.join(job.argv)}`, still running (the lesson menu started it)")
    if app.track.name.startswith("generated-") and not app.track.source:
        out.append(f"the generated track {app.track.name} (E saves it and opens it in the editor)")
    return out


def draw_question(surf: pygame.Surface, area: pygame.Rect, reasons: list[str], title: str = "Quit COIL Lab?",
                  yes: str = "quit") -> pygame.Rect:
    """The quit question (or, with ``title`` and ``yes``, the question before a change that would lose your
    drive) over ``area`` (shaded behind); returns the card's rect."""
    shade = pygame.Surface(area.size, pygame.SRCALPHA)
    shade.fill((0, 0, 0, 150))
    surf.blit(shade, area.topleft)
    pad = text.px(18)
    width = min(area.width - 2 * text.px(12), text.px(520))
    body = []
    for reason in reasons or ["nothing will be lost"]:
        body += text.wrap(("You would lose " if reasons else "") + reason + ".", width - 2 * pad, 13)
    keys = f"Return / Y: {yes}    Esc: stay" if yes != "quit" else "Return / Q: quit    Esc: stay"
    line = text.line_height(13) + text.px(2)
    height = pad + text.line_height(18, True) + text.px(10) + line * len(body) + text.px(12) + line + pad
    card = pygame.Rect(0, 0, width, min(height, area.height - 2 * text.px(12)))
    card.center = area.center
    draw.panel(surf, card, alpha=245, border=COLOURS["warn"] if reasons else (70, 78, 94))
    y = card.top + pad
    text.blit(surf, title, (card.left + pad, y), 18, COLOURS["title"], bold=True)
    y += text.line_height(18, True) + text.px(10)
    for part in body:
        text.blit(surf, part, (card.left + pad, y), 13, (215, 218, 226))
        y += line
    text.blit(surf, keys, (card.left + pad, y + text.px(12)), 13, COLOURS["good"], bold=True)
    return card
