"""Test-drive: a driver (the centre guide, or a chosen model) laps the track being edited (no pygame).

:class:`TestDrive` steps the ``CoilLab/ConeTrack-v1`` environment one
control step at a time so the editor can animate it; :func:`test_drive`
runs it to the end for tests and scripts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

import coil_lab  # noqa: F401  (registers the environment)
from coil_lab.agents import load_policy
from coil_lab.agents.rollout import Rollout
from coil_lab.app.driver_choices import SHORT, menu_label
from coil_lab.env import EnvConfig
from coil_lab.tracks import Track
from coil_lab.ui.palette import driver_colour

DEFAULT_DRIVER = "guide:centre"


@dataclass
class DriveResult:
    """How a test-drive went."""

    driver: str
    laps_wanted: int
    laps: int = 0
    lap_times: list[float] = field(default_factory=list)
    crash: str | None = None  # None, "cone" or "off_track"
    crash_point: tuple[float, float] | None = None
    time: float = 0.0
    progress: float = 0.0  # laps driven, fractional
    timed_out: bool = False
    error: str = ""  # the track or driver could not be used at all
    label: str = ""  # the driver's name as the app shows it ("Guide (centre)", "COIL")
    paper_clock: float | None = None  # the paper's seconds per simulated second (its lap times' clock)

    @property
    def name(self) -> str:
        return self.label or self.driver

    def lap_text(self, t: float) -> str:
        """A lap time as the app's HUD gives it: simulated seconds, and the paper's clock beside them."""
        return f"{t:.2f} s" + (f" (paper {t * self.paper_clock:.2f})" if self.paper_clock else "")

    @property
    def finished(self) -> bool:
        return self.laps >= self.laps_wanted and not self.crash and not self.error

    def summary(self) -> str:
        if self.error:
            return f"test-drive failed: {self.error}"
        laps = ", ".join(self.lap_text(t) for t in self.lap_times)
        if self.finished:
            return f"{self.name} lapped: {self.laps} lap{'s' if self.laps != 1 else ''} ({laps})"
        if self.crash:
            what = "hit a cone" if self.crash == "cone" else "left the track"
            x, y = self.crash_point or (0.0, 0.0)
            return (f"{self.name} {what} at ({x:.1f}, {y:.1f}) m after {self.time:.1f} s, "
                    f"{self.progress * 100:.0f}% of a lap" + (f"; laps {laps}" if laps else ""))
        return f"{self.name} timed out after {self.time:.1f} s ({self.progress * 100:.0f}% of a lap)"


def make_driver(spec: str, env=None):
    """A driver from a spec (``guide:centre`` or a model file); raises ValueError with a clear message.

    ``env`` lets a model check that its observation layout matches the environment's.
    """
    try:
        return load_policy(spec, env=env) if env is not None else load_policy(spec)
    except (ValueError, OSError, KeyError, ImportError) as exc:
        raise ValueError(f"cannot load driver {spec!r}: {exc}") from None


def driver_label(spec: str) -> str:
    """The name the desktop app gives ``spec`` ("Guide (centre)", "COIL", a model file's name)."""
    try:
        return menu_label(spec)
    except Exception:  # noqa: BLE001 - a name is never worth a failed drive
        return spec


def driver_colour_of(spec: str) -> tuple:
    """The colour the desktop app gives ``spec``'s car (a guide's green, COIL's orange ...)."""
    low = spec.lower()
    if low.startswith("guide:"):
        return driver_colour("guide", low.split(":", 1)[1])
    return driver_colour(SHORT[low][0] if low in SHORT else "model")


class TestDrive:
    """One test-drive in progress: call :meth:`step` until :attr:`done`."""

    __test__ = False  # not a pytest class

    def __init__(self, track: Track, driver_spec: str = DEFAULT_DRIVER, laps: int = 1) -> None:
        self.track = track
        self.result = DriveResult(driver=driver_spec, laps_wanted=int(laps), label=driver_label(driver_spec))
        self.path: list[tuple[float, float]] = []
        self.done = False
        self.env = None
        try:
            self.env = gym.make("CoilLab/ConeTrack-v1", tracks=[track], laps=int(laps))
            # No layout check against this bare environment: a COIL model adds its own guide inputs
            # from info["perception"], so act(obs20, info) suits every driver.
            self.driver = make_driver(driver_spec)

            self.rollout = Rollout(self.env, self.driver)
            self.obs, self.info = self.rollout.reset(seed=0)
            self.result.paper_clock = float(getattr(self.config.sim, "paper_clock", 0.0)) or None
        except Exception as exc:  # noqa: BLE001 - any failure here is reported in the editor, not raised
            self.result.error = str(exc)
            self.done = True
            self.close()
            return
        self.path.append(self.pose[:2])

    @property
    def pose(self) -> tuple[float, float, float]:
        if self.env is None:
            return (float(self.track.start_position[0]), float(self.track.start_position[1]), self.track.start_heading)
        x, y, h = self.env.unwrapped.world.pose
        return float(x), float(y), float(h)

    @property
    def config(self):
        """The environment's config (the world's car, cones and sensor), or the default world's."""
        if self.env is None:
            return EnvConfig()
        return self.env.unwrapped.config

    @property
    def control_dt(self) -> float:
        """Simulated seconds per :meth:`step` (the world's control period)."""
        return float(self.config.sim.control_dt)

    @property
    def world(self):
        return None if self.env is None else self.env.unwrapped.world

    def car_corners(self) -> np.ndarray:
        if self.env is None:
            return np.zeros((0, 2))
        return np.asarray(self.env.unwrapped.world.car_corners())

    def step(self, n: int = 1) -> bool:
        """Advance ``n`` control steps (:attr:`control_dt` each); returns :attr:`done`."""
        for _ in range(n):
            if self.done:
                break
            try:
                self.obs, _r, terminated, truncated, self.info = self.rollout.step()
            except Exception as exc:  # noqa: BLE001 - a failing model is reported, not raised
                self.result.error = f"the driver failed: {exc}"
                self.done = True
                break
            x, y, _h = self.pose
            self.path.append((x, y))
            info = self.info
            r = self.result
            r.laps, r.lap_times = int(info["laps"]), list(info["lap_times"])
            r.time, r.progress = float(info["time"]), float(info["progress"])
            if terminated or truncated:
                r.crash = info["crash"]
                if r.crash:
                    r.crash_point = (x, y)
                r.timed_out = bool(truncated and not r.crash)
                self.done = True
        if self.done:
            self.close()
        return self.done

    def close(self) -> None:
        if self.env is not None:
            try:
                self.env.close()
            except Exception:  # noqa: BLE001
                pass


def test_drive(track: Track, driver_spec: str = DEFAULT_DRIVER, laps: int = 1, max_steps: int = 100_000) -> DriveResult:
    """Drive ``track`` to the end and return the result."""
    drive = TestDrive(track, driver_spec, laps)
    steps = 0
    while not drive.done and steps < max_steps:
        drive.step(50)
        steps += 50
    return drive.result


test_drive.__test__ = False  # not a pytest function

