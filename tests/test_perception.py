import math

import numpy as np

from coil_lab.perception import BoundaryPerception, SensorConfig, observation_labels

_DEFAULT_SENSOR = SensorConfig()


def perceive(left, right, pose=(0.0, 0.0, 0.0), config=_DEFAULT_SENSOR):
    left = np.array(left, float).reshape(-1, 2)
    right = np.array(right, float).reshape(-1, 2)
    positions = np.vstack([left, right])
    sides = np.array([0] * len(left) + [1] * len(right))
    keys = np.concatenate([np.arange(len(left)), np.arange(len(right))])
    return BoundaryPerception(config).perceive(pose, positions, sides, keys, (len(left), len(right)))


def expected_obs(points, range_=_DEFAULT_SENSOR.range):
    out = []
    for x, y in points:
        out += [2 * math.hypot(x, y) / range_ - 1, math.atan2(y, x) / (math.pi / 2)]
    return np.array(out)


def test_hand_built_layout_matches_hand_computed_values():
    # Straight boundaries: the spline through collinear cones is the line itself.
    p = perceive(left=[(1, 1), (3, 1), (5, 1)], right=[(2, -1), (4, -1)])
    left_samples = [(1, 1), (2, 1), (3, 1), (4, 1), (5, 1)]
    right_samples = [(2, -1), (2.5, -1), (3, -1), (3.5, -1), (4, -1)]
    assert p.observation.shape == (20,) and p.observation.dtype == np.float32
    np.testing.assert_allclose(p.observation[:10], expected_obs(left_samples), atol=1e-6)
    np.testing.assert_allclose(p.observation[10:], expected_obs(right_samples), atol=1e-6)
    np.testing.assert_allclose(p.r[0], math.sqrt(2))
    np.testing.assert_allclose(p.theta[0], math.pi / 4)
    assert observation_labels()[:2] == ["left_r1", "left_theta1"] and observation_labels()[10] == "right_r1"


def test_pose_is_applied_rotation_and_translation():
    # The same layout seen from a car at (10, 5) facing +y: rotate the world by +90 degrees.
    def rot(p):
        return (10 - p[1], 5 + p[0])

    left = [rot(p) for p in [(1, 1), (3, 1), (5, 1)]]
    right = [rot(p) for p in [(2, -1), (4, -1)]]
    a = perceive(left, right, pose=(10.0, 5.0, math.pi / 2))
    b = perceive([(1, 1), (3, 1), (5, 1)], [(2, -1), (4, -1)])
    np.testing.assert_allclose(a.observation, b.observation, atol=1e-6)


def test_only_cones_in_range_and_angle_are_detected():
    p = perceive(left=[(1, 1), (3, 1), (8, 1), (-1, 1), (1, 3)], right=[(2, -1)])
    # (8, 1) is out of range (7 m); (-1, 1) is behind; (1, 3) is at 71.6 degrees, outside ±60.
    assert sorted(p.detected.tolist()) == [0, 1, 5]
    cones = np.array([(1, 1), (3, 1), (8, 1), (-1, 1), (1, 3), (2, -1)], float)
    mask = BoundaryPerception().detect((0.0, 0.0, 0.0), cones)
    assert np.flatnonzero(mask).tolist() == [0, 1, 5]


def test_one_cone_gives_five_identical_samples():
    p = perceive(left=[(3, 1)], right=[(2, -1), (4, -1)])
    np.testing.assert_allclose(p.observation[:10], expected_obs([(3, 1)] * 5), atol=1e-6)


def test_no_cone_on_a_side_gives_the_edge_of_the_view():
    p = perceive(left=[], right=[(2, -1), (4, -1)])
    np.testing.assert_allclose(p.observation[0:10:2], 1.0)  # r = range
    np.testing.assert_allclose(p.observation[1:10:2], 60 / 90, atol=1e-6)  # theta = +fov
    p = perceive(left=[(2, 1), (4, 1)], right=[])
    np.testing.assert_allclose(p.observation[10::2], 1.0)
    np.testing.assert_allclose(p.observation[11::2], -60 / 90, atol=1e-6)
    assert np.all(np.abs(perceive([], []).observation) <= 1)


def test_curved_boundary_samples_are_equidistant_along_the_spline():
    angles = np.linspace(-0.5, 0.5, 6)
    left = np.column_stack([4 * np.sin(angles) + 3, 4 - 4 * np.cos(angles) + 1])
    p = perceive(left, [(2, -1), (4, -1)])
    s = p.left.samples
    gaps = np.hypot(*np.diff(s, axis=0).T)
    assert gaps.std() / gaps.mean() < 0.02
    assert np.allclose(s[0], left[0]) and np.allclose(s[-1], left[-1])


def test_wrap_around_keys_keep_the_side_contiguous():
    # Five cones whose track indices wrap past 0: 18, 19, 0, 1, 2 of a 20-cone side.
    left = np.array([(1, 1), (2, 1), (3, 1), (4, 1), (5, 1)], float)
    keys = np.array([18, 19, 0, 1, 2, 0])
    positions = np.vstack([left, [(3, -1)]])
    sides = np.array([0, 0, 0, 0, 0, 1])
    p = BoundaryPerception().perceive((0, 0, 0), positions, sides, keys, (20, 1))
    assert p.left.keys == (18, 19, 0, 1, 2)
    np.testing.assert_allclose(p.left.samples[:, 0], [1, 2, 3, 4, 5])


def test_unlabelled_cones_from_a_lidar_give_the_same_observation():
    left = [(1, 1), (3, 1), (5, 1)]
    right = [(2, -1), (4, -1)]
    labelled = perceive(left, right)
    shuffled = BoundaryPerception().perceive_points((0, 0, 0), left[::-1], right[::-1])
    np.testing.assert_allclose(shuffled.observation, labelled.observation, atol=1e-6)


def test_cached_result_equals_a_fresh_fit():
    rng = np.random.default_rng(0)
    left = np.column_stack([np.arange(0, 12, 1.6), 1.25 + 0.1 * rng.standard_normal(8)])
    right = np.column_stack([np.arange(0.8, 12, 1.6), -1.25 + 0.1 * rng.standard_normal(7)])
    positions = np.vstack([left, right])
    sides = np.array([0] * 8 + [1] * 7)
    keys = np.concatenate([np.arange(8), np.arange(7)])
    bp = BoundaryPerception()
    for x in np.linspace(0, 4, 9):
        pose = (x, 0.05, 0.02)
        cached = bp.perceive(pose, positions, sides, keys, (8, 7))
        fresh = BoundaryPerception().perceive(pose, positions, sides, keys, (8, 7))
        np.testing.assert_array_equal(cached.observation, fresh.observation)
    assert bp.fits < 2 * 9


def test_spline_equals_scipy_natural_cubic_spline():
    from scipy.interpolate import CubicSpline

    from coil_lab.perception.spline import natural_cubic_curve

    rng = np.random.default_rng(0)
    for n in (3, 4, 7, 12):
        y = rng.normal(size=(n, 2))
        t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 2.0, n - 1))])
        ours = natural_cubic_curve(t.tolist(), y, 8)
        at = np.append(np.concatenate([np.linspace(t[i], t[i + 1], 8, endpoint=False) for i in range(n - 1)]), t[-1])
        np.testing.assert_allclose(ours, CubicSpline(t, y, bc_type="natural")(at), atol=1e-9)


def test_coincident_cones_are_merged():
    from coil_lab.perception import fit_side

    curve, samples = fit_side(np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]), 5, 8)
    np.testing.assert_allclose(samples[:, 0], np.linspace(0, 1, 5))
