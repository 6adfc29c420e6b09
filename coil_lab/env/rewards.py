"""The paper's reward, equation (1): r = C1·r_Ω1 + C2·r_Ω2 + C3·r_Ω3.

* r_Ω1 (survival) = 70·1{finishes} − 100·1{crash} + 2.5·(number of newly detected cones).
  A cone is new the first time it is detected in a lap, so weaving cannot farm it.
* r_Ω2 (speed) = −0.8·T·1{finishes}, T the time taken in seconds on the paper's
  clock: the original simulator's wall clock, on which its simulated time ran
  twice as fast, so T is half the simulated time in the paper world
  (``SimConfig.paper_clock``) and the simulated time in the classic world.
* r_Ω3 (smoothness) = −|θ − θ̄|, θ the car's heading (radians) and θ̄ an
  exponentially weighted moving average of its previous values:
  θ̄ ← α·θ + (1 − α)·θ̄ after each step.

Two options reproduce the paper's own code instead of its text:

* ``finish="lap"`` pays the finish bonus and the time term at every completed
  lap (T = that lap's time); the default ``"episode"`` pays them once, when the
  car finishes the episode's laps (T = the whole time), as equation (1) reads.
* ``smoothness="steering"`` measures r_Ω3 on the steering command (radians)
  rather than the heading. The default is the heading, as the text and
  Table 2 define smoothness.

Each term is returned separately so the environment can report it in ``info``.
"""

from __future__ import annotations

from dataclasses import dataclass

from coil_lab.configs import check_ranges, choice, ranged


@dataclass(frozen=True)
class RewardConfig:
    finish_bonus: float = ranged(70.0, -1e6, 1e6)
    crash_penalty: float = ranged(100.0, -1e6, 1e6)
    new_cone_bonus: float = ranged(2.5, -1e6, 1e6)
    time_cost: float = ranged(0.8, -1e6, 1e6)
    c1: float = ranged(1.0, -1e6, 1e6)  # survival
    c2: float = ranged(1.0, -1e6, 1e6)  # speed
    c3: float = ranged(1.0, -1e6, 1e6)  # smoothness
    finish: str = choice("episode", "episode", "lap")
    smoothness: str = choice("heading", "heading", "steering")
    ewma_alpha: float = ranged(0.2, 0, 1, lo_open=True)

    def __post_init__(self) -> None:
        check_ranges(self, "reward")  # the ranges beside the fields (coil_lab.configs)


class Reward:
    """Stateful reward of one episode: keeps θ̄."""

    def __init__(self, config: RewardConfig = RewardConfig()) -> None:
        self.config = config
        self.theta_bar = 0.0

    def reset(self, heading: float, steering_rad: float = 0.0) -> None:
        self.theta_bar = heading if self.config.smoothness == "heading" else steering_rad

    def step(
        self,
        *,
        heading: float,
        steering_rad: float,
        crashed: bool,
        new_cones: int,
        laps_completed: int,
        finished: bool,
        episode_time: float,
        lap_time: float | None,
    ) -> dict[str, float]:
        """Reward terms of one step.

        ``laps_completed`` is the number of laps completed during this step,
        ``finished`` whether the episode's last lap was completed,
        ``lap_time`` the time of the lap completed this step (if any).
        """
        cfg = self.config
        if cfg.finish == "lap":
            n_finish = laps_completed
            t_finish = (lap_time or 0.0) * laps_completed
        else:
            n_finish = 1 if finished else 0
            t_finish = episode_time if finished else 0.0
        finish_term = cfg.finish_bonus * n_finish
        crash_term = -cfg.crash_penalty if crashed else 0.0
        cone_term = cfg.new_cone_bonus * new_cones
        omega1 = finish_term + crash_term + cone_term
        omega2 = -cfg.time_cost * t_finish
        theta = heading if cfg.smoothness == "heading" else steering_rad
        omega3 = -abs(theta - self.theta_bar)
        self.theta_bar = cfg.ewma_alpha * theta + (1.0 - cfg.ewma_alpha) * self.theta_bar
        total = cfg.c1 * omega1 + cfg.c2 * omega2 + cfg.c3 * omega3
        return {
            "omega1": omega1,
            "omega2": omega2,
            "omega3": omega3,
            "finish": finish_term,
            "crash": crash_term,
            "new_cones": cone_term,
            "total": total,
        }

