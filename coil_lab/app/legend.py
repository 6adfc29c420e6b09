"""The legend: every symbol on screen with its meaning and the key that toggles it (dimmed when off), and
the drivers on the track — one name and one colour each, green for the guides only."""

from __future__ import annotations

import pygame

from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS, guide_colour

W = 264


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
        e.append((f"guide{i}", f"G{'' if len(guide_names) == 1 else i + 1}: guide {name}'s suggestion", "needles"))
    e.append(("agent", "A: the driver's steering", "needles"))
    e.append(("human", "Y: your steering", "needles"))
    return e


def legend_width() -> int:
    return text.px(W)


class Legend:
    def __init__(self) -> None:
        self._key = None
        self._surf = None

    def size(self, guide_names, drivers=()) -> tuple[int, int]:
        row = text.px(19)
        n = len(_entries(guide_names)) + (len(drivers) + 1 if drivers else 0)
        return legend_width(), text.px(30) + row * n + (text.px(8) if drivers else 0)

    def draw(self, surf, topleft, enabled: dict, guide_names, hotkeys: dict, drivers=()) -> pygame.Rect:
        """``drivers``: (name, colour, blurb) of each car on the track."""
        key = (tuple(sorted(enabled.items())), tuple(guide_names), tuple(drivers), text.get_scale())
        if key != self._key:
            self._surf = draw.fast(self._render(enabled, guide_names, hotkeys, drivers))
            self._key = key
        rect = self._surf.get_rect(topleft=topleft)
        surf.blit(self._surf, rect)
        return rect

    def _render(self, enabled, guide_names, hotkeys, drivers) -> pygame.Surface:
        entries = _entries(guide_names)
        w, h = self.size(guide_names, drivers)
        row = text.px(19)
        out = pygame.Surface((w, h), pygame.SRCALPHA)
        draw.panel(out, out.get_rect())
        text.blit(out, "Legend", (text.px(12), text.px(6)), 13, COLOURS["title"], bold=True)
        text.blit(out, "key", (w - text.px(12), text.px(8)), 11, COLOURS["muted"], anchor="topright")
        y = text.px(30)
        for sym, label, layer in entries:
            on = layer is None or enabled.get(layer, True)
            colour = COLOURS["text"] if on else COLOURS["text_dim"]
            self._symbol(out, sym, (text.px(24), y + text.px(8)), on)
            text.blit(out, label, (text.px(44), y), 12, colour)
            if layer is not None:
                text.blit(out, hotkeys.get(layer, ""), (w - text.px(14), y), 12,
                          COLOURS["muted"] if on else COLOURS["text_dim"], bold=True, anchor="topright")
            y += row
        if drivers:
            y += text.px(8)
            text.blit(out, "Drivers (green = a guide, only)", (text.px(12), y), 12, COLOURS["title"], bold=True)
            y += row
            for name, colour, blurb in drivers:
                pygame.draw.rect(out, colour, (text.px(14), y + text.px(4), text.px(20), text.px(10)),
                                 border_radius=3)
                label = f"{name}: {blurb}" if blurb else name
                while len(label) > 8 and text.width(label, 12) > w - text.px(52):
                    label = label.rstrip("…")[:-1] + "…"
                text.blit(out, label, (text.px(44), y), 12, COLOURS["text"])
                y += row
        return out

    @staticmethod
    def _symbol(surf, sym, c, on) -> None:
        x, y = c
        s = text.px

        def dim(col):
            return col if on else tuple(int(v * 0.4 + 30) for v in col)

        if sym in ("cone_l", "cone_r"):
            draw.disc(surf, dim(COLOURS["left" if sym == "cone_l" else "right"]), (x, y), s(5))
            draw.disc(surf, dim((255, 255, 255)), (x, y), s(2))
        elif sym == "fov":
            pts = [(x - s(10), y + s(5)), (x + s(10), y - s(6)), (x + s(10), y + s(10))]
            pygame.draw.polygon(surf, dim((60, 75, 100)), pts)
            pygame.draw.aalines(surf, dim(COLOURS["fov"]), True, pts)
        elif sym == "detected":
            for dx, side in ((-5, "left"), (7, "right")):
                draw.disc(surf, dim(COLOURS[side]), (x + s(dx), y), s(4))
                draw.ring(surf, dim((255, 255, 255)), (x + s(dx), y), s(6.5), 2)
        elif sym == "undetected":
            draw.disc(surf, dim(COLOURS["left_dim"]), (x - s(5), y), s(4))
            draw.disc(surf, dim(COLOURS["right_dim"]), (x + s(7), y), s(4))
        elif sym == "spline":
            for i in range(5):
                draw.disc(surf, dim(COLOURS["left_spline"]), (x - s(12) + i * s(6), y - s(3)), 1.6)
                draw.disc(surf, dim(COLOURS["right_spline"]), (x - s(12) + i * s(6), y + s(4)), 1.6)
        elif sym == "sample":
            draw.disc(surf, dim(COLOURS["sample"]), (x, y), s(5), outline=dim((255, 255, 255)))
        elif sym == "centre":
            draw.dashed_polyline(surf, dim(guide_colour(0)), [(x - s(14), y), (x + s(4), y)], dash=5, gap=3, width=2)
            draw.ring(surf, dim(guide_colour(0)), (x + s(9), y), s(4), 2)
        elif sym.startswith("guide"):
            col = dim(guide_colour(int(sym[5:])))
            draw.dashed_polyline(surf, col, [(x - s(14), y), (x + s(2), y)], dash=5, gap=3, width=3)
            draw.arrow(surf, col, (x + s(2), y), 0.0, s(10), width=2, head=s(9), hollow=True)
        elif sym in ("agent", "human"):
            draw.arrow(surf, dim(COLOURS[sym]), (x - s(14), y), 0.0, s(26), width=s(4), head=s(10))
