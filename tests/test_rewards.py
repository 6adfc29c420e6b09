import math

import pytest

from coil_lab.env.rewards import Reward, RewardConfig


def step(reward, **kw):
    args = dict(heading=0.0, steering_rad=0.0, crashed=False, new_cones=0, laps_completed=0, finished=False,
                episode_time=10.0, lap_time=None)
    args.update(kw)
    return reward.step(**args)


def test_crash_term():
    r = Reward()
    r.reset(0.0)
    t = step(r, crashed=True)
    assert t["crash"] == -100 and t["omega1"] == -100 and t["total"] == -100


def test_new_cone_term():
    r = Reward()
    r.reset(0.0)
    assert step(r, new_cones=3)["omega1"] == pytest.approx(7.5)


def test_finish_pays_once_at_the_end_by_default():
    r = Reward()
    r.reset(0.0)
    lap = step(r, laps_completed=1, lap_time=30.0, episode_time=30.0)
    assert lap["finish"] == 0 and lap["omega2"] == 0
    end = step(r, laps_completed=1, finished=True, lap_time=31.0, episode_time=91.0)
    assert end["finish"] == 70 and end["omega2"] == pytest.approx(-0.8 * 91.0)
    assert end["total"] == pytest.approx(70 - 0.8 * 91.0)


def test_finish_per_lap_option_as_in_the_papers_code():
    r = Reward(RewardConfig(finish="lap"))
    r.reset(0.0)
    t = step(r, laps_completed=1, lap_time=30.0, episode_time=30.0)
    assert t["finish"] == 70 and t["omega2"] == pytest.approx(-24.0)


def test_smoothness_is_distance_from_the_moving_average_of_heading():
    r = Reward(RewardConfig(ewma_alpha=0.5))
    r.reset(0.0)
    assert step(r, heading=0.2)["omega3"] == pytest.approx(-0.2)  # theta_bar was 0, becomes 0.1
    assert step(r, heading=0.2)["omega3"] == pytest.approx(-0.1)  # theta_bar 0.1 -> 0.15
    assert step(r, heading=0.2)["omega3"] == pytest.approx(-0.05)
    assert step(r, heading=0.2)["omega3"] == pytest.approx(-0.025)


def test_smoothness_on_steering_option_ignores_heading():
    r = Reward(RewardConfig(smoothness="steering", ewma_alpha=1.0))
    r.reset(heading=5.0, steering_rad=0.0)
    assert step(r, heading=5.0, steering_rad=math.radians(10))["omega3"] == pytest.approx(-math.radians(10))


def test_coefficients_weight_the_terms():
    r = Reward(RewardConfig(c1=2.0, c2=0.5, c3=0.0))
    r.reset(0.0)
    t = step(r, new_cones=2, finished=True, episode_time=10.0, heading=1.0)
    assert t["total"] == pytest.approx(2 * (70 + 5) + 0.5 * (-8.0))


def test_bad_options_are_named():
    with pytest.raises(ValueError, match="finish"):
        RewardConfig(finish="sometimes")
    with pytest.raises(ValueError, match="ewma_alpha"):
        RewardConfig(ewma_alpha=0.0)
