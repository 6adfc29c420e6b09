import numpy as np
import pytest

from coil_lab.env import (
    ConeTrackEnv,
    DiscreteSteering,
    GuideObservation,
    LayoutMismatch,
    NormalizedSteering,
    ObservationLayout,
    check_layout,
    env_layout,
)
from coil_lab.guides import CentreGuide, RacingGuide


@pytest.mark.parametrize("guides", [["centre"], ["centre", "racing"]])
def test_coil_wrapper_space_and_values(guides):
    env = GuideObservation(ConeTrackEnv(tracks="kidney"), guides)
    n = 20 + len(guides)
    assert env.observation_space.shape == (n,)
    assert np.all(env.observation_space.low[20:] == -1) and np.all(env.observation_space.high[20:] == 1)
    assert env_layout(env) == ObservationLayout(20, tuple(guides))
    plain = ConeTrackEnv(tracks="kidney")
    refs = [CentreGuide(), RacingGuide()][: len(guides)]
    obs, info = env.reset(seed=0)
    pobs, pinfo = plain.reset(seed=0)
    biggest = 0.0
    for _ in range(300):
        biggest = max(biggest, float(np.abs(obs[20:]).max()))
        assert obs.shape == (n,) and obs.dtype == np.float32
        assert env.observation_space.contains(obs)
        np.testing.assert_array_equal(obs[:20], pobs)
        expected = [g.act(pobs, pinfo) for g in refs]
        assert info["guide_actions"] == pytest.approx(expected)
        assert info["guide_names"] == guides
        np.testing.assert_allclose(obs[20:], np.clip(np.array(expected) / 80.0, -1, 1), atol=1e-6)
        action = [info["guide_actions"][0]]
        obs, _, te, _, info = env.step(action)
        pobs, _, _, _, pinfo = plain.step(action)
        assert not te
    assert biggest > 0.05  # it turned: the suggestions carry signal


@pytest.mark.slow
def test_coil_wrapper_passes_sb3_checker_and_needs_perception():
    import gymnasium as gym
    from stable_baselines3.common.env_checker import check_env

    env = NormalizedSteering(GuideObservation(ConeTrackEnv(tracks="oval"), ["centre", "noisy:0.1:0"]))
    check_env(env, warn=False)

    class NoPerception(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (3,))
        action_space = gym.spaces.Box(-1, 1, (1,))

        def reset(self, *, seed=None, options=None):
            return np.zeros(3, np.float32), {}

    with pytest.raises(ValueError, match="perception"):
        GuideObservation(NoPerception(), ["centre"]).reset()


def test_normalized_and_discrete_steering_map_to_degrees():
    env = NormalizedSteering(ConeTrackEnv(tracks="oval"))
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.5], np.float32))
    assert info["steering_deg"] == pytest.approx(40.0)
    d = DiscreteSteering(ConeTrackEnv(tracks="oval"), 9)
    assert d.action_space.n == 9
    d.reset(seed=0)
    _, _, _, _, info = d.step(0)
    assert info["steering_deg"] == pytest.approx(-80.0)
    _, _, _, _, info = d.step(4)
    assert info["steering_deg"] == pytest.approx(0.0)


def test_check_layout_states_both_layouts():
    with pytest.raises(LayoutMismatch) as exc:
        check_layout(ObservationLayout(20, ("centre",)), ObservationLayout(20, ("centre", "racing")))
    msg = str(exc.value)
    assert "1 guide suggestion (centre)" in msg and "2 guide suggestions (centre, racing)" in msg
    assert "21 numbers" in msg and "22 numbers" in msg


@pytest.mark.parametrize("algo", ["a2c", "sac", "td3", "dqn"])
@pytest.mark.slow
def test_coil_env_runs_under_other_sb3_algorithms(algo):
    import stable_baselines3 as sb3

    env = GuideObservation(ConeTrackEnv(tracks="oval"), ["centre"])
    env = DiscreteSteering(env, 9) if algo == "dqn" else NormalizedSteering(env)
    kwargs = {"learning_starts": 50} if algo != "a2c" else {}
    model = getattr(sb3, algo.upper())("MlpPolicy", env, seed=0, device="cpu", **kwargs)
    model.learn(200)
    assert model.num_timesteps == 200
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(action if algo != "dqn" else int(action))
