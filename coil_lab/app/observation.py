"""The observation panel: the numbers the network is given this step, as the paper lays them out.

Per side, left first, the samples along the spline estimate, each as (r, θ):
numbers 1–2 are the left side's nearest sample, 3–4 the next … 11–12 the right
side's nearest. A COIL driver gets one more number per guide (21, 22 …): its
suggestion divided by the steering limit. ``O`` switches between *raw*
values (metres, degrees) and *normalised* ones — exactly what the network
reads: r_n = 2 r / range − 1, θ_n = θ / 90°, the suggestion / 80°, all in
[−1, 1]. The panel shows the step the dial shows: the observation the last
steering was chosen on and the suggestion in it, so its number 21 and the
dial's G are the same value (before the first step: the observation now).
"""

from __future__ import annotations

import math

import pygame

from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS, guide_colour

W = 310


def panel_width() -> int:
    return text.px(W)


def guide_inputs(run) -> list[str]:
    """The guides whose suggestions are part of the driver's input (a COIL model's layout)."""
    if run.human_driving:
        return []
    layout = getattr(run.agent, "layout", None)
    return list(getattr(layout, "guides", ()) or ())


def shown_step(run) -> tuple:
    """(perception, suggestions) of the step the dial shows: the last step's input, else the one now."""
    rec, p = run.last, getattr(run, "decided_on", None)
    if rec is not None and p is not None:
        return p, tuple(rec.guides)
    return run.info["perception"], tuple(run.current_suggestions)


def observation_rows(run, normalised: bool) -> list[tuple[str, str, str]]:
    """(numbers, left cell, right cell) for each sample pair, then (number, guide text, '') per guide input."""
    p, shown = shown_step(run)
    n = len(p.r) // 2
    obs = p.observation
    rows = []
    for i in range(n):
        cells = []
        for side in (0, 1):
            j = side * n + i
            if normalised:
                cells.append(f"{obs[2 * j]:+.2f}  {obs[2 * j + 1]:+.2f}")
            else:
                cells.append(f"{p.r[j]:4.1f} m  {math.degrees(p.theta[j]):+4.0f}°")
        rows.append((f"{2 * i + 1}–{2 * i + 2} | {2 * n + 2 * i + 1}–{2 * n + 2 * i + 2}", *cells))
    limit = run.config.sim.car.max_steer_deg
    suggestions = dict(shown)
    for k, spec in enumerate(guide_inputs(run)):
        deg = suggestions.get(spec, shown[k][1] if len(shown) > k else 0.0)
        value = f"{max(-1.0, min(1.0, deg / limit)):+.3f}" if normalised else f"{deg:+.1f}°"
        rows.append((f"{4 * n + 1 + k}", f"guide {spec}: {value}", ""))
    return rows


def _extra_line(run, guides) -> int:
    return 1 if (not guides and not run.human_driving and getattr(run.agent, "layout", None) is not None) else 0


def observation_height(run) -> int:
    pad, line = text.px(12), text.line_height(12) + text.px(1)
    guides = guide_inputs(run)
    n = len(run.info["perception"].r) // 2
    return pad + text.line_height(13, True) + 2 * line + line * (n + len(guides) + _extra_line(run, guides)) + pad // 2


def draw_observation(surf: pygame.Surface, pos, run, normalised: bool = False) -> tuple[pygame.Rect, list]:
    """The panel with its top-left at ``pos``; returns (rect, rows shown)."""
    rows = observation_rows(run, normalised)
    guides = guide_inputs(run)
    pad, line = text.px(12), text.line_height(12) + text.px(1)
    w = panel_width()
    extra = _extra_line(run, guides)
    rect = pygame.Rect(pos[0], pos[1], w, observation_height(run))
    draw.panel(surf, rect)
    x, y = rect.left + pad, rect.top + pad // 2
    p = shown_step(run)[0]
    size = len(p.observation) + len(guides)
    mode = "normalised, as the network reads them" if normalised else "raw: metres, degrees"
    text.blit(surf, f"Observation: {size} numbers", (x, y), 13, COLOURS["title"], bold=True)
    y += text.line_height(13, True)
    text.blit(surf, f"{mode}   (O switches)", (x, y), 11, COLOURS["muted"])
    y += line
    cols = (x + text.px(82), x + text.px(190))
    text.blit(surf, "#", (x, y), 11, COLOURS["muted"])
    text.blit(surf, "left  r, θ", (cols[0], y), 11, COLOURS["left"], bold=True)
    text.blit(surf, "right  r, θ", (cols[1], y), 11, COLOURS["right"], bold=True)
    y += line
    n = len(p.r) // 2
    for i, (num, left, right) in enumerate(rows):
        if i < n:
            text.blit(surf, num, (x, y), 11, COLOURS["muted"])
            text.blit(surf, left, (cols[0], y), 12, COLOURS["text"])
            text.blit(surf, right, (cols[1], y), 12, COLOURS["text"])
        else:
            text.blit(surf, num, (x, y), 11, COLOURS["muted"])
            text.blit(surf, left, (cols[0], y), 12, guide_colour(i - n), bold=True)
        y += line
    if extra:
        text.blit(surf, "no guide input: it learned without one", (cols[0], y), 11, COLOURS["muted"])
    return rect, rows
