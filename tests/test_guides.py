import numpy as np
import pytest

from coil_lab.guides import GUIDES, CentreGuide, StraightsGuide, guide_from_spec, make_guide
from tests.helpers import make_env, run_episode


@pytest.mark.parametrize("spec", ["centre", "racing", "noisy:0.01:3"])
@pytest.mark.slow
def test_guide_laps_a_shipped_track(spec):
    env = make_env(tracks="kidney")
    steps, total, info, _ = run_episode(env, guide_from_spec(spec))
    assert info["crash"] is None and info["is_success"] and info["laps"] == 3


@pytest.mark.slow
def test_racing_guide_drives_off_centre_and_no_slower():
    def drive(guide):
        env = make_env(tracks="willow")
        obs, info = env.reset(seed=0)
        off, steps = [], 0
        while True:
            obs, _, te, tr, info = env.step([guide.act(obs, info)])
            off.append(env.unwrapped.progress.lateral2 ** 0.5)
            steps += 1
            if te or tr:
                return info, steps, float(np.mean(off))

    centre, c_steps, c_off = drive(make_guide("centre"))
    racing, r_steps, r_off = drive(make_guide("racing"))
    assert centre["is_success"] and racing["is_success"]
    assert r_steps < c_steps  # a shorter line (only slightly: the car's tightest circle is close to the corners')
    assert r_off > c_off * 1.1  # further from the centre line: it cuts towards the inside


@pytest.mark.slow
def test_straights_guide_is_centre_on_straights_and_straight_ahead_in_corners():
    env = make_env(tracks="delta")
    centre, straights = CentreGuide(), StraightsGuide()
    obs, info = env.reset(seed=0)
    kinds = set()
    for _ in range(2000):
        c = centre.act(obs, info)
        s = straights.act(obs, info)
        if straights.in_corner(info["perception"]):
            assert s == 0.0
            kinds.add("corner")
        else:
            assert s == c
            kinds.add("straight")
        obs, _, te, tr, info = env.step([c])
        assert not (te or tr)
    assert kinds == {"corner", "straight"}
    # Alone it is no expert: it leaves the track at the first real corner.
    _, _, info, _ = run_episode(make_env(tracks="delta"), StraightsGuide())
    assert info["crash"] is not None


def test_noisy_and_random_are_seeded():
    env = make_env(tracks="lagoon")
    obs, info = env.reset(seed=0)
    a = [guide_from_spec("noisy:0.2:5").act(obs, info) for _ in range(3)]
    b = [guide_from_spec("noisy:0.2:5").act(obs, info) for _ in range(3)]
    assert a == b and a[0] != CentreGuide().act(obs, info)
    g = guide_from_spec("random:1")
    r1 = [g.act(obs, info) for _ in range(50)]
    g.seed(1)
    r2 = [g.act(obs, info) for _ in range(50)]
    assert r1 == r2 and all(-80 <= x <= 80 for x in r1) and np.std(r1) > 20
    noisy = guide_from_spec("noisy:0.2:0")
    diffs = [noisy.act(obs, info) - CentreGuide().act(obs, info) for _ in range(400)]
    assert np.std(diffs) == pytest.approx(16.0, rel=0.15)  # sigma 0.2 of 80 degrees


@pytest.mark.parametrize("bad", ["noisy", "noisy:x", "random:1:2", "centre:3", "nope", "bc:"])
def test_bad_guide_specs_name_the_spec(bad):
    with pytest.raises(ValueError) as exc:
        guide_from_spec(bad)
    assert bad.split(":")[0] in str(exc.value)


def test_registry_lists_every_guide():
    assert set(GUIDES) == {"centre", "racing", "straights", "noisy", "random", "wrong-corners"}


def test_cached_centre_path_matches_a_fresh_computation_in_the_car_frame():
    from coil_lab.guides.centre import _centre_points, centre_path

    env = make_env(tracks="snake")
    guide = CentreGuide()
    obs, info = env.reset(seed=0)
    for _ in range(400):
        p = info["perception"]
        left = p.car_frame(p.left.curve) if len(p.left.curve) else np.empty((0, 2))
        right = p.car_frame(p.right.curve) if len(p.right.curve) else np.empty((0, 2))
        fresh = _centre_points(left, right, 1.25)
        fresh = fresh[np.argsort(np.hypot(fresh[:, 0], fresh[:, 1]))] if len(fresh) else fresh
        np.testing.assert_allclose(centre_path(p), fresh, atol=1e-9)
        obs, _, te, tr, info = env.step([guide.act(obs, info)])
        assert not (te or tr)


def _reference_target(mids, pose, lookahead):
    """The centre guide's target as first written (mask, then choose): what the fast version must equal bit for bit."""
    import math

    x, y, h = pose
    c, s = math.cos(h), math.sin(h)
    dx, dy = mids[:, 0] - x, mids[:, 1] - y
    fwd, lat = dx * c + dy * s, dy * c - dx * s
    ahead = fwd > 0.2
    if not ahead.any():
        return None
    f, lt = fwd[ahead], lat[ahead]
    d2 = f * f + lt * lt
    beyond = d2 >= lookahead * lookahead
    k = int(np.argmin(np.where(beyond, d2, np.inf))) if beyond.any() else int(np.argmax(d2))
    return [f[k], lt[k]]


def test_centre_target_equals_the_reference_bit_for_bit_ahead_behind_near_and_far():
    from types import SimpleNamespace

    from coil_lab.guides.centre import _centre_points

    rng = np.random.default_rng(7)
    guide = CentreGuide()
    kinds = {"none": 0, "near only": 0, "beyond": 0}
    for i in range(600):
        n_left, n_right = rng.integers(2, 30), rng.integers(2, 30)
        spread = [0.5, 3.0, 12.0][i % 3]  # all within the lookahead, mixed, mostly beyond it
        left, right = rng.normal(0, spread, (n_left, 2)), rng.normal(0, spread, (n_right, 2))
        pose = (float(rng.normal()), float(rng.normal()), float(rng.uniform(-np.pi, np.pi)))
        p = SimpleNamespace(left=SimpleNamespace(curve=left), right=SimpleNamespace(curve=right), pose=pose)
        want = _reference_target(_centre_points(left, right, 1.2), pose, guide.lookahead)
        got = guide.target(p)
        assert (got is None) == (want is None)
        if got is not None:
            assert got.tolist() == want  # the same floats, not merely close
            kinds["beyond" if got[0] ** 2 + got[1] ** 2 >= 4.0 else "near only"] += 1
        else:
            kinds["none"] += 1
    assert all(kinds.values()), kinds  # every branch was taken
