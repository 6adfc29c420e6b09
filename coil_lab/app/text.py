"""Cached text: rendering a string with a TrueType font costs far more than blitting it.

Every HUD label, legend entry and sample annotation goes through
:func:`render`; a string that has not changed since the last frame is a
dictionary look-up.
"""

from __future__ import annotations

import pygame

from coil_lab.app.theme import font

_CACHE: dict = {}
_MAX = 2048


def render(text: str, size: int = 14, colour=(235, 235, 240), bold: bool = False) -> pygame.Surface:
    """An anti-aliased surface with ``text`` (transparent background)."""
    key = (text, size, colour, bold)
    surf = _CACHE.get(key)
    if surf is None:
        if len(_CACHE) >= _MAX:
            _CACHE.clear()
        surf = _CACHE[key] = font(size, bold).render(text, True, colour)
    return surf


def blit(target: pygame.Surface, text: str, pos, size: int = 14, colour=(235, 235, 240), bold: bool = False,
         anchor: str = "topleft") -> pygame.Rect:
    """Draw ``text`` with its ``anchor`` (a pygame.Rect attribute name) at ``pos``; returns its rect."""
    surf = render(text, size, colour, bold)
    rect = surf.get_rect(**{anchor: (int(pos[0]), int(pos[1]))})
    target.blit(surf, rect)
    return rect


def line_height(size: int, bold: bool = False) -> int:
    return font(size, bold).get_linesize()


def blit_free(target: pygame.Surface, text: str, pos, taken: list, size: int = 14, colour=(235, 235, 240),
              bold: bool = False, anchor: str = "topleft") -> pygame.Rect | None:
    """Like :func:`blit`, but skipped when it would overlap a rect in ``taken`` (labels never pile up)."""
    surf = render(text, size, colour, bold)
    rect = surf.get_rect(**{anchor: (int(pos[0]), int(pos[1]))})
    if rect.collidelist(taken) >= 0:
        return None
    taken.append(rect)
    target.blit(surf, rect)
    return rect
