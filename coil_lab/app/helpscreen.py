"""The help (F1 or ?), two pages: the keys and mouse (from the app's keymap) and "What am I looking at".

The app pauses while the help is open. F1 goes to the next page and closes
after the last; Left / Right or Page Up / Down flip pages; Esc closes. Each
page is laid out in as many columns as the view needs (and a smaller font
when even four are not enough), at the UI scale.
"""

from __future__ import annotations

import pygame

from coil_lab.app.concepts import concept_sections
from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS

PAGES = ("keys and mouse", "What am I looking at")
FACTORS = (1.0, 0.85, 0.72, 0.6, 0.5, 0.42)  # of the UI scale, tried in turn until the page fits
_FACTORS: dict = {}
last_factor = 1.0  # the factor the last help page was drawn at
KEY_W = 150


def _blocks(page, keymap, run, col_w, size):
    """[(title, [(key, [lines])])] for a page, wrapped to ``col_w`` at font ``size``."""
    if page == 0:
        key_w = text.px(KEY_W)
        return [(section, [(k, text.wrap(what, col_w - key_w - text.px(8), size)) for k, what in items])
                for section, items in keymap.sections()]
    return [(title, [("", text.wrap(p, col_w, size)) for p in paras]) for title, paras in concept_sections(run)]


def _block_height(block, size) -> int:
    line = text.line_height(size) + text.px(1)
    _, rows = block
    return (text.line_height(size + 1, True) + text.px(4) + sum(max(1, len(lines)) * line for _, lines in rows)
            + text.px(4) * len(rows) + text.px(10))


def _columns(blocks, height, size):
    """Blocks into columns no taller than ``height`` (a block never splits)."""
    cols, col, used = [], [], 0
    for b in blocks:
        h = _block_height(b, size)
        if col and used + h > height:
            cols.append(col)
            col, used = [], 0
        col.append(b)
        used += h
    if col:
        cols.append(col)
    return cols


def _fit(page, keymap, run, width, height):
    """The font size, column width and columns that fit the card (the largest font that does), and whether
    they fit at all."""
    gap = text.px(24)
    for size in (13, 12, 11, 10):
        for n_cols in (1, 2, 3, 4, 5):
            col_w = (width - gap * (n_cols + 1)) // n_cols
            if col_w < text.px(KEY_W) + text.px(60):  # too narrow for a key and its words
                break
            cols = _columns(_blocks(page, keymap, run, col_w, size), height, size)
            if len(cols) <= n_cols and all(sum(_block_height(b, size) for b in c) <= height for c in cols):
                return size, col_w, cols, True
    return size, col_w, cols[:n_cols], False


def draw_help(surf: pygame.Surface, area: pygame.Rect, page: int, keymap, run) -> pygame.Rect:
    """Draw help page ``page`` (0 or 1) over ``area``; returns the card's rect.

    At a UI scale the view cannot hold (a big factor in a small window) the help is drawn at the largest
    smaller scale at which its page fits, rather than overlapping itself."""
    global last_factor
    scale = text.get_scale()
    key = (page, area.size, scale, id(run.config))
    try:
        if key not in _FACTORS:  # found once per page, window and scale (fitting wraps every paragraph)
            _FACTORS.clear()
            for factor in FACTORS:
                text.set_scale(scale * factor)
                if factor == FACTORS[-1] or _page_fits(page, keymap, run, area):
                    _FACTORS[key] = factor
                    break
        last_factor = _FACTORS[key]
        text.set_scale(scale * last_factor)
        return _draw_help(surf, area, page, keymap, run)
    finally:
        text.set_scale(scale)


def _page_fits(page, keymap, run, area) -> bool:
    margin = text.px(16)
    card = area.inflate(-2 * margin, -2 * margin)
    head = 2 * text.line_height(20, True) + text.px(24)
    return _fit(page, keymap, run, card.width, card.height - head - text.px(10))[3]


def _draw_help(surf: pygame.Surface, area: pygame.Rect, page: int, keymap, run) -> pygame.Rect:
    shade = pygame.Surface(area.size, pygame.SRCALPHA)
    shade.fill((0, 0, 0, 150))
    surf.blit(shade, area.topleft)
    margin = text.px(16)
    card = area.inflate(-2 * margin, -2 * margin)
    title = f"COIL Lab: {PAGES[page]}"
    hint = f"page {page + 1} of {len(PAGES)} · F1 next · Left / Right flip · Esc closes · paused"
    two_rows = text.width(title, 20, True) + text.width(hint, 12) + text.px(60) > card.width
    head = text.line_height(20, True) + text.px(24) + (text.line_height(12) + text.px(4) if two_rows else 0)
    size, col_w, cols, _ = _fit(page, keymap, run, card.width, card.height - head - text.px(10))
    used_h = max(sum(_block_height(b, size) for b in c) for c in cols)
    card.height = min(card.height, head + used_h + text.px(10))
    card.centery = area.centery
    draw.panel(surf, card, alpha=242)
    text.blit(surf, title, (card.left + text.px(20), card.top + text.px(14)), 20, COLOURS["title"], bold=True)
    if two_rows:  # a narrow card: the hint under the title, not over it
        text.blit(surf, hint, (card.left + text.px(20), card.top + text.px(18) + text.line_height(20, True)), 12,
                  COLOURS["muted"])
    else:
        text.blit(surf, hint, (card.right - text.px(20), card.top + text.px(20)), 12, COLOURS["muted"],
                  anchor="topright")
    x = card.left + text.px(24)
    for col in cols:
        _draw_column(surf, col, (x, card.top + head), page, size)
        x += col_w + text.px(24)
    return card


def _draw_column(surf, col, pos, page, size) -> None:
    x, y = pos
    line = text.line_height(size) + text.px(1)
    key_w = text.px(KEY_W) if page == 0 else 0
    for title, rows in col:
        text.blit(surf, title, (x, y), size + 1, COLOURS["agent"], bold=True)
        y += text.line_height(size + 1, True) + text.px(4)
        for key, lines in rows:
            if key:
                text.blit(surf, key, (x + text.px(8), y), size, COLOURS["title"], bold=True)
            for i, part in enumerate(lines or [""]):
                text.blit(surf, part, (x + key_w, y + i * line), size, (215, 218, 226))
            y += max(1, len(lines)) * line + text.px(4)
        y += text.px(10)
