"""Colours shared by every drawing of the lab.

Left and right boundaries are blue and amber: distinguishable with the common
forms of colour blindness (they differ in lightness as well as hue), and the
same pair Formula Student uses for its cones.
"""

PALETTE = {
    "background": (34, 38, 46),
    "grid": (44, 49, 58),
    "centre_line": (70, 76, 88),
    "left": (66, 135, 245),  # blue
    "right": (250, 190, 40),  # amber
    "detected": (240, 240, 240),
    "spline": (200, 200, 210),
    "sample": (255, 95, 160),
    "fov": (90, 110, 140),
    "car": (230, 80, 60),
    "crash": (255, 40, 40),
    "guide": (60, 220, 120),  # the guide's suggestion
    "agent": (255, 120, 40),  # the agent's actual steering
    "text": (235, 235, 240),
    "start": (245, 245, 245),
}
