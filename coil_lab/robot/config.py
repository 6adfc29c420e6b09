"""The robot link's settings: the sim-to-real scale, the robot's speed, cones, lidar mount and safety limits.

The scale is explicit: ``scale`` metres on the real track per simulated unit.
A policy trained in the simulated world sees the real track shrunk or
stretched by it: cone positions from the lidar are divided by ``scale``
before perception, the cone radius the circle fit uses is the world's times
``scale``, and the car's wheelbase in the (v, ω) command is the world's
times ``scale``. ``scale = 0`` (the default) means "speed / the world's
cruise speed": time then runs as in training (one simulated second per real
second), so a 1 unit/s world at the paper robot's 0.15 m/s gives 0.15 m per
unit. Every value can be given in a JSON file (``--config robot.json``) and
on the command line; the link prints the values it uses at start.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from coil_lab.agents.modelfile import ModelFileError, find_model, read_metadata, trained_config
from coil_lab.configs import load
from coil_lab.env.worlds import world_config
from coil_lab.fileio import read_small_json
from coil_lab.robot.command import DEFAULT_MAX_SPEED, DEFAULT_MAX_YAW_RATE
from coil_lab.robot.cones import LidarMount
from coil_lab.robot.limits import check

PAPER_ROBOT_SPEED = 0.15  # m/s, the paper's robot (§3.2)


@dataclass(frozen=True)
class RobotConfig:
    """Robot-side settings, in metres and seconds on the real track."""

    speed: float = PAPER_ROBOT_SPEED  # m/s forward, constant (as in training)
    scale: float = 0.0  # metres per simulated unit; 0 = speed / world speed (time runs as in training)
    classify: str = "side"  # cones left/right: "side" (relative to the direction of travel) or "size"
    cone_radius_m: float = 0.0  # 0 = the world's cone radius x scale
    left_radius_m: float = 0.0  # "size" mode
    right_radius_m: float = 0.0
    mount: LidarMount = field(default_factory=LidarMount)
    watchdog_s: float = 0.3  # no valid scan for this long -> stop
    max_speed: float = DEFAULT_MAX_SPEED  # m/s: the link clamps to it, the robot side refuses beyond it
    max_yaw_rate: float = DEFAULT_MAX_YAW_RATE  # rad/s, likewise

    def __post_init__(self) -> None:
        for name in ("speed", "scale", "watchdog_s", "max_speed", "max_yaw_rate", "cone_radius_m",
                     "left_radius_m", "right_radius_m"):
            check(name, getattr(self, name), f"robot setting {name}")  # finite and in range, or one line
        if not isinstance(self.mount, LidarMount):
            raise ValueError(f"robot setting mount must be X,Y,YAW (a LidarMount), got {self.mount!r}")
        if self.classify not in ("side", "size"):
            raise ValueError(f"robot setting classify must be 'side' or 'size', got {self.classify!r}")
        if self.classify == "size" and not (self.left_radius_m > 0 and self.right_radius_m > 0
                                            and self.left_radius_m != self.right_radius_m):
            raise ValueError("robot setting classify 'size' needs two different cone radii > 0 "
                             f"(left_radius_m {self.left_radius_m:g}, right_radius_m {self.right_radius_m:g}; "
                             "--cone-sizes LEFT,RIGHT)")

    def scale_for(self, env_config) -> float:
        """Metres per simulated unit for this world."""
        return self.scale if self.scale > 0 else self.speed / env_config.sim.speed

    def resolved(self, env_config) -> RobotConfig:
        """The same settings with ``scale`` and ``cone_radius_m`` filled in for a world."""
        scale = self.scale_for(env_config)
        radius = self.cone_radius_m or env_config.sim.cone_radius * scale
        return dataclasses.replace(self, scale=scale, cone_radius_m=radius)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def load_robot_config(path: str | None, **overrides) -> RobotConfig:
    """Settings from a JSON file (keys of :class:`RobotConfig`; ``mount`` a dict), then ``overrides`` (None = keep)."""
    data: dict = {}
    if path:
        try:
            data = read_small_json(path, "robot config")  # a regular file only: never a FIFO or /dev/zero
        except ValueError as exc:
            raise ValueError(f"robot config {path}: {exc}") from None
        if not isinstance(data, dict):
            raise ValueError(f"robot config {path}: expected a JSON object")
    config = load(RobotConfig, data, source=f"robot config {path}")  # the one strict loader (coil_lab.configs)
    try:
        return dataclasses.replace(config, **{k: v for k, v in overrides.items() if v is not None})
    except TypeError as exc:
        raise ValueError(f"robot config: {exc}") from None


def world_for(world: str | None = None, policy: str | None = None):
    """The :class:`~coil_lab.env.EnvConfig` the link runs in: ``world`` by name, else the model's own
    (from its metadata), else the default world."""
    if world:
        return world_config(world)
    if policy and not policy.startswith("guide:"):
        spec = policy[3:] if policy.startswith("bc:") else policy
        spec = spec[len("model:"):] if spec.startswith("model:") else spec
        try:
            trained = trained_config(read_metadata(find_model(spec)))  # the one reading of a model's world
        except (ModelFileError, OSError):  # load_policy reports a bad or missing model itself, in one line
            trained = None
        if trained is not None:
            return trained
    return world_config()
