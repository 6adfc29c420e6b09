"""Validation problems in plain words, and their callouts on the canvas.

Each :class:`~coil_lab.tracks.validate.Problem` the validator returns gets a
ring where it is and, for the first few, a callout box beside it: a short
title and one plain sentence saying what to do. An error (the track cannot be
test-driven) is red; a warning of a valid track (drivable, but worth fixing:
a thin view, a centre line tighter than the car) is amber, and says it is only
a warning. Clicking a callout (or the problem in the side panel) opens its
technical detail: the validator's own message, with the cone numbers and
distances. Callouts are laid out so that every box lies inside the canvas and
no two overlap; a problem outside the view gets an arrow at the canvas edge
pointing at it.
"""

from __future__ import annotations

import math
import re

import pygame

from coil_lab.ui import text
from coil_lab.ui.palette import COLOURS
from coil_lab.ui.text import wrap_text

RED = (255, 70, 70)
AMBER = COLOURS["warn"]  # a warning: drivable, worth fixing
BOX_W = 270  # widest callout, pixels (at UI scale 1)
MAX_CALLOUTS = 4
MARGIN = 8  # kept clear inside the canvas edge
TOP_CLEAR = 30  # the tool hint's line at the top of the canvas
RING = 18  # a problem's ring reaches this far from its spot, pixels (a radius of 13, pulsing to 17)


# severity -> (ring, border and title colour; box fill; detail text colour; the last line of a closed callout)
STYLES = {
    "error": (RED, (25, 18, 20, 228), (190, 170, 170), "click for details"),
    "warning": (AMBER, (26, 23, 16, 228), (195, 185, 160), "only a warning: it still drives · click for details"),
}


def style(problem) -> tuple:
    """How ``problem`` is drawn: :data:`STYLES` by its severity (an error's style for anything else)."""
    return STYLES.get(getattr(problem, "severity", "error"), STYLES["error"])


def colour(problem) -> tuple:
    """The colour of ``problem``'s ring, callout border and title: red for an error, amber for a warning."""
    return style(problem)[0]


def _side(problem) -> str:
    """The side a problem is about: from its location ("left cone 3"), else from its message."""
    for words in (problem.location.split(), problem.message.split()):
        for w in words:
            if w in ("left", "right"):
                return w
    return "one"


def plain(problem) -> tuple[str, str]:
    """(title, sentence) for a problem, in words a student understands; unknown codes use the message."""
    side = _side(problem)
    colour = {"left": "blue", "right": "amber"}.get(side, "")
    edge = f"{side} ({colour})" if colour else side
    if problem.code == "centre_line" and "control point" in problem.message:
        return "Centre line not closed yet", "Click at least 3 points to make a loop."
    texts = {
        "too_few_cones": ("Not enough cones", f"The {edge} side needs more cones: add some, or draw a centre line."),
        "loop_too_small": ("Loop too small", _loop_sentence(problem)),
        "not_closed": ("Gap in the edge", f"The {edge} edge does not join up. Add cones to close the gap."),
        "too_sparse": ("Cones too far apart", f"The car cannot see the {edge} edge here. Add a cone in the gap "
                                              "or lower the spacing."),
        "crossing": ("Edges cross", "The two edges of the track cross here. Move the cones apart."),
        "too_narrow": ("Too narrow for the car", "The car does not fit between the cones here. Move them apart "
                                                 "or widen the track."),
        "wrong_order": ("Cones out of order", f"The {edge} cones run against the driving direction here."),
        "wrong_side": ("Sides swapped", "Blue cones must be on the driver's left. Reverse the direction (D) "
                                        "or turn the start line round (T)."),
        "centre_line": ("Centre line problem", "The centre line cannot be turned into cones here. Move its "
                                               "points apart."),
        "degenerate": ("Cannot check the track", "The cones are bunched up too much to check. Spread them out."),
        "too_tight": ("Turn too tight", "The car cannot steer round this corner. Make the turn wider."),
        "unseen": ("Edge out of sight", f"The car would see too few {edge} cones ahead here to find that edge. "
                                        "Add cones there."),
        "too_sharp": ("Turn too tight", "The car cannot steer round this corner. Make the turn wider."),
        "too_wide": ("Too wide", "The track is much wider here than the car needs. Move the edges closer."),
        "too_short": ("Track too short", "The lap is too short. Make the loop bigger."),
        "too_long": ("Track too long", "The lap is too long. Make the loop smaller."),
        # warnings: the track drives, but
        "thin_view": ("Few cones in view", f"The car sees hardly any {edge} cones ahead along here. It can still "
                                           f"drive, but more {edge} cones make that edge easier to find."),
        "tight_centre": ("Tight for the guide", "The centre line bends tighter than the car can steer here, so the "
                                                "centre guide (the test-drive's driver) leaves the track. Give the "
                                                "bend a bigger radius."),
        "other_stretch": ("Another stretch in view", f"The car sees {edge} cones of another part of the track "
                                                     "from here. It keeps to its own stretch and leaves them out, "
                                                     "so it drives differently from a car that uses every cone it "
                                                     "sees. Move the two parts further apart to avoid it."),
    }
    if problem.code in texts:
        return texts[problem.code]
    first = problem.message.split(":")[0].strip()
    return problem.code.replace("_", " ").capitalize(), (first[:1].upper() + first[1:] + ".") if first else ""


def _loop_sentence(problem) -> str:
    """The centre line's loop is too small for enough cones: how big it is and how big it should be."""
    sizes = re.findall(r"(\d+(?:\.\d+)?) m round", problem.message)
    if len(sizes) == 2:
        return (f"The loop is {sizes[0]} m round, too small to hold enough cones. Drag its points out to about "
                f"{sizes[1]} m round, or lower the cone spacing.")
    return "The loop is too small to hold enough cones. Drag its points out, or lower the cone spacing."


def detail(problem) -> str:
    """The technical detail behind a callout: where, and the validator's own words."""
    return f"{problem.location}: {problem.message} [{problem.code}]"


def problem_key(problem) -> tuple:
    return (problem.code, problem.location)


class Callouts:
    """Lays out and draws the problem callouts; remembers which ones show their detail."""

    def __init__(self) -> None:
        self.open: set[tuple] = set()  # problem keys whose technical detail is shown
        self.boxes: list[tuple[pygame.Rect, object]] = []  # what was drawn last frame: (rect, problem)

    def toggle(self, problem) -> bool:
        key = problem_key(problem)
        self.open ^= {key}
        return key in self.open

    def is_open(self, problem) -> bool:
        return problem_key(problem) in self.open

    def click(self, pos) -> object | None:
        """The problem whose callout is at ``pos`` (its detail toggled), else None."""
        for rect, problem in self.boxes:
            if rect.collidepoint(pos):
                self.toggle(problem)
                return problem
        return None

    # ------------------------------------------------------------------ layout
    def layout(self, canvas: pygame.Rect, anchors, sizes, rings=None) -> list[pygame.Rect | None]:
        """A box for each anchor (screen point) of the given size, inside ``canvas``, none overlapping; where it
        can, a box hides none of the ``rings`` (screen points; default: the anchors)."""
        area = pygame.Rect(canvas.left + MARGIN, canvas.top + TOP_CLEAR, canvas.width - 2 * MARGIN,
                           canvas.height - TOP_CLEAR - MARGIN)
        placed: list[pygame.Rect] = []
        out: list[pygame.Rect | None] = []
        hidden_first = (_spots(anchors if rings is None else rings), _spots(anchors), [])  # what to leave in sight
        for (ax, ay), (w, h) in zip(anchors, sizes, strict=False):
            w = min(w, area.width)
            cands = [pygame.Rect(int(ax + dx), int(ay + dy), w, h).clamp(area)
                     for dx, dy in ((22, -h / 2), (-22 - w, -h / 2), (-w / 2, 22), (-w / 2, -22 - h))]
            free = [c for c in cands if not any(c.colliderect(p.inflate(8, 8)) for p in placed)]
            # best a place that hides no ring, else none of the callouts' own (a box pushed back inside the
            # canvas can land on its own ring)
            box = next((c for keep in hidden_first for c in free if c.collidelist(keep) < 0), None)
            if box is None:  # crowded: stack down the canvas's right edge
                y = max([p.bottom + 6 for p in placed if p.right >= area.right - 2] + [area.top])
                cand = pygame.Rect(area.right - w, y, w, h)
                if cand.bottom <= area.bottom and not any(cand.colliderect(p) for p in placed):
                    box = cand
            if box is not None:
                placed.append(box)
            out.append(box)
        return out

    # ------------------------------------------------------------------ drawing
    def draw(self, scr: pygame.Surface, canvas: pygame.Rect, problems, to_screen, time: float) -> None:
        """Ring every problem (errors first, then warnings) and draw the callouts of the first few."""
        self.boxes = []
        if not problems:
            return
        font, bold = text.font(12), text.font(13, True)
        pulse = 0.5 + 0.5 * math.sin(time * 5)
        inner = canvas.inflate(-2 * MARGIN, -2 * MARGIN)
        anchors, contents, rings = [], [], []
        for k, p in enumerate(problems):
            c, ring = to_screen([p.point])[0], colour(p)
            if inner.collidepoint(c):
                pygame.draw.circle(scr, ring, c, 13 + 4 * pulse, 3)
                pygame.draw.circle(scr, ring, c, 3)
            else:
                c = _edge_arrow(scr, inner, c, ring)
            rings.append((float(c[0]), float(c[1])))  # a ring, or an arrow at the edge: best left in sight
            if k < MAX_CALLOUTS:
                anchors.append((float(c[0]), float(c[1])))
                contents.append(self._content(p, font, bold))
        sizes = [(w, h) for w, h, _ in contents]
        boxes = self.layout(canvas, anchors, sizes, rings)
        for (ax, ay), box, (_, _, lines), p in zip(anchors, boxes, contents, problems, strict=False):
            if box is None:
                continue
            edge, fill, _, _ = style(p)
            panel = pygame.Surface(box.size, pygame.SRCALPHA)
            panel.fill(fill)
            scr.blit(panel, box.topleft)
            pygame.draw.rect(scr, edge, box, 1, border_radius=4)
            pygame.draw.line(scr, edge, (ax, ay), _nearest_on_rect(box, (ax, ay)), 1)
            y = box.top + 5
            for surf_font, words, shade in lines:
                scr.blit(surf_font.render(words, True, shade), (box.left + 8, y))
                y += surf_font.get_linesize()
            self.boxes.append((box, p))

    def _content(self, p, font, bold):
        """(width, height, [(font, text, colour)]) of one callout."""
        title, sentence = plain(p)
        edge, _, detail_colour, hint = style(p)
        width = text.px(BOX_W) - 16
        lines = [(bold, title, edge)] + [(font, t, COLOURS["text"]) for t in wrap_text(sentence, font, width)]
        if self.is_open(p):
            lines += [(font, t, detail_colour) for t in wrap_text(detail(p), font, width)]
        else:
            lines += [(font, t, COLOURS["muted"]) for t in wrap_text(hint, font, width)]
        w = max(f.size(t)[0] for f, t, _ in lines) + 16
        h = sum(f.get_linesize() for f, _, _ in lines) + 10
        return w, h, lines


def _spots(points) -> list[pygame.Rect]:
    """The squares the rings at ``points`` (screen) cover."""
    return [pygame.Rect(int(x) - RING, int(y) - RING, 2 * RING, 2 * RING) for x, y in points]


def _nearest_on_rect(rect: pygame.Rect, p) -> tuple[float, float]:
    return (min(max(p[0], rect.left), rect.right - 1), min(max(p[1], rect.top), rect.bottom - 1))


def _edge_arrow(scr, inner: pygame.Rect, c, colour=RED) -> tuple[float, float]:
    """An arrow on the canvas edge pointing at an off-view point; returns where it was drawn."""
    cx, cy = inner.center
    dx, dy = c[0] - cx, c[1] - cy
    t = min(abs((inner.width / 2 - 12) / dx) if dx else math.inf, abs((inner.height / 2 - 12) / dy) if dy else math.inf)
    ex, ey = cx + dx * t, cy + dy * t
    a = math.atan2(dy, dx)
    tip = (ex + 10 * math.cos(a), ey + 10 * math.sin(a))
    left = (ex + 10 * math.cos(a + 2.5), ey + 10 * math.sin(a + 2.5))
    right = (ex + 10 * math.cos(a - 2.5), ey + 10 * math.sin(a - 2.5))
    pygame.draw.polygon(scr, colour, [tip, left, right])
    return (ex, ey)


__all__ = ["AMBER", "RED", "Callouts", "colour", "detail", "plain", "problem_key", "style"]
