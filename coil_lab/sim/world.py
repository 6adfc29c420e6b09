"""The pymunk world: a rigid car steered by a kinematic bicycle model among physical cones.

The car is a dynamic box body. Every physics step the bicycle model (see
:mod:`coil_lab.sim.steering`: the original simulator's front reference,
yaw rate v*sin(delta)/L, or the rear-axle one, v*tan(delta)/L) sets the
body's velocity and angular velocity; pymunk integrates them and resolves
contacts. Cones are circle shapes on static bodies until the car touches one:
the contact is reported by a pymunk collision handler (a crash), and the cone
becomes a dynamic body so that the car knocks it away. The boundary lines
between consecutive cones are sensor segments, ``boundary_margin`` thick; the
car's centre coming within that margin of one is the other crash, leaving the
track (the original simulator's 0.25 units from a boundary sample).

Time advances only by the fixed physics step; nothing reads the clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pymunk

from coil_lab.configs import ConfigError, check_ranges, choice, ranged
from coil_lab.sim import fastpath
from coil_lab.sim.steering import STEERING_MODELS, lateral_offset, yaw_rate
from coil_lab.tracks.model import Track

CAR, CAR_CENTRE, CONE, BOUNDARY = 1, 2, 3, 4
LEFT, RIGHT = 0, 1

# Which shapes may touch which: the car's box meets cones, its centre meets boundary lines,
# knocked cones meet each other. Pairs outside these never reach the narrow phase.
_CAT = {CAR: 0b0001, CAR_CENTRE: 0b0010, CONE: 0b0100, BOUNDARY: 0b1000}
FILTERS = {
    CAR: pymunk.ShapeFilter(categories=_CAT[CAR], mask=_CAT[CONE]),
    CAR_CENTRE: pymunk.ShapeFilter(categories=_CAT[CAR_CENTRE], mask=_CAT[BOUNDARY]),
    CONE: pymunk.ShapeFilter(categories=_CAT[CONE], mask=_CAT[CAR] | _CAT[CONE]),
    BOUNDARY: pymunk.ShapeFilter(categories=_CAT[BOUNDARY], mask=_CAT[CAR_CENTRE]),
}


@dataclass(frozen=True)
class CarSpec:
    """The car's body and steering; defaults are the original COIL simulator's car (1 unit = 1 m).

    That car was drawn 30 x 13 px at 32 px per unit (0.94 x 0.41) and turned
    with R = L / sin(delta), L = 2 (``steering="front"``), so its tightest
    circle has a radius of 2 / sin 80° = 2.03.
    """

    # Each figure's range sits beside it (coil_lab.configs): a file or a caller outside it is refused in one line.
    length: float = ranged(0.94, 0, 50, lo_open=True)
    width: float = ranged(0.41, 0, 50, lo_open=True)
    wheelbase: float = ranged(2.0, 0, 50, lo_open=True)
    max_steer_deg: float = ranged(80.0, 0, 90, lo_open=True, hi_open=True)  # the steering limit, ± degrees
    steering: str = choice("front", *STEERING_MODELS)  # "front": R = L / sin(delta); "rear": R = L / tan(delta)
    mass: float = ranged(20.0, 0, 1e6, lo_open=True)

    def __post_init__(self) -> None:
        check_ranges(self, "sim.car")


@dataclass(frozen=True)
class SimConfig:
    """Physics settings; defaults are the original COIL simulator's (the ``paper`` world).

    The control period is ``substeps * physics_dt`` seconds: 2/60 = 1/30 s, as
    the original advanced its simulation by frame-ms / 500 at 60 frames a
    second. That also made its simulated time run at twice the wall clock, and
    the paper's lap times are on that wall clock: ``paper_clock`` is the
    paper's seconds per simulated second (0.5), used to report lap times
    beside Table 2.
    """

    car: CarSpec = field(default_factory=CarSpec)
    speed: float = ranged(1.0, 0, 100, lo_open=True)  # constant cruise speed, m/s
    physics_dt: float = ranged(1.0 / 60.0, 1e-4, 0.5)  # s
    substeps: int = ranged(2, 1, 100, integer=True)  # physics steps per control step: a 1/30 s control period
    cone_radius: float = ranged(0.095, 0, 10, lo_open=True)
    cone_mass: float = ranged(0.1, 0, 1e6, lo_open=True)
    boundary_margin: float = ranged(0.25, 0, 10)  # the car's centre this close to a boundary line is off the track
    ground_damping: float = ranged(0.25, 0, 1)  # fraction of its velocity a free body keeps after one second
    paper_clock: float = ranged(0.5, 0, 100, lo_open=True)  # the paper's (wall-clock) seconds per simulated second

    def __post_init__(self) -> None:
        check_ranges(self, "sim")
        if not isinstance(self.car, CarSpec):
            raise ConfigError(f"sim.car must be a CarSpec, got {type(self.car).__name__}")

    @property
    def control_dt(self) -> float:
        return self.physics_dt * self.substeps

    @property
    def step_length(self) -> float:
        """Metres driven per control step."""
        return self.speed * self.control_dt


class World:
    """One car on one track in a pymunk space."""

    def __init__(self, track: Track, config: SimConfig = SimConfig(), fast: bool = True) -> None:
        self.track = track
        self.config = config
        # pymunk's cffi functions for the car's hot loop, or None: the public API then does the same steps
        self._cp = fastpath.lib() if fast else None
        self.space = pymunk.Space()
        self.space.damping = config.ground_damping
        car = config.car
        self.car = pymunk.Body(car.mass, pymunk.moment_for_box(car.mass, (car.length, car.width)))
        self.car_shape = pymunk.Poly.create_box(self.car, (car.length, car.width), radius=0.0)
        self.car_shape.collision_type = CAR
        self.car_shape.filter = FILTERS[CAR]
        self.car_shape.friction = 0.6
        self.car_centre = pymunk.Circle(self.car, 0.01)
        self.car_centre.sensor = True
        self.car_centre.collision_type = CAR_CENTRE
        self.car_centre.filter = FILTERS[CAR_CENTRE]
        self.space.add(self.car, self.car_shape, self.car_centre)
        self._rear_offset = lateral_offset(car)  # body centre ahead of the point moving along the heading

        # Cone positions as arrays (for perception); index = LEFT cones then RIGHT cones.
        self.cone_home = np.vstack([track.left, track.right])
        self.cone_side = np.concatenate([np.full(len(track.left), LEFT), np.full(len(track.right), RIGHT)])
        self.cone_index = np.concatenate([np.arange(len(track.left)), np.arange(len(track.right))])
        self.cone_positions = self.cone_home.copy()
        # 0 while every cone is where the track has it; a fresh number each time one moves.
        self.cones_version = 0
        self._versions = 0
        self._cone_bodies: list[pymunk.Body] = []
        self._shape_cone: dict[pymunk.Shape, int] = {}
        self._build_cones()
        self._build_boundaries()

        self.space.on_collision(CAR, CONE, begin=self._on_cone_contact)
        self.space.on_collision(CAR_CENTRE, BOUNDARY, begin=self._on_boundary)
        self.knocked: list[int] = []  # cones made dynamic (they may have moved)
        self._touched: list[int] = []  # cones touched while static, not yet knocked
        self.crash: str | None = None
        self.crash_cone: int | None = None
        self.time = 0.0
        self.steering_deg = 0.0
        self.reset()

    # ------------------------------------------------------------------ construction
    def _build_cones(self) -> None:
        for i, (x, y) in enumerate(self.cone_home):
            body = pymunk.Body(body_type=pymunk.Body.STATIC)
            body.position = (float(x), float(y))
            shape = pymunk.Circle(body, self.config.cone_radius)
            shape.mass = self.config.cone_mass
            shape.friction = 0.8
            shape.elasticity = 0.2
            shape.collision_type = CONE
            shape.filter = FILTERS[CONE]
            self.space.add(body, shape)
            self._cone_bodies.append(body)
            self._shape_cone[shape] = i

    def _restore_cones(self) -> None:
        """Put knocked cones back where the track has them, static again."""
        for i in self.knocked:
            body = self._cone_bodies[i]
            self.space.remove(body, *body.shapes)
            body.body_type = pymunk.Body.STATIC
            body.position = tuple(self.cone_home[i])
            body.angle = 0.0
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0
            self.space.add(body, *body.shapes)
        self.knocked = []
        self.cone_positions = self.cone_home.copy()
        self.cones_version = 0

    def _build_boundaries(self) -> None:
        static = self.space.static_body
        # the centre circle (0.01) touching a segment this thick: centre within boundary_margin of the line
        radius = max(self.config.boundary_margin - 0.01, 0.005)
        for side in (self.track.left, self.track.right):
            for a, b in zip(side, np.roll(side, -1, axis=0), strict=False):
                seg = pymunk.Segment(static, (float(a[0]), float(a[1])), (float(b[0]), float(b[1])), radius)
                seg.sensor = True
                seg.collision_type = BOUNDARY
                seg.filter = FILTERS[BOUNDARY]
                self.space.add(seg)

    # ------------------------------------------------------------------ collision handlers
    def _on_cone_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data) -> None:
        cone_shape = arbiter.shapes[1]
        index = self._shape_cone.get(cone_shape)
        if self.crash is None:
            self.crash = "cone"
            self.crash_cone = index
        if index is not None and cone_shape.body.body_type == pymunk.Body.STATIC:
            # A static cone would stop the car dead: let this first touch pass. If the
            # world keeps running (``coast``), the cone becomes dynamic and the next
            # contact knocks it away; an episode that simply ends never pays for that.
            arbiter.process_collision = False
            if index not in self._touched:
                self._touched.append(index)

    def _knock_touched(self) -> None:
        for index in self._touched:
            body = self._cone_bodies[index]
            if body.body_type == pymunk.Body.STATIC:
                self.space.remove(body, *body.shapes)
                body.body_type = pymunk.Body.DYNAMIC
                self.space.add(body, *body.shapes)
                self.knocked.append(index)
        self._touched = []

    def _on_boundary(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data) -> None:
        if self.crash is None:
            self.crash = "off_track"

    # ------------------------------------------------------------------ state
    def reset(self, position=None, heading: float | None = None) -> None:
        """Put the car at the start (or ``position``/``heading``), restore knocked cones, clear the crash."""
        if self.knocked:
            self._restore_cones()
        self._touched = []
        pos = self.track.start_position if position is None else np.asarray(position, dtype=float)
        car = self.car
        _cp = self._cp
        if _cp is not None:
            body = car._body
            _cp.cpBodySetPosition(body, (float(pos[0]), float(pos[1])))
            _cp.cpBodySetAngle(body, float(self.track.start_heading if heading is None else heading))
            _cp.cpBodySetVelocity(body, (0.0, 0.0))
            _cp.cpBodySetAngularVelocity(body, 0.0)
        else:
            car.position = (float(pos[0]), float(pos[1]))
            car.angle = float(self.track.start_heading if heading is None else heading)
            car.velocity = (0.0, 0.0)
            car.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(car)
        self.crash = None
        self.crash_cone = None
        self.time = 0.0
        self._physics_steps = 0
        self.steering_deg = 0.0

    @property
    def pose(self) -> tuple[float, float, float]:
        """(x, y, heading) of the car's centre; heading in radians, not wrapped."""
        _cp = self._cp
        if _cp is not None:
            body = self.car._body
            p = _cp.cpBodyGetPosition(body)
            return p.x, p.y, _cp.cpBodyGetAngle(body)
        p = self.car.position
        return p.x, p.y, self.car.angle

    def step(self, steering_deg: float) -> str | None:
        """Advance one control period with the given steering angle (degrees, clipped to the car's maximum).

        Stops early at the physics step where a crash happens. Returns the crash
        cause (``"cone"`` or ``"off_track"``) or ``None``.
        """
        cfg = self.config
        max_steer = cfg.car.max_steer_deg
        steer = min(max(float(steering_deg), -max_steer), max_steer)
        if steer != steer:  # NaN
            raise ValueError("steering angle is NaN")
        self.steering_deg = steer
        if self.crash is not None:
            self.coast(cfg.substeps)
            return self.crash
        v = cfg.speed
        omega = yaw_rate(v, steer, cfg.car)
        lateral = omega * self._rear_offset
        half = 0.5 * omega * cfg.physics_dt
        car = self.car
        space = self.space
        dt = cfg.physics_dt
        cos, sin = math.cos, math.sin
        _cp = self._cp
        if _cp is not None:
            # The hot loop calls chipmunk directly. Bypassing Space.step's Python wrapper is
            # safe here because no callback of this world adds, removes or defers anything
            # during a step (touched cones are knocked later, in ``coast``).
            body = car._body
            cp_space = space._space
            get_angle, set_w, set_v = _cp.cpBodyGetAngle, _cp.cpBodySetAngularVelocity, _cp.cpBodySetVelocity
            space_step = _cp.cpSpaceStep
            for _ in range(cfg.substeps):
                h = get_angle(body) + half  # midpoint heading over the step
                c, s = cos(h), sin(h)
                # Both are set every step: the space's damping (for knocked cones) decays them.
                set_w(body, omega)
                set_v(body, (v * c - lateral * s, v * s + lateral * c))
                space_step(cp_space, dt)
                if self.crash is not None:
                    break
        else:
            for _ in range(cfg.substeps):
                h = car.angle + half
                c, s = cos(h), sin(h)
                car.angular_velocity = omega
                car.velocity = (v * c - lateral * s, v * s + lateral * c)
                space.step(dt)
                if self.crash is not None:
                    break
        self._physics_steps += _ + 1
        self.time = self._physics_steps * dt
        if self.knocked:
            self._update_knocked()
        return self.crash

    def coast(self, physics_steps: int) -> None:
        """Let the car and knocked cones move freely (after a crash): pymunk contacts and ground damping only."""
        for _ in range(physics_steps):
            if self._touched:
                self._knock_touched()
            self.space.step(self.config.physics_dt)
        self._physics_steps += physics_steps
        self.time = self._physics_steps * self.config.physics_dt
        if self.knocked:
            self._update_knocked()

    def _update_knocked(self) -> None:
        moved = False
        for i in self.knocked:
            p = self._cone_bodies[i].position
            if p.x != self.cone_positions[i, 0] or p.y != self.cone_positions[i, 1]:
                self.cone_positions[i] = (p.x, p.y)
                moved = True
        if moved:
            self._versions += 1
            self.cones_version = self._versions

    def car_corners(self) -> np.ndarray:
        """The car box's four corners in world coordinates (for drawing)."""
        return np.array([tuple(self.car.local_to_world(v)) for v in self.car_shape.get_vertices()])
