"""A scripted driver that follows the track's true centre line (pure pursuit).

It reads the ground truth (the environment's track and progress), so it is a
test and demonstration tool, not a guide: guides see only what perception sees.
"""

from __future__ import annotations

import math

import numpy as np


class CentreLineOracle:
    """Pure pursuit on the true centre line, ``lookahead`` metres ahead."""

    name = "oracle"

    def __init__(self, env, lookahead: float = 2.5) -> None:
        self.env = env.unwrapped
        self.lookahead = lookahead

    def reset(self) -> None:
        pass

    def act(self, observation=None, info=None) -> float:
        env = self.env
        prog = env.progress
        x, y, h = env.world.pose
        spacing = prog.length / len(prog.points)
        target = prog.points[(prog.index + int(round(self.lookahead / spacing))) % len(prog.points)]
        dx, dy = target[0] - x, target[1] - y
        alpha = math.atan2(dy, dx) - h
        alpha = math.atan2(math.sin(alpha), math.cos(alpha))
        ld = max(math.hypot(dx, dy), 1e-6)
        wheelbase = env.config.sim.car.wheelbase
        delta = math.degrees(math.atan2(2.0 * wheelbase * math.sin(alpha), ld))
        limit = env.config.sim.car.max_steer_deg
        return float(np.clip(delta, -limit, limit))
