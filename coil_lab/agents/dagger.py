"""DAgger (Ross et al. 2011) with the project's Behavioral Cloning: the Random Forest retrained on the states the
learner visits, each labelled with what the guide would have done there.

Iteration 0 is Behavioral Cloning on the guide's own demonstrations (one lap
of each training track). Each later iteration ``i`` drives episodes on the
training tracks — each episode by the guide with probability β = 0.5^i, by the
current forest otherwise (seeded) — records every state with the guide's
label, adds them to the data and refits the forest (25 trees, leaves of 10, as
``train --method bc``). ``steps`` bounds every environment step, the
demonstrations' included. The model is a ``.skops`` Random Forest, driven like
any BC model (``bc:PATH``).
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from coil_lab.agents.bc import BCDriver, collect_demos, train_bc
from coil_lab.agents.modelfile import model_stem
from coil_lab.env import ConeTrackEnv, EnvConfig
from coil_lab.guides import DEFAULT_GUIDE, guide_from_spec
from coil_lab.seeding import derive_seed


@dataclass
class DaggerResult:
    model_path: Path
    steps: int
    pairs: int
    mse_test: float
    wall_s: float
    first_success_step: int | None  # the step at which a forest-driven episode first completed all its laps
    iterations: list = field(default_factory=list)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["model_path"] = str(self.model_path)
        return d


def train_dagger(guide: str = DEFAULT_GUIDE, tracks="train", steps: int = 20_000, iterations: int = 4, seed: int = 0,
                 out="models/dagger", env_config: dict | None = None, command: str | None = None) -> DaggerResult:
    """Run DAgger (module docstring) and save the final forest at ``out.skops`` (+ ``out.json``, ``out.dagger.json``)."""
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ValueError(f"steps must be a whole number >= 1, got {steps!r}")
    if not isinstance(iterations, int) or iterations < 1:
        raise ValueError(f"iterations must be a whole number >= 1, got {iterations!r}")
    guide_from_spec(guide)  # a bad spec fails here, with its message
    t0 = time.monotonic()
    cfg = EnvConfig.coerce(env_config)
    demos = collect_demos(guide=guide, tracks=tracks, laps=1, seed=seed, config=cfg.to_dict())
    max_steer = cfg.sim.car.max_steer_deg
    used = min(len(demos["actions"]), steps)  # within the budget, the demonstrations' steps included
    X, y = [demos["observations"][:used]], [demos["actions"][:used]]
    stem = model_stem(out)
    work = Path(str(stem) + ".dagger")
    work.mkdir(parents=True, exist_ok=True)
    env = ConeTrackEnv(tracks=tracks, config=cfg)
    names = [t.name for t in env.tracks]
    rng = np.random.default_rng(derive_seed(seed, "dagger"))
    per_iteration = max(1, (steps - used) // iterations)
    history, first_success, episode = [], None, 0

    def fit(where):
        data = {"observations": np.concatenate(X), "actions": np.concatenate(y), "meta": {**demos["meta"],
                "guide": guide, "pairs": int(sum(len(a) for a in y))}}
        return train_bc(data, out=where, seed=seed, command=command)

    fitted = fit(work / "iter0")
    for it in range(1, iterations + 1):
        if used >= steps:
            break
        learner = BCDriver.load(fitted.model_path)
        expert = guide_from_spec(guide)
        beta = 0.5 ** it
        budget = min(per_iteration, steps - used)
        rows_x, rows_y, learner_episodes, learner_laps = [], [], 0, 0
        while budget > 0:
            by_guide = bool(rng.random() < beta)
            driver = expert if by_guide else learner
            expert.reset()
            learner.reset()
            obs, info = env.reset(seed=derive_seed(seed, "dagger", it, episode),
                                  options={"track": names[episode % len(names)]})
            episode += 1
            done = False
            while not done and budget > 0:
                label = float(expert.act(obs, info))
                action = label if by_guide else float(driver.act(obs, info))
                rows_x.append(np.asarray(obs, dtype=np.float32))
                rows_y.append(np.clip(label, -max_steer, max_steer) / max_steer)
                obs, _r, terminated, truncated, info = env.step(np.array([action], dtype=np.float32))
                used += 1
                budget -= 1
                done = terminated or truncated
            if not by_guide:
                learner_episodes += 1
                if done and info.get("is_success"):
                    learner_laps += 1
                    first_success = first_success if first_success is not None else used
        X.append(np.asarray(rows_x, dtype=np.float32))
        y.append(np.asarray(rows_y, dtype=np.float32))
        fitted = fit(work / f"iter{it}")
        history.append({"iteration": it, "beta": beta, "pairs": int(sum(len(a) for a in y)), "steps": used,
                        "learner_episodes": learner_episodes, "learner_successes": learner_laps,
                        "mse_test": float(fitted.mse_test)})
    final = fit(stem)
    result = DaggerResult(final.model_path, used, int(final.pairs), float(final.mse_test),
                          round(time.monotonic() - t0, 2), first_success, history)
    (Path(str(stem) + ".dagger.json")).write_text(json.dumps(result.to_dict(), indent=1) + "\n", encoding="utf-8")
    return result
