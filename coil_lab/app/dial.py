"""The steering dial: the guide's suggestion and the driver's steering as two needles with their values."""

from __future__ import annotations

import math

import pygame

from coil_lab.app import draw, text
from coil_lab.app.overlays import guide_colour
from coil_lab.app.theme import COLOURS


def draw_dial(surf: pygame.Surface, rect: pygame.Rect, run, limit: float = 80.0) -> dict:
    """Draw the dial in ``rect``; returns the values drawn (degrees)."""
    draw.panel(surf, rect)
    rec = run.last
    cx, cy = rect.centerx, rect.top + rect.height * 0.62
    radius = min(rect.width * 0.40, rect.height * 0.48)
    # the scale: an arc from full right (-80°) to full left (+80°), straight ahead up
    steps = 33
    pts = []
    for i in range(steps):
        a = math.radians(-limit + 2 * limit * i / (steps - 1))
        pts.append((cx - math.sin(a) * radius, cy - math.cos(a) * radius))
    draw.polyline(surf, (90, 98, 116), pts, width=3)
    for v in (-80, -40, 0, 40, 80):
        a = math.radians(v)
        p0 = (cx - math.sin(a) * (radius - 6), cy - math.cos(a) * (radius - 6))
        p1 = (cx - math.sin(a) * (radius + 3), cy - math.cos(a) * (radius + 3))
        draw.thick_line(surf, (130, 138, 156), p0, p1, 2)
    text.blit(surf, "L", (cx - radius - 4, cy + 2), 11, COLOURS["muted"], anchor="topright")
    text.blit(surf, "R", (cx + radius + 4, cy + 2), 11, COLOURS["muted"], anchor="topleft")
    guides = rec.guides if rec is not None else run.suggestions
    shown = {"guides": [], "driver": None}
    for i, (name, deg) in enumerate(guides):
        a = math.radians(max(-limit, min(limit, deg)))
        draw.arrow(surf, guide_colour(i), (cx, cy), -math.pi / 2 - a, radius * 0.95, width=2, head=9, hollow=True)
        shown["guides"].append((name, float(deg)))
    if rec is not None:
        human = rec.human is not None
        value = rec.human if human else rec.agent
        colour = COLOURS["human"] if human else COLOURS["agent"]
        a = math.radians(max(-limit, min(limit, value)))
        draw.arrow(surf, colour, (cx, cy), -math.pi / 2 - a, radius * 0.8, width=4, head=10)
        shown["driver"] = float(value)
    draw.disc(surf, (220, 224, 232), (cx, cy), 4)
    # values
    y = rect.bottom - 30
    if guides:
        text.blit(surf, f"G {guides[0][1]:+5.1f}°", (rect.left + 10, y), 13, guide_colour(0), bold=True)
    if shown["driver"] is not None:
        letter = "Y" if rec.human is not None else "A"
        colour = COLOURS["human"] if rec.human is not None else COLOURS["agent"]
        text.blit(surf, f"{letter} {shown['driver']:+5.1f}°", (rect.right - 10, y), 13, colour, bold=True,
                  anchor="topright")
        if guides:
            d = shown["driver"] - guides[0][1]
            text.blit(surf, f"Δ {d:+.1f}°", (rect.centerx, y + 14), 11, COLOURS["muted"], anchor="midtop")
    text.blit(surf, "Steering", (rect.left + 10, rect.top + 5), 12, COLOURS["muted"], bold=True)
    return shown
