"""Text for both programs: fonts, the UI scale, cached rendering, anchored and collision-free labels, wrapping.

Sizes are given in *logical* pixels (the size at UI scale 1); every function
here multiplies them by the current UI scale (:func:`set_scale`), so a panel
written once reads the same on a laptop and on a projector. :func:`px` does
the same for lengths (padding, row heights).

The font is pygame_gui's bundled Noto Sans (the widgets use it too), so on-
screen text and widgets match. Rendering a TrueType string is far slower than
blitting it, so :func:`render` caches by (text, size, colour, bold).
"""

from __future__ import annotations

import os
from functools import lru_cache

import pygame

MIN_SCALE, MAX_SCALE = 0.6, 4.0
_state = {"scale": 1.0}
_CACHE: dict = {}
_MAX = 4096


def set_scale(scale: float) -> float:
    """Set the UI scale (clipped to 0.6 … 4); returns the value set."""
    s = float(min(MAX_SCALE, max(MIN_SCALE, scale)))
    if s != _state["scale"]:
        _state["scale"] = s
        _CACHE.clear()
    return s


def get_scale() -> float:
    return _state["scale"]


def px(value: float) -> int:
    """A logical length in pixels at the current UI scale (at least 1)."""
    return max(1, int(round(value * _state["scale"])))


def font_path(bold: bool = False) -> str | None:
    """pygame_gui's bundled Noto Sans, or None for pygame's default font."""
    try:
        import pygame_gui  # noqa: PLC0415 - optional: may be missing; optional (the app extra): without it, pygame's default font

        folder = os.path.join(os.path.dirname(pygame_gui.__file__), "data")
    except ImportError:  # pragma: no cover
        return None
    path = os.path.join(folder, "NotoSans-Bold.ttf" if bold else "NotoSans-Regular.ttf")
    return path if os.path.exists(path) else None


@lru_cache(maxsize=64)
def _font(pixels: int, bold: bool) -> pygame.font.Font:
    if not pygame.font.get_init():
        pygame.font.init()
    return pygame.font.Font(font_path(bold), pixels)


def font(size: float, bold: bool = False) -> pygame.font.Font:
    """The font for logical ``size`` at the current UI scale."""
    return _font(px(size), bool(bold))


def render(text: str, size: float = 14, colour=(235, 235, 240), bold: bool = False) -> pygame.Surface:
    """An anti-aliased surface with ``text`` (transparent background)."""
    key = (text, size, colour, bold)
    surf = _CACHE.get(key)
    if surf is None:
        if len(_CACHE) >= _MAX:
            _CACHE.clear()
        surf = _CACHE[key] = font(size, bold).render(text, True, colour)
    return surf


def blit(target: pygame.Surface, text: str, pos, size: float = 14, colour=(235, 235, 240), bold: bool = False,
         anchor: str = "topleft") -> pygame.Rect:
    """Draw ``text`` with its ``anchor`` (a pygame.Rect attribute name) at ``pos``; returns its rect."""
    surf = render(text, size, colour, bold)
    rect = surf.get_rect(**{anchor: (int(pos[0]), int(pos[1]))})
    target.blit(surf, rect)
    return rect


def blit_free(target: pygame.Surface, text: str, pos, taken: list, size: float = 14, colour=(235, 235, 240),
              bold: bool = False, anchor: str = "topleft") -> pygame.Rect | None:
    """Like :func:`blit`, but skipped when it would overlap a rect in ``taken`` (labels never pile up)."""
    surf = render(text, size, colour, bold)
    rect = surf.get_rect(**{anchor: (int(pos[0]), int(pos[1]))})
    if rect.collidelist(taken) >= 0:
        return None
    taken.append(rect)
    target.blit(surf, rect)
    return rect


def place_label(target: pygame.Surface, text: str, candidates, taken: list, size: float = 13, colour=(235, 235, 240),
                bold: bool = True, backdrop=None) -> pygame.Rect | None:
    """Draw ``text`` at the first of ``candidates`` — ``(pos, anchor)`` pairs — that overlaps nothing in
    ``taken``; a small dark ``backdrop`` box behind it when given. None when every place is taken."""
    surf = render(text, size, colour, bold)
    bounds = target.get_rect()
    for pos, anchor in candidates:
        rect = surf.get_rect(**{anchor: (int(pos[0]), int(pos[1]))})
        box = rect.inflate(px(6), px(2))
        if box.collidelist(taken) >= 0 or not bounds.contains(box):
            continue
        if backdrop is not None:
            shade = pygame.Surface(box.size, pygame.SRCALPHA)
            shade.fill((*backdrop[:3], 190))
            target.blit(shade, box)
        target.blit(surf, rect)
        taken.append(box)
        return box
    return None


def line_height(size: float, bold: bool = False) -> int:
    return font(size, bold).get_linesize()


def width(text: str, size: float = 14, bold: bool = False) -> int:
    return font(size, bold).size(text)[0]


def wrap_text(message: str, font_obj, width_px: int) -> list[str]:
    """Split ``message`` into lines no wider than ``width_px`` in ``font_obj`` (a longer word gets a line)."""
    lines, line = [], ""
    for word in message.split():
        trial = f"{line} {word}".strip()
        if font_obj.size(trial)[0] <= width_px or not line:
            line = trial
        else:
            lines.append(line)
            line = word
    if line:
        lines.append(line)
    return lines


def wrap(message: str, width_px: int, size: float = 14, bold: bool = False) -> list[str]:
    """:func:`wrap_text` with the font of logical ``size`` at the current scale."""
    return wrap_text(message, font(size, bold), width_px)


def has_glyphs(text: str, size: float = 14, bold: bool = False) -> bool:
    """Whether the font draws every character of ``text`` (not the missing-glyph box)."""
    f = font(size, bold)
    missing = f.metrics("\U0010fffd")[0]
    box = None
    for ch, m in zip(text, f.metrics(text), strict=False):
        if ch.isspace() or m != missing:
            continue
        if box is None:  # same metrics as the box: compare the pictures
            box = pygame.image.tobytes(f.render("\U0010fffd", False, (255, 255, 255)), "RGBA")
        if pygame.image.tobytes(f.render(ch, False, (255, 255, 255)), "RGBA") == box:
            return False
    return True
