"""Every safety-relevant value of the robot link, in one table: finite and in range, or refused in one line.

The command line (``robot``, ``virtual-robot``, ``transfer``, ``robot-bridge``,
``robot-estop``) and the config file (``robot.json``, :class:`~coil_lab.robot.config.RobotConfig`)
check through :func:`check`, so a value cannot switch a limit off: ``inf``,
``nan`` and ``1e308`` are refused with the valid range in the message
(``--watchdog inf: must be a finite number in (0, 2] s``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from coil_lab.errors import UserError


class LimitError(ValueError):
    """A value out of its range (one line naming it and the range)."""


@dataclass(frozen=True)
class Limit:
    lo: float
    hi: float
    unit: str = ""
    lo_open: bool = False  # True: lo itself is refused (a value must be > lo)
    zero_means: str = ""  # 0 is also accepted and means this (automatic)
    integer: bool = False
    allow_inf: bool = False  # +inf accepted (a duration: "until stopped")

    def describe(self) -> str:
        lo = "(" if self.lo_open else "["
        unit = f" {self.unit}" if self.unit else ""
        kind = "an integer" if self.integer else "a finite number"
        text = f"{kind} in {lo}{self.lo:g}, {self.hi:g}]{unit}"
        if self.zero_means:
            text += f", or 0 ({self.zero_means})"
        if self.allow_inf:
            text += ", or inf (no limit)"
        return text

    def ok(self, value) -> bool:
        try:
            v = float(value)
        except (TypeError, ValueError, OverflowError):
            return False
        if isinstance(value, bool):
            return False
        if self.allow_inf and v == math.inf:
            return True
        if not math.isfinite(v):
            return False
        if self.integer and v != int(v):
            return False
        if self.zero_means and v == 0:
            return True
        return (v > self.lo if self.lo_open else v >= self.lo) and v <= self.hi


MAX_WATCHDOG_S = 2.0  # a watchdog above this lets a blind or silent robot drive too far to be a watchdog
MAX_ROBOT_TIMEOUT_S = 2.0
A1_SAMPLE_US = (100, 1000)  # GET_SAMPLERATE's standard-scan period an A1 may report (it gives 125-500 µs)

LIMITS: dict[str, Limit] = {
    # the link (robot / robot.json)
    "watchdog_s": Limit(0.0, MAX_WATCHDOG_S, "s", lo_open=True),
    "speed": Limit(0.0, 10.0, "m/s", lo_open=True),
    "max_speed": Limit(0.0, 10.0, "m/s", lo_open=True),
    "max_yaw_rate": Limit(0.0, 20.0, "rad/s", lo_open=True),
    "scale": Limit(0.0, 100.0, "m per simulated unit", lo_open=True, zero_means="automatic"),
    "cone_radius_m": Limit(0.0, 1.0, "m", lo_open=True, zero_means="the world's x scale"),
    "left_radius_m": Limit(0.0, 1.0, "m", lo_open=True, zero_means="unused"),
    "right_radius_m": Limit(0.0, 1.0, "m", lo_open=True, zero_means="unused"),
    "mount.x_m": Limit(-2.0, 2.0, "m"),
    "mount.y_m": Limit(-2.0, 2.0, "m"),
    "mount.yaw_deg": Limit(-360.0, 360.0, "degrees"),
    "duration_s": Limit(0.0, 1e9, "s", lo_open=True, allow_inf=True),
    # the robot side (robot-bridge, virtual-robot)
    "timeout_s": Limit(0.0, MAX_ROBOT_TIMEOUT_S, "s", lo_open=True),
    "time_scale": Limit(0.0, 100.0, "simulated s per wall s", lo_open=True),
    "port": Limit(0, 65535, integer=True),
    "noise_m": Limit(0.0, 1.0, "m"),
    "dropout": Limit(0.0, 0.99999999, "(a probability below 1)"),
    "samples": Limit(16, 8000, "samples a rotation", integer=True),
    "scan_hz": Limit(0.5, 50.0, "Hz"),
    "laps": Limit(0, 1000, integer=True, zero_means="until stopped"),
    # transfer, robot-estop
    "attempts": Limit(1, 1000, integer=True),
    "transfer_laps": Limit(1, 1000, integer=True),
    "estop_wait_s": Limit(0.0, 60.0, "s", lo_open=True),
    "sample_us": Limit(*A1_SAMPLE_US, "µs a sample (the A1's standard scan: 125-500)"),
}


def problem(name: str, value, label: str | None = None) -> str | None:
    """Why ``value`` is not a valid ``name`` (one line: the value and the valid range), or None."""
    lim = LIMITS[name]
    if lim.ok(value):
        return None
    shown = f"{value:g}" if isinstance(value, float) else repr(value)
    return f"{label or name} {shown}: must be {lim.describe()}"


def check(name: str, value, label: str | None = None):
    """``value`` when it is a valid ``name``; else :class:`LimitError` (one line)."""
    why = problem(name, value, label)
    if why:
        raise LimitError(why)
    return value


def check_cli(flag: str, value, name: str):
    """:func:`check` for a command-line flag (None = not given): a :class:`~coil_lab.errors.UserError`."""
    if value is None:
        return None

    why = problem(name, value, flag)
    if why:
        raise UserError(why)
    return value
