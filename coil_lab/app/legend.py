"""The legend: every symbol on screen with its meaning and the key that toggles it (dimmed when off)."""

from __future__ import annotations

import pygame

from coil_lab.app import draw, text
from coil_lab.app.overlays import guide_colour
from coil_lab.app.theme import COLOURS

ROW = 19
W = 232


def _entries(guide_names):
    e = [
        ("cone_l", "left boundary cones", None),
        ("cone_r", "right boundary cones", None),
        ("fov", "field of view", "fov"),
        ("detected", "detected cone", "cones"),
        ("undetected", "not detected", "cones"),
        ("spline", "spline boundary estimate", "splines"),
        ("sample", "sample point (r, θ)", "samples"),
        ("centre", "guide's centre path / target", "centre"),
    ]
    for i, name in enumerate(guide_names):
        e.append((f"guide{i}", f"guide suggestion ({name})", "needles"))
    e.append(("agent", "agent's steering", "needles"))
    e.append(("human", "your steering", "needles"))
    return e


class Legend:
    def __init__(self) -> None:
        self._key = None
        self._surf = None

    def size(self, guide_names) -> tuple[int, int]:
        return W, 30 + ROW * len(_entries(guide_names))

    def draw(self, surf, topleft, enabled: dict, guide_names, hotkeys: dict) -> pygame.Rect:
        key = (tuple(sorted(enabled.items())), tuple(guide_names))
        if key != self._key:
            self._surf = self._render(enabled, guide_names, hotkeys)
            self._key = key
        rect = self._surf.get_rect(topleft=topleft)
        surf.blit(self._surf, rect)
        return rect

    def _render(self, enabled, guide_names, hotkeys) -> pygame.Surface:
        entries = _entries(guide_names)
        w, h = W, 30 + ROW * len(entries)
        out = pygame.Surface((w, h), pygame.SRCALPHA)
        draw.panel(out, out.get_rect())
        text.blit(out, "Legend", (12, 6), 13, (255, 255, 255), bold=True)
        text.blit(out, "key", (w - 12, 8), 11, COLOURS["muted"], anchor="topright")
        y = 30
        for sym, label, layer in entries:
            on = layer is None or enabled.get(layer, True)
            colour = (230, 232, 238) if on else (95, 100, 112)
            self._symbol(out, sym, (24, y + 8), on)
            text.blit(out, label, (44, y), 12, colour)
            if layer is not None:
                text.blit(out, hotkeys.get(layer, ""), (w - 14, y), 12, COLOURS["muted"] if on else (95, 100, 112),
                          bold=True, anchor="topright")
            y += ROW
        return out

    @staticmethod
    def _symbol(surf, sym, c, on) -> None:
        x, y = c
        dim = (lambda col: col) if on else (lambda col: tuple(int(v * 0.4 + 30) for v in col))
        if sym in ("cone_l", "cone_r"):
            col = COLOURS["left" if sym == "cone_l" else "right"]
            draw.disc(surf, dim(col), (x, y), 5)
            draw.disc(surf, dim((255, 255, 255)), (x, y), 2)
        elif sym == "fov":
            pts = [(x - 10, y + 5), (x + 10, y - 6), (x + 10, y + 10)]
            pygame.draw.polygon(surf, dim((60, 75, 100)), pts)
            pygame.draw.aalines(surf, dim(COLOURS["fov"]), True, pts)
        elif sym == "detected":
            draw.disc(surf, dim(COLOURS["left"]), (x - 5, y), 4)
            draw.ring(surf, dim((255, 255, 255)), (x - 5, y), 6.5, 2)
            draw.disc(surf, dim(COLOURS["right"]), (x + 7, y), 4)
            draw.ring(surf, dim((255, 255, 255)), (x + 7, y), 6.5, 2)
        elif sym == "undetected":
            draw.disc(surf, dim(COLOURS["left_dim"]), (x - 5, y), 4)
            draw.disc(surf, dim(COLOURS["right_dim"]), (x + 7, y), 4)
        elif sym == "spline":
            for i in range(5):
                draw.disc(surf, dim(COLOURS["left_spline"]), (x - 12 + i * 6, y - 3), 1.6)
                draw.disc(surf, dim(COLOURS["right_spline"]), (x - 12 + i * 6, y + 4), 1.6)
        elif sym == "sample":
            draw.disc(surf, dim(COLOURS["sample"]), (x, y), 5, outline=dim((255, 255, 255)))
        elif sym == "centre":
            draw.dashed_polyline(surf, dim(guide_colour(0)), [(x - 14, y), (x + 4, y)], dash=5, gap=3, width=2)
            draw.ring(surf, dim(guide_colour(0)), (x + 9, y), 4, 2)
        elif sym.startswith("guide"):
            col = dim(guide_colour(int(sym[5:])))
            draw.dashed_polyline(surf, col, [(x - 14, y), (x + 2, y)], dash=5, gap=3, width=3)
            draw.arrow(surf, col, (x + 2, y), 0.0, 10, width=2, head=9, hollow=True)
        elif sym in ("agent", "human"):
            draw.arrow(surf, dim(COLOURS[sym]), (x - 14, y), 0.0, 26, width=4, head=10)
