"""The virtual robot: the pymunk world as a robot, with an RPLidar on a TCP socket and a UDP command receiver.

* **Lidar**: it spins: ``samples_per_scan`` samples a rotation (angular
  resolution), ``scan_hz`` rotations a second (the A1 does 5.5–10 Hz), and at
  every physics step the samples that have come due are raycast from the
  lidar's pose on the car at that moment against the cones of the pymunk
  space (the shapes a bounding-box query returns within the lidar's range,
  where pymunk has them, so a knocked cone is seen where it lies) and sent at
  once through :class:`~coil_lab.robot.emulator.LidarEmulator`, the real byte
  protocol: every sample, the 0° one included, leaves when it is measured.
  Gaussian range noise, dropouts (no return, as the A1 reports distance 0), a
  lidar mounted off-centre.
* **Latency, as the robot sees it**: the time each rotation's last sample left
  the lidar is kept; a command names the rotation it was computed from, so
  its arrival gives the end-to-end latency (``status()['latency_ms']``); a
  stop arriving after moving commands is timed from the lidar's last bytes
  (``stop_delays``: the link's watchdog as the robot sees it).
* **Commands**: authenticated (v, ω) frames (:mod:`coil_lab.robot.command`);
  forged, unsigned, replayed or out-of-limit frames are refused and never move
  the car. (v, ω) are turned back into the world's steering angle with the
  world's own steering model (κ = ω / v → δ), so the car moves as the
  simulator's car does; v is the real speed divided by the scale.
* **Safety**: with no valid command for ``command_timeout_s`` the car stops
  (counted in ``timeout_stops``), at that moment, not at the next physics
  step; a flood of refused frames stops it at once (``flood_stops``); an
  ESTOP frame latches stop until restart.
* **Time**: ``lockstep`` — after each rotation it waits (up to
  ``lockstep_timeout_s`` of wall time) for the link's next command, so a run
  is as fast as the CPU allows and independent of load; otherwise it runs in
  real time, ``time_scale`` simulated seconds per wall second.
"""

from __future__ import annotations

import dataclasses
import math
import select
import time
from dataclasses import dataclass

import numpy as np
import pymunk

from coil_lab.env.progress import Progress
from coil_lab.robot.command import (
    DEFAULT_MAX_SPEED,
    DEFAULT_MAX_YAW_RATE,
    DEFAULT_ROBOT_TIMEOUT_S,
    NO_SCAN,
    CommandReceiver,
)
from coil_lab.robot.cones import LidarMount
from coil_lab.robot.emulator import LidarEmulator, encode_samples
from coil_lab.sim import CONE, World
from coil_lab.sim.steering import steering_for_curvature


@dataclass(frozen=True)
class LidarSimConfig:
    """The emulated lidar, in real metres."""

    samples_per_scan: int = 360  # angular resolution: 360 / samples degrees
    scan_hz: float = 5.5
    noise_m: float = 0.0  # range noise, standard deviation
    dropout: float = 0.0  # probability a sample has no return
    max_range_m: float = 12.0
    mount: LidarMount = LidarMount()
    left_radius_m: float = 0.0  # 0 = the world's cone radius x scale; two sizes for "size" classification
    right_radius_m: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not 16 <= self.samples_per_scan <= 8000:
            raise ValueError(f"lidar samples per scan must be in 16..8000, got {self.samples_per_scan}")
        if not 0.5 <= self.scan_hz <= 50:
            raise ValueError(f"lidar scan rate must be in 0.5..50 Hz, got {self.scan_hz}")
        if self.noise_m < 0 or not 0 <= self.dropout < 1:
            raise ValueError("lidar noise must be >= 0 m and dropout in [0, 1)")


def raycast(origin, heading: float, centres: np.ndarray, radii: np.ndarray, n: int, max_range: float):
    """Distances (n,) of rays at angles heading − 2πk/n (clockwise) from ``origin`` to the nearest circle (inf = none)."""
    return raycast_angles(origin, heading - 2 * math.pi * np.arange(n) / n, centres, radii, max_range)


def raycast_angles(origin, ang: np.ndarray, centres: np.ndarray, radii: np.ndarray, max_range: float):
    """Distances of rays at world angles ``ang`` (radians) from ``origin`` to the nearest circle (inf = none)."""
    n = len(ang)
    d = np.column_stack([np.cos(ang), np.sin(ang)])  # (n, 2)
    if not len(centres):
        return np.full(n, np.inf)
    w = centres - np.asarray(origin)  # (m, 2)
    b = d @ w.T  # (n, m)
    c = (w * w).sum(axis=1) - radii * radii  # (m,)
    disc = b * b - c
    hit = disc >= 0
    t = np.where(hit, b - np.sqrt(np.where(hit, disc, 0.0)), np.inf)
    t = np.where(t > 0, t, np.inf)
    out = t.min(axis=1)
    out[out > max_range] = np.inf
    return out


class VirtualRobot:
    """A simulated car driven by UDP commands, seen through an emulated RPLidar.

    ``track``: a :class:`~coil_lab.tracks.Track` (in simulated units);
    ``env_config``: the world; ``scale``: metres per simulated unit.
    """

    def __init__(self, track, env_config, scale: float, key: bytes, lidar: LidarSimConfig = LidarSimConfig(),
                 lidar_host: str = "127.0.0.1", lidar_port: int = 5600, cmd_url: str = "udp://127.0.0.1:5601",
                 allow_remote: bool = False, lockstep: bool = False, lockstep_timeout_s: float = 1.0,
                 time_scale: float = 1.0, command_timeout_s: float = DEFAULT_ROBOT_TIMEOUT_S,
                 max_speed: float = DEFAULT_MAX_SPEED, max_yaw_rate: float = DEFAULT_MAX_YAW_RATE) -> None:
        if not scale > 0:
            raise ValueError(f"scale must be > 0 metres per unit, got {scale}")
        self.track = track
        self.env_config = env_config
        self.scale = scale
        self.lidar = lidar
        self.world = World(track, env_config.sim)
        self._base_sim = env_config.sim
        self.progress = Progress(track.centre_line)
        self.progress.reset(track.start_position)
        self.emulator = LidarEmulator(lidar_host, lidar_port, lidar.samples_per_scan, lidar.scan_hz)
        self.receiver = CommandReceiver(cmd_url, key, allow_remote, max_speed, max_yaw_rate)
        self.receiver.keep_arrivals = True
        self.lockstep = lockstep
        self.lockstep_timeout_s = lockstep_timeout_s
        self.time_scale = time_scale
        self.command_timeout_s = command_timeout_s
        self.rng = np.random.default_rng(lidar.seed)
        r = env_config.sim.cone_radius * scale
        self._radii_m = np.where(self.world.cone_side == 0, lidar.left_radius_m or r, lidar.right_radius_m or r)
        self.v = 0.0  # m/s, from the last accepted command
        self.omega = 0.0
        self.time = 0.0  # simulated seconds
        self.moving_time = 0.0
        self.distance = 0.0  # simulated units driven
        self.lap_times: list[float] = []
        self._lap_start = 0.0
        self.crash: str | None = None
        self.steering_log: list[float] = []  # steering angle (deg) applied at each control step while moving
        self._last_cmd_wall = -math.inf
        self.scans = 0  # rotations completed on the stream
        self.timeout_stops = 0  # the car stopped itself: no valid command for command_timeout_s
        self.flood_stops = 0  # the car stopped itself: a flood of refused frames (CommandReceiver.flooded)
        self.latencies_ms: list[float] = []  # rotation's last sample sent -> command computed from it arrives
        self.stop_delays: list[tuple[float, float]] = []  # (stop arrival, lidar's last bytes), after moving
        self.stop_arrivals: list[float] = []  # time.monotonic() of every stop frame's arrival (the last 1000)
        self.last_lidar_send = -math.inf  # time.monotonic() of the last lidar bytes sent
        self._moving = False  # the last accepted command moved the car
        self._stream_gen = None  # the emulator's scan generation being streamed
        self._stream_t0 = 0.0
        self._next_sample = 0
        self._starts_sent = 0
        self._rotation_sent: dict[int, float] = {}

    @property
    def lidar_url(self) -> str:
        return self.emulator.url

    @property
    def cmd_address(self) -> tuple[str, int]:
        return self.receiver.address

    @property
    def laps(self) -> int:
        return len(self.lap_times)

    # ------------------------------------------------------------------ lidar
    def _lidar_view(self):
        """(origin in m, the lidar's 0° world angle, cone centres in m, radii in m) at the current pose."""
        cfg = self.lidar
        x, y, h = self.world.pose
        m = cfg.mount
        ox = x + (m.x_m * math.cos(h) - m.y_m * math.sin(h)) / self.scale
        oy = y + (m.x_m * math.sin(h) + m.y_m * math.cos(h)) / self.scale
        reach = cfg.max_range_m / self.scale

        hits = self.world.space.bb_query(pymunk.BB(ox - reach, oy - reach, ox + reach, oy + reach),
                                         pymunk.ShapeFilter())
        idx = [self.world._shape_cone[s] for s in hits if s.collision_type == CONE and s in self.world._shape_cone]
        centres = np.array([tuple(self.world._cone_bodies[i].position) for i in idx]).reshape(-1, 2) * self.scale
        radii = self._radii_m[idx] if idx else np.empty(0)
        return (ox * self.scale, oy * self.scale), h + math.radians(m.yaw_deg), centres, radii

    def _measure(self, k: np.ndarray) -> np.ndarray:
        """Distances in mm (0 = no return) of samples ``k`` (indices within a rotation) from the current pose."""
        cfg = self.lidar
        origin, heading, centres, radii = self._lidar_view()
        n = cfg.samples_per_scan
        dist = raycast_angles(origin, heading - 2 * math.pi * k / n, centres, radii, cfg.max_range_m)
        if cfg.noise_m > 0:
            dist = dist + self.rng.normal(0.0, cfg.noise_m, len(k))
        if cfg.dropout > 0:
            dist[self.rng.random(len(k)) < cfg.dropout] = np.inf
        return np.where(np.isfinite(dist) & (dist > 0), dist * 1000.0, 0.0)

    def scan(self) -> tuple[np.ndarray, np.ndarray]:
        """One whole rotation from the current pose: (angles deg clockwise, distances mm; 0 = no return)."""
        n = self.lidar.samples_per_scan
        return 360.0 * np.arange(n) / n, self._measure(np.arange(n))

    def publish_scan(self) -> bool:
        """Send one whole rotation from the current pose at once (tests; :meth:`run` streams instead)."""
        angles, dist = self.scan()
        ok = self.emulator.publish(angles, dist, np.where(dist > 0, 47, 0))
        self.scans += ok
        return ok

    def stream_lidar(self) -> int:
        """Send the samples that have come due by now (simulated time), measured now; returns the number of
        rotations this completed. A silent lidar skips its samples; a new SCAN starts the count again."""
        em = self.emulator
        if em.client is None or not em.scanning:
            self._stream_gen = None
            return 0
        n = self.lidar.samples_per_scan
        period = 1.0 / (self.lidar.scan_hz * n)
        if em.scan_generation != self._stream_gen:
            self._stream_gen = em.scan_generation
            self._stream_t0, self._next_sample, self._starts_sent = self.time, 0, 0
            self._rotation_sent.clear()
        due = int(math.floor((self.time - self._stream_t0) / period + 1e-6)) + 1  # samples measured by now
        if due <= self._next_sample:
            return 0
        if em.silent:
            self._next_sample = due
            return 0
        idx = np.arange(self._next_sample, due)
        self._next_sample = due
        k = idx % n
        dist = self._measure(k)
        start = k == 0
        if not em.stream(encode_samples(360.0 * k / n, dist, np.where(dist > 0, 47, 0), start)):
            return 0
        now = time.monotonic()
        self.last_lidar_send = now
        completed = 0
        for _ in range(int(start.sum())):
            if self._starts_sent >= 1:  # this start flag closes the previous rotation
                self._rotation_sent[self._starts_sent - 1] = now
                completed += 1
            self._starts_sent += 1
        if len(self._rotation_sent) > 512:
            for r in sorted(self._rotation_sent)[:256]:
                del self._rotation_sent[r]
        self.scans += completed
        return completed

    # ------------------------------------------------------------------ motion
    def _poll_commands(self) -> bool:
        cmd = self.receiver.poll()
        for t, c in self.receiver.arrivals:
            sent = self._rotation_sent.get(c.scan) if c.scan != NO_SCAN else None
            if sent is not None and not c.stop:
                self.latencies_ms.append((t - sent) * 1000.0)
            if c.stop:
                if self._moving:
                    self.stop_delays.append((t, self.last_lidar_send))
                self.stop_arrivals.append(t)
                if len(self.stop_arrivals) > 2000:
                    del self.stop_arrivals[:1000]
            self._moving = not c.stop
        self.receiver.arrivals.clear()
        if cmd is not None:
            self._last_cmd_wall = time.monotonic()
            stop = cmd.stop or self.receiver.estopped
            self.v, self.omega = (0.0, 0.0) if stop else (max(0.0, cmd.v), cmd.omega)
        if self.receiver.flooded and not self.lockstep:  # a flood of refused frames: stand still at once
            if self.v != 0.0 or self.omega != 0.0:
                self.flood_stops += 1
            self.v, self.omega = 0.0, 0.0
        return cmd is not None

    def _step(self) -> None:
        """One control period of the world with the current command."""
        dt = self._base_sim.control_dt
        if not self.lockstep:
            self._check_timeout()
        v_sim = self.v / self.scale
        if self.crash is None and v_sim > 1e-9:
            steer = steering_for_curvature(self.omega / v_sim, self._base_sim.car)
            if self.world.config.speed != v_sim:
                self.world.config = dataclasses.replace(self._base_sim, speed=v_sim)
            if self.moving_time == 0.0:
                self._lap_start = self.time  # lap time runs from the first move
            before = self.world.pose
            crash = self.world.step(steer)
            after = self.world.pose
            self.distance += math.hypot(after[0] - before[0], after[1] - before[1])
            self.steering_log.append(steer)
            self.moving_time += dt
            if crash is not None:
                self.crash = crash
            total = self.progress.update(after[:2])
            laps_now = max(0, int(total // self.progress.length))
            while self.crash is None and laps_now > len(self.lap_times):
                self.lap_times.append(self.time + dt - self._lap_start)
                self._lap_start = self.time + dt
        self.time += dt

    def _check_timeout(self) -> None:
        """No valid command for ``command_timeout_s`` (monotonic, from the last accepted one, whatever else
        arrives): the car stops itself."""
        if time.monotonic() - self._last_cmd_wall > self.command_timeout_s:
            if self.v != 0.0 or self.omega != 0.0:
                self.timeout_stops += 1
            self.v, self.omega = 0.0, 0.0

    def _wait_until(self, wall: float) -> None:
        """Real time: sleep until ``wall`` (time.monotonic()), taking each command the moment it arrives, and
        stopping the car the moment its command times out (not only at the next physics step)."""
        while True:
            now = time.monotonic()
            left = wall - now
            if left <= 0:
                return
            if self.v != 0.0 or self.omega != 0.0:
                left = min(left, max(0.0, self._last_cmd_wall + self.command_timeout_s - now) + 0.0005)
            ready, _, _ = select.select([self.receiver.sock], [], [], left)
            if ready:
                self._poll_commands()
            self._check_timeout()

    def run(self, max_time: float = math.inf, laps: int | None = None, stop_event=None,
            on_step=None) -> None:
        """Drive until ``laps`` laps, a crash, ``max_time`` simulated seconds or ``stop_event`` is set."""
        wall0 = time.monotonic()
        t0 = self.time
        while self.time < max_time and not (stop_event is not None and stop_event.is_set()):
            if laps is not None and self.laps >= laps:
                break
            if self.crash is not None and self.lockstep:
                break
            if self.lockstep and not self.emulator.wants_scan():
                time.sleep(0.005)  # no client scanning (yet, or the lidar is silent): the world waits
                self._poll_commands()
                continue
            completed = self.stream_lidar()
            if self.lockstep and completed:
                deadline = time.monotonic() + self.lockstep_timeout_s
                got = False
                while time.monotonic() < deadline:
                    if self._poll_commands() and not self._stale_answer():
                        got = True
                        break
                    # sleep until a datagram arrives (no spinning: the link may share this process)
                    select.select([self.receiver.sock], [], [], max(0.0, deadline - time.monotonic()))
                if not got:
                    self.v, self.omega = 0.0, 0.0  # nobody answered: stand still
            if not self.lockstep:
                self._poll_commands()
            self._step()
            if on_step is not None:
                on_step(self)
            if not self.lockstep:
                self._wait_until(wall0 + (self.time - t0) / self.time_scale)

    def _stale_answer(self) -> bool:
        """Lockstep: the last command named a rotation before the newest one (an answer to an older scan)."""
        last = self.receiver.last
        return last is not None and last.scan != NO_SCAN and last.scan < self._starts_sent - 2

    def status(self) -> dict:
        x, y, h = self.world.pose
        lat = np.asarray(self.latencies_ms)
        pct = (lambda q: round(float(np.percentile(lat, q)), 2)) if len(lat) else (lambda q: None)
        return {"time": round(self.time, 3), "laps": self.laps, "lap_times": [round(t, 3) for t in self.lap_times],
                "crash": self.crash, "pose": [round(x, 3), round(y, 3), round(h, 4)], "scans": self.scans,
                "distance_m": round(self.distance * self.scale, 3),
                "commands_accepted": self.receiver.verifier.accepted,
                "commands_refused": dict(self.receiver.verifier.refused),
                "sessions": self.receiver.verifier.sessions, "estopped": self.receiver.estopped,
                "timeout_stops": self.timeout_stops, "flood_stops": self.flood_stops,
                "latency_ms": {"n": len(lat), "p50": pct(50), "p99": pct(99),
                               "max": round(float(lat.max()), 2) if len(lat) else None},
                "stop_delays_ms": [round((a - b) * 1000.0, 1) for a, b in self.stop_delays],
                "lidar_slow_client_drops": self.emulator.slow_client_drops}

    def close(self) -> None:
        self.emulator.close()
        self.receiver.close()
