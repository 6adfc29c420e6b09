"""Named worlds: the car, its dynamics, the cones and the sensor that make a task what it is.

``paper`` (the default)
    The original COIL simulator (its public code): a 0.94 x 0.41 car whose
    wheelbase L = 2 enters only the turning model R = L / sin δ, δ ≤ 80°
    (tightest circle 2.03); 1 m/s; a 1/30 s control period; cones 0.19
    across; off the track when the car's centre is within 0.25 of a
    boundary; a view of 7.03 at ±60°. Lap times are also reported on the
    paper's clock (half the simulated time). Its tracks are ``train`` and
    ``test``.
``classic``
    COIL Lab's first world: a 2 x 1 car, rear-axle steering R = L / tan δ with
    L = 1.4 (tightest circle 0.25), 5 m/s, a 0.1 s control period, cones 0.3
    across, a view of 7 at ±60°. Its tracks are ``classic-train`` and
    ``classic-test``. Models trained before worlds existed are classic.

A model file records the world it was trained in; loading it into another
world is refused (:func:`world_mismatch`).
"""

from __future__ import annotations

import dataclasses

from coil_lab.env.config import WORLDS, EnvConfig, world_config  # the worlds are configs: defined there

# The track sets each world was built with (names in tracks/sets.json).
WORLD_TRACKS = {"paper": ("train", "test"), "classic": ("classic-train", "classic-test")}


def world_names() -> list[str]:
    return list(WORLDS)


def physics_of(config: EnvConfig) -> dict:
    """What a trained driver depends on: the car, its dynamics and the sensor (not the reward or the laps)."""
    return {"sim": dataclasses.asdict(config.sim), "sensor": dataclasses.asdict(config.sensor)}


def world_name(config: EnvConfig) -> str:
    """The world's name, or "NAME (modified: field, ...)" when the physics differ from the named world's."""
    base = WORLDS.get(config.world)
    if base is None:
        return config.world
    diff = _differences(physics_of(base), physics_of(config))
    return config.world if not diff else f"{config.world} (modified: {', '.join(diff)})"


def world_mismatch(trained: EnvConfig, target: EnvConfig) -> str | None:
    """None when a driver trained in ``trained`` may drive in ``target``; else a message naming both worlds."""
    diff = _differences(physics_of(trained), physics_of(target))
    if not diff:
        return None
    return (f"it was trained in the {world_name(trained)} world and this is the {world_name(target)} world "
            f"(they differ in {', '.join(diff[:6])}{' …' if len(diff) > 6 else ''})")


def _differences(a: dict, b: dict, prefix: str = "") -> list[str]:
    out = []
    for key in sorted(set(a) | set(b)):
        va, vb = a.get(key), b.get(key)
        if isinstance(va, dict) and isinstance(vb, dict):
            out.extend(_differences(va, vb, f"{prefix}{key}."))
        elif va != vb:
            out.append(f"{prefix}{key}")
    return out


__all__ = ["WORLDS", "WORLD_TRACKS", "physics_of", "world_config", "world_mismatch", "world_name", "world_names"]
