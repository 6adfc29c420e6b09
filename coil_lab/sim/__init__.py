"""The pymunk world: car, cones, contacts, fixed time step."""

from coil_lab.sim.world import BOUNDARY, CAR, CONE, LEFT, RIGHT, CarSpec, SimConfig, World

__all__ = ["BOUNDARY", "CAR", "CONE", "LEFT", "RIGHT", "CarSpec", "SimConfig", "World"]
