"""The pygame_gui theme of both programs, in the palette and at the UI scale.

``gui_theme(scale, accent)`` returns a theme dictionary for
``pygame_gui.UIManager(size, theme)``: dark panels, Noto Sans at the scaled
sizes, rounded buttons, and check boxes whose tick is a glyph the font has.
"""

from __future__ import annotations

from coil_lab.ui.palette import COLOURS, hex_colour

# The tick of a checked box. Noto Sans has no "✓" (it draws a missing-glyph box), so the check box's own
# font is Fira Code, which has one (the box's label is a separate label in Noto Sans).
CHECK_SYMBOL = "✓"


def _size(points: float, scale: float) -> str:
    return str(max(8, int(round(points * scale))))


def gui_theme(scale: float = 1.0, accent=COLOURS["agent"]) -> dict:
    """A pygame_gui theme dict; ``accent`` colours selected buttons (the app: orange; the editor: its blue)."""
    acc = hex_colour(accent)
    dark_acc = hex_colour(tuple(int(v * 0.76) for v in accent))
    c = {
        "normal_bg": "#2a2f39", "hovered_bg": "#363d4a", "disabled_bg": "#20242b",
        "selected_bg": dark_acc, "active_bg": dark_acc, "dark_bg": "#15181e",
        "disabled_dark_bg": "#15181e",
        "normal_text": "#dfe2e8", "hovered_text": "#ffffff", "disabled_text": "#6c7280",
        "selected_text": "#ffffff", "active_text": "#ffffff",
        "normal_border": "#3f4757", "hovered_border": "#5b6679", "disabled_border": "#2c313a",
        "selected_border": acc, "active_border": acc,
        "text_cursor": "#ffffff", "link_text": "#7fb2ff", "link_hover": "#a9ccff", "link_selected": "#a9ccff",
        "filled_bar": acc, "unfilled_bar": "#2a2f38",
    }

    def font(points, bold=False):
        out = {"name": "noto_sans", "size": _size(points, scale)}
        if bold:
            out["bold"] = "1"
        return out

    body = font(14)
    return {
        # pygame_gui does not apply the "defaults" font to the elements below: each gets its own
        "defaults": {"colours": c, "font": body},
        "button": {"font": body, "misc": {"shape": "rounded_rectangle",
                                          "shape_corner_radius": str(max(3, round(5 * scale))),
                                          "border_width": "1", "shadow_width": "0"}},
        "drop_down_menu": {"font": body},
        "selection_list": {"font": body},
        "label": {"font": body, "colours": {"dark_bg": "#00000000", "normal_text": "#dfe2e8"}},
        "text_entry_line": {"font": body},
        "window": {"font": body},
        "tool_tip": {"font": font(13)},
        "text_box": {"colours": {"dark_bg": "#15181e", "normal_border": "#2c313a"}, "font": font(12)},
        "@heading": {"font": font(13, True), "colours": {"normal_text": "#9aa3b5"}},
        "@title": {"font": font(22, True), "colours": {"normal_text": "#ffffff"}},
        "@note": {"font": font(12), "colours": {"normal_text": hex_colour(COLOURS["warn"])}},
        "panel": {"colours": {"dark_bg": "#111318", "normal_border": "#2c313a"}},
        # the tick: Noto Sans has no "✓", Fira Code (bundled with pygame_gui) has
        "check_box": {"font": {"name": "fira_code_symbols", "size": _size(14, scale)}, "misc": {"check_symbol": CHECK_SYMBOL}},
    }
