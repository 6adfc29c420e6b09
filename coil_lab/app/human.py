"""The human driver: arrow keys / A-D (or a gamepad's stick) turn the wheel.

Keyboard steering a student can hold, at any simulation speed (every rate is
in *simulated* seconds, so a run is reproducible from the key timeline):

* a **tap** turns the wheel ``tap_deg`` at once (the key went down and up
  between two steps and still did something);
* **holding** a key turns it towards full lock, slowly at first (``rate``)
  and faster the longer it is held (up to ``max_rate`` after ``ramp_s``), so
  a short hold is a small correction and a long one a hairpin;
* **letting go** returns the wheel to the centre at ``return_rate``, as a
  car's wheel does; ``centre()`` (↓ / S) straightens it at once.

The rates (20°/s, up to 40°/s after 1 s held, back to the centre at 90°/s) were chosen with a scripted
first-timer who looks 5 times a second and acts on what it saw 0.2 s before (``tests/helpers/scripted_human.py``;
``benchmarks/scripted_human_laps.py`` prints the table): with the old wheel (up to 100°/s, back at 30°/s) it
swung from lock to lock and crashed at ×2 on all 5 tracks, as the issue's tester did (issue 28); with these it
laps all 5 at ×1 and ×2. A quick return is what damps a late driver: the wheel comes back as soon as they let go.

The **sensitivity** (``,`` softer, ``.`` sharper in the app; saved like the UI scale) multiplies how far a
tap and a hold turn the wheel, and how much lock a gamepad's stick or the mouse gives at full throw: at ×0.5 a
hold turns half as fast and a full stick gives half the lock. The return to the centre is the car's own and
does not change.

When you take the wheel (H or T, or the sidebar's button) it starts at the angle
the driver was steering and stays there until you use a steering key, so a
takeover in a curve goes on turning. A gamepad's first axis sets the angle
directly.
"""

from __future__ import annotations

SENSITIVITY_STEPS = (0.35, 0.5, 0.7, 0.85, 1.0, 1.2, 1.4, 1.7, 2.0)  # what , and . step through
SENSITIVITY_RANGE = (SENSITIVITY_STEPS[0], SENSITIVITY_STEPS[-1])  # = settings.STEER_SENSITIVITY_RANGE


class HumanDriver:
    """A Driver whose steering comes from :meth:`set_input` (−1 right … +1 left) and :meth:`nudge`."""

    name = "you"

    def __init__(self, max_steer_deg: float, rate: float = 20.0, max_rate: float = 40.0,
                 ramp_s: float = 1.0, return_rate: float = 90.0, tap_deg: float = 5.0,
                 control_dt: float = 0.1, sensitivity: float = 1.0) -> None:
        self.max_steer_deg = max_steer_deg
        self.rate, self.max_rate, self.ramp_s = rate, max_rate, ramp_s
        self.return_rate = return_rate
        self.tap_deg = tap_deg
        self.control_dt = control_dt
        self.sensitivity = sensitivity  # × the rates, the tap and the stick's lock (not the return)
        self.input = 0.0  # -1 .. 1, from keys
        self.analog: float | None = None  # -1 .. 1, from a gamepad or the mouse (overrides keys)
        self.steering = 0.0
        self.centring = False
        self.self_centring = False  # after a steering key: a released wheel returns to the centre
        self.held_s = 0.0  # simulated seconds the current key has been held

    def reset(self) -> None:
        self.steering = 0.0
        self.centring = False
        self.self_centring = False
        self.held_s = 0.0

    def set_input(self, value: float, analog: float | None = None) -> None:
        value = max(-1.0, min(1.0, float(value)))
        if value != self.input:
            self.held_s = 0.0
        self.input = value
        self.analog = analog
        if self.input != 0.0:
            self.centring = False
            self.self_centring = True

    def nudge(self, direction: float) -> None:
        """A steering key went down: the wheel turns ``tap_deg`` that way at once."""
        limit = self.max_steer_deg
        tap = self.tap_deg * self.sensitivity
        self.steering = max(-limit, min(limit, self.steering + (1.0 if direction > 0 else -1.0) * tap))
        self.self_centring = True
        self.centring = False

    def centre(self) -> None:
        """Straighten the wheel at once (↓ / S)."""
        self.steering = 0.0
        self.centring = False

    def act(self, observation=None, info=None) -> float:
        if self.analog is not None:
            value = max(-1.0, min(1.0, self.analog * self.sensitivity))
            self.steering = value * self.max_steer_deg
            return self.steering
        dt = self.control_dt
        if self.input != 0.0:
            self.held_s += dt
            target = self.input * self.max_steer_deg
            rate = (self.rate + (self.max_rate - self.rate) * min(1.0, self.held_s / self.ramp_s)) * self.sensitivity
            if self.steering * self.input < 0:  # counter-steering: at least as fast as the wheel returns
                rate = max(rate, self.return_rate)
        elif self.self_centring:
            target, rate = 0.0, self.return_rate
        else:
            return self.steering  # taken over and not yet steered: the wheel stays where the driver had it
        step = rate * dt
        self.steering += max(-step, min(step, target - self.steering))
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
