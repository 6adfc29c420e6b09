"""The fixed-step simulation clock.

Physics always advances in control steps of the world's fixed length
(``SimConfig.control_dt``: 1/30 s in the paper world). Each frame the clock is given the
frame's duration; the time warp (×¼ … ×16: simulated seconds per wall-clock second; the car's
speed in m/s is the world's ``sim.speed``) scales how much simulated time
that frame owes, and the clock answers with a whole number of control steps
to run. So the simulation's step rate never depends on the frame rate — a
slow frame just runs more steps — and the step itself never changes.
"""

from __future__ import annotations

TIME_WARPS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)


def warp_label(warp: float) -> str:
    """``×2``, ``×½``: simulated seconds per wall-clock second."""
    return {0.25: "×¼", 0.5: "×½"}.get(warp, f"×{warp:g}")


def paper_rate(paper_clock: float) -> float:
    """The time warp at which simulated time runs as in the paper's simulator (1 / its clock ratio).

    The original simulator ran its simulation at twice the wall clock (its
    clock ratio 0.5), so the paper world plays at ×2 by default.
    """
    return min(TIME_WARPS, key=lambda s: abs(s - 1.0 / max(paper_clock, 1e-9)))


class SimClock:
    """Turns frame time into control steps. ``alpha`` is how far the next step is (for drawing in between)."""

    def __init__(self, control_dt: float, time_warp: float = 1.0, max_steps_per_frame: int = 48,
                 max_frame_dt: float = 0.25) -> None:  # a 4 fps machine still runs at the chosen warp
        self.control_dt = float(control_dt)
        self.time_warp = float(time_warp)
        self.max_steps_per_frame = int(max_steps_per_frame)
        self.max_frame_dt = float(max_frame_dt)
        self.paused = False
        self._owed = 0.0  # simulated time owed, in control steps
        self._single = 0
        self.lagging = False  # the last frame owed more steps than it could run
        self.steps = 0

    @property
    def alpha(self) -> float:
        return min(max(self._owed, 0.0), 1.0)

    def set_time_warp(self, time_warp: float) -> None:
        self.time_warp = float(time_warp)

    def faster(self) -> float:
        i = min(TIME_WARPS.index(self._nearest()) + 1, len(TIME_WARPS) - 1)
        self.time_warp = TIME_WARPS[i]
        return self.time_warp

    def slower(self) -> float:
        i = max(TIME_WARPS.index(self._nearest()) - 1, 0)
        self.time_warp = TIME_WARPS[i]
        return self.time_warp

    def _nearest(self) -> float:
        return min(TIME_WARPS, key=lambda s: abs(s - self.time_warp))

    def single_step(self) -> None:
        """Run exactly one step at the next frame (pauses the clock)."""
        self.paused = True
        self._single += 1

    def reset(self) -> None:
        self._owed = 0.0
        self._single = 0

    def advance(self, frame_dt: float) -> int:
        """Control steps to run for a frame that lasted ``frame_dt`` seconds of wall time."""
        if self.paused:
            n, self._single = self._single, 0
            self._owed = 0.0
            self.steps += n
            return n
        dt = min(max(frame_dt, 0.0), self.max_frame_dt)
        self._owed += dt * self.time_warp / self.control_dt
        n = int(self._owed + 1e-9)
        self._owed -= n
        self.lagging = n > self.max_steps_per_frame
        if self.lagging:
            n = self.max_steps_per_frame
            self._owed = 0.0
        self.steps += n
        return n
