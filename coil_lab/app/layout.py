"""Where the panels go, so the car is never hidden: columns left and right, a strip at the bottom, and
what folds when the view is small.

:func:`plan` takes the view's size and each panel's wanted size and returns
a :class:`Plan`: a rectangle per panel (or a small *chip* — its title and
key — for a folded one) and ``free``, the rectangle no panel covers. The
camera puts the car in the middle of ``free`` (its ``anchor``), so however
small the window, the car and the road ahead stay in view.

Folding, in order, until the free area is at least ``min_free`` wide and
tall: panels that do not fit their column's height fold; then the right
column's panels (in their priority order), then the left column's. A chip
clicked (or the panel's key pressed twice) pins it open again.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pygame

from coil_lab.ui import text


@dataclass
class Panel:
    """A panel to place: ``name``, wanted ``size``, the ``chip`` text when folded, fold ``priority``
    (lower folds first), and whether it may fold at all."""

    name: str
    size: tuple[int, int]
    chip: str
    priority: int = 5
    foldable: bool = True


@dataclass
class Plan:
    rects: dict = field(default_factory=dict)  # name -> Rect (full panels)
    chips: dict = field(default_factory=dict)  # name -> Rect (folded panels)
    free: pygame.Rect = field(default_factory=lambda: pygame.Rect(0, 0, 1, 1))
    bottom: pygame.Rect | None = None

    def taken(self) -> list[pygame.Rect]:
        return list(self.rects.values()) + list(self.chips.values()) + ([self.bottom] if self.bottom else [])


def chip_size(label: str) -> tuple[int, int]:
    return text.width(label, 12, True) + text.px(20), text.line_height(12, True) + text.px(8)


def _stack(panels, x_of, top, bottom, folded, pins) -> tuple[dict, dict, int]:
    """Stack ``panels`` from ``top`` down; returns (rects, chips, lowest y used)."""
    rects, chips = {}, {}
    gap = text.px(8)
    y = top
    for p in panels:
        fold = p.name in folded and p.name not in pins
        w, h = chip_size(p.chip) if fold else p.size
        if not fold and y + h > bottom and p.foldable and p.name not in pins:
            fold = True
            w, h = chip_size(p.chip)
        rect = pygame.Rect(x_of(w), y, w, h)
        (chips if fold else rects)[p.name] = rect
        y = rect.bottom + gap
    return rects, chips, y - gap


def _free(view, left_edge, right_edge, right_low, left_low, bottom_top) -> pygame.Rect:
    """The biggest of: between the columns; under the right column; under the left column."""
    m = text.px(12)
    options = [pygame.Rect(left_edge, 0, right_edge - left_edge, bottom_top),
               pygame.Rect(left_edge, right_low, view[0] - m - left_edge, bottom_top - right_low),
               pygame.Rect(m, left_low, right_edge - m, bottom_top - left_low)]
    options = [r for r in options if r.width > 0 and r.height > 0]
    return max(options, key=lambda r: min(r.width, 1.6 * r.height) * r.height) if options else pygame.Rect(0, 0, 1, 1)


def plan(view_size, left, right, bottom_h: int, min_free=(340, 260), pins=()) -> Plan:
    """Place ``left`` and ``right`` panel lists and a bottom strip of ``bottom_h`` (0: none) in the view."""
    w, h = view_size
    m, gap = text.px(12), text.px(8)
    bottom = pygame.Rect(m, h - m - bottom_h, w - 2 * m, bottom_h) if bottom_h else None
    bottom_top = (bottom.top - gap) if bottom else h - m
    want_w, want_h = (text.px(v) for v in min_free)
    order = sorted([p for p in right if p.foldable], key=lambda p: p.priority) + \
        sorted([p for p in left if p.foldable], key=lambda p: p.priority)
    folded: set = set()
    while True:
        lrects, lchips, left_low = _stack(left, lambda pw: m, m, bottom_top, folded, pins)
        rrects, rchips, right_low = _stack(right, lambda pw: w - m - pw, m, bottom_top, folded, pins)
        left_edge = max([r.right for r in list(lrects.values()) + list(lchips.values())] or [0]) + gap
        right_edge = min([r.left for r in list(rrects.values()) + list(rchips.values())] or [w]) - gap
        free = _free(view_size, left_edge, right_edge, right_low + gap, left_low + gap, bottom_top)
        todo = [p for p in order if p.name not in folded and p.name not in pins]
        if (free.width >= want_w and free.height >= want_h) or not todo:
            break
        folded.add(todo[0].name)
    return Plan({**lrects, **rrects}, {**lchips, **rchips}, free, bottom)
