"""``EnvConfig``: everything that defines an environment, its dict form for files, and the named worlds.

The defaults are the ``paper`` world (:data:`WORLDS`; described in
:mod:`coil_lab.env.worlds`). A dict may name a world (``{"world": "classic",
...}``): its settings start from that world's and the rest of the dict
overrides them. A dict without a ``world`` key starts from the paper world,
except a complete dump written before worlds existed (its car has no
``steering`` entry): that one was the ``classic`` world, and is read as such so
that older model files keep their meaning.

Every setting has its range beside it (:func:`coil_lab.configs.ranged`), here
and in the sim, sensor and reward configs; :meth:`EnvConfig.from_dict` reads a
mapping with the one strict loader (:func:`coil_lab.configs.load`), so an
unknown key or a value out of range is refused in one line naming it, before
anything is built. :meth:`EnvConfig.coerce` takes an ``EnvConfig``, a dict or
``None``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

from coil_lab.configs import ConfigError, check_ranges, coerce, describe_range, load, ranged
from coil_lab.env.rewards import RewardConfig
from coil_lab.perception import SensorConfig
from coil_lab.sim import CarSpec, SimConfig


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines an environment; defaults reproduce the paper's original simulator."""

    sim: SimConfig = field(default_factory=SimConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    laps: int = ranged(3, 1, 1000, integer=True)
    # truncate after this many times the time 'laps' take at cruise speed
    time_limit_factor: float = ranged(2.5, 0, 100, lo_open=True)
    # Random start pose (seeded by reset): uniform lateral offset (m) and heading offset (deg), each ±.
    # 0 = the paper's fixed start; evaluation trials use a little so that trials differ.
    start_noise_m: float = ranged(0.0, 0, 10)
    start_noise_deg: float = ranged(0.0, 0, 90)
    world: str = "paper"  # the named world these settings started from (WORLDS)

    def __post_init__(self) -> None:
        check_ranges(self, "")
        for name, klass in (("sim", SimConfig), ("sensor", SensorConfig), ("reward", RewardConfig)):
            if not isinstance(getattr(self, name), klass):
                raise ConfigError(f"{name} must be a {klass.__name__}, got {type(getattr(self, name)).__name__}")
        if not isinstance(self.world, str):
            raise ConfigError(f"world must be a name, got {type(self.world).__name__}")

    @property
    def observation_size(self) -> int:
        return self.sensor.observation_size

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping | None) -> EnvConfig:
        """Inverse of :meth:`to_dict`; unknown keys or bad values raise a one-line ``ConfigError`` naming them."""
        if data is not None and not isinstance(data, Mapping):
            raise ConfigError(f"environment config must be a mapping, got {type(data).__name__}")
        data = dict(data or {})
        world = data.pop("world", None)
        if world is None:
            sim = data.get("sim")
            legacy = isinstance(sim, Mapping) and isinstance(sim.get("car"), Mapping) and "steering" not in sim["car"]
            world = "classic" if legacy else "paper"
        if not isinstance(world, str):
            raise ConfigError(f"world must be a name, got {type(world).__name__}")
        return load(cls, data, "", world_config(world))

    @classmethod
    def coerce(cls, value: EnvConfig | Mapping | None) -> EnvConfig:
        """An ``EnvConfig`` as it is, a dict read by :meth:`from_dict`, ``None`` as the paper world."""
        return coerce(cls, value, "environment config")


WORLDS: dict[str, EnvConfig] = {
    "paper": EnvConfig(),
    "classic": EnvConfig(
        sim=SimConfig(
            car=CarSpec(length=2.0, width=1.0, wheelbase=1.4, max_steer_deg=80.0, steering="rear", mass=150.0),
            speed=5.0, substeps=6, cone_radius=0.15, cone_mass=0.75, boundary_margin=0.07, paper_clock=1.0),
        sensor=SensorConfig(range=7.0),
        world="classic"),
}


def world_config(name: str = "paper", **overrides) -> EnvConfig:
    """The named world's environment config, with top-level fields replaced by ``overrides``."""
    try:
        config = WORLDS[name]
    except (KeyError, TypeError):
        raise ConfigError(f"unknown world {str(name)[:40]!r}; known worlds: {', '.join(WORLDS)}") from None
    return dataclasses.replace(config, **overrides) if overrides else config


__all__ = ["WORLDS", "CarSpec", "EnvConfig", "SensorConfig", "SimConfig", "world_config"]


def settings_table() -> str:
    """Every setting with its paper and classic value and its range, as the Markdown table in docs/environment.md
    (``python -c "from coil_lab.env.config import settings_table as t; print(t())"``)."""
    def fmt(x) -> str:
        return f"{x:g}" if isinstance(x, (int, float)) and not isinstance(x, bool) else str(x)

    def rows(paper, classic, where):
        for f in dataclasses.fields(paper):
            value, other = getattr(paper, f.name), getattr(classic, f.name)
            name = f"{where}.{f.name}" if where else f.name
            if dataclasses.is_dataclass(value):
                yield from rows(value, other, name)
                continue
            if "range" in f.metadata:
                allowed = describe_range(*f.metadata["range"])
            elif "choices" in f.metadata:
                allowed = "one of " + ", ".join(f.metadata["choices"])
            else:
                allowed = "a world's name (" + ", ".join(f"`{w}`" for w in WORLDS) + ")"
            yield f"| `{name}` | {fmt(value)} | {fmt(other)} | {allowed} |"

    head = "| setting | paper | classic | range |\n| --- | --- | --- | --- |\n"
    return head + "\n".join(rows(WORLDS["paper"], WORLDS["classic"], "")) + "\n"
