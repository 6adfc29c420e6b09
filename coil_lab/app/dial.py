"""The steering dial: the guide's suggestion (G) and the driver's steering (A, or Y for you) as two needles
with their values and their difference Δ = A − G."""

from __future__ import annotations

import math

import pygame

from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS, guide_colour

W = 170


def dial_width() -> int:
    return text.px(W)


def degrees(value: float) -> str:
    """A dial value: tenths of a degree, but whole degrees where the text is drawn smaller than 12 pixels,
    whose decimal point is a pixel or two and vanishes ("+25.2°" read as "+252°" at 800×500: issue 28)."""
    return f"{round(value):+d}°" if text.px(13) < 12 else f"{value:+5.1f}°"  # round: never "-0°"


def draw_dial(surf: pygame.Surface, rect: pygame.Rect, run, limit: float | None = None) -> dict:
    """Draw the dial in ``rect``; returns the values drawn (degrees).

    Rows from the top: the title; the arc with its L / R ends; a row per guide
    (G1, G2 ... on the left; the driver's A, or Y for you, on the right of the
    first); Δ against the first guide. The arc gets what the rows leave, so
    nothing overlaps at any UI scale or strip height.
    """
    if limit is None:
        limit = run.config.sim.car.max_steer_deg  # the steering limit of the run's car
    draw.panel(surf, rect)
    px = text.px
    rec = run.last
    guides = list(rec.guides if rec is not None else run.current_suggestions)[:3]
    human = rec is not None and rec.human is not None
    colour = COLOURS["human"] if human else run.colour
    value_h, small_h = text.line_height(13, True), text.line_height(11)
    rows_top = rect.bottom - px(5) - small_h - value_h * max(1, len(guides))
    arc_top = rect.top + px(6) + text.line_height(12, True)
    cy = rows_top - px(3) - small_h  # the L / R labels sit under the arc's ends, above the rows
    radius = max(px(8), min(rect.width * 0.40, cy - arc_top - px(2)))
    cx = rect.centerx
    pts = []
    for i in range(33):  # an arc from full right (-limit) to full left (+limit), straight ahead up
        a = math.radians(-limit + 2 * limit * i / 32)
        pts.append((cx - math.sin(a) * radius, cy - math.cos(a) * radius))
    draw.polyline(surf, (90, 98, 116), pts, width=3)
    for v in (-1.0, -0.5, 0.0, 0.5, 1.0):  # ticks at full lock, half and straight ahead
        a = math.radians(v * limit)
        p0 = (cx - math.sin(a) * (radius - px(6)), cy - math.cos(a) * (radius - px(6)))
        p1 = (cx - math.sin(a) * (radius + px(3)), cy - math.cos(a) * (radius + px(3)))
        draw.thick_line(surf, (130, 138, 156), p0, p1, 2)
    text.blit(surf, "L", (cx - radius, cy + px(1)), 11, COLOURS["muted"], anchor="midtop")
    text.blit(surf, "R", (cx + radius, cy + px(1)), 11, COLOURS["muted"], anchor="midtop")
    shown = {"guides": [], "driver": None, "labels": []}
    for i, (name, deg) in enumerate(guides):
        a = math.radians(max(-limit, min(limit, deg)))
        draw.arrow(surf, guide_colour(i), (cx, cy), -math.pi / 2 - a, radius * 0.95, width=2, head=px(9),
                   hollow=True)
        shown["guides"].append((name, float(deg)))
    if rec is not None:
        value = rec.driver
        a = math.radians(max(-limit, min(limit, value)))
        draw.arrow(surf, colour, (cx, cy), -math.pi / 2 - a, radius * 0.8, width=px(4), head=px(10))
        shown["driver"] = float(value)
    draw.disc(surf, (220, 224, 232), (cx, cy), px(4))
    y = rows_top
    many = len(guides) > 1
    labels = shown["labels"]
    for i, (_, deg) in enumerate(guides):
        labels.append(f"G{i + 1 if many else ''} {degrees(deg)}")
        text.blit(surf, labels[-1], (rect.left + px(8), y + i * value_h), 13, guide_colour(i), bold=True)
    me = "Y" if human else "A"
    if shown["driver"] is not None:
        labels.append(f"{me} {degrees(shown['driver'])}")
        text.blit(surf, labels[-1], (rect.right - px(8), y), 13, colour, bold=True, anchor="topright")
        if guides:
            d = shown["driver"] - guides[0][1]
            shown["delta"] = d
            labels.append(f"Δ = {me} − G{'1' if many else ''}  {degrees(d)}")
            text.blit(surf, labels[-1], (rect.centerx, y + value_h * max(1, len(guides))), 11, COLOURS["muted"],
                      anchor="midtop")
    text.blit(surf, "Steering", (rect.left + px(8), rect.top + px(4)), 12, COLOURS["muted"], bold=True)
    return shown
