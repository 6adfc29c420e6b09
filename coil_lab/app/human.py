"""The human driver: arrow keys / A-D (or a gamepad's stick) turn the wheel.

Holding a key turns the wheel towards full lock at ``rate`` degrees per
second of *simulated* time; letting go returns it to centre at ``return_rate``.
So the feel is the same at any simulation speed, and a run is reproducible
from the key timeline. A gamepad's first axis sets the angle directly.
"""

from __future__ import annotations


class HumanDriver:
    """A Driver whose steering comes from :meth:`set_input` (−1 right … +1 left)."""

    name = "you"

    def __init__(self, max_steer_deg: float = 80.0, rate: float = 150.0, return_rate: float = 250.0,
                 control_dt: float = 0.1) -> None:
        self.max_steer_deg = max_steer_deg
        self.rate = rate
        self.return_rate = return_rate
        self.control_dt = control_dt
        self.input = 0.0  # -1 .. 1, from keys
        self.analog: float | None = None  # -1 .. 1, from a gamepad (overrides keys)
        self.steering = 0.0

    def reset(self) -> None:
        self.steering = 0.0

    def set_input(self, value: float, analog: float | None = None) -> None:
        self.input = max(-1.0, min(1.0, float(value)))
        self.analog = analog

    def act(self, observation=None, info=None) -> float:
        if self.analog is not None:
            self.steering = self.analog * self.max_steer_deg
            return self.steering
        target = self.input * self.max_steer_deg
        rate = self.rate if self.input != 0.0 else self.return_rate
        step = rate * self.control_dt
        delta = target - self.steering
        self.steering += max(-step, min(step, delta))
        return self.steering


def key_input(pressed, left_keys, right_keys) -> float:
    """−1 … +1 from the keyboard state (left positive, as the steering angle)."""
    left = any(pressed[k] for k in left_keys)
    right = any(pressed[k] for k in right_keys)
    return float(left) - float(right)


def stick_input(joystick, deadzone: float = 0.12) -> float | None:
    """The first axis of a gamepad as −1 … +1 (stick left = steer left), None inside the dead zone."""
    try:
        x = float(joystick.get_axis(0))
    except Exception:  # noqa: BLE001 - a gamepad unplugged mid-frame
        return None
    if abs(x) < deadzone:
        return None
    return -x
