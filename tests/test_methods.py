"""The other ways to use a guide (issue 16, item 5): BC-initialised PPO, jump-start RL, residual RL, DAgger."""

import gymnasium as gym
import numpy as np
import pytest

from coil_lab.agents.jsrl import JumpStart
from coil_lab.agents.residual import SCALE, ResidualDriver, ResidualSteering
from coil_lab.env import ConeTrackEnv, GuideObservation, NormalizedSteering

TINY = {"n_steps": 64, "batch_size": 64, "n_epochs": 1}


class Corridor(gym.Env):
    """Episodes of ``length`` steps; a step with action < 0 crashes. Counts the steps of each episode."""

    observation_space = gym.spaces.Box(-1, 1, (1,))
    action_space = gym.spaces.Box(-80, 80, (1,))

    def __init__(self, length=5):
        self.length, self.t = length, 0

    def reset(self, *, seed=None, options=None):
        self.t = 0
        return np.zeros(1, np.float32), {"perception": None}

    def step(self, action):
        self.t += 1
        crash = "off_track" if float(action[0]) < 0 else None
        done = crash is not None or self.t >= self.length
        return np.zeros(1, np.float32), 1.0, done, False, {"crash": crash, "is_success": done and crash is None,
                                                           "perception": None}


def test_jump_start_drives_the_start_and_hands_over_as_the_learner_survives():
    env = JumpStart(Corridor(length=10), lambda obs, info: 1.0, start_steps=6, stages=3, window=2, threshold=1.0)
    env.reset(seed=0)
    assert env.env.t == 6 and env.horizon == 6  # the guide drove 6 steps before the learner's first
    *_, info = env.step(np.array([1.0]))
    for _ in range(3):
        *_, info = env.step(np.array([1.0]))
    assert info["jump_start_steps"] == 6 and info["is_success"] is False  # not the learner's alone
    env.reset()
    for _ in range(4):
        *_, info = env.step(np.array([1.0]))
    assert env.horizon == 4  # two survived episodes: hand over 2 steps earlier
    env.reset()
    *_, info = env.step(np.array([-1.0]))  # a crash
    assert env.horizon == 4 and info["crash"] == "off_track"


def test_jump_start_at_horizon_zero_lets_the_learner_succeed():
    env = JumpStart(Corridor(length=3), lambda obs, info: 1.0, start_steps=0)
    env.reset(seed=0)
    for _ in range(3):
        *_, info = env.step(np.array([1.0]))
    assert info["is_success"] is True and info["jump_start_steps"] == 0


def test_residual_steering_applies_the_guide_plus_the_scaled_correction():
    env = NormalizedSteering(ResidualSteering(GuideObservation(ConeTrackEnv(tracks="oval"), ["centre"])))
    _, info = env.reset(seed=0)
    for a in (0.0, 0.5, -1.0):
        guide = info["guide_actions"][0]
        _, _, _, _, info = env.step(np.array([a], np.float32))
        assert info["steering_deg"] == pytest.approx(np.clip(guide + SCALE * 80 * a, -80, 80), abs=1e-3)


class Fixed:
    meta, max_steer_deg = {"method": "coil"}, 80.0

    def __init__(self, out, suggestion):
        self.out, self.last_suggestions_deg = out, [suggestion]

    def act(self, obs, info):
        return self.out

    def reset(self):
        pass


def test_residual_driver_adds_the_guide_and_refuses_a_bad_scale():
    assert ResidualDriver(Fixed(10.0, 30.0), 0.5).act(None, {}) == pytest.approx(35.0)
    assert ResidualDriver(Fixed(80.0, 70.0), 0.5).act(None, {}) == pytest.approx(80.0)  # clipped to the limit
    assert ResidualDriver(Fixed(0.0, 1.0), 0.5).meta == {"method": "coil"}
    with pytest.raises(ValueError, match="residual.scale"):
        ResidualDriver.of(Fixed(0.0, 0.0), {"scale": 1e9}, "m.zip")


def test_methods_are_validated_in_reproduce_settings():
    from coil_lab.experiments.config import build_config
    from coil_lab.experiments.sweep import plan

    assert "methods" not in build_config("smoke").to_dict()  # folders started before --methods still continue
    cfg = build_config("smoke", {"methods": "rl,coil,dagger,jsrl"})
    ids = {r.id for r in plan(cfg)}
    assert {"train-dagger-s0", "eval-dagger-s0-test", "train-jsrl-s1"} <= ids and "eval-oil-test" not in ids
    with pytest.raises(ValueError, match="--methods"):
        build_config("smoke", {"methods": "rl,sarsa"})


@pytest.mark.slow
def test_each_ppo_method_trains_and_its_model_file_says_what_it_is(tmp_path):
    from coil_lab.agents.loading import load_policy
    from coil_lab.agents.modelfile import read_metadata
    from coil_lab.agents.training import train_ppo

    for method in ("bc-ppo", "jsrl", "residual"):
        out = tmp_path / method
        train_ppo(method, (), steps=64, n_envs=1, vec="dummy", out=out, eval_tracks=None, progress=False,
                  tracks="oval", overrides=TINY, tensorboard=False)
        meta = read_metadata(out.with_suffix(".zip"))
        assert meta["training_method"] == method
        assert meta["method"] == ("coil" if method == "residual" else "ppo")
        assert meta["observation"]["guides"] == (["centre"] if method == "residual" else [])
        driver = load_policy(str(out.with_suffix(".zip")))
        assert isinstance(driver, ResidualDriver) == (method == "residual")
        env = ConeTrackEnv(tracks="oval")
        obs, info = env.reset(seed=0)
        for _ in range(20):
            steer = driver.act(obs, info)
            assert np.isfinite(steer) and abs(steer) <= 80
            obs, _, _, _, info = env.step(np.array([steer], np.float32))
    import json

    pre = json.loads((tmp_path / "bc-ppo.run" / "pretrain.json").read_text())
    assert pre["mse"] < pre["mse_zero"] / 4  # the actor learned the guide's steering before PPO began


@pytest.mark.slow
def test_dagger_aggregates_the_learners_states_and_saves_a_forest(tmp_path):
    from coil_lab.agents.bc import BCDriver
    from coil_lab.agents.dagger import train_dagger

    r = train_dagger(tracks="oval", steps=6000, iterations=2, out=tmp_path / "dagger")  # a lap of oval: ~4,800
    assert r.steps == 6000 and r.pairs == r.steps and len(r.iterations) == 2
    assert train_dagger(tracks="oval", steps=900, iterations=2, out=tmp_path / "short").pairs == 900
    assert [it["beta"] for it in r.iterations] == [0.5, 0.25][:len(r.iterations)]
    assert BCDriver.load(r.model_path).act(np.zeros(20, np.float32), {}) == pytest.approx(
        BCDriver.load(r.model_path).act(np.zeros(20, np.float32), {}))
    with pytest.raises(ValueError, match="steps"):
        train_dagger(steps=0, out=tmp_path / "x")


def test_residual_policy_adds_the_guide_back_for_probes_of_the_whole_driver():
    from coil_lab.agents.residual import ResidualPolicy

    class Half:
        def predict(self, x, state=None, episode_start=None, deterministic=True):
            return np.full((len(x), 1), 0.5, np.float32), state

    rows = np.zeros((2, 21), np.float32)
    rows[:, 20] = [0.2, 0.9]  # the guide's suggestion, normalised
    out, _ = ResidualPolicy(Half(), 20, 0.5).predict(rows)
    assert out.ravel() == pytest.approx([0.45, 1.0])  # 0.2 + 0.25; 0.9 + 0.25 clipped to the limit
