"""Test-drive: a driver (the centre guide, or a chosen model) laps the track being edited (no pygame).

:class:`TestDrive` steps the ``CoilLab/ConeTrack-v1`` environment one
control step at a time so the editor can animate it; :func:`test_drive`
runs it to the end for tests and scripts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from coil_lab.tracks import Track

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

    @property
    def finished(self) -> bool:
        return self.laps >= self.laps_wanted and not self.crash and not self.error

    def summary(self) -> str:
        if self.error:
            return f"test-drive failed: {self.error}"
        laps = ", ".join(f"{t:.2f} s" for t in self.lap_times)
        if self.finished:
            return f"{self.driver} lapped: {self.laps} lap{'s' if self.laps != 1 else ''} ({laps})"
        if self.crash:
            what = "hit a cone" if self.crash == "cone" else "left the track"
            x, y = self.crash_point or (0.0, 0.0)
            return (f"{self.driver} {what} at ({x:.1f}, {y:.1f}) m after {self.time:.1f} s, "
                    f"{self.progress * 100:.0f}% of a lap" + (f"; laps {laps}" if laps else ""))
        return f"{self.driver} timed out after {self.time:.1f} s ({self.progress * 100:.0f}% of a lap)"


def make_driver(spec: str, env=None):
    """A driver from a spec (``guide:centre`` or a model file); raises ValueError with a clear message.

    ``env`` lets a model check that its observation layout matches the environment's.
    """
    from coil_lab.agents import load_policy

    try:
        return load_policy(spec, env=env) if env is not None else load_policy(spec)
    except (ValueError, OSError, KeyError, ImportError) as exc:
        raise ValueError(f"cannot load driver {spec!r}: {exc}") from None


class TestDrive:
    """One test-drive in progress: call :meth:`step` until :attr:`done`."""

    __test__ = False  # not a pytest class

    def __init__(self, track: Track, driver_spec: str = DEFAULT_DRIVER, laps: int = 1) -> None:
        import gymnasium as gym

        import coil_lab  # noqa: F401  (registers the environment)

        self.track = track
        self.result = DriveResult(driver=driver_spec, laps_wanted=int(laps))
        self.path: list[tuple[float, float]] = []
        self.done = False
        self.env = None
        try:
            self.env = gym.make("CoilLab/ConeTrack-v1", tracks=[track], laps=int(laps))
            # No layout check against this bare environment: a COIL model adds its own guide inputs
            # from info["perception"], so act(obs20, info) suits every driver.
            self.driver = make_driver(driver_spec)
            from coil_lab.agents.rollout import Rollout  # the one rollout loop

            self.rollout = Rollout(self.env, self.driver)
            self.obs, self.info = self.rollout.reset(seed=0)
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
            from coil_lab.env import EnvConfig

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

