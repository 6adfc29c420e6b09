"""Training and inference build the same observation: GuideObservation (what PPO trained on) and a loaded
model's own model_input (what it is fed when driving from plain observations) agree bit for bit, and so do
their actions."""

import numpy as np
import pytest

from coil_lab.agents import load_policy
from coil_lab.agents.envs import make_policy_env
from coil_lab.agents.modelfile import to_degrees
from coil_lab.agents.training import train_ppo
from coil_lab.env import ConeTrackEnv
from coil_lab.seeding import derive_seed

GUIDES = ["centre", "noisy:0.2"]  # two guides, one of them random: the seeding must agree too


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    out = tmp_path_factory.mktemp("parity") / "coil"
    train_ppo("coil", GUIDES, steps=128, n_envs=1, vec="dummy", out=out, eval_tracks=None, progress=False,
              tensorboard=False, overrides={"n_steps": 64, "batch_size": 64, "n_epochs": 1})
    return out.with_suffix(".zip")


def test_the_wrapper_and_the_loaded_driver_build_the_same_observation_and_action(model):
    from stable_baselines3 import PPO

    trained = PPO.load(str(model), device="cpu")  # SB3's own loader: our own file, trusted here
    driver = load_policy(str(model))
    training_env = make_policy_env("kidney", GUIDES)  # the training stack: guides in, normalised steering
    plain = ConeTrackEnv(tracks="kidney")
    seed = 11
    wrapped_obs, _ = training_env.reset(seed=seed)
    obs, info = plain.reset(seed=seed)
    driver.seed(seed)  # guide i gets derive_seed(seed, "guide", i), as in GuideObservation.reset
    driver.reset()
    assert derive_seed(seed, "guide", 1) != derive_seed(seed, "guide", 0)
    for _ in range(120):
        fed = driver.model_input(obs, info)
        assert fed.dtype == wrapped_obs.dtype == np.float32
        assert np.array_equal(fed, wrapped_obs)  # bit for bit, suggestions included
        raw, _ = trained.predict(wrapped_obs, deterministic=True)
        expected = float(np.clip(raw[0], -1, 1)) * 80.0
        mine, _ = driver.model.predict(fed, deterministic=True)  # the driver's own (safely loaded) network
        assert to_degrees(driver.action_meta, mine) == pytest.approx(expected, abs=1e-4)
        wrapped_obs, _, te1, tr1, _ = training_env.step(raw)
        obs, _, te2, tr2, info = plain.step(training_env.action(raw))  # the same steering, to the bit
        assert (te1, tr1) == (te2, tr2)
        if te1 or tr1:
            break
