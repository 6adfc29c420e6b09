"""Boundary estimation and the observation vector, shared by the simulator and the robot link."""

from coil_lab.perception.boundary import (
    OBS_SIZE,
    BoundaryPerception,
    Perception,
    SensorConfig,
    SideEstimate,
    fit_side,
    observation_labels,
)

__all__ = ["OBS_SIZE", "BoundaryPerception", "Perception", "SensorConfig", "SideEstimate", "fit_side",
           "observation_labels"]
