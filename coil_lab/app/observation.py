"""The observation panel: the numbers the network is given this step, as the paper lays them out.

Five (r, θ) samples per side, left first — 20 numbers — and, for a COIL
driver, one more per guide: its suggestion, normalised by the steering limit.
"""

from __future__ import annotations

import math

import pygame

from coil_lab.app import draw, text
from coil_lab.app.overlays import guide_colour
from coil_lab.app.theme import COLOURS

W = 300


def draw_observation(surf: pygame.Surface, pos, run) -> pygame.Rect:
    p = run.info["perception"]
    n = len(p.r) // 2
    layout = getattr(run.agent, "layout", None)
    guides = list(getattr(layout, "guides", ()) or ()) if not run.human_driving else []
    rows = n + 2 + len(guides)
    rect = pygame.Rect(pos[0], pos[1], W, 32 + rows * 16 + 4)
    draw.panel(surf, rect)
    x, y = rect.left + 12, rect.top + 7
    size = len(p.observation) + len(guides)
    text.blit(surf, f"Observation — {size} numbers", (x, y), 13, (255, 255, 255), bold=True)
    y += 22
    cols = (x + 26, x + 150)
    text.blit(surf, "left  r, θ", (cols[0], y), 11, COLOURS["left"], bold=True)
    text.blit(surf, "right  r, θ", (cols[1], y), 11, COLOURS["right"], bold=True)
    y += 16
    for i in range(n):
        text.blit(surf, f"{i + 1}", (x + 4, y), 11, COLOURS["muted"])
        for side, cx in ((0, cols[0]), (1, cols[1])):
            j = side * n + i
            text.blit(surf, f"{p.r[j]:4.1f} m  {math.degrees(p.theta[j]):+4.0f}°", (cx, y), 12, (230, 232, 238))
        y += 16
    for k, spec in enumerate(guides):
        rec = run.last
        deg = rec.guides[k][1] if rec is not None and len(rec.guides) > k else 0.0
        text.blit(surf, f"{21 + k}", (x, y), 11, COLOURS["muted"])
        text.blit(surf, f"guide {spec}: {deg:+.1f}°  (input {deg / run.config.sim.car.max_steer_deg:+.3f})",
                  (cols[0], y), 12, guide_colour(k), bold=True)
        y += 16
    if not guides and not run.human_driving and layout is not None:
        text.blit(surf, "no guide input: it learned without one", (cols[0], y), 11, COLOURS["muted"])
    return rect
