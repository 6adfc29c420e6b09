"""The car's steering model: how a steering angle becomes a turn, and back.

Two references of the kinematic bicycle model are offered (``CarSpec.steering``):

``"front"`` — the original COIL simulator's model
    R = L / sin δ. The car's centre moves along its heading and turns at
    ω = v · sin δ / L. With L = 2 and δ ≤ 80° the tightest circle has a
    radius of L / sin 80° ≈ 2.03.
``"rear"`` — the rear-axle model
    R = L / tan δ for the rear axle, which sits ``wheelbase / 2`` behind the
    body's centre: ω = v · tan δ / L, and the centre has a sideways velocity
    ω · L / 2 as well.

The simulator (:mod:`coil_lab.sim.world`), the guides' pure pursuit and the
robot link's (v, ω) command all call these functions, so a steering angle
means the same turn everywhere.
"""

from __future__ import annotations

import math

STEERING_MODELS = ("front", "rear")


def _check(model: str) -> None:
    if model not in STEERING_MODELS:
        raise ValueError(f"unknown steering model {model!r}; expected one of {', '.join(STEERING_MODELS)}")


def curvature(steering_deg: float, car) -> float:
    """Signed curvature (1/m, positive = left) of the reference point's path at a steering angle."""
    _check(car.steering)
    delta = math.radians(steering_deg)
    f = math.sin(delta) if car.steering == "front" else math.tan(delta)
    return f / car.wheelbase


def yaw_rate(speed: float, steering_deg: float, car) -> float:
    """Angular velocity (rad/s, positive = left) of the car at ``speed`` (m/s) and a steering angle."""
    return speed * curvature(steering_deg, car)


def lateral_offset(car) -> float:
    """Distance from the body's centre back to the point that moves along the heading (0 for "front")."""
    _check(car.steering)
    return 0.0 if car.steering == "front" else car.wheelbase / 2.0


def steering_for_curvature(kappa: float, car) -> float:
    """The steering angle (degrees, clipped to the car's maximum) that drives a path of curvature ``kappa``."""
    _check(car.steering)
    x = kappa * car.wheelbase
    if car.steering == "front":
        delta = math.degrees(math.asin(max(-1.0, min(1.0, x))))
    else:
        delta = math.degrees(math.atan(x))
    limit = car.max_steer_deg
    return max(-limit, min(limit, delta))


def min_turn_radius(car) -> float:
    """Radius (m) of the tightest circle the reference point can drive, at full lock."""
    k = abs(curvature(car.max_steer_deg, car))
    return math.inf if k == 0 else 1.0 / k


def command(speed: float, steering_deg: float, car) -> tuple[float, float]:
    """(v, ω): forward speed (m/s) and yaw rate (rad/s) for a steering angle, clipped to the car's maximum."""
    limit = car.max_steer_deg
    steer = max(-limit, min(limit, float(steering_deg)))
    return float(speed), yaw_rate(speed, steer, car)
