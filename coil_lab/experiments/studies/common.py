"""What every study shares: its runs and their scheduling, the standard training and evaluation runs, statistics
and the report's files.

A study is a list of :class:`~coil_lab.experiments.manifest.RunSpec` (an id, a
kind, parameters, dependencies). A run's kind is one of the reproduction's
(``demos``, ``bc``, ``train``, ``eval``: :func:`coil_lab.experiments.tasks.run_task`)
or ``"call:MODULE:FUNCTION"``, a function ``f(params, run_dir, root) -> dict``.
:func:`run_study` runs what is not done yet (a run is done when its folder
holds ``result.json``, written last) on ``workers`` processes, then builds the
report from every result: re-running the same command continues a study.
"""

from __future__ import annotations

import importlib
import json
import math
import multiprocessing
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

import numpy as np

from coil_lab.agents.evaluate import EVAL_START_NOISE, evaluate
from coil_lab.agents.training import TrainConfig, hyperparameters, train
from coil_lab.experiments.backends import _init_worker
from coil_lab.experiments.manifest import (
    DONE,
    FAILED,
    RUNNING,
    Manifest,
    RunSpec,
    check_result_file,
    read_result,
    write_json,
)
from coil_lab.experiments.tasks import environment_versions, first_success_step, iteration_rewards, run_task
from coil_lab.fileio import atomic_output, atomic_write_text

SWEEP_KINDS = ("demos", "bc", "train", "eval", "dagger")


def call(function: str) -> str:
    """The run kind that calls ``function`` (``"module:function"`` or a function object)."""
    if callable(function):
        function = f"{function.__module__}:{function.__qualname__}"
    return f"call:{function}"


def execute(spec: dict, root: str) -> dict:
    """Do one run in ``root/runs/<id>/`` and write its ``result.json`` (atomically, last)."""
    kind = spec["kind"]
    if kind in SWEEP_KINDS:
        return run_task(spec, root)
    if not kind.startswith("call:"):
        raise ValueError(f"unknown run kind {kind!r}")
    module, _, name = kind[len("call:"):].rpartition(":")
    fn = getattr(importlib.import_module(module), name)
    run_dir = Path(root) / "runs" / spec["id"]
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json(run_dir / "spec.json", spec)
    result = fn(spec["params"], run_dir, Path(root))
    result = {"kind": kind, "id": spec["id"], "params": spec["params"], **result}
    write_json(run_dir / "result.json", result)
    return result


def _worker_run(spec: dict, root: str) -> dict:
    _init_worker()
    return execute(spec, root)


def run_jobs(out: Path, config: dict, jobs: list[RunSpec], workers: int = 1, progress: bool = True) -> Manifest:
    """Run every job of ``jobs`` not done yet, ``workers`` at a time (1: in this process, in order).

    The manifest refuses a folder started with another ``config`` (one line
    naming what changed). A failed run is recorded with its error and blocks
    the runs that depend on it; the others go on.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    manifest = Manifest(out, config, jobs)
    pool = None
    if workers > 1:
        pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker)
    running: dict = {}
    t0 = time.monotonic()
    try:
        while True:
            for spec in manifest.ready():
                if len(running) >= max(1, workers):
                    break
                manifest.mark(spec.id, RUNNING, started=time.strftime("%Y-%m-%dT%H:%M:%S"))
                if pool is None:
                    _finish(manifest, spec, lambda s=spec: execute(s.to_dict(), str(out)))
                    _progress(manifest, t0, progress)
                    continue
                running[pool.submit(_worker_run, spec.to_dict(), str(out))] = spec
            if not running:
                if not manifest.ready():
                    break
                continue
            done, _ = wait(list(running), timeout=1.0, return_when=FIRST_COMPLETED)
            for handle in done:
                spec = running.pop(handle)
                _finish(manifest, spec, handle.result)
                _progress(manifest, t0, progress)
    finally:
        if pool is not None:
            pool.shutdown(wait=not running, cancel_futures=bool(running))
        if running:
            for spec in running.values():
                manifest.state[spec.id]["state"] = "pending"
            manifest.save()
    return manifest


def _finish(manifest: Manifest, spec: RunSpec, get_result: Callable) -> None:
    try:
        get_result()
        result, problem = check_result_file(manifest.run_dir(spec.id))
        ok = result is not None
        error = (f"the run wrote an invalid result.json ({problem})" if problem
                 else "the run ended without writing result.json")
        manifest.mark(spec.id, DONE if ok else FAILED, finished=time.strftime("%Y-%m-%dT%H:%M:%S"),
                      **({} if ok else {"error": error}))
    except Exception as exc:  # noqa: BLE001 - a failed run must not stop the others
        manifest.mark(spec.id, FAILED, error=f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}")
        manifest.block_dependents()


def _progress(manifest: Manifest, t0: float, show: bool) -> None:
    if not show:
        return
    c = manifest.counts()
    print(f"  runs {c[DONE]}/{len(manifest.runs)} done" + (f", {c[FAILED]} failed" if c[FAILED] else "")
          + f" | {(time.monotonic() - t0) / 60:.1f} min", file=sys.stderr, flush=True)


def results(out: Path) -> dict[str, dict]:
    """Every finished run's result in ``out/runs/``, by run id."""
    found = {}
    for run_dir in sorted((Path(out) / "runs").glob("*")):
        r = read_result(run_dir)
        if r is not None:
            found[run_dir.name] = r
    return found


def run_study(name: str, scale: str, scales: dict, plan: Callable, report: Callable, out, workers: int = 1,
              progress: bool = True) -> Path:
    """The whole of a study's ``run``: its scale's config, its runs, then ``report(cfg, results) -> (markdown, data)``.

    Writes ``out/report.md`` and ``out/results.json`` (``{"study", "scale", "config", "failed", ...data}``).
    """
    if scale not in scales:
        raise ValueError(f"study {name}: unknown scale {scale!r}; expected one of {', '.join(scales)}")
    out = Path(out)
    cfg = {"study": name, "scale": scale, **scales[scale]}

    manifest = run_jobs(out, {**cfg, "versions": environment_versions()}, plan(cfg), workers, progress)
    failed = {k: v.get("error") for k, v in manifest.state.items() if v["state"] == FAILED}
    markdown, data = report(cfg, results(out))
    if failed:
        markdown += "\n## Failed runs\n\n" + "\n".join(f"- `{k}`: {v}" for k, v in sorted(failed.items())) + "\n"
    header = (f"<!-- written by `python main.py study {name} --scale {scale} --out {out}`; "
              "re-run it to continue or rebuild -->\n")
    atomic_write_text(out / "report.md", header + markdown)
    write_json(out / "results.json", {"study": name, "scale": scale, "config": cfg, "failed": failed, **data})
    return out / "report.md"


# ---------------------------------------------------------------------- standard runs
def train_job(params: dict, run_dir: Path, root: Path) -> dict:
    """One ConeTrack training run (any :class:`~coil_lab.agents.training.TrainConfig` field in ``params["config"]``),
    resumed from its last checkpoint when a killed attempt left one; the model is ``run_dir/model.zip``."""
    config = TrainConfig.from_dict({"n_envs": 1, "vec": "dummy", "eval_tracks": None, "threads": 1,
                                    **params["config"]})
    resume = (run_dir / "model.run" / "checkpoints" / "last.resume.pt").exists()
    result = train(config, run_dir / "model", resume, progress=False, tensorboard=False,
                   command=f"python main.py study (run {run_dir.name})")
    if result.interrupted:
        raise RuntimeError(f"training interrupted by {result.interrupted}; it resumes on the next run")
    episodes = run_dir / "model.run" / "episodes.csv"
    t, r = [], []
    if config.algo == "ppo":
        hp = hyperparameters("ppo", config.preset, config.overrides)
        t, r = iteration_rewards(episodes, int(hp["n_steps"]))
    return {"steps": int(result.steps), "first_success_step": first_success_step(episodes),
            "wall_s": float(result.wall_s), "max_avg_reward": max(r) if r else None,
            "best_reward": result.best_reward if math.isfinite(result.best_reward) else None,
            "curve_t": t, "curve_r": r, "model": "model.zip"}


def policy_of(spec: str, root: Path) -> str:
    """A policy spec where ``run:ID/FILE`` names a file of another run of this study."""
    for prefix in ("bc:", ""):
        if spec.startswith(prefix + "run:"):
            return prefix + str(Path(root) / "runs" / spec[len(prefix) + 4:])
    return spec


def eval_job(params: dict, run_dir: Path, root: Path) -> dict:
    """Drive ``params["policy"]`` (``run:ID/model.zip`` for a study's own model) round ``params["tracks"]``."""
    spec = policy_of(params["policy"], root)
    report = evaluate(spec, tracks=params["tracks"], trials=int(params["trials"]), laps=int(params["laps"]),
                      seed=int(params.get("eval_seed", 1000)), workers=1,
                      config={**EVAL_START_NOISE, "world": params.get("world", "paper")})
    o = report["overall"]
    return {"completion": o["completion_rate"], "reward": o["reward"]["mean"],
            "rewards": [float(r["reward"]) for r in report["records"]],
            "completed": [bool(r["success"]) for r in report["records"]],
            "listening": o.get("listening"),
            "per_track": {k: {"completion": v["completion_rate"], "reward": v["reward"]["mean"]}
                          for k, v in report["per_track"].items()}}


# ---------------------------------------------------------------------- statistics and tables
def mean_ci(values, confidence: float = 0.95) -> tuple[float, float, int]:
    """Mean and the half-width of its Student-t confidence interval (NaN half-width below two values)."""
    from scipy import stats  # noqa: PLC0415 - heavy: scipy

    a = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if not len(a):
        return math.nan, math.nan, 0
    if len(a) < 2:
        return float(a.mean()), math.nan, 1
    half = float(stats.t.ppf(0.5 + confidence / 2, len(a) - 1) * a.std(ddof=1) / math.sqrt(len(a)))
    return float(a.mean()), half, int(len(a))


def fmt_ci(values, digits: int = 1) -> str:
    m, h, n = mean_ci(values)
    if n == 0:
        return "–"
    return f"{m:.{digits}f}" + (f" ± {h:.{digits}f}" if math.isfinite(h) else "") + f" (n={n})"


def welch_p(a, b) -> float:
    """Two-sided Welch t-test p-value (NaN when undefined)."""
    from scipy import stats  # noqa: PLC0415 - heavy: scipy

    a = np.asarray([v for v in a if v is not None and math.isfinite(v)], dtype=float)
    b = np.asarray([v for v in b if v is not None and math.isfinite(v)], dtype=float)
    if len(a) < 2 or len(b) < 2 or (a.var() == 0 and b.var() == 0):
        return math.nan
    return float(stats.ttest_ind(a, b, equal_var=False).pvalue)


def fmt_p(p: float) -> str:
    if p is None or not math.isfinite(p):
        return "n/a"
    return f"{p:.3g}" if p >= 1e-3 else f"{p:.1e}"


def fmt_steps(values, budget: int) -> str:
    """Steps to a first success over seeds: the median of those that got there, and how many did."""
    got = [v for v in values if v is not None]
    if not got:
        return f"none within {budget:,}"
    return f"{int(np.median(got)):,} (median; {len(got)}/{len(values)} seeds)"


def table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def scale_line(cfg: dict) -> str:
    keys = ", ".join(f"{k} {v}" for k, v in cfg.items() if k not in ("study", "scale") and not isinstance(v, dict))
    return f"Scale **{cfg['scale']}**: {keys}.\n"


def plot(path: Path, series: dict[str, tuple[list, list]], xlabel: str, ylabel: str, title: str) -> str | None:
    """A line figure of ``series`` (label -> (x, y)) at ``path`` (PNG, headless); its file name, None without data."""
    if not any(len(x) for x, _ in series.values()):
        return None
    import matplotlib  # noqa: PLC0415 - heavy: matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - heavy: matplotlib

    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=100)
    for label, (x, y) in series.items():
        if len(x):
            ax.plot(x, y, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_output(path, ".tmp.png") as tmp:
        fig.savefig(tmp, metadata={"Software": None})
    plt.close(fig)
    return path.name


def dump(data) -> str:
    return json.dumps(data, indent=1, sort_keys=True, default=str)
