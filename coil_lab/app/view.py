"""Drawing one frame of the app's view: the world (ground, cones, overlays, the listening map, the cars and
their labels) and then the panels, placed by :mod:`coil_lab.app.layout` so the car is never under them."""

from __future__ import annotations

import numpy as np
import pygame

from coil_lab.app import layout
from coil_lab.app.chart import StripChart
from coil_lab.app.class_board import student_name
from coil_lab.app.detail import CHART_EVERY, PANEL_EVERY
from coil_lab.app.dial import dial_width, draw_dial
from coil_lab.app.helpscreen import draw_help
from coil_lab.app.hud import (
    class_board_height,
    class_board_rows,
    draw_class_board,
    draw_hud,
    draw_leaderboard,
    hud_height,
    hud_width,
    leaderboard_height,
)
from coil_lab.app.legend import Legend
from coil_lab.app.listening_map import ListeningMap
from coil_lab.app.minimap import Minimap
from coil_lab.app.observation import draw_observation, observation_height, panel_width
from coil_lab.app.overlays import LAYERS, OverlayRenderer
from coil_lab.app.quitting import draw_question
from coil_lab.app.wheel import board as class_board
from coil_lab.sim import LEFT
from coil_lab.ui import draw, settings, text
from coil_lab.ui.car import draw_car
from coil_lab.ui.palette import COLOURS
from coil_lab.ui.track import GroundPainter, cone_radius_px, draw_cones

STRIP_H = 132
KEY = (1, 2, 3)  # the colour key of cached panels' corners
CHIPS = {"hud": "HUD (8)", "leaderboard": "Leaderboard", "class": "Class best", "observation": "Observation (4)",
         "minimap": "Minimap (0)", "legend": "Legend (9)", "listening": "Listening (L)"}


class ViewPainter:
    """Everything drawn inside the view rectangle; ``shown`` keeps what was drawn (tests read it)."""

    def __init__(self) -> None:
        self.ground = GroundPainter()
        self.overlays = OverlayRenderer()
        self.chart = StripChart()
        self.legend = Legend()
        self.minimap = Minimap()
        self.listening = ListeningMap()
        self.plan = layout.Plan()
        self.pins: set = set()
        self.detail = None  # the app's coil_lab.app.detail.Detail (None: full detail)
        self._cache: dict = {}  # panel name -> its cached picture (detail level 1 and up)
        self.shown: dict = {}
        self.labels: list = []

    # ------------------------------------------------------------------ layout
    def panels(self, app) -> tuple[list, list, int]:
        ov, run = self.overlays, app.run
        left, right = [], []
        if ov.on("hud"):
            left.append(layout.Panel("hud", (hud_width(), hud_height(run)), CHIPS["hud"], priority=9))
        if app.mode == "compare":
            left.append(layout.Panel("leaderboard", (hud_width(), leaderboard_height(len(app.runs))),
                                     CHIPS["leaderboard"], priority=8))
        board = class_board(app) if app.mode == "drive" else None
        if board is not None:  # Drive mode: the class's best laps on this track (coil_lab.app.class_board)
            rows = class_board_rows(board, app.track.name, student_name())
            left.append(layout.Panel("class", (hud_width(), class_board_height(len(rows))), CHIPS["class"],
                                     priority=7))
        if ov.on("samples"):
            left.append(layout.Panel("observation", (panel_width(), observation_height(run)),
                                     CHIPS["observation"], priority=3))
        mw, mh = self.minimap.size
        if ov.on("minimap"):
            right.append(layout.Panel("minimap", (mw, mh), CHIPS["minimap"], priority=2))
        if ov.on("listening") and app.mode == "watch":
            right.append(layout.Panel("listening", (mw + text.px(40), self.listening.height(run)),
                                      CHIPS["listening"], priority=4))
        if ov.on("legend"):
            right.append(layout.Panel("legend", self.legend.size(self._guide_names(app), self._drivers(app)),
                                      CHIPS["legend"], priority=1))
        bottom = text.px(STRIP_H) if (ov.on("chart") or ov.on("needles")) else 0
        return left, right, min(bottom, app.view_rect.height // 4)

    def relayout(self, app) -> layout.Plan:
        left, right, bottom = self.panels(app)
        self.plan = layout.plan(app.view_rect.size, left, right, bottom, pins=self.pins)
        return self.plan

    @staticmethod
    def _guide_names(app) -> list[str]:
        return [name for name, _ in app.run.guides]

    @staticmethod
    def _drivers(app) -> tuple:
        seen, out = set(), []
        for r in app.runs:
            if r.choice.label not in seen:
                seen.add(r.choice.label)
                out.append((r.choice.label, r.colour, r.choice.blurb))
        return tuple(out)

    # ------------------------------------------------------------------ the world
    def draw(self, app, view: pygame.Surface) -> None:
        cam, run, ov = app.camera, app.run, self.overlays
        ov.lite = self.detail is not None and self.detail.lite
        alpha = app.clock.alpha
        pose = run.drawn_pose(alpha)
        self.ground.draw(view, cam, app.track)
        ov.draw_under(view, cam, run, pose)
        if ov.on("listening") and app.mode == "watch":
            self.listening.draw_path(view, cam, run)
        world = run.world
        draw_cones(view, cam.to_screen(world.cone_positions), world.cone_side == LEFT,
                   cone_radius_px(cam, world.config.cone_radius), seen=_seen(run), dim_unseen=ov.on("cones"))
        ov.draw_over(view, cam, run, pose)
        self._draw_cars(app, view, pose, alpha)
        if run.state == "crashed":
            x, y = cam.point(pose[0], pose[1])
            pygame.draw.circle(view, COLOURS["crash"], (x, y), text.px(14) + (run.ended_steps % 10) * text.px(3), 2)
        ov.draw_car_layers(view, cam, run, pose)
        self._draw_panels(app, view)

    def _draw_cars(self, app, view, pose, alpha) -> None:
        cam = app.camera
        taken = list(self.plan.taken())
        boxes = []
        order = [i for i in range(len(app.runs)) if i != app.focus] + [app.focus]
        for i in order:
            other = app.runs[i]
            p = pose if i == app.focus else other.drawn_pose(alpha)
            box = draw_car(view, cam, p, other.config.sim.car, other.world.steering_deg, other.colour,
                           alpha=255 if i == app.focus else 150, crashed=other.state == "crashed")
            if box is not None:
                boxes.append((i, box))
        taken += [b for _, b in boxes] + self.overlays.needle_boxes(cam, app.run, pose)  # A and G stay readable
        self.labels = []
        if len(app.runs) > 1:
            for i, box in sorted(boxes, key=lambda b: b[0] != app.focus):
                run = app.runs[i]
                g = text.px(4)
                cands = [((box.centerx, box.top - g), "midbottom"), ((box.centerx, box.bottom + g), "midtop"),
                         ((box.right + g, box.centery), "midleft"), ((box.left - g, box.centery), "midright"),
                         ((box.right + g, box.top - g), "bottomleft"), ((box.left - g, box.top - g), "bottomright"),
                         ((box.right + g, box.bottom + g), "topleft"), ((box.left - g, box.bottom + g), "topright")]
                rect = text.place_label(view, run.choice.label, cands, taken, 12, run.colour,
                                        backdrop=COLOURS["panel"])
                self.labels.append((i, rect))

    # ------------------------------------------------------------------ panels
    def _draw_panels(self, app, view) -> None:
        plan, run, ov = self.plan, app.run, self.overlays
        rects = plan.rects
        self.shown = {k: v for k, v in self.shown.items() if k in ("leaderboard", "observation")}
        painters = {
            "hud": lambda s, p: draw_hud(s, p, run, app.clock, hint=not app.headless),
            "leaderboard": lambda s, p: self._keep("leaderboard", draw_leaderboard(s, p, app.runs, app.focus)),
            "class": lambda s, p: draw_class_board(s, p, class_board(app), run, student_name()),
            "observation": lambda s, p: self._keep("observation", draw_observation(s, p, run, app.obs_normalised)),
            "minimap": lambda s, p: self.minimap.draw(s, p, self.ground.geometry(app.track), app.runs, app.focus,
                                                      app.camera),
            "listening": lambda s, p: self.listening.draw_panel(s, p, run, rects["listening"].width),
            "legend": lambda s, p: self.legend.draw(s, p, ov.enabled, self._guide_names(app),
                                                    {layer.key: layer.hotkey for layer in LAYERS}, self._drivers(app)),
        }
        for i, (name, paint) in enumerate(painters.items()):
            if name in rects:
                self._panel(view, name, rects[name], paint, i)
        for name, rect in plan.chips.items():
            draw.panel(view, rect, alpha=200)
            text.blit(view, CHIPS[name], rect.center, 12, COLOURS["muted"], bold=True, anchor="center")
        if plan.bottom is not None:
            self._draw_strip(app, view, plan.bottom)
        self._draw_notes(app, view)
        if app.help_visible:
            draw_help(view, view.get_rect(), app.help_page, app.keymap, run)
        app.lessons.draw_badge(view, self.plan.free)
        if app.lessons.visible:
            self.shown["lesson_menu"] = app.lessons.draw(view, view.get_rect())
        if app.quit_question is not None:
            change = getattr(app, "pending_change", None)
            self.shown["quit_question"] = draw_question(view, view.get_rect(), app.quit_question,
                                                        *((change[0], "go on") if change else ()))

    def _keep(self, name, result) -> None:
        self.shown[name] = result[1]

    def _panel(self, view, name, rect, paint, offset) -> None:
        """Draw a panel, or (above detail level 0) blit its cached picture, refreshed every few frames.

        A cached panel is opaque (drawn over a near-black colour key, which its corners keep transparent):
        blitting it costs little, where a translucent panel is blended pixel by pixel every frame."""
        detail = self.detail
        if detail is None or detail.level == 0:
            self._cache.pop(name, None)
            paint(view, rect.topleft)
            return
        entry = self._cache.get(name)
        if entry is None or entry.get_size() != rect.size or detail.due(PANEL_EVERY, offset):
            entry = pygame.Surface(rect.size).convert() if pygame.display.get_surface() else pygame.Surface(rect.size)
            entry.fill(KEY)
            entry.set_colorkey(KEY)
            paint(entry, (0, 0))
            self._cache[name] = entry
        view.blit(entry, rect.topleft)

    def _draw_strip(self, app, view, strip) -> None:
        ov, run = self.overlays, app.run
        x = strip.left
        if ov.on("needles"):
            dial = pygame.Rect(x, strip.top, dial_width(), strip.height)
            app.dial_shown = draw_dial(view, dial, run)
            x = dial.right + text.px(8)
        if ov.on("chart") and strip.right - x > text.px(120):
            chart = pygame.Rect(x, strip.top, strip.right - x, strip.height)
            room = chart.width - text.px(20)
            rates = next((r for r in (app.rates_text(), app.rates_text(short=True))
                          if text.width(r, 11) <= room), app.rates_text(short=True))
            every = CHART_EVERY[self.detail.level] if self.detail is not None else 2
            self.chart.draw(view, chart, run, title_room=room - text.width(rates, 11) - text.px(12), every=every)
            self.shown["rates"] = rates
            text.blit(view, rates, (chart.right - text.px(10), chart.top + text.px(5)), 11,
                      COLOURS["warn"] if app.clock_behind() else COLOURS["muted"], anchor="topright")

    def _draw_notes(self, app, view) -> None:
        """Passing messages (saved files, speed, notes), stacked upwards from the bottom of the free area."""
        free = self.plan.free

        for problem in settings.take_problems():  # a bad settings.json: the default is in use, and it says so
            app.toast(problem, COLOURS["warn"], 12.0)
        app.toasts = [t for t in app.toasts if t[2] > app.t]
        y = free.bottom - text.px(8)
        width = max(text.px(200), free.width - text.px(24))
        for message, colour, _ in reversed(app.toasts):
            lines = text.wrap(message, width, 13, True)
            surfs = [text.render(line, 13, colour, True) for line in lines]
            h = sum(s.get_height() for s in surfs)
            wmax = max(s.get_width() for s in surfs)
            box = pygame.Rect(0, 0, wmax + text.px(24), h + text.px(12))
            box.midbottom = (free.centerx, y)
            box.clamp_ip(view.get_rect())
            draw.panel(view, box, alpha=230, border=colour)
            yy = box.top + text.px(6)
            for s in surfs:
                view.blit(s, s.get_rect(midtop=(box.centerx, yy)))
                yy += s.get_height()
            y = box.top - text.px(6)

    def chip_at(self, pos) -> str | None:
        for name, rect in self.plan.chips.items():
            if rect.collidepoint(pos):
                return name
        return None


def _seen(run):
    seen = np.zeros(len(run.world.cone_positions), dtype=bool)
    detected = run.info["perception"].detected
    if len(detected):
        seen[detected] = True
    return seen
