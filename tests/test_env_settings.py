"""One validation of environment settings: every physical and sensor field has a range, a config out of it is
refused in one line naming the field and the value, and a model file whose metadata holds one is refused by every
consumer (eval, the app's watch and compare, the robot, the lessons) before anything is built."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from coil_lab.agents.modelfile import ModelFileError, check_world, read_metadata, trained_config
from coil_lab.configs import ConfigError, load
from coil_lab.env import EnvConfig
from coil_lab.env.worlds import WORLDS
from coil_lab.sim import SimConfig

ROOT = Path(__file__).resolve().parents[1]

# (where, field, a value out of range): the hostile settings of issue 21 and one per other field.
OUT_OF_RANGE = [
    ("sim", "ground_damping", -0.5), ("sim", "ground_damping", 1.5), ("sim", "substeps", 10**6),
    ("sim", "substeps", 0), ("sim", "physics_dt", 0.0), ("sim", "physics_dt", 10.0), ("sim", "speed", 1e9),
    ("sim", "speed", -1.0), ("sim", "cone_radius", 0), ("sim", "cone_mass", float("nan")),
    ("sim", "boundary_margin", -1), ("sim", "paper_clock", 0), ("sim.car", "max_steer_deg", 90.0),
    ("sim.car", "wheelbase", -1.0), ("sim.car", "length", 1e9), ("sim.car", "mass", 0),
    ("sim.car", "steering", "sideways"),
    ("sensor", "spline_resolution", 10**8), ("sensor", "spline_resolution", 0), ("sensor", "range", 1e9),
    ("sensor", "fov_deg", 270), ("sensor", "samples_per_side", 10**6), ("sensor", "theta_scale_deg", 0),
    ("reward", "ewma_alpha", 0), ("reward", "finish", "never"), ("reward", "c1", float("inf")),
    ("", "laps", 10**9), ("", "laps", 0), ("", "time_limit_factor", 1e9), ("", "time_limit_factor", 0),
    ("", "start_noise_m", -1), ("", "start_noise_deg", 180),
]


def _nested(where: str, key: str, value) -> dict:
    data: dict = {key: value}
    for part in reversed([p for p in where.split(".") if p]):
        data = {part: data}
    return data


@pytest.mark.parametrize(("where", "key", "value"), OUT_OF_RANGE)
def test_every_setting_out_of_range_is_refused_in_one_line_naming_it(where, key, value):
    with pytest.raises(ConfigError) as exc:
        EnvConfig.from_dict(_nested(where, key, value))
    msg = str(exc.value)
    name = f"{where}.{key}" if where else key
    assert "\n" not in msg and f"{name} = " in msg and "must be" in msg, msg


def test_a_config_built_in_code_is_held_to_the_same_ranges():
    with pytest.raises(ConfigError, match="sim.ground_damping = -0.5"):
        SimConfig(ground_damping=-0.5)
    with pytest.raises(ConfigError, match="laps = 0"):
        EnvConfig(laps=0)


def test_the_named_worlds_are_in_range_and_round_trip():
    for config in WORLDS.values():
        assert EnvConfig.from_dict(config.to_dict()) == config
        assert EnvConfig.coerce(config) is config and EnvConfig.coerce(config.to_dict()) == config
    assert EnvConfig.coerce(None) == EnvConfig()
    with pytest.raises(ConfigError, match="expected a EnvConfig or a mapping"):
        EnvConfig.coerce(3)


def test_unknown_keys_are_named_with_the_known_ones():
    with pytest.raises(ConfigError) as exc:
        EnvConfig.from_dict({"sim": {"gravity": 9.8}})
    assert "sim: unknown setting(s) gravity; known: boundary_margin" in str(exc.value)
    with pytest.raises(ConfigError, match="must be a mapping"):
        load(SimConfig, [1, 2], "sim")


def _hostile_model(tmp_path, where, key, value) -> Path:
    """The shipped COIL model's weights with metadata whose environment has one setting out of range."""
    meta = json.loads((ROOT / "models" / "coil.json").read_text())
    section = meta["env"]["config"]
    for part in [p for p in where.split(".") if p]:
        section = section[part]
    section[key] = value
    stem = tmp_path / f"hostile-{key}"
    shutil.copy(ROOT / "models" / "coil.zip", stem.with_suffix(".zip"))
    stem.with_suffix(".json").write_text(json.dumps(meta))
    return stem


HOSTILE = [("sim", "ground_damping", -0.5), ("sensor", "spline_resolution", 10**8), ("sim", "substeps", 10**6),
           ("", "laps", 10**9)]


@pytest.mark.parametrize(("where", "key", "value"), HOSTILE)
def test_a_hostile_model_is_refused_by_the_metadata_reader_and_every_consumer(tmp_path, where, key, value):
    stem = _hostile_model(tmp_path, where, key, value)
    with pytest.raises(ModelFileError) as exc:
        read_metadata(stem)
    msg = str(exc.value)
    assert "\n" not in msg and f"env.config: {where + '.' if where else ''}{key} = " in msg
    # the one reading of a model's world, for code that has the metadata already
    meta = json.loads(stem.with_suffix(".json").read_text())
    with pytest.raises(ModelFileError, match=key):
        trained_config(meta)
    with pytest.raises(ModelFileError, match=key):
        check_world(meta, EnvConfig())


@pytest.mark.parametrize(("where", "key", "value"), HOSTILE[:2])
def test_eval_refuses_a_hostile_model_in_one_line(tmp_path, capsys, where, key, value):
    from coil_lab.cli import main

    stem = _hostile_model(tmp_path, where, key, value)
    assert main(["eval", "--policy", str(stem), "--tracks", "oval", "--trials", "1", "--laps", "1",
                 "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err and f"{key} = " in err


@pytest.mark.parametrize(("where", "key", "value"), HOSTILE[:2])
def test_watch_falls_back_to_the_centre_guide_saying_why(tmp_path, where, key, value):
    from coil_lab.app.driver_choices import load_driver, model_world

    choice = load_driver(str(stem := _hostile_model(tmp_path, where, key, value)))
    assert choice.note and f"{key} = " in choice.note and "centre guide drives instead" in choice.note
    assert model_world(choice) is None  # the app builds the track's or the paper world, not the file's
    assert str(stem) in choice.note


def test_the_robot_and_the_lessons_read_a_models_world_the_same_way(tmp_path):
    from coil_lab.lessons.catalog import world_of_model
    from coil_lab.robot.config import world_for

    assert world_of_model(str(ROOT / "models" / "coil.zip")) == "paper"
    assert world_for(policy=str(ROOT / "models" / "classic-coil.zip")).world == "classic"
    stem = _hostile_model(tmp_path, "sim", "ground_damping", -0.5)
    assert world_of_model(str(stem.with_suffix(".zip"))) is None
    assert world_for(policy=str(stem)) == WORLDS["paper"]  # load_policy then refuses the model in one line


def test_the_manual_lists_every_setting_with_its_range():
    from coil_lab.env.config import settings_table

    assert settings_table() in (ROOT / "docs" / "environment.md").read_text(encoding="utf-8")


def test_a_speed_is_the_cars_and_the_apps_time_warp_has_its_own_name():
    import dataclasses as dc

    from coil_lab.app.app import AppOptions
    from coil_lab.cli import build_parser
    from coil_lab.cli.app import options_from_args

    assert "speed" not in {f.name for f in dc.fields(AppOptions)}
    for flag in ("--time-warp", "--speed"):  # the new name, and the old one still taken
        args = build_parser().parse_args(["watch", "--track", "lagoon", flag, "4"])
        assert options_from_args(args).time_warp == 4.0


def test_the_steering_limit_comes_from_the_config():
    from coil_lab.agents.modelfile import box_action
    from coil_lab.env import ConeTrackEnv
    from coil_lab.env.wrappers import GuideObservation

    config = EnvConfig.from_dict({"sim": {"car": {"max_steer_deg": 30.0}}})
    assert box_action(config.sim.car.max_steer_deg)["high_deg"] == 30.0
    env = GuideObservation(ConeTrackEnv(tracks="lagoon", config=config), ["centre"])
    assert env.max_steer_deg == 30.0
