"""The test-drive on the canvas: run it frame by frame, draw the car, its trail and what its driver sees.

:class:`DriveView` starts, advances, finishes and stops a
:class:`~track_editor.drive.TestDrive` and draws it. With overlays on (O), it
draws the same perception layers as the desktop app — the field of view, the
cones the car detects (the others dimmed), the spline boundary estimates and
the guide's centre path with its target point — through the app's own
:class:`~coil_lab.app.overlays.OverlayRenderer`, and the cones and the car
through the shared UI layer.
"""

from __future__ import annotations

import numpy as np
import pygame

from coil_lab.app.overlays import OverlayRenderer
from coil_lab.guides import guide_from_spec
from coil_lab.sim import LEFT
from coil_lab.ui import text
from coil_lab.ui import track as track_draw
from coil_lab.ui.car import draw_car
from coil_lab.ui.palette import COLOURS
from track_editor.drive import DEFAULT_DRIVER, TestDrive, driver_colour_of

PLAYBACK = 4.0  # simulated seconds per second on screen: a 100 m lap at 1 m/s takes 25 s to watch
BANNER_S = 6.0  # screen seconds the LAPPED / CRASHED banner stays after a drive
EDITOR_LAYERS = ("fov", "cones", "splines", "centre")  # the app's overlay layers a test-drive shows


class _RunView:
    """What the app's overlay renderer reads of a car run (its info, config, guides), for a test-drive."""

    def __init__(self, drive: TestDrive, guides) -> None:
        self.info = drive.info
        self.config = drive.config
        self.guides = guides
        self.last = None
        self.suggestions = []


class DriveView:
    """The editor's test-drive: at most one at a time, stale as soon as the track changes."""

    def __init__(self) -> None:
        self.drive: TestDrive | None = None
        self.made_for = None  # the document state it drives on
        self.overlays = True
        self.speed = PLAYBACK
        self._acc = 0.0
        self._renderer = None
        self._guides = None
        self.done_for = 0.0  # screen seconds since the drive ended (its banner shows for BANNER_S)
        self._driver = DEFAULT_DRIVER

    @property
    def driving(self) -> bool:
        return self.drive is not None and not self.drive.done

    def start(self, state, driver: str, laps: int) -> TestDrive:
        self.stop()
        self.made_for = state
        self.drive = TestDrive(state.to_track(), driver, laps)
        self._acc = 0.0
        self.done_for = 0.0
        self._guides = None
        self._driver = driver
        return self.drive

    def finish(self) -> None:
        """Run the drive to its end now."""
        if self.drive is not None:
            while not self.drive.done:
                self.drive.step(500)

    def stop(self) -> None:
        if self.drive is not None:
            self.drive.close()
        self.drive = None
        self.made_for = None

    def advance(self, dt: float, state) -> bool:
        """Step the drive by ``dt`` seconds of screen time; True when it just ended."""
        d = self.drive
        if d is None:
            return False
        if self.made_for is not state:  # the track changed: the drive is stale
            self.stop()
            return False
        if d.done:
            self.done_for += dt
            return False
        self._acc += dt * self.speed
        n = int(self._acc / d.control_dt)
        if n:
            self._acc -= n * d.control_dt
            return d.step(n)
        return False

    # ------------------------------------------------------------------ drawing
    def _overlay_renderer(self):
        if self._renderer is None:
            self._renderer = OverlayRenderer()
            for key in self._renderer.enabled:
                self._renderer.enabled[key] = key in EDITOR_LAYERS
        return self._renderer

    def guides(self):
        """The guide whose target is drawn: the driver itself when it is a guide, else the centre guide."""
        if self._guides is None:
            spec = self._driver if self._driver.startswith("guide:") else DEFAULT_DRIVER
            name = spec.split(":", 1)[1]
            try:
                self._guides = [(name, guide_from_spec(name))]
            except (ValueError, KeyError):
                self._guides = [("centre", guide_from_spec("centre"))]
        return self._guides

    def run_view(self) -> _RunView | None:
        """The test-drive as the overlay renderer sees it (None before the first step or after an error)."""
        d = self.drive
        if d is None or d.world is None or "perception" not in getattr(d, "info", {}):
            return None
        return _RunView(d, self.guides())

    def draw(self, surf, cam) -> bool:
        """Draw the drive on the canvas surface ``surf`` (camera coordinates); True when overlays were drawn."""
        d = self.drive
        if d is None:
            return False
        run = self.run_view() if self.overlays else None
        if run is not None:
            self._overlay_renderer().draw_under(surf, cam, run, d.pose)
            self._draw_seen_cones(surf, cam, d, run.info["perception"])
            self._overlay_renderer().draw_over(surf, cam, run, d.pose)
        if len(d.path) >= 2:
            pygame.draw.aalines(surf, driver_colour_of(self._driver), False, cam.to_screen(d.path).tolist())
        if d.world is not None:
            draw_car(surf, cam, d.pose, d.config.sim.car, 0.0, driver_colour_of(self._driver),
                     crashed=d.result.crash is not None)
        if d.result.crash_point is not None:
            self._draw_crash(surf, cam, d.result.crash_point)
        return run is not None

    def _draw_seen_cones(self, surf, cam, d, perception) -> None:
        world = d.world
        pts = cam.to_screen(world.cone_positions)
        seen = np.zeros(len(pts), dtype=bool)
        seen[list(perception.detected_set)] = True
        left = np.asarray(world.cone_side) == LEFT
        radius = track_draw.cone_radius_px(cam, d.config.sim.cone_radius)
        track_draw.draw_cones(surf, pts, left, radius, seen=seen, dim_unseen=True)

    @staticmethod
    def _draw_crash(surf, cam, point) -> None:
        c = cam.to_screen([point])[0]
        r = text.px(10)
        for s in (-1, 1):
            pygame.draw.line(surf, COLOURS["crash"], (c[0] - r, c[1] - r * s), (c[0] + r, c[1] + r * s), 4)
        pygame.draw.circle(surf, COLOURS["crash"], c, r * 1.8, 2)

    def banner(self) -> tuple[str, str, tuple] | None:
        """(headline, text, colour) of the banner over the canvas, or None."""
        d = self.drive
        if d is None:
            return None
        r = d.result
        if d.done and self.done_for > BANNER_S:
            return None  # the result stays in the status line; the banner leaves the canvas to the track
        if d.done:
            head = "LAPPED" if r.finished else ("CRASHED" if r.crash else ("TIMED OUT" if r.timed_out else "FAILED"))
            return head, r.summary(), (32, 92, 58) if r.finished else (110, 36, 36)
        lap = min(r.laps + 1, r.laps_wanted)
        what = "O: hide what it sees" if self.overlays else "O: show what it sees"
        clock = f" (paper {r.time * r.paper_clock:.1f})" if r.paper_clock else ""
        return ("DRIVING", f"{r.name}: lap {lap}/{r.laps_wanted}  {r.time:5.1f} s{clock}  {(r.progress % 1) * 100:3.0f}% "
                f"of the lap   (Space: skip to the end, Esc: stop, {what})", (40, 48, 62))


__all__ = ["DriveView", "EDITOR_LAYERS", "PLAYBACK"]
