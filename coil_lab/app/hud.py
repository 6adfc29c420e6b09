"""The heads-up display: who drives, lap and lap times (also on the paper's clock), speed, this step's and
this episode's reward split into Ω1 survival / Ω2 speed / Ω3 smoothness, the crash cause; and the
compare-mode leaderboard. Sizes are logical pixels (× the UI scale)."""

from __future__ import annotations

import math

import pygame

from coil_lab.app.car_run import CRASH_TEXT
from coil_lab.app.clock import warp_label
from coil_lab.app.quitting import lap_credit
from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS

W = 310
TERMS = (("omega1", "Ω1 survival"), ("omega2", "Ω2 speed"), ("omega3", "Ω3 smoothness"))


def fmt_time(t) -> str:
    return "–" if t is None else f"{t:.2f} s"


def paper_time(t, ratio: float) -> str:
    """A simulated time also on the paper's clock (its lap times are wall-clock: half the simulated time)."""
    if t is None:
        return "–"
    if abs(ratio - 1.0) < 1e-9:
        return f"{t:.2f} s"
    return f"{t:.2f} s (paper {t * ratio:.2f})"


def hud_width() -> int:
    return text.px(W)


def fitted(value: str, room: int, size: float = 13, bold: bool = True) -> tuple[str, float]:
    """``value`` and its text size as the HUD draws it in ``room`` pixels: its gaps closed up, then a size or
    two smaller, so it never runs past the card (at UI scale 0.6 the text does not shrink as far as the card,
    and "episode +104.0" was cut: issue 28)."""
    for v in (value, " ".join(value.split())):
        for s in (size, size - 1, size - 2):
            if text.width(v, s, bold) <= room:
                return v, s
    while len(v) > 4 and text.width(v + "…", size - 2, bold) > room:  # still too long: its end goes
        v = v[:-1]
    return v + "…", size - 2


def hud_rows(run, compact: bool = False) -> list[tuple[str, str, tuple]]:
    """(label, value, colour) rows of the HUD for ``run``."""
    info = run.info
    lap = min(info["laps"] + 1, run.laps_target)
    ratio = run.paper_clock
    white = COLOURS["text"]
    rows = [("Track", f"{run.track.name}   lap {lap}/{run.laps_target}", white),
            ("Lap time", f"{paper_time(run.lap_time_now, ratio)}  {info['lap_progress'] * 100:3.0f}%", white),
            ("Best lap", paper_time(run.best_lap, ratio), white),
            ("Last lap", paper_time(run.last_lap, ratio), white)]
    if compact:
        return rows
    vx, vy = run.world.car.velocity
    rows.append(("Speed", f"{math.hypot(vx, vy):.2f} m/s", white))
    rows.append(("Reward", f"step {run.step_reward:+.3f}   episode {run.episode_return:+.1f}", white))
    return rows


def _note_lines(run) -> list[str]:
    return text.wrap(run.choice.note, hud_width() - text.px(24), 12) if run.choice.note else []


def hud_height(run, compact: bool = False) -> int:
    pad, line = text.px(12), text.line_height(13) + text.px(1)
    rows = 4 if compact else 6 + len(TERMS)
    return (pad + text.line_height(17, True) + text.px(6) + (rows + 1) * line + pad
            + len(_note_lines(run)) * text.line_height(12))


def draw_hud(surf: pygame.Surface, pos, run, clock, compact: bool = False, hint: bool = True) -> pygame.Rect:
    """The HUD card for ``run`` with its top-left at ``pos``; returns its rect."""
    x0, y0 = pos
    w = hud_width()
    pad, line = text.px(12), text.line_height(13) + text.px(1)
    note = _note_lines(run)
    rows = hud_rows(run, compact)
    rect = pygame.Rect(x0, y0, w, hud_height(run, compact))
    draw.panel(surf, rect)
    x, y = x0 + pad, y0 + pad - text.px(4)
    badge, colour = (("YOU are driving", COLOURS["human"]) if run.human_driving
                     else (f"{run.choice.label} is driving", run.colour))
    pygame.draw.rect(surf, colour, (x, y + text.px(4), text.px(6), text.px(18)), border_radius=3)
    text.blit(surf, badge, (x + text.px(12), y), 17, COLOURS["title"], bold=True)
    y += text.line_height(17, True) + text.px(6)
    vx = text.px(96)
    for label, value, c in rows:
        text.blit(surf, label, (x, y), 13, COLOURS["muted"])
        value, size = fitted(value, w - 2 * pad - vx)
        text.blit(surf, value, (x + vx, y), size, c, bold=True)
        y += line
    if not compact:
        terms = run.step_terms
        for key, name in TERMS:
            c = COLOURS[key]
            text.blit(surf, name, (x, y), 13, c)
            text.blit(surf, f"{run.episode_terms[key]:+9.2f}", (x + text.px(118), y), 13, c, bold=True)
            text.blit(surf, f"step {terms.get(key, 0.0):+.3f}", (x + text.px(196), y + text.px(1)), 12,
                      COLOURS["muted"])
            y += line
    msg, c = _status(run, clock, hint)
    text.blit(surf, msg, (x, y), 13, c, bold=c != COLOURS["muted"])
    y += line
    for part in note:
        text.blit(surf, part, (x, y), 12, COLOURS["warn"])
        y += text.line_height(12)
    return rect


def _status(run, clock, hint: bool = True) -> tuple[str, tuple]:
    """The HUD's last line; ``hint``: say how to take the wheel while a driver drives (not in a recording)."""
    info = run.info
    if run.state == "crashed":
        return f"CRASH: {CRASH_TEXT.get(run.crash, run.crash)}", COLOURS["bad"]
    if run.state == "finished":
        return f"FINISHED {run.laps_target} laps in {paper_time(info['time'], run.paper_clock)}", COLOURS["good"]
    if run.state == "timeout":
        return "TIME LIMIT", COLOURS["warn"]
    if run.waiting:
        return "Press Up (or Left / Right) to start", COLOURS["human"]
    paused = "   PAUSED" if clock.paused else ""
    if hint and not run.human_driving and not paused:  # a takeover is deliberate: say how (issue 28)
        return "hold Left / Right or press T to drive", COLOURS["human"]
    steer = f"   steer ×{run.human.sensitivity:g}" if run.human_driving else ""
    return f"t {info['time']:.1f} s   sim {warp_label(clock.time_warp)}{steer}{paused}", COLOURS["muted"]


def leaderboard_rows(runs) -> list[dict]:
    """Every car, best lap first: name, colour, laps, best, last lap (kept across episodes), crashes."""
    # a lap you took over is not the driver's: its best is over the laps it drove all of (issue 28)
    order = sorted(range(len(runs)), key=lambda i: (runs[i].own_best is None, runs[i].own_best or 0.0,
                                                    -runs[i].laps_total, -runs[i].info["progress"]))
    return [{"index": i, "name": runs[i].choice.label, "colour": runs[i].colour, "laps": runs[i].laps_total,
             "best": runs[i].own_best, "last": runs[i].last_lap, "crashes": runs[i].crashes,
             "crashed": runs[i].state == "crashed"} for i in order]


def leaderboard_height(n: int) -> int:
    return text.px(34) + (text.line_height(13) + text.px(3)) * n + text.px(6)


def draw_leaderboard(surf: pygame.Surface, pos, runs, focus: int) -> tuple[pygame.Rect, list[dict]]:
    """Compare mode: every car with its colour, laps, best and last lap; returns (rect, rows shown)."""
    x0, y0 = pos
    w = hud_width()
    rows = leaderboard_rows(runs)
    row_h = text.line_height(13) + text.px(3)
    rect = pygame.Rect(x0, y0, w, leaderboard_height(len(rows)))
    draw.panel(surf, rect)
    x, y = x0 + text.px(12), y0 + text.px(8)
    text.blit(surf, "Leaderboard", (x, y), 14, COLOURS["title"], bold=True)
    cols = [x + text.px(v) for v in (18, 128, 160, 218, 272)]
    for label, cx in (("laps", cols[1]), ("best", cols[2]), ("last", cols[3])):
        text.blit(surf, label, (cx, y + text.px(3)), 11, COLOURS["muted"])
    right = rect.right - text.px(10)  # the last column ends inside the panel at any UI scale ("crasl": issue 28)
    text.blit(surf, "crashes", (right, y + text.px(3)), 11, COLOURS["muted"], anchor="topright")
    y += text.px(26)
    for rank, r in enumerate(rows):
        if r["index"] == focus:
            pygame.draw.rect(surf, COLOURS["panel_highlight"], (x0 + 4, y - 2, w - 8, row_h), border_radius=4)
        draw.disc(surf, r["colour"], (x + text.px(6), y + row_h // 2 - 1), text.px(5))
        name = r["name"] if len(r["name"]) <= 15 else r["name"][:14] + "…"
        white = COLOURS["text"]
        text.blit(surf, name, (cols[0], y), 13, COLOURS["bad"] if r["crashed"] else white, bold=r["index"] == focus)
        text.blit(surf, f"{r['laps']}", (cols[1] + text.px(6), y), 13, white)
        text.blit(surf, fmt_time(r["best"]), (cols[2], y), 13, COLOURS["good"] if rank == 0 and r["best"] else white)
        text.blit(surf, "CRASH" if r["crashed"] else fmt_time(r["last"]), (cols[3], y), 13,
                  COLOURS["bad"] if r["crashed"] else white, bold=r["crashed"])
        text.blit(surf, f"{r['crashes']}", (right, y), 13, COLOURS["bad"] if r["crashes"] else COLOURS["muted"],
                  anchor="topright")
        y += row_h
    return rect, rows


CLASS_ROWS = 5


def class_board_rows(board, track: str, name: str) -> list[tuple[str, str, bool]]:
    """(place and name, lap time, is this student) rows of the class leaderboard for ``track``: the best
    :data:`CLASS_ROWS`, and this student's place below them when it is further down."""
    entries = board.tracks.get(track, [])
    rows = [(f"{i + 1}. {e['name'][:16]}", fmt_time(e["time"]), e["name"] == name)
            for i, e in enumerate(entries[:CLASS_ROWS])]
    place = board.rank(track, name)
    if place is not None and place > CLASS_ROWS:
        e = entries[place - 1]
        rows.append((f"{place}. {e['name'][:16]}", fmt_time(e["time"]), True))
    return rows


def class_board_height(n_rows: int) -> int:
    return text.px(34) + (text.line_height(13) + text.px(3)) * (max(1, n_rows) + 1) + text.px(6)


def draw_class_board(surf: pygame.Surface, pos, board, run, name: str) -> pygame.Rect:
    """Drive mode: the class's best laps on this track (this machine), and whose laps this drive's were."""
    x0, y0 = pos
    rows = class_board_rows(board, run.track.name, name)
    row_h = text.line_height(13) + text.px(3)
    rect = pygame.Rect(x0, y0, hud_width(), class_board_height(len(rows)))
    draw.panel(surf, rect)
    x, y = x0 + text.px(12), y0 + text.px(8)
    text.blit(surf, f"Class best laps · {run.track.name}", (x, y), 14, COLOURS["title"], bold=True)
    y += text.px(26)
    right = rect.right - text.px(12)
    if not rows:
        text.blit(surf, "none yet: a whole lap of yours goes here", (x, y), 13, COLOURS["muted"])
        y += row_h
    for label, value, mine in rows:
        colour = COLOURS["human"] if mine else COLOURS["text"]
        text.blit(surf, label, (x, y), 13, colour, bold=mine)
        text.blit(surf, value, (right, y), 13, colour, bold=mine, anchor="topright")
        y += row_h

    text.blit(surf, f"this drive: {lap_credit(run)}", (x, y), 12, COLOURS["muted"])
    return rect
