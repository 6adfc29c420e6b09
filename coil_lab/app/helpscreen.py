"""The help (F1 or ?), two pages: the keys and mouse (from the app's keymap) and "What am I looking at".

The app pauses while the help is open. F1 goes to the next page and closes
after the last; Left / Right or Page Up / Down flip pages; Esc closes. Each
page is laid out in as many columns as the view needs, at the UI scale.
"""

from __future__ import annotations

import pygame

from coil_lab.app.concepts import concept_sections
from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS

PAGES = ("Keys and mouse", "What am I looking at")


def _key_blocks(keymap, col_w):
    blocks = []
    key_w = text.px(150)
    for section, items in keymap.sections():
        rows = [(k, text.wrap(what, col_w - key_w - text.px(8), 13)) for k, what in items]
        blocks.append((section, rows))
    return blocks


def _block_height(block) -> int:
    line = text.line_height(13) + text.px(2)
    title, rows = block
    return text.line_height(14, True) + text.px(6) + sum(max(1, len(lines)) * line for _, lines in rows) + text.px(12)


def _concept_blocks(run, col_w):
    return [(title, [("", text.wrap(p, col_w, 13)) for p in paras]) for title, paras in concept_sections(run)]


def _columns(blocks, height):
    """Blocks into columns no taller than ``height``."""
    cols, col, used = [], [], 0
    for b in blocks:
        h = _block_height(b)
        if col and used + h > height:
            cols.append(col)
            col, used = [], 0
        col.append(b)
        used += h
    if col:
        cols.append(col)
    return cols


def draw_help(surf: pygame.Surface, area: pygame.Rect, page: int, keymap, run) -> pygame.Rect:
    """Draw help page ``page`` (0 or 1) over ``area``; returns the card's rect."""
    shade = pygame.Surface(area.size, pygame.SRCALPHA)
    shade.fill((0, 0, 0, 150))
    surf.blit(shade, area.topleft)
    margin = text.px(20)
    card = area.inflate(-2 * margin, -2 * margin)
    head = text.line_height(20, True) + text.px(24)
    body_h = card.height - head - text.px(12)
    for n_cols in (1, 2, 3, 4):
        col_w = (card.width - text.px(24) * (n_cols + 1)) // n_cols
        blocks = _key_blocks(keymap, col_w) if page == 0 else _concept_blocks(run, col_w)
        cols = _columns(blocks, body_h)
        if len(cols) <= n_cols:
            break
    used_h = max(sum(_block_height(b) for b in c) for c in cols)
    card.height = min(card.height, head + used_h + text.px(12))
    card.centery = area.centery
    draw.panel(surf, card, alpha=242)
    text.blit(surf, f"COIL Lab: {PAGES[page].lower()}", (card.left + text.px(20), card.top + text.px(14)), 20,
              COLOURS["title"], bold=True)
    text.blit(surf, f"page {page + 1} of {len(PAGES)}   F1 next   Left / Right flip   Esc closes   (paused)",
              (card.right - text.px(20), card.top + text.px(20)), 12, COLOURS["muted"], anchor="topright")
    x = card.left + text.px(24)
    for col in cols:
        _draw_column(surf, col, (x, card.top + head), col_w, page)
        x += col_w + text.px(24)
    return card


def _draw_column(surf, col, pos, col_w, page) -> None:
    x, y = pos
    line = text.line_height(13) + text.px(2)
    key_w = text.px(150) if page == 0 else 0
    for title, rows in col:
        text.blit(surf, title, (x, y), 14, COLOURS["agent"], bold=True)
        y += text.line_height(14, True) + text.px(6)
        for key, lines in rows:
            if key:
                text.blit(surf, key, (x + text.px(8), y), 13, COLOURS["title"], bold=True)
            for i, part in enumerate(lines or [""]):
                text.blit(surf, part, (x + key_w, y + i * line), 13, (215, 218, 226))
            y += max(1, len(lines)) * line
        y += text.px(12)
