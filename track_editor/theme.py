"""The editor's pygame_gui theme (dark, in the lab's palette)."""

THEME = {
    "defaults": {
        "colours": {
            "normal_bg": "#313844",
            "hovered_bg": "#3c4553",
            "disabled_bg": "#2a2f38",
            "selected_bg": "#2f6fd6",
            "active_bg": "#2f6fd6",
            "dark_bg": "#1f232b",
            "normal_text": "#e6e8ee",
            "hovered_text": "#ffffff",
            "selected_text": "#ffffff",
            "disabled_text": "#7a8190",
            "text_cursor": "#ffffff",
            "normal_border": "#46505f",
            "hovered_border": "#6a7689",
            "selected_border": "#6ea2f7",
            "active_border": "#6ea2f7",
            "filled_bar": "#4287f5",
            "unfilled_bar": "#2a2f38"
        },
        "misc": {
            "shape": "rounded_rectangle",
            "shape_corner_radius": "4",
            "border_width": "1",
            "shadow_width": "0"
        },
        "font": {
            "name": "noto_sans",
            "size": "13"
        }
    },
    "label": {
        "colours": {
            "normal_text": "#c9ceda"
        },
        "misc": {
            "text_horiz_alignment": "left"
        }
    },
    "#value": {
        "colours": {
            "normal_text": "#ffffff"
        },
        "misc": {
            "text_horiz_alignment": "right"
        }
    },
    "#primary": {
        "colours": {
            "normal_bg": "#2e8b57",
            "hovered_bg": "#37a366",
            "normal_border": "#4cc283"
        },
        "font": {
            "name": "noto_sans",
            "size": "14",
            "bold": "1"
        }
    },
    "horizontal_slider": {
        "colours": {
            "dark_bg": "#262b33"
        },
        "misc": {
            "enable_arrow_buttons": "0"
        }
    },
    "horizontal_slider.#sliding_button": {
        "colours": {
            "normal_bg": "#4287f5",
            "hovered_bg": "#6ea2f7",
            "active_bg": "#6ea2f7"
        },
        "misc": {
            "shape": "ellipse"
        }
    },
    "window": {
        "colours": {
            "dark_bg": "#262b33",
            "normal_border": "#5a6475"
        }
    }
}
