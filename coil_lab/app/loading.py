"""The loading screen: what the app is doing while it starts (the first start imports torch and loads the
models, which takes up to a minute on a busy laptop), so the window is never black and silent."""

from __future__ import annotations

import pygame

from coil_lab.app import startup
from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS


def show(screen: pygame.Surface, message: str, step: int = 0, steps: int = 0) -> None:
    """Draw the loading card with ``message`` (and ``step`` of ``steps`` when known) and show it now."""
    pygame.event.pump()  # the window manager sees a live window
    screen.fill(COLOURS["background"])
    w, h = screen.get_size()
    card = pygame.Rect(0, 0, min(w - text.px(40), text.px(560)), text.px(150))
    card.center = (w // 2, h // 2)
    draw.panel(screen, card, alpha=240)
    pad = text.px(22)
    text.blit(screen, "COIL Lab", (card.left + pad, card.top + pad), 22, COLOURS["title"], bold=True)
    y = card.top + pad + text.line_height(22, True) + text.px(8)
    for line in text.wrap(message, card.width - 2 * pad, 14)[:2]:
        text.blit(screen, line, (card.left + pad, y), 14, (215, 218, 226))
        y += text.line_height(14)
    if steps:
        bar = pygame.Rect(card.left + pad, card.bottom - pad - text.px(8), card.width - 2 * pad, text.px(8))
        pygame.draw.rect(screen, (50, 56, 68), bar, border_radius=text.px(4))
        done = bar.copy()
        done.width = max(text.px(8), bar.width * min(step, steps) // steps)
        pygame.draw.rect(screen, COLOURS["good"], done, border_radius=text.px(4))
    pygame.display.flip()
    startup.mark("first_frame")
