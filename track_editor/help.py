"""The help screen (F1): every key and mouse action, straight from the keymap, in three columns."""

from __future__ import annotations

import pygame

from coil_lab.ui import text
from coil_lab.ui.palette import COLOURS

HEADING = (120, 160, 230)
FOOT = ("Cones follow the centre line: moving a control point or a slider rebuilds them. Validation is live: each "
        "problem is ringed in red on the canvas (a warning, which blocks nothing, in amber), in plain words beside it; "
        "click it for the details.")


def draw_help(scr: pygame.Surface, keymap) -> list[tuple[str, str, str]]:
    """Draw the help over the whole window; returns the rows drawn as (section, keys, help)."""
    w, h = scr.get_size()
    shade = pygame.Surface((w, h), pygame.SRCALPHA)
    shade.fill((10, 12, 16, 238))
    scr.blit(shade, (0, 0))
    x0 = text.px(40)
    text.blit(scr, "Track editor — keys and mouse", (x0, text.px(24)), 20, COLOURS["title"], bold=True)
    text.blit(scr, "F1, H or Esc closes this help", (x0, text.px(54)), 14, COLOURS["muted"])
    sections = keymap.sections()
    col_w = (w - 2 * x0) // 3
    key_w = min(text.px(170), col_w // 2)
    line = text.line_height(14)
    top = text.px(90)

    def height(rows) -> int:
        return text.line_height(15, True) + text.px(14) + sum(
            line * max(1, len(text.wrap(what, col_w - key_w - text.px(16), 14))) + text.px(3) for _, what in rows)

    # Balance the columns by drawn height, keeping the sections in order.
    target = sum(height(rows) for _, rows in sections) / 3
    columns: list[list] = [[]]
    filled = 0
    for section in sections:
        h_section = height(section[1])
        if columns[-1] and filled + h_section / 2 > target and len(columns) < 3:
            columns.append([])
            filled = 0
        columns[-1].append(section)
        filled += h_section
    drawn = []
    for c, groups in enumerate(columns):
        x, y = x0 + c * col_w, top
        for title, rows in groups:
            text.blit(scr, title, (x, y), 15, HEADING, bold=True)
            y += text.line_height(15, True) + text.px(2)
            for keys, what in rows:
                text.blit(scr, keys, (x, y), 14, COLOURS["right"], bold=True)
                lines = text.wrap(what, col_w - key_w - text.px(16), 14)
                for j, part in enumerate(lines):
                    text.blit(scr, part, (x + key_w, y + j * line), 14, COLOURS["text"])
                y += line * max(1, len(lines)) + text.px(3)
                drawn.append((title, keys, what))
            y += text.px(12)
    for j, part in enumerate(text.wrap(FOOT, w - 2 * x0, 14)):
        text.blit(scr, part, (x0, h - text.px(60) + j * line), 14, COLOURS["muted"])
    return drawn


__all__ = ["draw_help"]
