import math

import gymnasium as gym
import numpy as np
import pytest

import coil_lab  # noqa: F401
from coil_lab.env import ConeTrackEnv, EnvConfig
from coil_lab.env.oracle import CentreLineOracle
from coil_lab.tracks import track_names
from tests.helpers import make_env, run_episode


def test_readme_example():
    env = gym.make("CoilLab/ConeTrack-v1", tracks="train", render_mode=None)
    obs, info = env.reset(seed=0)
    assert obs.shape == (20,) and obs.dtype == np.float32 and np.all(np.abs(obs) <= 1)
    obs, r, terminated, truncated, info = env.step([12.5])
    assert info["steering_deg"] == 12.5
    assert set(info["reward_terms"]) >= {"omega1", "omega2", "omega3", "total"}
    assert info["reward_terms"]["total"] == pytest.approx(r)
    assert env.action_space.low[0] == -80 and env.action_space.high[0] == 80


@pytest.mark.slow
def test_gymnasium_and_sb3_checkers_pass():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = ConeTrackEnv(tracks="train")
    with pytest.warns(UserWarning):  # both recommend a [-1, 1] action space; the paper's is degrees
        check_env(env)
    with pytest.warns(UserWarning):
        sb3_check_env(env)


@pytest.mark.parametrize("name", track_names()[:10])
def test_scripted_centre_line_driver_laps_every_shipped_track(name):
    env = make_env(tracks=name)
    steps, total, info, _ = run_episode(env, CentreLineOracle(env))
    assert info["crash"] is None and info["is_success"]
    assert info["laps"] == 3 and len(info["lap_times"]) == 3
    length = env.unwrapped.track.length
    assert info["distance"] == pytest.approx(3 * length, abs=1.0)
    # Lap time ~ lap length / speed (the oracle drives near the centre line); the paper's clock shows half.
    sim = env.unwrapped.config.sim
    for t, paper in zip(info["lap_times"], info["paper_lap_times"], strict=False):
        assert t == pytest.approx(length / sim.speed, rel=0.05)
        assert paper == pytest.approx(t * 0.5)


def test_same_seed_same_trajectory():
    def run(seed):
        env = make_env(tracks="train")
        rng = np.random.default_rng(1)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(300):
            obs, r, te, tr, info = env.step([float(rng.uniform(-15, 15))])
            out.append(np.append(obs, r))
            if te or tr:
                obs, _ = env.reset()
                out.append(obs)
        return np.concatenate(out)

    a, b = run(3), run(3)
    assert np.array_equal(a, b)


def test_seeds_choose_training_tracks_at_random():
    env = make_env(tracks="train")
    names = {env.reset(seed=s)[1]["track"] for s in range(40)}
    assert len(names) >= 5


@pytest.mark.slow
def test_new_cones_pay_once_per_lap():
    env = make_env(tracks="lagoon")
    oracle = CentreLineOracle(env)
    obs, info = env.reset(seed=0)
    per_lap = [0.0, 0.0, 0.0]
    while True:
        lap = info["laps"]
        obs, r, te, tr, info = env.step([oracle.act()])
        per_lap[min(lap, 2)] += info["reward_terms"]["new_cones"]
        if te or tr:
            break
    cones = env.unwrapped.track.cone_count
    # Every cone is seen once per lap (the few in view at the start line are carried over).
    for paid in per_lap:
        assert 2.5 * (cones - 20) <= paid <= 2.5 * cones
    # Weaving on the spot cannot farm the bonus: cones already seen pay nothing.
    env.reset(seed=0)
    total = 0.0
    for k in range(12):
        obs, r, te, tr, info = env.step([8.0 if k % 2 else -8.0])
        total += info["reward_terms"]["new_cones"]
    assert total <= 2.5 * 12


def test_crossing_the_start_line_back_and_forth_counts_no_lap():
    env = make_env(tracks="oval")
    base = env.unwrapped
    env.reset(seed=0)
    world = base.world
    x, y = base.track.start_position
    h = base.track.start_heading
    for k in range(6):
        # Teleport a little behind and ahead of the line, as a car reversing over it would.
        d = -1.0 if k % 2 == 0 else 1.0
        world.reset(position=(x + d * math.cos(h), y + d * math.sin(h)), heading=h)
        obs, r, te, tr, info = env.step([0.0])
        assert info["laps"] == 0


def test_crash_terminates_with_penalty_and_cause():
    env = make_env(tracks="oval")
    env.reset(seed=0)
    for _ in range(100):
        obs, r, te, tr, info = env.step([80.0])
        if te:
            break
    assert te and info["crash"] in ("cone", "off_track")
    assert info["reward_terms"]["crash"] == -100
    assert not info["is_success"]


def test_finishing_pays_the_finish_terms():
    env = make_env(tracks="lagoon", laps=1)
    steps, total, info, _ = run_episode(env, CentreLineOracle(env))
    t = info["reward_terms"]
    assert t["finish"] == 70
    # T is on the paper's clock: half the simulated time in the paper world
    assert t["omega2"] == pytest.approx(-0.8 * info["time"] * 0.5)
    classic = make_env(tracks="kidney", laps=1, world="classic")
    steps, total, info, _ = run_episode(classic, CentreLineOracle(classic))
    assert info["reward_terms"]["omega2"] == pytest.approx(-0.8 * info["time"])


def test_time_limit_truncates():
    env = make_env(tracks="lagoon", config={"time_limit_factor": 0.01})
    env.reset(seed=0)
    oracle = CentreLineOracle(env)
    for _ in range(1000):
        obs, r, te, tr, info = env.step([oracle.act()])
        if te or tr:
            break
    assert tr and not te


def test_config_round_trip_and_unknown_key_named():
    cfg = EnvConfig()
    assert EnvConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="speeed"):
        EnvConfig.from_dict({"sim": {"speeed": 3}})


def test_rgb_array_render_without_a_window():
    env = make_env(tracks="oval", render_mode="rgb_array")
    env.reset(seed=0)
    frame0 = env.render()
    for _ in range(5):
        env.step([0.0])
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    assert frame.std() > 5 and not np.array_equal(frame0, frame)


def test_info_carries_what_a_guide_needs():
    env = make_env(tracks="oval")
    obs, info = env.reset(seed=0)
    p = info["perception"]
    assert len(p.left.cones) >= 2 and len(p.right.cones) >= 2
    assert p.left.curve.shape[1] == 2 and p.samples_world.shape == (10, 2)
    np.testing.assert_array_equal(p.observation, obs)


def test_start_noise_is_seeded_and_small():
    env = make_env(tracks="oval", config={"start_noise_m": 0.3, "start_noise_deg": 5.0})
    starts = []
    for seed in (1, 1, 2):
        env.reset(seed=seed)
        starts.append(env.unwrapped.world.pose)
    assert starts[0] == starts[1] and starts[0] != starts[2]
    track = env.unwrapped.track
    for x, y, h in starts:
        assert math.hypot(x - track.start_position[0], y - track.start_position[1]) <= 0.3 + 1e-9
        assert abs(math.degrees(h - track.start_heading)) <= 5.0 + 1e-9
    obs, r, te, tr, info = env.step([0.0])
    assert abs(info["distance"]) < 1.0  # progress measured from the actual start


def test_classic_world_is_v0_and_keeps_its_numbers():
    env = gym.make("CoilLab/ConeTrack-v0")
    cfg = env.unwrapped.config
    assert cfg.world == "classic" and cfg.sim.speed == 5.0 and cfg.sim.car.steering == "rear"
    assert cfg.sim.control_dt == pytest.approx(0.1)
    assert {t.name for t in env.unwrapped.tracks} == {"oval", "kidney", "hairpin", "snake", "triangle", "lshape",
                                                      "chicanes"}
    paper = gym.make("CoilLab/ConeTrack-v1").unwrapped.config
    assert paper.world == "paper" and paper.sim.car.length == 0.94 and paper.sim.control_dt == pytest.approx(1 / 30)


def test_world_dicts_round_trip_and_legacy_dumps_are_classic():
    from coil_lab.env.worlds import world_config

    classic = world_config("classic")
    assert EnvConfig.from_dict(classic.to_dict()) == classic
    legacy = classic.to_dict()
    del legacy["world"], legacy["sim"]["car"]["steering"], legacy["sim"]["boundary_margin"]
    del legacy["sim"]["paper_clock"]
    assert EnvConfig.from_dict(legacy) == classic  # a model file from before worlds were named
    assert EnvConfig.from_dict({"sensor": {"samples_per_side": 3}}).world == "paper"
    with pytest.raises(ValueError, match="unknown world 'moon'"):
        EnvConfig.from_dict({"world": "moon"})
    with pytest.raises(ValueError, match="car.steering"):
        EnvConfig.from_dict({"sim": {"car": {"steering": "sideways"}}})


def test_world_mismatch_names_both_worlds():
    from coil_lab.env.worlds import world_config, world_mismatch

    msg = world_mismatch(world_config("classic"), world_config("paper"))
    assert "classic world" in msg and "paper world" in msg and "sim.car.length" in msg
    assert world_mismatch(world_config("paper"), world_config("paper", laps=1)) is None  # laps are not physics


@pytest.mark.parametrize("n", [3, 7])
def test_samples_per_side_sizes_the_space_and_the_guide_still_drives(n):
    from gymnasium.utils.env_checker import check_env

    from coil_lab.guides import make_guide

    env = ConeTrackEnv(tracks="lagoon", config={"sensor": {"samples_per_side": n}}, laps=1)
    assert env.observation_space.shape == (4 * n,)
    obs, info = env.reset(seed=0)
    assert obs.shape == (4 * n,)
    with pytest.warns(UserWarning):
        check_env(env, skip_render_check=True)
    steps, total, info, _ = run_episode(env, make_guide("centre"))
    assert info["is_success"]


def test_the_guides_steer_the_car_of_the_world_they_are_in():
    """One guide object, two worlds: the steering it asks for follows each car's steering model."""
    from coil_lab.guides import make_guide

    guide = make_guide("centre")
    for world, laps_ok in (("paper", True), ("classic", True)):
        env = make_env(tracks="lagoon" if world == "paper" else "kidney", laps=1, world=world)
        steps, total, info, _ = run_episode(env, guide)
        assert info["is_success"] is laps_ok, world
