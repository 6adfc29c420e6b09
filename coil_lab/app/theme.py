"""The app's colours and fonts: the library palette plus what only the app draws.

Left/right boundaries keep the library's blue/amber pair (colour-blind safe:
they differ in lightness as well as hue). The guide's suggestion is green and
the agent's steering orange, as everywhere in the lab; because green and
orange are close for red-green colour blindness, they also differ in shape
(the guide's needle is hollow-tipped and dashed, the agent's solid) and
carry letters (G / A).
"""

from __future__ import annotations

import os
from functools import lru_cache

import pygame

from coil_lab.render.palette import PALETTE

COLOURS = dict(PALETTE)
COLOURS.update({
    "background": (26, 29, 36),
    "grass": (26, 29, 36),
    "asphalt": (47, 52, 62),
    "grid": (36, 40, 49),
    "centre_line": (88, 95, 110),
    "left_dim": (40, 70, 120),
    "right_dim": (120, 95, 35),
    "left_spline": (140, 185, 255),
    "right_spline": (255, 215, 120),
    "human": (190, 120, 255),  # the human at the wheel
    "panel": (16, 18, 23),
    "panel_border": (70, 78, 94),
    "muted": (150, 156, 170),
    "good": (90, 210, 130),
    "bad": (255, 90, 80),
    "warn": (255, 200, 80),
    "omega1": (110, 170, 255),
    "omega2": (255, 170, 70),
    "omega3": (200, 130, 255),
    "fov_fill": (120, 150, 200),
})

# Ghost cars in compare mode, in order; distinct in hue and lightness.
GHOST_COLOURS = [
    (255, 120, 40),  # orange (the agent colour)
    (60, 220, 120),  # green
    (90, 170, 255),  # sky blue
    (240, 90, 200),  # magenta
    (245, 235, 90),  # yellow
    (160, 120, 255),  # violet
]

# Extra guides' suggestions (after the first, which is the guide green).
GUIDE_COLOURS = [(60, 220, 120), (40, 200, 210), (190, 230, 70), (150, 240, 200)]

_FONT_DIR = None


def font_path(bold: bool = False) -> str | None:
    """pygame_gui's bundled Noto Sans (the widgets use it too), or None for pygame's default font."""
    global _FONT_DIR
    if _FONT_DIR is None:
        try:
            import pygame_gui

            _FONT_DIR = os.path.join(os.path.dirname(pygame_gui.__file__), "data")
        except ImportError:  # pragma: no cover
            _FONT_DIR = ""
    path = os.path.join(_FONT_DIR, "NotoSans-Bold.ttf" if bold else "NotoSans-Regular.ttf")
    return path if os.path.exists(path) else None


@lru_cache(maxsize=32)
def font(size: int, bold: bool = False) -> pygame.font.Font:
    if not pygame.font.get_init():
        pygame.font.init()
    return pygame.font.Font(font_path(bold), size)


def hex_colour(rgb) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb[:3])


def gui_theme() -> dict:
    """A pygame_gui theme matching the drawing: dark panels, the agent orange as the accent."""
    c = {
        "normal_bg": "#2a2f39", "hovered_bg": "#363d4a", "disabled_bg": "#20242b",
        "selected_bg": "#c2611f", "active_bg": "#c2611f", "dark_bg": "#15181e",
        "disabled_dark_bg": "#15181e",
        "normal_text": "#dfe2e8", "hovered_text": "#ffffff", "disabled_text": "#6c7280",
        "selected_text": "#ffffff", "active_text": "#ffffff",
        "normal_border": "#3f4757", "hovered_border": "#5b6679", "disabled_border": "#2c313a",
        "selected_border": "#ff8a3d", "active_border": "#ff8a3d",
        "text_cursor": "#ffffff", "link_text": "#7fb2ff", "link_hover": "#a9ccff", "link_selected": "#a9ccff",
    }
    return {
        "defaults": {"colours": c, "font": {"name": "noto_sans", "size": "14"}},
        "label": {"colours": {"dark_bg": "#00000000", "normal_text": "#dfe2e8"}},
        "@heading": {"font": {"name": "noto_sans", "size": "13", "bold": "1"},
                     "colours": {"normal_text": "#9aa3b5"}},
        "@title": {"font": {"name": "noto_sans", "size": "22", "bold": "1"},
                   "colours": {"normal_text": "#ffffff"}},
        "@note": {"font": {"name": "noto_sans", "size": "12"}, "colours": {"normal_text": "#ffc850"}},
        "panel": {"colours": {"dark_bg": "#111318", "normal_border": "#2c313a"}},
        "text_box": {"colours": {"dark_bg": "#15181e", "normal_border": "#2c313a"},
                     "font": {"name": "noto_sans", "size": "12"}},
        "button": {"misc": {"shape": "rounded_rectangle", "shape_corner_radius": "5", "border_width": "1",
                            "shadow_width": "0"}},
        "check_box": {"font": {"name": "noto_sans", "size": "13"}},
    }
