import math

import numpy as np
import pymunk
import pytest

from coil_lab.env.worlds import world_config
from coil_lab.sim import CarSpec, SimConfig, World
from coil_lab.sim.steering import min_turn_radius
from coil_lab.tracks import load_track, track_from_centre_line

PAPER = world_config("paper").sim
CLASSIC = world_config("classic").sim


def wide_track(width=8.0):
    """A big rounded rectangle, far wider than the car, whose first straight runs along +x."""
    pts = [(0, 0), (30, 0), (60, 0), (90, 0), (105, 20), (90, 40), (60, 40), (30, 40), (0, 40), (-15, 20)]
    return track_from_centre_line("wide", np.array(pts, float), width=width, spacing=1.6)


def lane(half_width=4.0, spacing=1.6):
    """Two exactly straight cone lines along +x (the world needs no closed or valid track)."""
    from coil_lab.tracks.model import Track

    xs = np.arange(0.0, 100.0, spacing)
    return Track(name="lane", left=np.column_stack([xs, np.full_like(xs, half_width)]),
                 right=np.column_stack([xs, np.full_like(xs, -half_width)]),
                 start_position=np.array([1.0, 0.0]), start_heading=0.0)


def straight_bit(track, side="left", near=(45.0, 0.0)):
    """Index, position and unit direction of the boundary segment of ``side`` nearest ``near``."""
    cones = getattr(track, side)
    i = int(np.argmin(np.hypot(*(cones - np.array(near)).T)))
    d = cones[i + 1] - cones[i]
    return i, cones[i], d / np.hypot(*d)


def test_paper_world_turning_circle_is_the_originals_L_over_sin_delta():
    world = World(wide_track(), PAPER)
    assert min_turn_radius(PAPER.car) == pytest.approx(2.0 / math.sin(math.radians(80.0)))  # 2.03
    world.reset(position=(1000.0, 1000.0), heading=0.0)  # far from every cone
    xs = []
    for _ in range(400):
        world.step(80.0)
        xs.append(world.pose[:2])
    xs = np.array(xs)
    # The car's centre (the point the original moved along its heading) runs on a circle of radius L / sin(80°)
    centre = np.array([1000.0, 1000.0 + 2.0 / math.sin(math.radians(80.0))])
    radii = np.hypot(*(xs - centre).T)
    assert radii == pytest.approx(2.0309, abs=2e-3)
    # yaw rate v sin(delta) / L
    assert world.pose[2] == pytest.approx(400 * PAPER.control_dt * math.sin(math.radians(80)) / 2.0, rel=1e-9)


def test_classic_world_keeps_the_rear_axle_model():
    world = World(wide_track(), CLASSIC)
    world.reset(position=(1000.0, 1000.0), heading=0.0)
    steer = 20.0
    for _ in range(10):
        world.step(steer)
    omega = CLASSIC.speed * math.tan(math.radians(steer)) / CLASSIC.car.wheelbase
    assert world.pose[2] == pytest.approx(omega * 10 * CLASSIC.control_dt, rel=1e-9)
    radius = CLASSIC.car.wheelbase / math.tan(math.radians(steer))
    x, y, h = world.pose
    half = CLASSIC.car.wheelbase / 2
    rear = np.array([x - math.cos(h) * half, y - math.sin(h) * half])
    centre = np.array([1000.0 - half, 1000.0 + radius])
    assert np.hypot(*(rear - centre)) == pytest.approx(radius, rel=1e-3)


def _drive_straight(world, position, heading, steps=400):
    world.reset(position=position, heading=heading)
    for _ in range(steps):
        if world.step(0.0):
            return world.crash
    return None


def test_head_on_cone_contact_happens_at_the_cars_front_a_pymunk_contact():
    track = wide_track()
    world = World(track, PAPER)
    i, cone, d = straight_bit(track, "left")
    calls = []
    original = world._on_cone_contact
    world.space.on_collision(1, 3, begin=lambda arb, space, data: (calls.append(1), original(arb, space, data)))
    normal = np.array([-d[1], d[0]])  # from the left line outwards
    start = cone - normal * 3.0  # 3 m inside the track, facing the cone
    assert _drive_straight(world, start, math.atan2(normal[1], normal[0])) == "cone"
    assert calls, "the crash must come from the pymunk collision handler"
    assert world.crash_cone == i
    gap = math.hypot(*(np.array(world.pose[:2]) - cone))
    reach = PAPER.car.length / 2 + PAPER.cone_radius  # 0.565: box front + cone radius
    assert reach - PAPER.step_length <= gap <= reach + 1e-6
    # the original's 0.4 crash circle lies between the box's side reach (0.30) and its front reach (0.565)
    assert PAPER.car.width / 2 + PAPER.cone_radius < 0.4 < reach


@pytest.mark.parametrize("offset, crash", [(0.27, "cone"), (0.32, None)])
def test_side_contact_distance_is_half_the_car_width_plus_the_cone_radius(offset, crash):
    world = World(lane(), PAPER)
    world.reset(position=(40.0, 4.0 - offset), heading=0.0)  # along the left cone line, `offset` m inside
    result = None
    for _ in range(60):  # 2 m: past the next cones
        if world.step(0.0):
            result = world.crash
            break
    assert result == crash


def test_off_track_when_the_centre_comes_within_the_boundary_margin():
    track = wide_track()
    # a wide gap in the right line: the car's box passes between cones, its centre meets the line
    i, cone, d = straight_bit(track, "right", near=(45.0, 4.0))
    right = np.delete(track.right, [i + 1, i + 2], axis=0)
    gap_track = track.copy(right=right)
    world = World(gap_track, PAPER)
    mid = (track.right[i + 1] + track.right[i + 2]) / 2
    normal = np.array([d[1], -d[0]])  # outwards, to the right of the driving direction
    assert _drive_straight(world, mid - normal * 2.0, math.atan2(normal[1], normal[0])) == "off_track"
    a, b = right[i], right[i + 1]
    p = np.array(world.pose[:2])
    t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
    dist = math.hypot(*(p - (a + t * (b - a))))
    assert PAPER.boundary_margin - PAPER.step_length <= dist <= PAPER.boundary_margin + 1e-6


def test_a_hit_cone_is_knocked_away_and_reset_restores_it():
    track = wide_track()
    world = World(track, PAPER)
    i, cone, d = straight_bit(track, "left")
    normal = np.array([-d[1], d[0]])
    assert _drive_straight(world, cone - normal * 2.0, math.atan2(normal[1], normal[0])) == "cone"
    hit = world.crash_cone
    home = world.cone_home[hit].copy()
    for _ in range(60):
        world.step(0.0)  # after a crash the car coasts into the cone
    assert world._cone_bodies[hit].body_type == pymunk.Body.DYNAMIC
    moved = np.hypot(*(world.cone_positions[world.knocked] - world.cone_home[world.knocked]).T)
    assert moved.max() > 0.02
    assert world.cones_version != 0
    world.reset()
    assert world.crash is None and world.cones_version == 0
    assert np.array_equal(world.cone_positions, world.cone_home)
    assert world._cone_bodies[hit].body_type == pymunk.Body.STATIC
    assert tuple(world._cone_bodies[hit].position) == pytest.approx(tuple(home))


def test_steering_is_clipped_and_time_is_fixed_steps():
    world = World(wide_track())
    world.reset(position=(500.0, 500.0), heading=0.0)  # nothing to hit out here
    world.step(500.0)
    assert world.steering_deg == 80.0
    assert world.time == pytest.approx(SimConfig().control_dt)
    assert SimConfig().control_dt == pytest.approx(1 / 30)
    with pytest.raises(ValueError):
        world.step(float("nan"))


def test_car_spec_rejects_nonsense_with_the_field_named():
    with pytest.raises(ValueError, match="steering"):
        CarSpec(steering="sideways")
    with pytest.raises(ValueError, match="car.wheelbase"):
        CarSpec(wheelbase=-1.0)
    with pytest.raises(ValueError, match="sim.substeps"):
        SimConfig(substeps=0)


def _trajectory(fast, track, config, seed=5, steps=300):
    world = World(track, config, fast=fast)
    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(steps):
        world.step(float(rng.uniform(-30, 30)))
        poses.append(world.pose)
        if world.crash:
            world.reset()
    return poses


@pytest.mark.parametrize("config", [PAPER, CLASSIC], ids=["paper", "classic"])
def test_same_inputs_same_trajectory_bit_for_bit(config):
    track = load_track("oval") if config is CLASSIC else wide_track()
    assert _trajectory(True, track, config) == _trajectory(True, track, config)


@pytest.mark.parametrize("config", [PAPER, CLASSIC], ids=["paper", "classic"])
def test_fast_path_and_public_pymunk_api_give_the_same_trajectory_bit_for_bit(config):
    from coil_lab.sim import fastpath

    assert fastpath.lib() is not None, "pymunk 7 is pinned: the fast path should be active"
    track = wide_track(width=2.4)
    fast = _trajectory(True, track, config)
    public = _trajectory(False, track, config)
    assert World(track, config, fast=False)._cp is None
    assert fast == public
