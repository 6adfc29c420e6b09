"""``EnvConfig``: everything that defines an environment, and its dict form for files.

The defaults are the ``paper`` world (see :mod:`coil_lab.env.worlds`). A dict
may name a world (``{"world": "classic", ...}``): its settings start from that
world's and the rest of the dict overrides them. A dict without a ``world``
key starts from the paper world, except a complete dump written before worlds
existed (its car has no ``steering`` entry): that one was the ``classic``
world, and is read as such so that older model files keep their meaning.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from coil_lab.env.rewards import RewardConfig
from coil_lab.perception import SensorConfig
from coil_lab.sim import CarSpec, SimConfig


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines an environment; defaults reproduce the paper's original simulator."""

    sim: SimConfig = field(default_factory=SimConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    laps: int = 3
    time_limit_factor: float = 2.5  # truncate after this many times the time 'laps' take at cruise speed
    # Random start pose (seeded by reset): uniform lateral offset (m) and heading offset (deg), each ±.
    # 0 = the paper's fixed start; evaluation trials use a little so that trials differ.
    start_noise_m: float = 0.0
    start_noise_deg: float = 0.0
    world: str = "paper"  # the named world these settings started from (coil_lab.env.worlds)

    def __post_init__(self) -> None:
        if not (isinstance(self.laps, int) and self.laps >= 1):
            raise ValueError(f"laps must be a whole number >= 1, got {self.laps!r}")
        if not (self.time_limit_factor > 0):
            raise ValueError(f"time_limit_factor must be > 0, got {self.time_limit_factor!r}")
        if not (self.start_noise_m >= 0 and self.start_noise_deg >= 0):
            raise ValueError("start_noise_m and start_noise_deg must be >= 0")

    @property
    def observation_size(self) -> int:
        return self.sensor.observation_size

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> EnvConfig:
        """Inverse of :meth:`to_dict`; unknown keys or bad values raise a ``ValueError`` naming them."""
        from coil_lab.env.worlds import world_config

        if data is not None and not isinstance(data, dict):
            raise ValueError(f"environment config must be a mapping, got {type(data).__name__}")
        data = dict(data or {})
        world = data.pop("world", None)
        if world is None:
            sim = data.get("sim")
            legacy = isinstance(sim, dict) and isinstance(sim.get("car"), dict) and "steering" not in sim["car"]
            world = "classic" if legacy else "paper"
        base = world_config(str(world))
        return _merge(base, data)


def _fields(klass) -> set[str]:
    return {f.name for f in dataclasses.fields(klass)}


def _replace(obj, values, where: str):
    if not isinstance(values, dict):
        raise ValueError(f"{where} settings must be a mapping, got {type(values).__name__}")
    unknown = sorted(set(values) - _fields(type(obj)))
    if unknown:
        raise ValueError(f"unknown {where} setting(s): {', '.join(map(str, unknown))}")
    try:
        return dataclasses.replace(obj, **values)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"bad {where} setting: {exc}") from None


def _merge(base: EnvConfig, data: dict) -> EnvConfig:
    data = dict(data)
    sim = data.pop("sim", None)
    if sim is not None:
        if not isinstance(sim, dict):
            raise ValueError(f"sim settings must be a mapping, got {type(sim).__name__}")
        sim = dict(sim)
        car = sim.pop("car", None)
        new_sim = _replace(base.sim, sim, "sim")
        if car is not None:
            new_sim = dataclasses.replace(new_sim, car=_replace(base.sim.car, car, "sim.car"))
        base = dataclasses.replace(base, sim=new_sim)
    for key in ("sensor", "reward"):
        if key in data:
            base = dataclasses.replace(base, **{key: _replace(getattr(base, key), data.pop(key), key)})
    return _replace(base, data, "environment")


__all__ = ["CarSpec", "EnvConfig", "SensorConfig", "SimConfig"]
