"""The one palette of COIL Lab's two programs (the app and the track editor) and of ``rgb_array`` frames.

Pure data (no pygame). Rules the colours keep:

* Left and right boundaries are blue and amber, the pair Formula Student uses;
  they differ in lightness as well as hue, so they survive colour blindness.
* **Green is the guide's and nobody else's.** Every guide (its needle, its
  centre path, a guide driving a ghost car) is a shade of green; no other
  driver is ever drawn green.
* One colour per driver everywhere — car, needle, chart line, leaderboard
  dot: :data:`DRIVER_COLOURS` by driver kind, then :data:`EXTRA_DRIVER_COLOURS`
  for more drivers of a kind (see :func:`driver_colour`).
* Colours that are close for red-green colour blindness (guide green, agent
  orange) also differ in shape and carry letters (G / A).
"""

from __future__ import annotations

COLOURS = {
    # the world
    "background": (26, 29, 36),
    "grass": (26, 29, 36),
    "asphalt": (47, 52, 62),
    "grid": (36, 40, 49),
    "centre_line": (88, 95, 110),
    "start": (235, 235, 235),
    "left": (66, 135, 245),  # blue
    "right": (250, 190, 40),  # amber
    "left_dim": (40, 70, 120),
    "right_dim": (120, 95, 35),
    "left_spline": (140, 185, 255),
    "right_spline": (255, 215, 120),
    "detected": (240, 240, 240),
    "spline": (200, 200, 210),
    "sample": (255, 95, 160),
    "fov": (90, 110, 140),
    "fov_fill": (120, 150, 200),
    "car": (230, 80, 60),
    "crash": (255, 40, 40),
    "tyre": (14, 14, 18),
    "glass": (28, 32, 42),
    # who steers
    "guide": (60, 220, 120),  # the guide's suggestion: green, only for guides
    "agent": (255, 120, 40),  # the agent's steering (COIL)
    "human": (190, 120, 255),  # you at the wheel
    # panels and text
    "text": (235, 235, 240),
    "text_dim": (95, 100, 112),
    "title": (255, 255, 255),
    "panel": (16, 18, 23),
    "panel_border": (70, 78, 94),
    "panel_highlight": (45, 50, 62),
    "muted": (150, 156, 170),
    "good": (90, 210, 130),
    "bad": (255, 90, 80),
    "warn": (255, 200, 80),
    "omega1": (110, 170, 255),
    "omega2": (255, 170, 70),
    "omega3": (200, 130, 255),
}

# The guides' greens, in order (the first is the guide green). Used by index for a car's
# suggestions (G1, G2 ...) and by name for a guide driving a car of its own.
GUIDE_COLOURS = [(60, 220, 120), (175, 235, 40), (120, 250, 220), (20, 160, 70)]  # green, lime, mint, deep: apart
GUIDE_COLOUR_BY_NAME = {"centre": GUIDE_COLOURS[0], "racing": GUIDE_COLOURS[1], "straights": GUIDE_COLOURS[2],
                        "noisy": GUIDE_COLOURS[3], "random": (120, 170, 90)}

# One colour per kind of driver (never green: that is the guides').
DRIVER_COLOURS = {
    "coil": (255, 120, 40),  # orange, the agent colour
    "rl": (90, 170, 255),  # sky blue
    "oil": (240, 90, 200),  # magenta
    "human": (190, 120, 255),  # violet
}
# For a second driver of a kind, or a model of unknown kind (never green).
EXTRA_DRIVER_COLOURS = [(245, 235, 90), (255, 120, 120), (230, 230, 240), (255, 170, 200), (150, 200, 255)]


def guide_colour(index: int) -> tuple:
    """The colour of a car's ``index``-th guide suggestion (G1 green, G2 lime, G3 mint, G4 deep green)."""
    return GUIDE_COLOURS[index % len(GUIDE_COLOURS)]


def driver_colour(kind: str, guide: str | None = None, taken=()) -> tuple:
    """The colour of a driver of ``kind`` (``coil``, ``rl``, ``oil``, ``human``, ``guide``, ``model``).

    A guide gets its green (``guide`` names it: ``centre``, ``racing`` ...).
    Colours in ``taken`` (already given to other cars) are skipped for
    non-guide drivers, so two COIL models in one race differ.
    """
    if kind == "guide":
        base = (guide or "centre").split(":")[0]
        return GUIDE_COLOUR_BY_NAME.get(base, GUIDE_COLOURS[0])
    first = DRIVER_COLOURS.get(kind)
    if first is not None and first not in taken:
        return first
    for colour in EXTRA_DRIVER_COLOURS:
        if colour not in taken:
            return colour
    return first or EXTRA_DRIVER_COLOURS[0]


def dimmed(colour, amount: float = 0.6) -> tuple:
    """``colour`` mixed towards the background (``amount`` 1 = all background)."""
    bg = COLOURS["background"]
    return tuple(int(c * (1 - amount) + b * amount) for c, b in zip(colour[:3], bg, strict=False))


def hex_colour(rgb) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb[:3])

