"""The track rules of a world: the car's and the sensor's figures, handed down to :mod:`coil_lab.tracks`.

:mod:`coil_lab.tracks` is the ground floor and imports nothing above it, so the
environment, which knows the car (:mod:`coil_lab.sim`) and the sensor
(:mod:`coil_lab.perception`), makes the :class:`~coil_lab.tracks.TrackRules`
a track is validated against.
"""

from __future__ import annotations

from coil_lab.env.config import EnvConfig, world_config
from coil_lab.sim.steering import min_turn_radius
from coil_lab.tracks.validate import TrackRules


def track_rules(config: EnvConfig | None = None) -> TrackRules:
    """The rules for the car and sensor of ``config`` (default: the paper world's)."""
    config = config or EnvConfig()
    sim, car = config.sim, config.sim.car
    return TrackRules.for_car(
        car_width=car.width,
        cone_radius=sim.cone_radius,
        boundary_margin=sim.boundary_margin,
        min_turn_radius=min_turn_radius(car),
        sensor_range=config.sensor.range,
        fov_deg=config.sensor.fov_deg,
    )


def world_track_rules(world: str = "paper") -> TrackRules:
    """The rules for a named world (``paper``, ``classic``)."""
    return track_rules(world_config(world))
