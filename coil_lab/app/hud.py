"""The heads-up display: who drives, lap and lap times, speed, this step's and this episode's reward
split into Ω1 survival / Ω2 speed / Ω3 smoothness, and the crash cause; the compare-mode leaderboard."""

from __future__ import annotations

import math

import pygame

from coil_lab.app import draw, text
from coil_lab.app.car_run import CRASH_TEXT
from coil_lab.app.clock import speed_label
from coil_lab.app.theme import COLOURS

W = 300


def _fmt_time(t) -> str:
    return "–" if t is None else f"{t:.2f} s"


def draw_hud(surf: pygame.Surface, pos, run, clock, mode: str) -> pygame.Rect:
    """The HUD card for ``run`` with its top-left at ``pos``; returns its rect."""
    x0, y0 = pos
    rows = 11
    note = wrap(run.choice.note, W - 24, 12) if run.choice.note else []
    rect = pygame.Rect(x0, y0, W, 30 + rows * 18 + 8 + len(note) * 16 + (6 if note else 0))
    draw.panel(surf, rect)
    x, y = x0 + 12, y0 + 8
    # who drives
    if run.human_driving:
        badge, colour = "YOU are driving", COLOURS["human"]
    else:
        badge, colour = f"{run.choice.label} is driving", run.colour
    pygame.draw.rect(surf, colour, (x, y + 3, 6, 18), border_radius=3)
    text.blit(surf, badge, (x + 12, y), 17, (255, 255, 255), bold=True)
    y += 28
    info = run.info
    laps_done = info["laps"]
    lap = min(laps_done + 1, run.laps_target)
    last = run.lap_times[-1] if run.lap_times else None
    line = 18

    def row(label, value, colour=(235, 235, 240), vx=118):
        nonlocal y
        text.blit(surf, label, (x, y), 13, COLOURS["muted"])
        text.blit(surf, value, (x + vx, y), 13, colour, bold=True)
        y += line

    row("Track", f"{run.track.name}   lap {lap}/{run.laps_target}")
    row("Lap time", f"{run.lap_time_now:6.2f} s   ({info['lap_progress'] * 100:3.0f}%)")
    row("Best / last lap", f"{_fmt_time(run.best_lap)}  /  {_fmt_time(last)}")
    vx, vy = run.world.car.velocity
    row("Speed", f"{math.hypot(vx, vy):.1f} m/s    sim {speed_label(clock.speed)}"
        + ("  PAUSED" if clock.paused else ""))
    terms = run.step_terms
    row("Reward (step)", f"{run.step_reward:+8.3f}")
    row("Reward (episode)", f"{run.episode_return:+8.2f}")
    for key, name in (("omega1", "Ω1 survival"), ("omega2", "Ω2 speed"), ("omega3", "Ω3 smoothness")):
        total = run.episode_terms[key]
        text.blit(surf, f"  {name}", (x, y), 13, COLOURS[key])
        text.blit(surf, f"{total:+8.2f}", (x + 118, y), 13, COLOURS[key], bold=True)
        text.blit(surf, f"step {terms.get(key, 0.0):+.3f}", (x + 190, y + 1), 11, COLOURS["muted"])
        y += line
    if run.state == "crashed":
        msg, c = f"CRASH — {CRASH_TEXT.get(run.crash, run.crash)}", COLOURS["bad"]
    elif run.state == "finished":
        msg, c = f"FINISHED {run.laps_target} laps in {info['time']:.1f} s", COLOURS["good"]
    elif run.state == "timeout":
        msg, c = "TIME LIMIT", COLOURS["warn"]
    elif run.waiting:
        msg, c = "Press Left / Right (or A / D) to start", COLOURS["human"]
    else:
        msg, c = f"steps {run.total_steps}   t {info['time']:.1f} s", COLOURS["muted"]
    text.blit(surf, msg, (x, y + 2), 14 if c != COLOURS["muted"] else 12, c, bold=c != COLOURS["muted"])
    y += line + 6
    for part in note:
        text.blit(surf, part, (x, y), 12, COLOURS["warn"])
        y += 16
    return rect


def wrap(message: str, width: int, size: int) -> list[str]:
    """Split ``message`` into lines no wider than ``width`` pixels at font ``size``."""
    from coil_lab.app.theme import font
    from coil_lab.render.text import wrap_text

    return wrap_text(message, font(size), width)


def draw_leaderboard(surf: pygame.Surface, pos, runs, focus: int) -> pygame.Rect:
    """Compare mode: every car with its colour, laps, best and last lap; best lap first."""
    x0, y0 = pos
    order = sorted(range(len(runs)), key=lambda i: (runs[i].best_lap is None, runs[i].best_lap or 0.0,
                                                    -runs[i].laps_total, -runs[i].info["progress"]))
    rect = pygame.Rect(x0, y0, W, 34 + 20 * len(runs) + 6)
    draw.panel(surf, rect)
    x, y = x0 + 12, y0 + 8
    text.blit(surf, "Leaderboard", (x, y), 14, (255, 255, 255), bold=True)
    cols = (x + 18, x + 118, x + 144, x + 198, x + 242)
    for label, cx in (("laps", cols[1]), ("best", cols[2] + 8), ("last", cols[3] + 8), ("crash", cols[4])):
        text.blit(surf, label, (cx, y + 2), 11, COLOURS["muted"])
    y += 24
    for rank, i in enumerate(order):
        run = runs[i]
        if i == focus:
            pygame.draw.rect(surf, (45, 50, 62), (x0 + 4, y - 2, W - 8, 20), border_radius=4)
        draw.disc(surf, run.colour, (x + 6, y + 8), 5)
        name = run.choice.label if len(run.choice.label) <= 14 else run.choice.label[:13] + "…"
        crashed = run.state == "crashed"
        text.blit(surf, name, (cols[0], y), 13, COLOURS["bad"] if crashed else (235, 235, 240), bold=i == focus)
        text.blit(surf, f"{run.laps_total}", (cols[1] + 8, y), 13, (235, 235, 240))
        best_colour = COLOURS["good"] if rank == 0 and run.best_lap else (235, 235, 240)
        text.blit(surf, _fmt_time(run.best_lap), (cols[2], y), 13, best_colour)
        last = run.lap_times[-1] if run.lap_times else None
        text.blit(surf, "CRASH" if crashed else _fmt_time(last), (cols[3], y), 13,
                  COLOURS["bad"] if crashed else (235, 235, 240), bold=crashed)
        text.blit(surf, f"{run.crashes}", (cols[4] + 12, y), 13, COLOURS["bad"] if run.crashes else COLOURS["muted"])
        y += 20
    return rect
