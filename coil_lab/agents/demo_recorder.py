"""Your own laps as demonstrations: what the car saw and what you steered, in the ``.npz`` that ``demos`` writes.

A :class:`DemoRecorder` takes every control step a person drives (the
20-value observation the car saw before the step, the steering they gave, the
laps completed after it) and makes of it the same dictionary as
:func:`coil_lab.agents.bc.collect_demos`, with ``guide: "human"``, so
``train --method bc --demos FILE`` clones the driver, and the clone is a
guide like any other (``bc:FILE.skops``).

Only whole laps are demonstrations. Starting a recording mid-lap waits for
the lap line (``armed``), and so does stopping one (:meth:`DemoRecorder.request_stop`); a lap that ends in a crash
or runs out of time makes the recording one that is refused, in one line, as
is one with no finished lap (:class:`DemoRefused`).
"""

from __future__ import annotations

import numpy as np

from coil_lab.agents.bc import save_demos
from coil_lab.agents.modelfile import library_versions


class DemoRefused(ValueError):
    """Demonstrations that are not laps: one line saying why."""


class DemoRecorder:
    """Collects a person's driving on ``track`` (a :class:`~coil_lab.tracks.Track`) under ``config``."""

    def __init__(self, track, config, seed: int = 0) -> None:
        self.track = track
        self.config = config
        self.seed = int(seed)
        self.observations: list = []
        self.actions_deg: list[float] = []
        self.episodes: list[dict] = []
        self._laps_at_start: int | None = None
        self._episode_steps = 0
        self._laps_now = 0
        self.recording = False
        self.armed = False  # waiting for the lap line to start recording
        self.stop_at_line = False  # stop when the lap in progress is finished
        self.unfinished: str | None = None  # why a lap was not finished (the recording is then refused)

    # ------------------------------------------------------------------ recording
    def start(self, laps_now: int, at_line: bool = True) -> None:
        """Start recording; ``laps_now``: laps of the episode so far; ``at_line``: the car is on the start line
        (a new episode), else the recording begins when the car next crosses the line (``armed``)."""
        self.armed = not at_line
        self.recording = at_line
        self.stop_at_line = False
        self._laps_at_start = int(laps_now)
        self._laps_now = int(laps_now)
        self._episode_steps = 0

    def request_stop(self) -> None:
        """Stop at the next lap line (at once when no step of a new lap was recorded yet)."""
        self.armed = False
        if not self.recording:
            return
        if self._episode_steps == 0:
            self.recording = False
        else:
            self.stop_at_line = True

    def add(self, observation, steering_deg: float, laps_after: int) -> None:
        """One control step the person drove: the observation before it and their steering (degrees)."""
        if self.armed:
            if int(laps_after) > self._laps_now:  # the line: from the next step on, a whole lap
                self.armed, self.recording = False, True
                self._laps_now = self._laps_at_start = int(laps_after)
            return
        if not self.recording:
            return
        self.observations.append(np.asarray(observation, dtype=np.float32).reshape(-1).copy())
        self.actions_deg.append(float(steering_deg))
        self._episode_steps += 1
        if int(laps_after) > self._laps_now:
            self._laps_now = int(laps_after)
            if self.stop_at_line:
                self._close("stopped at the lap line")
                self.recording = False

    def episode_over(self, crash, laps: int, success: bool) -> None:
        """The episode ended (a crash, its last lap, or its time limit)."""
        if self.armed:  # it never reached the line: record from the next episode's start
            self.start(0)
            return
        if not self.recording or self._episode_steps == 0:
            return
        self._laps_now = int(laps)
        if not success:
            lap = int(laps) + 1
            how = {"cone": "the car touched a cone", "off_track": "the car left the track"}.get(
                crash, "the time ran out" if not crash else str(crash))
            self.unfinished = f"lap {lap} was not finished ({how})"
        self._close("crash" if crash else "finished" if success else "timeout")
        if success:
            self.start(0)  # the next episode goes on being recorded
        else:
            self.recording = False

    def _close(self, ending: str) -> None:
        laps = self._laps_now - (self._laps_at_start or 0)
        self.episodes.append({"track": self.track.name, "steps": self._episode_steps, "laps": int(laps),
                              "crash": ending if ending in ("crash",) else None, "ending": ending})
        self._episode_steps = 0
        self._laps_at_start = self._laps_now

    # ------------------------------------------------------------------ the result
    @property
    def laps(self) -> int:
        return sum(e["laps"] for e in self.episodes) + (max(0, self._laps_now - (self._laps_at_start or 0))
                                                        if self.recording else 0)

    @property
    def pairs(self) -> int:
        return len(self.actions_deg)

    def problem(self) -> str | None:
        """Why these steps are not demonstrations yet, or None when they are."""
        if self.unfinished:
            return f"{self.unfinished}; only whole laps are demonstrations: record again (K) and finish each lap"
        if self.recording and self._episode_steps:
            return "the lap in progress is not finished: drive it to the line (K stops the recording there)"
        finished = sum(e["laps"] for e in self.episodes)
        if finished < 1:
            return (f"too few demonstrations: {self.pairs} steps and no finished lap; drive at least one whole lap "
                    "while recording (K)")
        return None

    def demos(self) -> dict:
        """The demonstrations (:func:`~coil_lab.agents.bc.collect_demos`'s keys); :class:`DemoRefused` when
        :meth:`problem` says they are not."""
        why = self.problem()
        if why:
            raise DemoRefused(why)
        max_steer = float(self.config.sim.car.max_steer_deg)
        deg = np.asarray(self.actions_deg, dtype=np.float64)
        return {
            "observations": np.asarray(self.observations, dtype=np.float32),
            "actions": (np.clip(deg, -max_steer, max_steer) / max_steer).astype(np.float32),
            "actions_deg": deg.astype(np.float32),
            "track_index": np.zeros(len(deg), dtype=np.int16),
            "meta": {"guide": "human", "tracks": [self.track.name], "laps": sum(e["laps"] for e in self.episodes),
                     "seed": self.seed, "max_steer_deg": max_steer, "env_config": self.config.to_dict(),
                     "episodes": self.episodes, "pairs": len(deg), "versions": library_versions()},
        }

    def save(self, path):
        """Write the demonstrations (``.npz``, atomically); :class:`DemoRefused` when they are not laps."""
        return save_demos(path, self.demos())
