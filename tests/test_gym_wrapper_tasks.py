"""COIL as a plain Gymnasium wrapper on environments no one here wrote (issue 16, item 8)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from coil_lab.env import GuideObservation
from coil_lab.env.gym_tasks import PendulumGuide, guide_observation, make_task_env


def _checks(env) -> None:
    # Render modes are the wrapped environment's own concern (and LunarLander's "human" opens a window).
    gym_check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=False)


def test_a_callable_guide_on_pendulum_is_appended_normalised_by_the_action_bounds():
    env = GuideObservation(gym.make("Pendulum-v1"), [lambda obs, info: np.array([1.0])])  # torque 1 of ±2
    obs, info = env.reset(seed=0)
    assert env.observation_space.shape == (4,) and obs.shape == (4,)
    assert obs[-1] == pytest.approx(0.5) and info["guide_actions"] == [[1.0]]
    obs, *_ = env.step(np.array([0.0], np.float32))
    assert obs[-1] == pytest.approx(0.5)
    assert env.layout.size == 4 and env.layout.guides == ("<lambda>",)


def test_guided_tasks_pass_gymnasiums_and_sb3s_env_checkers():
    _checks(make_task_env("pendulum"))
    two = GuideObservation(gym.make("Pendulum-v1"), [PendulumGuide(), lambda o, i: np.zeros(1)])
    _checks(two)
    assert two.observation_space.shape == (5,)


class ActOnly:  # an object with act() and nothing else is a guide too
    name = "act-only"

    def act(self, obs, info):
        return np.array([-2.0])


def test_an_object_with_act_is_a_guide_and_bad_environments_are_refused():
    env = GuideObservation(gym.make("Pendulum-v1"), [ActOnly()])
    obs, _ = env.reset(seed=1)
    assert obs[-1] == pytest.approx(-1.0)
    with pytest.raises(ValueError, match="Box action space"):
        GuideObservation(gym.make("CartPole-v1"), [ActOnly()])

    class Unbounded(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (2,))
        action_space = gym.spaces.Box(-np.inf, np.inf, (1,))

    with pytest.raises(ValueError, match="finite bounds"):
        GuideObservation(Unbounded(), [ActOnly()])
    with pytest.raises(ValueError, match="a guide is"):
        GuideObservation(gym.make("Pendulum-v1"), [42])


def _episode(env, act, seed):
    obs, info = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, r, terminated, truncated, info = env.step(act(obs, info))
        total += r
        done = terminated or truncated
    return total


def test_the_pendulum_guide_swings_up_and_balances():
    env = gym.make("Pendulum-v1")
    guide = PendulumGuide()
    rng = np.random.default_rng(0)
    guided = [_episode(env, guide.act, s) for s in range(3)]
    random = [_episode(env, lambda o, i: rng.uniform(-2, 2, 1).astype(np.float32), s) for s in range(3)]
    assert np.mean(guided) > -300 > np.mean(random) - 500  # a random torque scores about -1200


def test_lunar_lander_with_gymnasiums_heuristic_as_guide():
    pytest.importorskip("Box2D", reason="LunarLander needs Box2D: pip install -e .[box2d] (box2d==2.3.10)")
    from gymnasium.envs.box2d.lunar_lander import heuristic

    env = make_task_env("lunar")
    _checks(env)
    obs, info = env.reset(seed=3)
    assert obs.shape == (10,)
    expected = heuristic(env.unwrapped, obs[:8])
    assert info["guide_actions"][0] == pytest.approx(list(expected), abs=1e-6)
    assert guide_observation(env).layout.guides == ("lunar-heuristic[0]", "lunar-heuristic[1]")
    # the guide lands: its own actions (read back from the observation's guide part, [-1, 1] = the bounds) score > 200
    assert _episode(env, lambda o, i: np.asarray(o[8:], np.float32), seed=0) > 200


def test_an_unknown_task_is_one_line():
    with pytest.raises(ValueError, match="unknown task 'mars'"):
        make_task_env("mars")
