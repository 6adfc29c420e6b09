"""The on-screen key and mouse reference (F1 or ?)."""

from __future__ import annotations

import pygame

from coil_lab.app import draw, text
from coil_lab.app.theme import COLOURS

KEYS = [
    ("Driving", [
        ("Left Right / A D", "steer — takes the wheel from the driver"),
        ("H", "take the wheel / hand it back"),
        ("gamepad stick", "steer (button A: take / hand back)"),
    ]),
    ("Simulation", [
        ("Space", "pause / resume"),
        ("N", "single step (pauses)"),
        ("R", "reset: car to the start, every cone back"),
        ("+ / −", "speed ×¼ … ×16 (physics step never changes)"),
    ]),
    ("What the agent sees", [
        ("1 … 6", "field of view, cones, splines, samples, centre path, needles"),
        ("7 8 9 0", "steering chart, HUD, legend, minimap"),
    ]),
    ("Camera", [
        ("C", "follow the car / free camera"),
        ("F", "fit the whole track"),
        ("drag / wheel", "pan / zoom (free camera)"),
        ("Tab", "next car (compare mode)"),
    ]),
    ("Window", [
        ("P", "save a screenshot (PNG)"),
        ("V / Shift+V", "start / stop recording a GIF / an MP4"),
        ("F2", "hide / show the sidebar"),
        ("F1 or ?", "this help"),
        ("Esc / Q", "close help / quit"),
    ]),
]


def draw_help(surf: pygame.Surface, area: pygame.Rect) -> pygame.Rect:
    rows = sum(len(items) + 1 for _, items in KEYS)
    w, h = 620, 64 + rows * 21
    rect = pygame.Rect(0, 0, w, h)
    rect.center = area.center
    shade = pygame.Surface(area.size, pygame.SRCALPHA)
    shade.fill((0, 0, 0, 120))
    surf.blit(shade, area.topleft)
    draw.panel(surf, rect, alpha=240)
    text.blit(surf, "COIL Lab — keys and mouse", (rect.left + 20, rect.top + 14), 20, (255, 255, 255), bold=True)
    text.blit(surf, "F1 / ? / Esc to close", (rect.right - 20, rect.top + 20), 12, COLOURS["muted"], anchor="topright")
    y = rect.top + 52
    for title, items in KEYS:
        text.blit(surf, title, (rect.left + 20, y), 13, COLOURS["agent"], bold=True)
        y += 21
        for key, what in items:
            text.blit(surf, key, (rect.left + 36, y), 13, (255, 255, 255), bold=True)
            text.blit(surf, what, (rect.left + 190, y), 13, (215, 218, 226))
            y += 21
    return rect
