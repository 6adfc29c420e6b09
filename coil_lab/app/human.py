"""The human driver: arrow keys / A-D (or a gamepad's stick) turn the wheel.

Holding a key turns the wheel towards full lock at ``rate`` degrees per
second of *simulated* time; letting go leaves the wheel where it is, so a
steady turn is held without tapping (``centre()`` — the ↓ / S key —
straightens it at ``return_rate``, or at once). So the feel is the same at
any simulation speed, and a run is reproducible from the key timeline. When
you take the wheel it starts at the angle the driver was steering, so a
takeover in a curve goes on turning. A gamepad's first axis sets the angle
directly.
"""

from __future__ import annotations


class HumanDriver:
    """A Driver whose steering comes from :meth:`set_input` (−1 right … +1 left)."""

    name = "you"

    def __init__(self, max_steer_deg: float = 80.0, rate: float = 150.0, return_rate: float = 300.0,
                 control_dt: float = 0.1) -> None:
        self.max_steer_deg = max_steer_deg
        self.rate = rate
        self.return_rate = return_rate
        self.control_dt = control_dt
        self.input = 0.0  # -1 .. 1, from keys
        self.analog: float | None = None  # -1 .. 1, from a gamepad (overrides keys)
        self.steering = 0.0
        self.centring = False

    def reset(self) -> None:
        self.steering = 0.0
        self.centring = False

    def set_input(self, value: float, analog: float | None = None) -> None:
        self.input = max(-1.0, min(1.0, float(value)))
        self.analog = analog
        if self.input != 0.0:
            self.centring = False

    def centre(self) -> None:
        """Straighten the wheel (over the next steps, at ``return_rate``)."""
        self.centring = True

    def act(self, observation=None, info=None) -> float:
        if self.analog is not None:
            self.steering = self.analog * self.max_steer_deg
            return self.steering
        if self.input != 0.0:
            target, rate = self.input * self.max_steer_deg, self.rate
        elif self.centring:
            target, rate = 0.0, self.return_rate
        else:
            return self.steering  # no key: the wheel stays where it is
        step = rate * self.control_dt
        self.steering += max(-step, min(step, target - self.steering))
        if self.centring and self.steering == 0.0:
            self.centring = False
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
