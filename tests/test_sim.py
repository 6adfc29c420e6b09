import math

import numpy as np
import pymunk
import pytest

from coil_lab.sim import SimConfig, World
from coil_lab.tracks import load_track, track_from_centre_line


def straight_track():
    """A long rounded rectangle whose first straight points along +x."""
    pts = [(0, 0), (20, 0), (40, 0), (60, 0), (70, 10), (60, 20), (40, 20), (20, 20), (0, 20), (-10, 10)]
    return track_from_centre_line("straight", np.array(pts, float))


def test_driving_straight_into_a_cone_crashes_through_the_pymunk_contact():
    track = straight_track()
    world = World(track, SimConfig(speed=2.0))
    # On the centre line, facing left cone 6 across the track.
    target = track.left[6]
    world.reset(position=(target[0], track.start_position[1]), heading=math.pi / 2)
    calls = []
    original = world._on_cone_contact
    world.space.on_collision(1, 3, begin=lambda arb, space, data: (calls.append(1), original(arb, space, data)))
    for _ in range(100):
        if world.step(0.0):
            break
    assert world.crash == "cone"
    assert calls, "the crash must come from the pymunk collision handler"
    assert world.crash_cone == 6


def test_a_hit_cone_is_knocked_away_and_reset_restores_it():
    track = straight_track()
    world = World(track)
    target = track.left[6]
    world.reset(position=(target[0], track.start_position[1]), heading=math.pi / 2)
    while world.step(0.0) is None:
        pass
    hit = world.crash_cone
    home = world.cone_home[hit].copy()
    for _ in range(30):
        world.step(0.0)  # after a crash the car coasts into the cone
    assert world._cone_bodies[hit].body_type == pymunk.Body.DYNAMIC
    moved = np.hypot(*(world.cone_positions[world.knocked] - world.cone_home[world.knocked]).T)
    assert moved.max() > 0.05
    assert world.cones_version != 0
    world.reset()
    assert world.crash is None and world.cones_version == 0
    assert np.array_equal(world.cone_positions, world.cone_home)
    assert world._cone_bodies[hit].body_type == pymunk.Body.STATIC
    assert tuple(world._cone_bodies[hit].position) == pytest.approx(tuple(home))


def test_leaving_the_track_between_cones_is_a_crash():
    track = straight_track()
    world = World(track, SimConfig(speed=2.0))
    # Aim between two right cones, perpendicular to the track: the car centre crosses the boundary line.
    gap = (track.right[8] + track.right[9]) / 2
    x0, y0 = (gap[0], track.start_position[1])
    world.reset(position=(x0, y0), heading=-math.pi / 2)
    for _ in range(50):
        if world.step(0.0):
            break
    assert world.crash in ("off_track", "cone")
    # Through the middle of a wide gap the car's centre crosses the line: make the gap wide.
    right = np.delete(track.right, [9], axis=0)
    wide = track.copy(right=right)
    world = World(wide, SimConfig(speed=2.0))
    world.reset(position=(track.right[9][0], y0), heading=-math.pi / 2)
    for _ in range(50):
        if world.step(0.0):
            break
    assert world.crash == "off_track"


def test_bicycle_model_turn_radius():
    cfg = SimConfig()
    world = World(straight_track(), cfg)
    world.reset(position=(1000.0, 1000.0), heading=0.0)  # far from every cone
    steer = 20.0
    omega = cfg.speed * math.tan(math.radians(steer)) / cfg.car.wheelbase
    for _ in range(10):
        world.step(steer)
    assert world.pose[2] == pytest.approx(omega * 10 * cfg.control_dt, rel=1e-9)
    # The rear axle moves on a circle of radius L / tan(delta).
    radius = cfg.car.wheelbase / math.tan(math.radians(steer))
    x, y, h = world.pose
    rear = np.array([x - math.cos(h) * cfg.car.wheelbase / 2, y - math.sin(h) * cfg.car.wheelbase / 2])
    start_rear = np.array([1000.0 - cfg.car.wheelbase / 2, 1000.0])
    centre = start_rear + np.array([0.0, radius])
    assert np.hypot(*(rear - centre)) == pytest.approx(radius, rel=1e-3)


def test_steering_is_clipped_and_time_is_fixed_steps():
    world = World(load_track("oval"))
    world.reset(position=(500.0, 500.0), heading=0.0)  # nothing to hit out here
    world.step(500.0)
    assert world.steering_deg == 80.0
    assert world.time == pytest.approx(SimConfig().control_dt)
    with pytest.raises(ValueError):
        world.step(float("nan"))


def test_same_inputs_same_trajectory_bit_for_bit():
    def trajectory():
        world = World(load_track("kidney"))
        rng = np.random.default_rng(5)
        poses = []
        for _ in range(40):
            world.step(float(rng.uniform(-10, 10)))
            poses.append(world.pose)
        return poses

    assert trajectory() == trajectory()
