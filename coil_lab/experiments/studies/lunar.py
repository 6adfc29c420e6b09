"""Study ``lunar``: COIL as a plain Gymnasium wrapper on tasks no one here wrote, against PPO.

``LunarLanderContinuous-v3`` with Gymnasium's own heuristic controller as the
guide (its two-number action appended to the observation), and ``Pendulum-v1``
with a hand-written energy/PD guide (:mod:`coil_lab.env.gym_tasks`). For each
task, method (PPO on the plain task; COIL: PPO on the guided one) and seed:
the deterministic policy is scored every ``eval_every`` steps on
``eval_episodes`` seeded episodes; *steps to solved* is the first such score at
or above the task's solved score (200 for LunarLander), *final score* the last.
The guide driving alone is scored on the same episodes.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from coil_lab.env.gym_tasks import TASKS, make_task_env, task_guide
from coil_lab.experiments.manifest import RunSpec
from coil_lab.experiments.studies import common

DESCRIPTION = ("COIL on LunarLanderContinuous (Gymnasium's heuristic as guide) and Pendulum (energy/PD guide) "
               "vs PPO over seeds: steps to a solved score, final score")

# PPO settings after RL Zoo's for LunarLanderContinuous (n_steps x n_envs per rollout, 4 epochs, γ 0.999, λ 0.98,
# entropy 0.01) and Pendulum (γ 0.9, λ 0.95, lr 1e-3, 10 epochs), with fewer environments for a small machine.
PPO = {
    "lunar": {"n_envs": 8, "n_steps": 256, "batch_size": 64, "n_epochs": 4, "gamma": 0.999, "gae_lambda": 0.98,
              "ent_coef": 0.01, "learning_rate": 3e-4},
    "pendulum": {"n_envs": 4, "n_steps": 512, "batch_size": 64, "n_epochs": 10, "gamma": 0.9, "gae_lambda": 0.95,
                 "ent_coef": 0.0, "learning_rate": 1e-3},
}
SMOKE_PPO = {"n_envs": 2, "n_steps": 64, "batch_size": 64, "n_epochs": 1}

SCALES = {
    "smoke": {"tasks": {"lunar": 128, "pendulum": 128}, "seeds": 1, "eval_every": {"lunar": 128, "pendulum": 128},
              "eval_episodes": 1,
              "final_episodes": 1, "max_episode_steps": 100, "ppo": SMOKE_PPO},
    "quick": {"tasks": {"lunar": 60_000, "pendulum": 15_000}, "seeds": 3,
              "eval_every": {"lunar": 6_000, "pendulum": 3_000},
              "eval_episodes": 5, "final_episodes": 10, "max_episode_steps": None, "ppo": {}},
    "full": {"tasks": {"lunar": 1_000_000, "pendulum": 200_000}, "seeds": 6,
             "eval_every": {"lunar": 20_000, "pendulum": 10_000},
             "eval_episodes": 10, "final_episodes": 50, "max_episode_steps": None, "ppo": {}},
}
METHODS = ("ppo", "coil")


def plan(cfg: dict) -> list[RunSpec]:
    runs = []
    for task, steps in cfg["tasks"].items():
        common_params = {"task": task, "eval_episodes": cfg["final_episodes"],
                         "max_episode_steps": cfg["max_episode_steps"]}
        runs.append(RunSpec(f"{task}-guide", common.call(guide_job), common_params))
        for method in METHODS:
            for seed in range(cfg["seeds"]):
                runs.append(RunSpec(f"{task}-{method}-s{seed}", common.call(train_job), {
                    **common_params, "method": method, "seed": seed, "steps": steps,
                    "eval_every": cfg["eval_every"][task],
                    "curve_episodes": cfg["eval_episodes"], "ppo": {**PPO[task], **cfg["ppo"]}}, steps=steps))
    return runs


def _env(task: str, guided: bool, max_episode_steps):
    kw = {"max_episode_steps": int(max_episode_steps)} if max_episode_steps else {}
    return make_task_env(task, guided=guided, **kw)


EVAL_SEED = 10_000  # evaluation episodes use seeds EVAL_SEED + k, apart from training's


def score(act, env, episodes: int) -> list[float]:
    """The return of ``episodes`` seeded episodes with ``act(obs, info) -> action``."""
    returns = []
    for k in range(episodes):
        obs, info = env.reset(seed=EVAL_SEED + k)
        total, done = 0.0, False
        while not done:
            obs, r, terminated, truncated, info = env.step(act(obs, info))
            total += float(r)
            done = terminated or truncated
        returns.append(total)
    return returns


def guide_job(params: dict, run_dir: Path, root: Path) -> dict:
    env = _env(params["task"], False, params["max_episode_steps"])
    guide = task_guide(params["task"], env)
    returns = score(guide.act, env, int(params["eval_episodes"]))
    env.close()
    return {"returns": returns, "final": float(np.mean(returns))}


def train_job(params: dict, run_dir: Path, root: Path) -> dict:
    """PPO (``method`` ppo) or COIL (PPO on the guided task) with a score curve; the model is ``model.zip``."""
    import torch  # noqa: PLC0415 - heavy: torch
    from stable_baselines3 import PPO as SB3PPO  # noqa: PLC0415 - heavy: stable_baselines3
    from stable_baselines3.common.callbacks import BaseCallback  # noqa: PLC0415 - heavy: stable_baselines3
    from stable_baselines3.common.env_util import make_vec_env  # noqa: PLC0415 - heavy: stable_baselines3
    from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: PLC0415 - heavy: stable_baselines3

    task, guided, seed = params["task"], params["method"] == "coil", int(params["seed"])
    hp = dict(params["ppo"])
    n_envs = int(hp.pop("n_envs"))
    torch.manual_seed(seed)
    vec = make_vec_env(lambda: _env(task, guided, params["max_episode_steps"]), n_envs=n_envs, seed=seed,
                       vec_env_cls=DummyVecEnv)
    eval_env = _env(task, guided, params["max_episode_steps"])
    model = SB3PPO("MlpPolicy", vec, seed=seed, device="cpu", verbose=0, **hp)
    solved = TASKS[task].solved

    def act(obs, info):
        return model.predict(obs, deterministic=True)[0]

    curve_t, curve_r = [], []
    t0 = time.monotonic()

    class Curve(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next = int(params["eval_every"])

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next:
                self.next += int(params["eval_every"])
                curve_t.append(int(self.num_timesteps))
                curve_r.append(float(np.mean(score(act, eval_env, int(params["curve_episodes"])))))
            return True

    model.learn(total_timesteps=int(params["steps"]), callback=Curve(), progress_bar=False)
    wall = time.monotonic() - t0
    final = score(act, eval_env, int(params["eval_episodes"]))
    model.save(str(run_dir / "model.zip"))
    vec.close()
    eval_env.close()
    reached = [t for t, r in zip(curve_t, curve_r, strict=True) if r >= solved]
    (run_dir / "curve.json").write_text(json.dumps({"t": curve_t, "r": curve_r}) + "\n", encoding="utf-8")
    return {"task": task, "method": params["method"], "seed": seed, "steps": int(model.num_timesteps),
            "wall_s": round(wall, 1), "curve_t": curve_t, "curve_r": curve_r, "final_returns": final,
            "final": float(np.mean(final)), "solved_step": reached[0] if reached else None, "solved_score": solved}


def report(cfg: dict, res: dict, out_dir: Path | None = None) -> tuple[str, dict]:
    """The report's markdown and data; with ``out_dir``, a figure per task is drawn there and linked at the end."""
    md = ["# Study: COIL on a second task\n", common.scale_line(cfg),
          "\nCOIL here is SB3's PPO on the task wrapped in `GuideObservation(env, guides=[guide])`: the guide's "
          "action, normalised to [-1, 1], appended to the observation; nothing else changes. PPO is the same "
          "algorithm and settings on the plain task. *Steps to solved*: the first evaluation (deterministic "
          f"policy, {cfg['eval_episodes']} seeded episodes, every "
          f"{', '.join(f'{v:,} ({k})' for k, v in cfg['eval_every'].items())} steps) scoring at least the "
          f"solved score; *best evaluation*: the highest of those scores in the run. *Final score*: the final policy "
          f"on {cfg['final_episodes']} seeded episodes, mean ± 95 % CI over seeds; *p*: two-sided Welch t-test of the "
          "seeds' final scores, COIL vs PPO.\n"]
    data: dict = {"tasks": {}}
    figures = []
    for task, steps in cfg["tasks"].items():
        guide = res.get(f"{task}-guide")
        per = {m: [res[f"{task}-{m}-s{s}"] for s in range(cfg["seeds"]) if f"{task}-{m}-s{s}" in res]
               for m in METHODS}
        finals = {m: [r["final"] for r in per[m]] for m in METHODS}
        p = common.welch_p(finals["coil"], finals["ppo"])
        best = {m: [max(r["curve_r"]) for r in per[m] if r["curve_r"]] for m in METHODS}
        p_best = common.welch_p(best["coil"], best["ppo"])
        rows = [["guide alone", "–", "–", common.fmt_ci([guide["final"]]) if guide else "–", "", ""]]
        for m in METHODS:
            rows.append([m.upper(), common.fmt_steps([r["solved_step"] for r in per[m]], steps),
                         common.fmt_ci(best[m]), common.fmt_ci(finals[m]),
                         ", ".join(f"{v:.0f}" for v in finals[m]), common.fmt_p(p) if m == "coil" else ""])
        md.append(f"\n## {TASKS[task].env_id} (solved: {TASKS[task].solved:g}; {steps:,} steps a run)\n\n")
        md.append(common.table(["driver", "steps to solved", "best evaluation", "final score", "final, per seed",
                                "p (COIL vs PPO, final)"], rows))
        md.append(f"\nBest evaluation, COIL vs PPO: p = {common.fmt_p(p_best)} (two-sided Welch).\n")
        data["tasks"][task] = {"guide": guide["final"] if guide else None, "p": p, "p_best": p_best, **{
            m: {"final": finals[m], "best": best[m], "solved_step": [r["solved_step"] for r in per[m]],
                "wall_s": [r["wall_s"] for r in per[m]]} for m in METHODS}}
        if per["ppo"] or per["coil"]:
            series = {}
            for m in METHODS:
                if per[m]:
                    t = per[m][0]["curve_t"]
                    ys = [r["curve_r"] for r in per[m] if r["curve_t"] == t]
                    series[f"{m.upper()} (mean of {len(ys)} seeds)"] = (t, list(np.mean(ys, axis=0)) if t else [])
            if guide:
                t = next((r["curve_t"] for m in METHODS for r in per[m] if r["curve_t"]), [])
                series["guide alone"] = (t, [guide["final"]] * len(t))
            figures.append((task, series))
        md.append("\n" + verdict(task, data["tasks"][task], steps, cfg) + "\n")
    data["figures"] = [t for t, _ in figures]
    data["_series"] = {t: {k: [list(map(float, x)), list(map(float, y))] for k, (x, y) in s.items()}
                       for t, s in figures}
    if out_dir is not None:
        md.append(_figures(Path(out_dir), data["_series"]))
    return "".join(md), data


TASKS_SOLVED = {"lunar": 200.0, "pendulum": -200.0}


def verdict(task: str, d: dict, steps: int, cfg: dict) -> str:
    c, p_ = d["coil"], d["ppo"]
    if not c["final"] or not p_["final"]:
        return "**Verdict:** not enough finished runs."
    cm, pm = float(np.mean(c["final"])), float(np.mean(p_["final"]))
    cs = sum(s is not None for s in c["solved_step"])
    ps = sum(s is not None for s in p_["solved_step"])
    sig = "significant" if d["p"] == d["p"] and d["p"] < 0.05 else "not significant"
    cb = float(np.mean(c["best"])) if c["best"] else float("nan")
    pb = float(np.mean(p_["best"])) if p_["best"] else float("nan")
    text = (f"**Verdict:** reached the solved score within {steps:,} steps: COIL {cs}/{len(c['final'])} seeds, "
            f"PPO {ps}/{len(p_['final'])}; best evaluation COIL {cb:.1f} vs PPO {pb:.1f} "
            f"(p = {common.fmt_p(d['p_best'])}); final score COIL {cm:.1f} vs PPO {pm:.1f} ({sig} at 0.05, "
            f"p = {common.fmt_p(d['p'])}, {len(c['final'])} vs {len(p_['final'])} seeds).")
    solved_score = TASKS_SOLVED.get(task)
    if cs and solved_score is not None and min(c["final"]) < solved_score:
        text += (f" COIL's final policy is not always its best: at least one seed that had reached the solved "
                 f"score ended below it (lowest final {min(c['final']):.0f}); the learner's policy (PPO's, in both) still changes a lot "
                 "between evaluations at this budget.")
    if cfg["scale"] == "smoke":
        text += " Smoke scale: a few hundred steps, it checks the pipeline only."
    return text


def run(scale: str, out, workers: int = 1):
    out = Path(out)
    return common.run_study("lunar", scale, SCALES, plan, lambda cfg, res: report(cfg, res, out), out, workers)


def _figures(out: Path, series_by_task: dict) -> str:
    """One figure per task (score against steps) drawn in ``out``; the report's section linking them ('' if none)."""
    links = []
    for task, series in series_by_task.items():
        name = common.plot(out / f"{task}.png", {k: (v[0], v[1]) for k, v in sorted(series.items())}, "training steps",
                           "score (deterministic policy)", f"{task}: COIL vs PPO")
        if name:
            links.append(f"![{task}]({name})")
    return "\n## Figures\n\n" + "\n\n".join(links) + "\n" if links else ""
