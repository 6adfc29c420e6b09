"""What the agent sees, drawn on the world: each layer switched on and off with its key (see :data:`LAYERS`).

* field of view — the sensor's wedge (range, ±fov)
* detected cones — bright with a ring; undetected cones dimmed
* spline boundary estimates — dotted, per side (the paper's Fig. 2 draws them so)
* samples — the equidistant points the observation is made of, with (r, θ)
* guide's centre path — the centre guide's estimate and the point it steers to
* steering needles — on the car's front axle: each guide's suggestion (green,
  hollow tip, dashed, "G") and the steering the driver returned (the driver's
  colour, solid, "A" for the agent, "Y" for you)
* the listening map — see :mod:`coil_lab.app.listening_map`

The needles draw the values recorded in the car's last :class:`StepRecord`
(G and A of the same observation, so Δ = A − G means something); ``shown``
keeps exactly what was drawn so a test can compare it with what the policy
and guide returned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pygame

from coil_lab.guides.centre import MidpointCache, centre_path
from coil_lab.ui import draw, text
from coil_lab.ui.car import drawn_size, front_axle
from coil_lab.ui.palette import COLOURS, guide_colour


@dataclass(frozen=True)
class Layer:
    key: str  # id
    hotkey: str  # the key that toggles it
    label: str  # short (check boxes, legend)
    help: str  # one line (help screen, README)


LAYERS = [
    Layer("fov", "1", "FOV", "field of view (the sensor's range and ±angle)"),
    Layer("cones", "2", "Cones", "detected cones bright, the others dimmed"),
    Layer("splines", "3", "Splines", "spline boundary estimates (dotted)"),
    Layer("samples", "4", "Samples", "the samples (r, θ) and the observation panel"),
    Layer("centre", "5", "Centre", "the guide's centre path and target"),
    Layer("needles", "6", "Needles", "steering needles G / A on the car, and the dial"),
    Layer("chart", "7", "Chart", "steering strip chart, guide vs driver"),
    Layer("hud", "8", "HUD", "heads-up display: lap, times, reward terms"),
    Layer("legend", "9", "Legend", "legend: every symbol and colour"),
    Layer("minimap", "0", "Minimap", "minimap"),
    Layer("listening", "L", "Listening", "listening map: the path coloured by influence or by |A − G| (Shift+L)"),
]
LAYER_BY_HOTKEY = {layer.hotkey: layer.key for layer in LAYERS}


def driver_colour_of(run, human: bool):
    return COLOURS["human"] if human else run.colour


class OverlayRenderer:
    """Draws the enabled layers for one car (the focused one)."""

    def __init__(self) -> None:
        self.enabled = {layer.key: True for layer in LAYERS}
        self.lite = False  # detail level 2 (coil_lab.app.detail): no translucent fill, no sample labels
        self.shown: dict = {}
        self._centre_key = None
        self._centre_value = None
        self._midpoints = None  # the centre path's midpoints per pair of boundary estimates (guides.centre)

    def toggle(self, key: str) -> bool:
        self.enabled[key] = not self.enabled[key]
        return self.enabled[key]

    def on(self, key: str) -> bool:
        return self.enabled.get(key, False)

    # ------------------------------------------------------------------ layers by depth
    def draw_under(self, surf, cam, run, pose) -> None:
        if self.on("fov"):
            self._fov(surf, cam, run, pose)

    def draw_over(self, surf, cam, run, pose) -> None:
        """Layers above cones and below the car."""
        p = run.info["perception"]
        if self.on("splines"):
            for est, colour in ((p.left, COLOURS["left_spline"]), (p.right, COLOURS["right_spline"])):
                if len(est.curve) > 1:
                    draw.dotted_polyline(surf, colour, cam.to_screen(est.curve), spacing=text.px(7),
                                         radius=max(1.6, text.px(1.8)))
        if self.on("centre"):
            self._centre_path(surf, cam, run)
        if self.on("samples"):
            self._samples(surf, cam, run, pose)

    def draw_car_layers(self, surf, cam, run, pose) -> None:
        """Layers on top of the car."""
        self.shown = {}
        if self.on("needles"):
            self._needles(surf, cam, run, pose)

    # ------------------------------------------------------------------ pieces
    def _fov(self, surf, cam, run, pose) -> None:
        sensor = run.config.sensor
        x, y, h = pose
        fov = math.radians(sensor.fov_deg)
        angles = np.linspace(h - fov, h + fov, 25)
        arc = np.column_stack([x + sensor.range * np.cos(angles), y + sensor.range * np.sin(angles)])
        pts = cam.to_screen(np.vstack([[x, y], arc]))
        if not self.lite:  # the translucent fill is the first detail a slow machine drops
            draw.translucent_polygon(surf, COLOURS["fov_fill"], 34, pts)
        draw.polyline(surf, COLOURS["fov"], pts, closed=True)

    def _centre_path(self, surf, cam, run) -> None:
        path, targets = self._centre_geometry(run)
        if path is not None:
            draw.dashed_polyline(surf, guide_colour(0), cam.to_screen(path), dash=text.px(7), gap=text.px(5),
                                 width=text.px(2))
        r = text.px(6)
        for i, target in targets:
            tx, ty = cam.to_screen(target)[0]
            c = guide_colour(i)
            draw.ring(surf, c, (tx, ty), r, 2)
            draw.thick_line(surf, c, (tx - 1.5 * r, ty), (tx + 1.5 * r, ty), 1)
            draw.thick_line(surf, c, (tx, ty - 1.5 * r), (tx, ty + 1.5 * r), 1)

    def _centre_geometry(self, run):
        """The centre guide's path and each guide's target point, in world metres; computed once per step."""
        p = run.info["perception"]
        key = (id(run), id(p))
        if self._centre_key == key:
            return self._centre_value
        if self._midpoints is None:
            self._midpoints = MidpointCache()
        path = centre_path(p, cache=self._midpoints)
        path = path[path[:, 0] > -0.5] if len(path) else path
        world = _car_to_world(p.pose, path) if len(path) >= 2 else None
        targets = []
        for i, (_, guide) in enumerate(run.guides):
            target_fn = getattr(guide, "target", None)
            if target_fn is None:
                continue
            try:
                target = target_fn(p)
            except Exception:  # noqa: BLE001 - a guide that cannot say
                target = None
            if target is not None:
                targets.append((i, _car_to_world(p.pose, np.asarray(target, dtype=float).reshape(1, 2))))
        self._centre_key, self._centre_value = key, (world, targets)
        return self._centre_value

    def _samples(self, surf, cam, run, pose) -> None:
        p = run.info["perception"]
        pts = cam.to_screen(p.samples_world)
        car = cam.point(pose[0], pose[1])
        n = len(pts) // 2
        labels = cam.scale * run.config.sensor.range / max(1, n) >= text.px(34) and not self.lite
        h = pose[2]
        out = np.array([-math.sin(h), -math.cos(h)])  # the car's left normal on screen (y down)
        for sx, sy in ([] if self.lite else pts.tolist()):
            draw.thick_line(surf, (96, 104, 122), car, (sx, sy), 1)
        taken: list = []
        r_dot = text.px(5)
        for i, (sx, sy) in enumerate(pts.tolist()):
            left = i < n
            draw.disc(surf, COLOURS["sample"], (sx, sy), r_dot, outline=(255, 255, 255))
            if labels:
                side = out if left else -out
                anchor = "midleft" if side[0] >= 0 else "midright"
                lx, ly = sx + side[0] * 2 * r_dot, sy + side[1] * 2 * r_dot
                label = f"{float(p.r[i]):.1f} m {math.degrees(float(p.theta[i])):+.0f}°"
                text.blit_free(surf, label, (lx, ly), taken, 12, COLOURS["left" if left else "right"],
                               anchor=anchor)

    def needle_boxes(self, cam, run, pose) -> list:
        """Screen rectangles the needles of ``run`` will cover (car labels keep out of them)."""
        if not self.on("needles"):
            return []
        rec, car, h = run.last, run.config.sim.car, pose[2]
        start = cam.point(*front_axle(pose, car, cam))
        length = max(text.px(48), 1.5 * drawn_size(cam, car.length, car.width, text.px(30))[0] * cam.scale)
        degs = [d for _, d in (rec.guides if rec is not None else run.current_suggestions)]
        if rec is not None and rec.driver is not None:
            degs.append(rec.driver)
        boxes, pad = [], text.px(12)
        for deg in degs:
            angle = -(h + math.radians(_clip(deg, car.max_steer_deg)))
            tip = (start[0] + math.cos(angle) * (length + pad), start[1] + math.sin(angle) * (length + pad))
            box = pygame.Rect(min(start[0], tip[0]), min(start[1], tip[1]), abs(tip[0] - start[0]) + 1,
                              abs(tip[1] - start[1]) + 1)
            boxes.append(box.inflate(pad, pad))
        return boxes

    def _needles(self, surf, cam, run, pose) -> None:
        rec = run.last
        car = run.config.sim.car
        h = pose[2]
        start = cam.point(*front_axle(pose, car, cam))
        length = max(text.px(48), 1.5 * drawn_size(cam, car.length, car.width, text.px(30))[0] * cam.scale)
        guides = rec.guides if rec is not None else run.current_suggestions
        font = 13
        for i, (_name, deg) in enumerate(guides):
            angle = -(h + math.radians(_clip(deg, car.max_steer_deg)))
            c = guide_colour(i)
            tip = (start[0] + math.cos(angle) * length, start[1] + math.sin(angle) * length)
            draw.dashed_polyline(surf, c, [start, tip], dash=text.px(7), gap=text.px(4), width=text.px(3))
            head = text.px(11)
            draw.arrow(surf, c, (tip[0] - math.cos(angle) * head, tip[1] - math.sin(angle) * head), angle, head,
                       width=2, head=head, hollow=True)
            text.blit(surf, "G" if len(guides) == 1 else f"G{i + 1}", (tip[0] + math.cos(angle) * head,
                                                                     tip[1] + math.sin(angle) * head), font, c,
                      bold=True, anchor="center")
        self.shown["guides"] = [(name, float(deg)) for name, deg in guides]
        if rec is None:
            return
        human = rec.human is not None
        value, letter = (rec.human, "Y") if human else (rec.agent, "A")
        colour = driver_colour_of(run, human)
        angle = -(h + math.radians(_clip(value, car.max_steer_deg)))
        tip = draw.arrow(surf, colour, start, angle, length * 0.92, width=text.px(4), head=text.px(12))
        text.blit(surf, letter, (tip[0] + math.cos(angle) * text.px(10), tip[1] + math.sin(angle) * text.px(10)),
                  font, colour, bold=True, anchor="center")
        self.shown["driver"] = float(value)
        self.shown["who"] = "human" if human else "agent"


def _clip(v: float, limit: float) -> float:
    return max(-limit, min(limit, float(v)))


def _car_to_world(pose, pts: np.ndarray) -> np.ndarray:
    x, y, h = pose
    c, s = math.cos(h), math.sin(h)
    return np.column_stack([x + pts[:, 0] * c - pts[:, 1] * s, y + pts[:, 0] * s + pts[:, 1] * c])
