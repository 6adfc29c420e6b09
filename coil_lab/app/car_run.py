"""One car on the track: its environment, its driver, the human who may take over, and what happened.

A :class:`CarRun` owns a :class:`~coil_lab.env.ConeTrackEnv` of its own, so
ghost cars in compare mode never touch each other. Each :meth:`CarRun.step`
is one control step (the world's fixed control period). Every step records
what the guides suggested and what the driver returned — the values the
overlays, the dial, the strip chart and the listening map draw, so what is
shown is what was decided.

After a crash the episode is over, but the world keeps coasting: the car
slides on and knocks cones away as pymunk's contacts dictate, until the app
resets (which puts every cone back).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from coil_lab.agents.influence import has_guide_input
from coil_lab.agents.listening import CornerMap, ListeningMeter
from coil_lab.app.class_board import SHARED, YOURS
from coil_lab.app.driver_choices import DriverChoice, check_fits, guide_driver, reported_suggestions
from coil_lab.app.human import HumanDriver
from coil_lab.env.cone_track import ConeTrackEnv
from coil_lab.guides import DEFAULT_GUIDE
from coil_lab.seeding import derive_seed

CRASH_TEXT = {"cone": "touched a cone", "off_track": "left the track"}
HUMAN_STEP = -1  # the "nearest guide" of a path point where you drove


@dataclass
class StepRecord:
    """One control step, as decided and as applied."""

    t: float  # simulated time at the end of the step (s)
    applied: float  # steering the car got (degrees, clipped to the car's limit)
    agent: float | None  # what the agent's driver returned (None while the human drove)
    human: float | None  # what the human steered (None while the agent drove)
    guides: tuple  # ((name, degrees), ...) the guides' suggestions for this step's observation
    reward: float
    terms: dict

    @property
    def driver(self) -> float:
        return self.agent if self.agent is not None else self.human


class CarRun:
    """A driver (and maybe a human) driving one car round one track, episode after episode."""

    def __init__(self, track, choice: DriverChoice, colour=(255, 120, 40), *, laps: int = 3,
                 guides: list[str] | None = None, config=None, seed: int = 0, history: int = 600) -> None:
        self.track = track
        self.colour = colour
        self.seed = seed
        self.env = ConeTrackEnv(tracks=[track], laps=laps, config=config)
        self.config = self.env.config
        self.choice = check_fits(choice, self.env)
        sim = self.config.sim
        self.human = HumanDriver(sim.car.max_steer_deg, control_dt=sim.control_dt)
        self.agent = self.choice.driver
        self.human_driving = self.choice.is_human

        self.has_guide_input = has_guide_input(self.agent)  # a COIL model: the listening map can show influence
        names = guides or self.choice.guide_names or [DEFAULT_GUIDE]
        self.guides = [(n, guide_driver(n)) for n in names]
        self.corners = CornerMap(track)
        self.history: deque[StepRecord] = deque(maxlen=history)
        self.log: list[tuple[float, str]] = []
        self.best_lap: float | None = None
        self.last_lap: float | None = None  # the last lap completed, in any episode
        self.lap_listening: list[dict] = []  # a listening summary per completed lap (see agents.listening)
        self.episodes = 0
        self.crashes = 0
        self.laps_total = 0  # laps completed over every episode
        self.total_steps = 0
        self.human_steps = 0  # control steps a person drove, over every episode (the quit question asks)
        # every lap completed and every crash, with who drove it (class_board.YOURS / SHARED / the driver's
        # label), its time and its Ω1-Ω3: the laps credited to you, the CSV export, the class leaderboard
        self.lap_records: list[dict] = []
        self.own_best: float | None = None  # the driver's best lap that nobody took over (the leaderboard's)
        self._log_offset = 0.0  # total simulated time of earlier episodes (log timestamps)
        self.new_laps: list[dict] = []  # laps completed that the app has not yet seen
        self.demo = None  # a DemoRecorder taking the steps you drive (coil_lab.app.my_laps)
        self.reset(first=True)

    # ------------------------------------------------------------------ properties
    @property
    def name(self) -> str:
        return self.choice.label

    @property
    def world(self):
        return self.env.world

    @property
    def driver_label(self) -> str:
        return "You" if self.human_driving else self.choice.label

    @property
    def running(self) -> bool:
        return self.state == "running"

    @property
    def last(self) -> StepRecord | None:
        return self.history[-1] if self.history else None

    @property
    def current_suggestions(self) -> tuple:
        """The guides' suggestions for the observation now on screen (before the first step too)."""
        return self.suggestions

    @property
    def lap_times(self) -> list[float]:
        return self.info["lap_times"]

    @property
    def lap_time_now(self) -> float:
        return self.info["time"] - sum(self.info["lap_times"])

    @property
    def laps_target(self) -> int:
        return self.config.laps

    @property
    def clock(self) -> float:
        """Simulated seconds since the app started this car (across episodes), for the log."""
        return self._log_offset + self.world.time

    @property
    def paper_clock(self) -> float:
        """The paper's seconds per simulated second (its lap times are on that clock)."""
        return float(getattr(self.config.sim, "paper_clock", 0.5))

    # ------------------------------------------------------------------ control
    def reset(self, first: bool = False) -> None:
        """A new episode: car at the start, every cone restored."""
        handed_back = False
        if not first:
            self._log_offset += self.world.time
            if self.human_driving and self.agent is not None:
                # a new episode goes back to the driver, so an unattended demo keeps running
                handed_back = True
                self.human_driving = False
        self.obs, self.info = self.env.reset(seed=self.seed, options={"track": self.track.name})
        if handed_back:
            self._note(f"new episode: {self.choice.label} drives again")
        for driver in [self.agent, self.human] + [g for _, g in self.guides]:
            if driver is None:
                continue
            driver.reset()
            if hasattr(driver, "seed"):
                driver.seed(derive_seed(self.seed, "episode", self.episodes))  # coil_lab.seeding
        self.state = "running"
        self.waiting = self.choice.is_human  # a human-only car waits for the first key
        self.ended_steps = 0
        self._laps_seen = 0
        self.episode_return = 0.0
        self.episode_terms = {"omega1": 0.0, "omega2": 0.0, "omega3": 0.0}
        self._new_lap()
        self.step_reward = 0.0
        self.step_terms = dict(self.info["reward_terms"])
        self.crash = None
        self.pose = self.prev_pose = self.world.pose
        self.suggestions = self._own_suggestions()
        self.episodes += 0 if first else 1
        self.history.clear()
        self.decided_on = None  # the perception the last step's steering was chosen on
        # (x, y, |A − G| deg, nearest guide, or HUMAN_STEP where you drove) per step
        self.path: list[tuple[float, float, float, int]] = []
        self.inputs: list = []  # per path point: the network input a COIL agent saw (None elsewhere), for influence
        self.lap_meter = ListeningMeter([n for n, _ in self.guides], corners=self.corners)

    def _new_lap(self) -> None:
        self.lap_terms = {"omega1": 0.0, "omega2": 0.0, "omega3": 0.0}
        self.lap_steps = {"you": 0, "driver": 0}  # who drove the lap under way, in control steps

    def lap_driver(self) -> str:
        """Who drove the lap under way (or the one just finished): "you" for all of it, "shared" when you and
        the driver both did, else the driver's label."""
        you, driver = self.lap_steps["you"], self.lap_steps["driver"]
        if you and not driver:
            return YOURS
        if you:
            return SHARED
        return self.choice.label

    @property
    def your_laps(self) -> int:
        return sum(1 for r in self.lap_records if r["result"] == "lap" and r["driver"] == YOURS)

    @property
    def shared_laps(self) -> int:
        return sum(1 for r in self.lap_records if r["result"] == "lap" and r["driver"] == SHARED)

    def _lap_record(self, result: str, seconds: float) -> dict:
        record = {"track": self.track.name, "episode": self.episodes + 1, "lap": len(self.info["lap_times"])
                  + (0 if result == "lap" else 1), "driver": self.lap_driver(), "result": result,
                  "time": float(seconds), **{k: float(v) for k, v in self.lap_terms.items()},
                  "your_steps": self.lap_steps["you"], "driver_steps": self.lap_steps["driver"]}
        self.lap_records.append(record)
        del self.lap_records[:-5000]
        return record

    def take_wheel(self) -> bool:
        """The human drives from the next step on, starting from the wheel's current angle."""
        if self.human_driving:
            return False
        self.human_driving = True
        self.human.steering = float(self.world.steering_deg)
        self.human.self_centring = False  # it stays at the driver's angle until you steer
        self.human.held_s = 0.0
        self.waiting = False
        self._note("you took the wheel")
        return True

    def hand_back(self) -> bool:
        """The driver drives again (False for a human-only car: there is nobody to hand back to)."""
        if not self.human_driving or self.agent is None:
            return False
        self.human_driving = False
        self._note(f"handed back to {self.choice.label}")
        return True

    def _note(self, text: str) -> None:
        self.log.append((self.clock, text))
        if len(self.log) > 200:
            del self.log[:50]

    def _own_suggestions(self) -> tuple:
        return tuple((name, float(g.act(self.obs, self.info))) for name, g in self.guides)

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        """One control step: decide, apply, record; or coast when the episode is over."""
        self.prev_pose = self.pose
        if self.state != "running":
            self.world.coast(self.config.sim.substeps)
            self.ended_steps += 1
            self.pose = self.world.pose
            return
        if self.waiting:
            return
        suggestions = self.suggestions
        position = self.pose[:2]
        seen = self.obs
        if self.human_driving:
            human, agent = float(self.human.act(self.obs, self.info)), None
            command = human
            self.human_steps += 1
            self.lap_steps["you"] += 1
        else:
            agent, human = float(self.agent.act(self.obs, self.info)), None
            command = agent
            self.lap_steps["driver"] += 1
            reported = reported_suggestions(self.agent)
            if reported:
                suggestions = tuple(reported)
        decided_on = self.info["perception"]
        self.obs, reward, terminated, truncated, self.info = self.env.step([command])
        self.decided_on = decided_on  # what this step's steering was chosen on (the observation panel)
        if self.demo is not None:
            if human is not None:
                self.demo.add(seen, human, int(self.info["laps"]))
            elif self.demo.recording:
                self.demo.unfinished = f"lap {int(self.info['laps']) + 1} was not all yours (the driver drove part)"
        self._record(suggestions, agent, human, reward, position)
        self.suggestions = self._own_suggestions()
        if terminated or truncated:
            self._episode_over()

    def _record(self, suggestions, agent, human, reward, position) -> None:
        self.total_steps += 1
        terms = self.info["reward_terms"]
        self.step_reward = reward
        self.step_terms = terms
        self.episode_return += reward
        for k in self.episode_terms:
            self.episode_terms[k] += terms[k]
            self.lap_terms[k] += terms[k]
        self.history.append(StepRecord(self.world.time, float(self.info["steering_deg"]), agent, human,
                                       suggestions, reward, terms))
        if agent is not None:  # the listening map measures the agent, not you
            diff, nearest = self.lap_meter.add(agent, [g for _, g in suggestions], position=position)
        else:
            diff, nearest = abs(human - suggestions[0][1]) if suggestions else 0.0, HUMAN_STEP
        self.path.append((float(position[0]), float(position[1]), diff, nearest))
        seen = getattr(self.agent, "last_input", None) if agent is not None and self.has_guide_input else None
        self.inputs.append(None if seen is None else seen.copy())
        laps = self.info["lap_times"]
        if len(laps) > self._laps_seen:
            self._lap_done(laps)
        self._laps_seen = len(laps)
        self.pose = self.world.pose

    def _episode_over(self) -> None:
        if self.demo is not None:
            self.demo.episode_over(self.info["crash"], int(self.info["laps"]), bool(self.info["is_success"]))
        if self.info["crash"]:
            self.state = "crashed"
            self.crashes += 1
            self.crash = self.info["crash"]
            self._lap_record(f"crash: {CRASH_TEXT.get(self.crash, self.crash)}", self.lap_time_now)
            self._note(f"crash: {CRASH_TEXT.get(self.crash, self.crash)}")
        elif self.info["is_success"]:
            self.state = "finished"
            self._note(f"finished {self.laps_target} laps in {self.info['time']:.1f} s")
        else:
            self.state = "timeout"
            self._note("time limit")

    def _lap_done(self, laps) -> None:
        self.laps_total += len(laps) - self._laps_seen
        t = laps[-1]
        self.last_lap = t
        best = self.best_lap is None or t < self.best_lap
        if best:
            self.best_lap = t
        record = self._lap_record("lap", t)
        who = record["driver"]
        if who == self.choice.label and (self.own_best is None or t < self.own_best):
            self.own_best = t
        self.lap_listening.append(self.lap_meter.summary())
        self.lap_meter.reset()
        credit = {"you": "  yours", "shared": f"  shared with {self.choice.label}"}.get(who, "")
        if self.choice.is_human:
            credit = ""  # Drive mode: every lap is yours
        self._note(f"lap {len(laps)}: {t:.2f} s" + ("  best" if best else "") + credit)
        self._new_lap()
        self.new_laps.append(record)  # the app takes them (the class leaderboard)

    # ------------------------------------------------------------------ drawing helpers
    def drawn_pose(self, alpha: float) -> tuple[float, float, float]:
        """The pose between the last two steps (``alpha`` 0 = previous, 1 = current): smooth motion at any fps."""
        x0, y0, h0 = self.prev_pose
        x1, y1, h1 = self.pose
        a = min(max(alpha, 0.0), 1.0)
        return x0 + (x1 - x0) * a, y0 + (y1 - y0) * a, h0 + (h1 - h0) * a

    def close(self) -> None:
        self.env.close()
