"""``CoilLab/ConeTrack-v1``: drive laps of a cone track with a steering angle, as in the COIL paper."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from coil_lab.env.config import EnvConfig, world_config
from coil_lab.env.progress import Progress
from coil_lab.env.rewards import Reward
from coil_lab.perception import BoundaryPerception, Perception
from coil_lab.sim import World
from coil_lab.tracks import Track, resolve_tracks


class _TrackState:
    """The per-track machinery, built once and reused across episodes."""

    def __init__(self, track: Track, config: EnvConfig) -> None:
        self.track = track
        self.world = World(track, config.sim)
        step_len = config.sim.step_length
        self.progress = Progress(track.centre_line)
        self.perception = BoundaryPerception(config.sensor)
        self.side_lengths = (len(track.left), len(track.right))
        self.max_steps = int(math.ceil(
            config.time_limit_factor * config.laps * self.progress.length / step_len))
        self.start_perception: Perception | None = None  # what the car sees from the plain start pose


class ConeTrackEnv(gym.Env):
    """Drive a car round a track marked by left and right cones, seeing only the cones ahead.

    ## Description
    The COIL paper's simulation (§3.1) on a pymunk world. In the default
    ``paper`` world (:mod:`coil_lab.env.worlds`) that is the original
    simulator's car: 0.94 x 0.41 m, turning with R = L / sin δ (L = 2), at a
    constant 1 m/s, a control step every 1/30 s, round a closed track of
    cones 0.19 m across. Touching a cone (a pymunk contact with the car's
    box) or leaving the track (the car's centre within 0.25 m of a boundary
    line) is a crash. ``world="classic"`` is COIL Lab's first world (a 2 m car
    at 5 m/s, 0.1 s steps).

    ## Action Space
    ``Box(-max_steer, max_steer, (1,), float32)``: the steering angle in
    degrees (positive = left); ±80° in both worlds.

    ## Observation Space
    ``Box(-1, 1, (4·n,), float32)``, n = ``sensor.samples_per_side`` (5, so
    20 numbers): n equidistant samples along the spline boundary estimate of
    each side, each as (r, θ) relative to the car, left side first; see
    :mod:`coil_lab.perception.boundary` for the layout and normalisation.

    ## Rewards
    The paper's equation (1), see :mod:`coil_lab.env.rewards`; each term is in
    ``info["reward_terms"]``.

    ## Reset Arguments
    ``seed`` seeds the track choice and the start noise. ``options``:
    ``{"track": name}`` picks the track instead of drawing one.

    ## Starting State
    At the start/finish line of a track drawn at random from ``tracks`` (or
    ``options={"track": name}``), facing the driving direction; with
    ``start_noise_m`` / ``start_noise_deg`` set, shifted across the track and
    turned by seeded uniform offsets.

    ## Episode End
    Terminates on a crash or when ``laps`` laps are complete (``info["is_success"]``);
    truncates after ``time_limit_factor`` times the time the laps take at cruise speed.

    ## Arguments
    ``tracks``: ``"train"`` (7 tracks), ``"test"`` (3), ``"all"``,
    ``"classic-train"`` / ``"classic-test"`` (the classic world's), a name, a
    file path, a list, or Track objects. ``world``: ``"paper"`` (default) or
    ``"classic"``. ``config``: an :class:`EnvConfig` or its dict (a dict may
    name its world; ``world`` then must agree). ``laps`` and ``speed``:
    shortcuts for those settings. ``render_mode``: ``None`` or ``"rgb_array"``.

    ## Info
    ``laps``, ``lap_times``, ``lap_progress`` (0..1 of the current lap),
    ``progress`` (laps driven, fractional), ``distance`` (m along the centre
    line), ``time`` (s), ``reward_terms``, ``crash`` (None, ``"cone"`` or
    ``"off_track"``), ``track``, ``steering_deg`` (applied), ``is_success``
    ``perception`` (a :class:`~coil_lab.perception.Perception`: detected
    cones, spline estimates and samples — what a guide needs) and ``car``
    (the :class:`~coil_lab.sim.CarSpec`, which guides steer with).
    ``lap_times`` are simulated seconds; ``paper_lap_times`` are the same
    laps on the paper's clock (Table 2's seconds: half the simulated time in
    the paper world).

    ## Version History
    * v1: the ``paper`` world is the default (the original simulator's car,
      dynamics, cone size and sensor; tracks of its kind); the observation
      size follows ``sensor.samples_per_side``; ``info`` gains ``car`` and
      ``paper_lap_times``.
    * v0: the ``classic`` world (2 m car, rear-axle steering, 5 m/s, 0.1 s
      steps). ``gym.make("CoilLab/ConeTrack-v0")`` still builds it.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        tracks="train",
        render_mode: str | None = None,
        config: EnvConfig | dict | None = None,
        laps: int | None = None,
        speed: float | None = None,
        render_size: tuple[int, int] = (640, 480),
        world: str | None = None,
    ) -> None:
        if isinstance(config, dict) and world is not None:
            config = {"world": world, **config}
        config = world_config(world or "paper") if config is None else EnvConfig.coerce(config)
        if world is not None and config.world != world:
            raise ValueError(f"world={world!r} but the config is the {config.world!r} world's")
        if laps is not None:
            config = dataclasses.replace(config, laps=int(laps))
        if speed is not None:
            config = dataclasses.replace(config, sim=dataclasses.replace(config.sim, speed=float(speed)))
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.config = config
        self.render_mode = render_mode
        self.render_size = render_size
        self.tracks = resolve_tracks(tracks)
        if not self.tracks:
            raise ValueError(f"no tracks in {tracks!r}")
        self._states: dict[int, _TrackState] = {}
        max_steer = config.sim.car.max_steer_deg
        self.action_space = spaces.Box(-max_steer, max_steer, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(config.sensor.observation_size,), dtype=np.float32)
        self._reward = Reward(config.reward)
        self._state: _TrackState | None = None
        self.perception: Perception | None = None
        self._renderer = None

    # ------------------------------------------------------------------ properties
    @property
    def track(self) -> Track:
        return self._current().track

    @property
    def world(self) -> World:
        return self._current().world

    @property
    def progress(self) -> Progress:
        return self._current().progress

    def _current(self) -> _TrackState:
        if self._state is None:
            raise RuntimeError("call reset() before using the environment")
        return self._state

    def track_index(self, name: str) -> int:
        for i, t in enumerate(self.tracks):
            if t.name == name:
                return i
        raise ValueError(f"track {name!r} is not in this environment's tracks: {[t.name for t in self.tracks]}")

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "track" in options:
            index = self.track_index(str(options["track"]))
        else:
            index = int(self.np_random.integers(len(self.tracks)))
        state = self._states.get(index)
        if state is None:
            state = self._states[index] = _TrackState(self.tracks[index], self.config)
        self._state = state
        world = state.world
        cfg = self.config
        if cfg.start_noise_m > 0 or cfg.start_noise_deg > 0:
            track = state.track
            h = track.start_heading
            offset = float(self.np_random.uniform(-cfg.start_noise_m, cfg.start_noise_m))
            turn = math.radians(float(self.np_random.uniform(-cfg.start_noise_deg, cfg.start_noise_deg)))
            start = track.start_position + offset * np.array([-math.sin(h), math.cos(h)])
            world.reset(position=start, heading=h + turn)
            state.progress.reset(start, remember=False)
        else:
            world.reset()
            state.progress.reset(world.track.start_position)
        self._steps = 0
        self._laps = 0
        self._lap_start = 0.0
        self._lap_times: list[float] = []
        self._seen: set[int] = set()  # cones detected so far in this lap
        self._episode_return = 0.0
        plain_start = not (cfg.start_noise_m > 0 or cfg.start_noise_deg > 0) and world.cones_version == 0
        if plain_start and state.start_perception is not None:
            perception = self.perception = state.start_perception  # same pose, same cones: same perception
        else:
            perception = self._perceive()
            if plain_start:
                state.start_perception = perception
        self._seen = set(perception.detected_set)
        self._reward.reset(world.car.angle, 0.0)
        return perception.observation.copy(), self._info(perception, None, False, None)

    def _perceive(self) -> Perception:
        state = self._state
        w = state.world
        self.perception = state.perception.perceive(
            w.pose, w.cone_positions, w.cone_side, w.cone_index, state.side_lengths, w.cones_version)
        return self.perception

    def step(self, action):
        state = self._current()
        world = state.world
        try:
            steer = float(action[0])
        except (TypeError, IndexError, ValueError):
            steer = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        if not math.isfinite(steer):
            raise ValueError(f"steering action must be a finite number of degrees, got {action!r}")
        last = self.perception
        crash = world.step(steer)
        x, y, heading = world.pose
        total = state.progress.update((x, y))
        self._steps += 1

        laps_now = max(0, int(total // state.progress.length))
        completed = 0
        lap_time = None
        if crash is None and laps_now > self._laps:
            completed = laps_now - self._laps
            lap_time = world.time - self._lap_start
            self._lap_times.extend([lap_time] * completed)
            self._lap_start = world.time
            self._laps = laps_now
        finished = crash is None and self._laps >= self.config.laps

        perception = self._perceive()
        new_cones = 0
        detected = perception.detected_set
        if detected is not last.detected_set:
            fresh = detected - self._seen
            if fresh:
                new_cones = len(fresh)
                self._seen |= fresh
        if completed:
            self._seen = set(detected)

        terms = self._reward.step(
            heading=heading,
            steering_rad=math.radians(world.steering_deg),
            crashed=crash is not None,
            new_cones=new_cones,
            laps_completed=completed,
            finished=finished,
            # T on the paper's clock (its wall-clock seconds, half the simulated time in the paper world)
            episode_time=world.time * self.config.sim.paper_clock,
            lap_time=None if lap_time is None else lap_time * self.config.sim.paper_clock,
        )
        reward = terms["total"]
        self._episode_return += reward
        terminated = crash is not None or finished
        truncated = not terminated and self._steps >= state.max_steps
        info = self._info(perception, crash, finished, terms)
        return perception.observation.copy(), float(reward), terminated, truncated, info

    def _info(self, perception: Perception, crash, finished: bool, terms) -> dict:
        state = self._state
        length = state.progress.length
        total = state.progress.total
        return {
            "track": state.track.name,
            "laps": self._laps,
            "lap_times": list(self._lap_times),
            "paper_lap_times": [t * self.config.sim.paper_clock for t in self._lap_times],
            "lap_progress": float((total % length) / length) if total >= 0 else 0.0,
            "progress": float(total / length),
            "distance": float(total),
            "time": state.world.time,
            "steering_deg": state.world.steering_deg,
            "pose": tuple(float(v) for v in state.world.pose),  # (x, y, heading rad), after the step
            "crash": crash,
            "is_success": finished,
            "reward_terms": terms or {"omega1": 0.0, "omega2": 0.0, "omega3": 0.0, "finish": 0.0, "crash": 0.0,
                                      "new_cones": 0.0, "total": 0.0},
            "episode_return": self._episode_return,
            "perception": perception,
            "car": self.config.sim.car,
        }

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from coil_lab.ui.topdown import TopDownRenderer  # noqa: PLC0415 - heavy: pygame; heavy: pygame (surfaces only, no display)

        if self._renderer is None:
            self._renderer = TopDownRenderer(self.render_size)
        return self._renderer.rgb_array(self.world, self.perception)

    def close(self) -> None:
        self._renderer = None
