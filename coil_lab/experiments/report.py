"""The reproduction report: Tables 1 and 2, Figure 6, the BC error and a verdict per claim, beside the paper.

``collect(root)`` gathers every finished run's ``result.json`` under
``root/runs/`` (runs from several machines can be merged by copying their
folders there); ``build_report(root)`` writes ``report.md``, ``results.json``,
the CSVs and ``figure6.png``.

Run results (written by :mod:`coil_lab.experiments.tasks`):

* train: ``{"kind": "train", "label": "rl"|"coil", "seed", "steps", "max_avg_reward",
  "curve_t": [...], "curve_r": [...]}`` — the average episode reward of each
  PPO iteration (paper footnote 1) against the steps at its end.
* eval: ``{"kind": "eval", "driver": "guide"|"oil"|"rl"|"coil", "split": "test"|"train",
  "seed", "trials": [{"track", "completed", "crashed", "lap_times", "smoothness", "reward"}, ...]}``.
* bc: ``{"kind": "bc", "mse", "pairs"}`` — a random split of the pairs.
* bc-tracks: ``{"kind": "bc-tracks", "folds": [{"track", "pairs", "mse", "mse_zero"}], "mse_mean",
  "mse_pooled", "pairs"}`` — leave-one-track-out (:mod:`coil_lab.experiments.bc_tracks`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from coil_lab.experiments.config import PAPER
from coil_lab.experiments.manifest import read_result, write_json
from coil_lab.experiments.stats import Summary, fmt_p, paired_greater, summarise, welch_greater
from coil_lab.tracks.io import atomic_write_text

DRIVERS = ("guide", "oil", "rl", "coil", "bc-ppo", "jsrl", "residual", "dagger")  # reproduce --methods adds the last 4
DRIVER_NAMES = {"guide": "Guide policy", "oil": "OIL (BC)", "rl": "RL (PPO)", "coil": "COIL",
                "bc-ppo": "BC-initialised PPO", "jsrl": "Jump-start RL", "residual": "Residual RL",
                "dagger": "DAgger (RF)"}
ALPHA = 0.05


def collect(root: str | Path) -> dict:
    """All finished runs of a results folder, grouped for the report."""
    root = Path(root)
    out: dict = {"training": {"rl": [], "coil": []}, "eval": {}, "bc": None, "bc_tracks": None, "demos": None}
    manifest = root / "manifest.json"
    if manifest.exists():
        try:
            blob = json.loads(manifest.read_text(encoding="utf-8"))
            out["config"] = blob.get("config", {})
            out["planned"] = sorted(r["id"] for r in blob.get("runs", []))
        except (OSError, json.JSONDecodeError, KeyError, TypeError, AttributeError):
            out["config"] = {}
    out["finished"] = []
    for run_dir in sorted((root / "runs").glob("*")):
        result = read_result(run_dir)
        if result is None:
            continue
        out["finished"].append(run_dir.name)
        kind = result.get("kind")
        if kind in ("train", "dagger"):
            out["training"].setdefault(result["label"], []).append(result)
        elif kind == "eval":
            _backfill_trial_seeds(result, run_dir)
            split = out["eval"].setdefault(result["split"], {})
            split.setdefault(result["driver"], []).extend(
                dict(t, seed=result.get("seed")) for t in result["trials"])
        elif kind == "bc":
            out["bc"] = result
        elif kind == "bc-tracks":
            out["bc_tracks"] = result
        elif kind == "demos":
            out["demos"] = result
    for runs in out["training"].values():
        runs.sort(key=lambda r: r.get("seed", 0))
    return out


def _backfill_trial_seeds(result: dict, run_dir: Path) -> None:
    """Results written before trials carried their seed: take it from the run's eval.json (same order)."""
    trials = result.get("trials", [])
    if not trials or all("trial_seed" in t for t in trials):
        return
    try:
        records = json.loads((run_dir / "eval.json").read_text(encoding="utf-8"))["records"]
    except (OSError, json.JSONDecodeError, KeyError):
        return
    if len(records) == len(trials) and all(r.get("track") == t.get("track") for r, t in zip(records, trials, strict=False)):
        for r, t in zip(records, trials, strict=False):
            t["trial_seed"] = r.get("seed")


# ---------------------------------------------------------------------------- tables
def table1(data: dict) -> dict:
    rl = [r["max_avg_reward"] for r in data["training"].get("rl", [])]
    coil = [r["max_avg_reward"] for r in data["training"].get("coil", [])]
    return {"rl": summarise(rl), "coil": summarise(coil), "p": welch_greater(coil, rl),
            "rl_values": rl, "coil_values": coil}


def driver_metrics(trials: list[dict]) -> dict[str, Summary]:
    lap_times = [t for trial in trials for t in trial.get("lap_times", [])]
    return {
        "lap_time": summarise(lap_times),
        "smoothness": summarise([t.get("smoothness") for t in trials]),
        "reward": summarise([t.get("reward") for t in trials]),
        "crash_rate": summarise([1.0 if t.get("crashed") else 0.0 for t in trials]),
        "completion": summarise([1.0 if t.get("completed") else 0.0 for t in trials]),
    }


def table2(data: dict, split: str = "test") -> dict:
    trials = data["eval"].get(split, {})
    rows = {d: driver_metrics(trials[d]) for d in DRIVERS if trials.get(d)}
    p, test = coil_vs_rl(trials.get("coil", []), trials.get("rl", []))
    return {"rows": rows, "p_reward": p, "test": test, "trials": trials}


def coil_vs_rl(coil: list[dict], rl: list[dict]) -> tuple[float, str]:
    """One-sided test that COIL's per-trial reward is higher than RL's: (p, the test's name).

    When every trial of one has a twin in the other — same model seed, track
    and trial seed, so the same start pose — the test is paired (track
    differences cancel); otherwise it is Welch's.
    """
    def key(t):
        return (t.get("seed"), t.get("track"), t.get("trial_seed"))

    rl_by_key = {key(t): t["reward"] for t in rl}
    paired = bool(coil) and len(coil) == len(rl) and all(t.get("trial_seed") is not None for t in coil) \
        and all(key(t) in rl_by_key for t in coil)
    if paired:
        return paired_greater([t["reward"] for t in coil], [rl_by_key[key(t)] for t in coil]), \
            f"paired t-test over {len(coil)} same-start trials"
    return welch_greater([t["reward"] for t in coil], [t["reward"] for t in rl]), "Welch test"


def learning_curves(data: dict, window: int | None) -> dict:
    """Per method: a common step grid, the mean and std over seeds of the average episode reward."""
    out = {}
    runs_all = [r for runs in data["training"].values() for r in runs if r.get("curve_t")]
    if not runs_all:
        return out
    horizon = min(max(r["curve_t"]) for r in runs_all)
    if window:
        horizon = min(horizon, window)
    start = min(max(min(r["curve_t"]) for r in runs_all), horizon)
    grid = np.linspace(start, horizon, 50)
    for label, runs in data["training"].items():
        ys = []
        for r in runs:
            t = np.asarray(r.get("curve_t", []), float)
            y = np.asarray(r.get("curve_r", []), float)
            if len(t) == 0:
                continue
            ys.append(np.interp(grid, t, y, left=np.nan))
        if ys:
            stack = np.vstack(ys)
            import warnings

            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # steps no seed has reached: nan
                mean = np.nanmean(stack, axis=0)
                std = np.nanstd(stack, axis=0)
            out[label] = {"t": grid, "mean": mean, "std": std, "runs": stack}
    return out


def early_areas(data: dict, window: int | None) -> dict[str, list[float]]:
    """Per method and seed, the mean of the learning curve over the early window (how fast it learns)."""
    import warnings

    curves = learning_curves(data, window)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a run with no episode in the window: nan, not a warning
        return {label: [float(np.nanmean(run)) for run in c["runs"]] for label, c in curves.items()}


# ---------------------------------------------------------------------------- verdicts
def _verdict(better: bool, p: float) -> str:
    if not better:
        return "does not hold"
    if p is None or math.isnan(p):
        return "not testable at this scale"
    return "holds" if p < ALPHA else "not significant at this scale"


NOT_RUN = "not run yet"  # the runs a claim needs have not finished in this folder
CLAIM_TABLE1 = "COIL reaches a higher max average episode reward than RL in training (Table 1)"
CLAIM_REWARD = "COIL has the highest mean reward on the unseen test tracks (Table 2)"
CLAIM_LAP = "COIL has the lowest mean lap time of the four drivers (Table 2)"
CLAIM_CURVE = "COIL learns faster than RL early in training (Figure 6)"
CLAIM_CURVE_FULL = "COIL's learning curve is above RL's over the whole run (Figure 6, whole run)"
CLAIM_FIRST = "COIL completes its first 3-lap training episode in fewer steps than RL"
CLAIM_BC = "Behavioral Cloning imitates the guide with a held-out MSE of about 0.015 (BC figures)"


def verdicts(data: dict, window: int | None) -> list[tuple[str, str, str, str]]:
    """(claim, verdict, evidence, the paper's value) for each claim of the paper."""
    out = []
    t1 = table1(data)
    better = t1["coil"].n and t1["rl"].n and t1["coil"].mean > t1["rl"].mean
    p1 = PAPER["table1"]
    out.append((CLAIM_TABLE1, _verdict(bool(better), t1["p"]) if t1["coil"].n and t1["rl"].n else NOT_RUN,
                f"COIL {t1['coil'].fmt()} vs RL {t1['rl'].fmt()} ({t1['coil'].n} and {t1['rl'].n} seeds), "
                f"one-sided Welch p = {fmt_p(t1['p'])}",
                f"COIL {p1['coil']} vs RL {p1['rl']} (6 seeds each), p = {p1['p']}"))

    t2 = table2(data, "test")
    rows = t2["rows"]
    p2 = PAPER["table2"]
    clock = paper_clock(data.get("config", {}))
    if rows:
        best = max(rows, key=lambda d: rows[d]["reward"].mean)
        out.append((CLAIM_REWARD, _verdict(best == "coil", t2["p_reward"]) if {"coil", "rl"} <= set(rows) else NOT_RUN,
                    f"highest: {DRIVER_NAMES[best]} ({rows[best]['reward'].fmt()}); COIL vs RL one-sided "
                    f"p = {fmt_p(t2['p_reward'])}",
                    f"COIL {p2['coil']['reward']} highest (RL {p2['rl']['reward']}), "
                    f"p = {p2['p_reward_coil_vs_rl']:.2e}"))
        timed = {d: m for d, m in rows.items() if m["lap_time"].n}
        if timed:
            fastest = min(timed, key=lambda d: timed[d]["lap_time"].mean)
            others = [d for d in timed if d != "coil"]

            def both_clocks(d):
                lap = timed[d]["lap_time"]
                return f"{lap.fmt(2)} s ({lap.mean * clock:.2f} s on the paper's clock)"

            if fastest == "coil" and others:
                runner_up = min(others, key=lambda d: timed[d]["lap_time"].mean)
                laps_c = [t for tr in t2["trials"]["coil"] for t in tr.get("lap_times", [])]
                laps_o = [t for tr in t2["trials"][runner_up] for t in tr.get("lap_times", [])]
                p = welch_greater([-t for t in laps_c], [-t for t in laps_o])
                evidence = (f"COIL {both_clocks('coil')} vs next fastest {DRIVER_NAMES[runner_up]} "
                            f"{both_clocks(runner_up)}, p = {fmt_p(p)}")
            else:
                p = math.nan
                evidence = (f"fastest: {DRIVER_NAMES[fastest]} {both_clocks(fastest)}"
                            + (f"; COIL {both_clocks('coil')}" if "coil" in timed and fastest != "coil" else "")
                            if "coil" in timed else "COIL completed no lap" if "coil" in rows else "COIL not evaluated yet")
            out.append((CLAIM_LAP, _verdict(fastest == "coil", p) if "coil" in rows else NOT_RUN, evidence,
                        f"COIL {p2['coil']['lap_time']} s, next RL {p2['rl']['lap_time']} s (no test given)"))
    for claim, win, paper in ((CLAIM_CURVE, window, "COIL above RL over the first 200,000 steps (a figure, no test)"),
                              (CLAIM_CURVE_FULL, None, "not shown (the paper plots the first 200,000 steps)")):
        areas = early_areas(data, win)
        if areas.get("coil") and areas.get("rl"):
            c, r = summarise(areas["coil"]), summarise(areas["rl"])
            p = welch_greater(areas["coil"], areas["rl"])
            span = "the plotted window" if win else "the whole run"
            out.append((claim, _verdict(c.mean > r.mean, p),
                        f"mean average episode reward over {span}: COIL {c.fmt()} vs RL {r.fmt()}, p = {fmt_p(p)}",
                        paper))
    fs = first_success(data)
    if fs.get("rl") and fs.get("coil"):
        rl_done = [s for s in fs["rl"] if s is not None]
        coil_done = [s for s in fs["coil"] if s is not None]
        if not coil_done and not rl_done:
            verdict, p = "not testable at this scale", math.nan
        elif not coil_done:
            verdict, p = "does not hold", math.nan
        else:
            p = welch_greater([-s for s in coil_done], [-s for s in rl_done])
            quicker = len(coil_done) > len(rl_done) or (
                len(coil_done) == len(rl_done) and float(np.median(coil_done)) < float(np.median(rl_done)))
            verdict = _verdict(quicker, p) if rl_done else ("holds" if quicker else "does not hold")

        def med(done, n):
            return f"median {int(np.median(done)):,} ({len(done)} of {n} seeds)" if done else f"never (0 of {n} seeds)"

        out.append((CLAIM_FIRST, verdict,
                    f"COIL {med(coil_done, len(fs['coil']))} vs RL {med(rl_done, len(fs['rl']))}, "
                    f"one-sided Welch p = {fmt_p(p)} (seeds that got there)",
                    "not given as a number (Figure 6: COIL learns faster)"))
    bc, lo = data.get("bc"), data.get("bc_tracks")
    lo = lo if lo and lo.get("mse_mean") is not None else None  # skipped: one training track
    if bc or lo:
        shown = lo["mse_mean"] if lo else bc["mse"]
        parts = ([f"random split {bc['mse']:.5f}"] if bc else []) + (
            [f"leave-one-track-out {lo['mse_mean']:.5f} (mean over {len(lo['folds'])} tracks)"] if lo else [])
        out.append((CLAIM_BC, "holds" if shown <= PAPER["bc_mse"] else "does not hold (higher error)",
                    "; ".join(parts) + ("" if lo else "; no track-wise split"),
                    f"{PAPER['bc_mse']} from {PAPER['bc_pairs']:,} pairs (split and units not described)"))
    return out


# ---------------------------------------------------------------------------- writing
def _figure(curves: dict, path: Path, title: str) -> bool:
    if not curves:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    colours = {"rl": "#d95f02", "coil": "#1b9e77"}
    for label in ("rl", "coil"):
        c = curves.get(label)
        if c is None:
            continue
        n = len(c["runs"])
        ax.plot(c["t"], c["mean"], color=colours[label], label=f"{'COIL' if label == 'coil' else 'RL (PPO)'} "
                                                              f"(mean of {n} seed{'s' if n != 1 else ''})")
        ax.fill_between(c["t"], c["mean"] - c["std"], c["mean"] + c["std"], color=colours[label], alpha=0.2)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("average episode reward")
    ax.set_title(f"{title}, PPO with and without COIL (band: ± 1 std over seeds)")
    ax.title.set_fontsize(9)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    tmp.replace(path)
    return True


def _csv(rows: list[list]) -> str:
    from coil_lab.fileio import csv_cell  # a driver or track named "=cmd" stays text in a spreadsheet

    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([csv_cell(c) for c in row] for row in rows)
    return buf.getvalue()


def paper_clock(cfg: dict) -> float:
    """The paper's seconds per simulated second in the sweep's world (0.5 in the paper world)."""
    from coil_lab.env.worlds import WORLDS

    # a sweep recorded before worlds were named ran in the classic world
    world = WORLDS.get(cfg.get("world", "classic")) if isinstance(cfg, dict) else None
    return world.sim.paper_clock if world is not None else 1.0


def _table2_md(t2: dict, paper: bool, clock: float = 0.5) -> list[str]:
    lines = ["| driver | mean lap time (s, simulated) | lap time (s, paper's clock) | mean smoothness | mean reward "
             "| crash rate | completion |"
             + (" paper lap time | paper smoothness | paper reward |" if paper else ""),
             "| --- | --- | --- | --- | --- | --- | --- |" + (" --- | --- | --- |" if paper else "")]
    for d in DRIVERS:
        m = t2["rows"].get(d)
        if m is None:
            continue
        lap = m["lap_time"]
        on_clock = Summary(lap.mean * clock, lap.std * clock, lap.n)
        row = (f"| {DRIVER_NAMES[d]} | {lap.fmt(2)} | {on_clock.fmt(2)} | {m['smoothness'].fmt(3)} | "
               f"{m['reward'].fmt(1)} | {m['crash_rate'].fmt(2)} | {m['completion'].fmt(2)} |")
        if paper:
            p = PAPER["table2"].get(d)
            row += (f" {p['lap_time']:.2f} | {p['smoothness']:.3f} | {p['reward']:.1f} |" if p
                    else " – | – | – |")
        lines.append(row)
    n_trials = sum(len(v) for v in t2["trials"].values())
    lines.append("")
    lines.append(f"COIL vs RL, one-sided {t2['test']} on the per-trial reward: p = {fmt_p(t2['p_reward'])}"
                 + (f" (paper: {PAPER['table2']['p_reward_coil_vs_rl']:.2e})" if paper else "")
                 + f". {n_trials} trials in all.")
    return lines


def first_success(data: dict) -> dict:
    """Per method: the training step of each seed's first episode that completed every lap (None: never)."""
    return {label: [r.get("first_success_step") for r in runs] for label, runs in data["training"].items()}


def _first_success_md(data: dict) -> list[str]:
    fs = first_success(data)
    if not fs:
        return ["No training runs yet."]
    lines = ["| method | per seed | median | seeds that got there |", "| --- | --- | --- | --- |"]
    for label in DRIVERS:
        steps = fs.get(label)
        if not steps:
            continue
        done = [s for s in steps if s is not None]
        med = f"{int(np.median(done)):,}" if done else "never"
        per = ", ".join(f"{s:,}" if s is not None else "never" for s in steps)
        lines.append(f"| {DRIVER_NAMES[label]} | {per} | {med} | {len(done)} of {len(steps)} |")
    rl = [s for s in fs.get("rl", []) if s is not None]
    coil = [s for s in fs.get("coil", []) if s is not None]
    if rl and coil:
        p = welch_greater([-s for s in coil], [-s for s in rl])
        lines += ["", f"One-sided Welch test that COIL gets there in fewer steps (seeds that got there): p = {fmt_p(p)}."]
    return lines


def _per_seed(data: dict, label: str) -> str:
    runs = data["training"].get(label, [])
    return ", ".join(f"s{r.get('seed')}: {r['max_avg_reward']:.1f}" for r in runs
                     if r.get("max_avg_reward") is not None) or "–"


def _bc_md(data: dict) -> list[str]:
    """BC's held-out error on a random split of the pairs and on unseen tracks (leave-one-track-out)."""
    bc, lo = data.get("bc"), data.get("bc_tracks")
    skipped = lo.get("skipped") if lo and lo.get("mse_mean") is None else None
    lo = None if skipped else lo
    lines = ["## Behavioral Cloning (OIL)", ""]
    if not bc and not lo and not skipped:
        return lines + ["Not trained yet.", ""]
    if bc or lo:
        lines += ["| split | held-out MSE (normalised action units) | pairs | paper |", "| --- | --- | --- | --- |"]
    if bc:
        pairs = bc.get("pairs")
        lines.append(f"| random 20 % of the pairs | {bc['mse']:.5f} | {f'{pairs:,}' if pairs else '?'} | "
                     f"{PAPER['bc_mse']} ({PAPER['bc_pairs']:,} pairs, split and units not described) |")
    if lo:
        lines.append(f"| leave one training track out (mean over {len(lo['folds'])} tracks) | {lo['mse_mean']:.5f} | "
                     f"{lo['pairs']:,} | – |")
        lines.append(f"| leave one training track out (pooled over every held-out pair) | {lo['mse_pooled']:.5f} | "
                     f"{lo['pairs']:,} | – |")
    lines.append("")
    lines.append("A random split holds out steps whose neighbours on the same lap were trained on; the track-wise "
                 "split trains the Random Forest (the same settings) on the other training tracks' demonstrations "
                 "and scores it on the held-out track's.")
    if lo:
        lines += ["", "| held-out track | pairs | MSE | MSE of always steering straight |", "| --- | --- | --- | --- |"]
        lines += [f"| {f['track']} | {f['pairs']:,} | {f['mse']:.5f} | {f['mse_zero']:.5f} |" for f in lo["folds"]]
        if lo.get("demos_rebuilt"):
            lines += ["", "(The demonstrations were rebuilt for this split: the results folder did not keep them.)"]
    elif skipped:
        lines += ["", f"No track-wise split: {skipped}."]
    else:
        lines += ["", "The track-wise split has not run yet in this folder (run `reproduce` on it again to add it)."]
    return lines + [""]


def render_markdown(data: dict) -> str:
    cfg = data.get("config", {})
    window = cfg.get("curve_steps")
    t1 = table1(data)
    lines = ["# COIL Lab: reproduction of the COIL paper's results", ""]
    if cfg:
        lines += [f"Scale **{cfg.get('scale', '?')}**: {cfg.get('seeds', '?')} seeds × {cfg.get('steps', '?'):,} "
                  f"steps per method, preset {cfg.get('preset', '?')}, guides {', '.join(cfg.get('guides', []))}, "
                  f"{cfg.get('trials', '?')} trials × {cfg.get('laps', '?')} laps per evaluation; training tracks "
                  f"{cfg.get('train_tracks')}, test tracks {cfg.get('test_tracks')}." if isinstance(cfg.get('steps'), int)
                  else f"Scale {cfg.get('scale', '?')}.", ""]
    planned = data.get("planned")
    if planned:
        left = sorted(set(planned) - set(data.get("finished", [])))
        lines += [f"Runs finished: {len(planned) - len(left)} of {len(planned)}"
                  + (f" — a partial report; still to run: {', '.join(left[:8])}"
                     + (f" and {len(left) - 8} more" if len(left) > 8 else "") + "." if left else "."), ""]
    lines += ["## Table 1: training (max average episode reward, mean ± std over seeds)", "",
              "| method | ours | seeds | per seed | paper |", "| --- | --- | --- | --- | --- |",
              f"| COIL | {t1['coil'].fmt()} | {t1['coil'].n} | {_per_seed(data, 'coil')} | {PAPER['table1']['coil']} |",
              f"| RL (PPO) | {t1['rl'].fmt()} | {t1['rl'].n} | {_per_seed(data, 'rl')} | {PAPER['table1']['rl']} |",
              "",
              f"One-sided Welch t-test, COIL > RL: p = {fmt_p(t1['p'])} (paper: p = {PAPER['table1']['p']}).", ""]
    clock = paper_clock(cfg)
    lines += ["## Table 2: the unseen test tracks", "",
              f"Lap times are simulated seconds and, for comparison with the paper's Table 2, seconds on the "
              f"paper's clock (× {clock:g}: the original simulator's simulated time ran at twice its wall clock).",
              ""] + _table2_md(table2(data, "test"), paper=True, clock=clock) + [""]
    if data["eval"].get("train"):
        lines += ["## The same on the training tracks (generalisation gap)", ""]
        lines += _table2_md(table2(data, "train"), paper=False, clock=clock) + [""]
    lines += ["## Steps to the first 3-lap episode", ""] + _first_success_md(data) + [""]
    lines += ["## Figure 6: learning curves", ""]
    if data.get("figure"):
        lines += ["![Figure 6](figure6.png)", "",
                  f"Average episode reward of each PPO iteration over the first "
                  f"{int(data['curve_horizon']):,} steps (the paper's Figure 6 shows the first "
                  f"{int(window or 0):,}), mean ± std over seeds.", ""]
        if data.get("figure_full"):
            lines += ["![Figure 6 over the whole run](figure6-full.png)", "",
                      f"The same over the whole run: to {int(data['curve_horizon_full']):,} steps "
                      f"(where every run has reached; each run has {cfg.get('steps', 0):,} steps when done).", ""]
    else:
        lines += ["No training curves yet.", ""]
    lines += _bc_md(data)
    lines += ["## Verdicts", "", "| claim of the paper | verdict | evidence | the paper |",
              "| --- | --- | --- | --- |"]
    for claim, verdict, evidence, paper in verdicts(data, window):
        lines.append(f"| {claim} | **{verdict}** | {evidence} | {paper} |")
    lines.append("")
    versions = cfg.get("versions")
    if versions:
        lines += ["## Settings and versions", "", "```json", json.dumps(cfg, indent=1, sort_keys=True), "```", ""]
    return "\n".join(lines)


def _summary_json(s: Summary) -> dict:
    return {"mean": None if math.isnan(s.mean) else s.mean, "std": None if math.isnan(s.std) else s.std, "n": s.n}


def build_report(root: str | Path) -> Path:
    """Write report.md, results.json, the CSVs and figure6.png into ``root``; returns the report's path."""
    root = Path(root)
    data = collect(root)
    cfg = data.get("config", {})
    curves = learning_curves(data, cfg.get("curve_steps"))
    data["figure"] = _figure(curves, root / "figure6.png", "Figure 6: early training")
    data["curve_horizon"] = float(max((c["t"][-1] for c in curves.values()), default=0.0))
    full = learning_curves(data, None)
    data["figure_full"] = _figure(full, root / "figure6-full.png", "Figure 6 over the whole run")
    data["curve_horizon_full"] = float(max((c["t"][-1] for c in full.values()), default=0.0))
    atomic_write_text(root / "report.md", render_markdown(data))

    t1 = table1(data)
    results = {
        "config": cfg,
        "table1": {"rl": _summary_json(t1["rl"]), "coil": _summary_json(t1["coil"]),
                   "p_coil_greater": None if math.isnan(t1["p"]) else t1["p"],
                   "rl_values": t1["rl_values"], "coil_values": t1["coil_values"], "paper": PAPER["table1"]},
        "bc": data.get("bc"),
        "bc_tracks": data.get("bc_tracks"),
        "first_3_lap_episode_step": first_success(data),
        "paper_clock": paper_clock(cfg),
        "verdicts": [{"claim": c, "verdict": v, "evidence": e, "paper": p}
                     for c, v, e, p in verdicts(data, cfg.get("curve_steps"))],
    }
    for split in data["eval"]:
        t2 = table2(data, split)
        results[f"table2_{split}"] = {
            "rows": {d: {k: _summary_json(v) for k, v in m.items()} for d, m in t2["rows"].items()},
            "p_reward_coil_greater": None if math.isnan(t2["p_reward"]) else t2["p_reward"],
        }
        rows = [["driver", "metric", "mean", "std", "n"]]
        for d, m in t2["rows"].items():
            for k, v in m.items():
                rows.append([d, k, v.mean, v.std, v.n])
        atomic_write_text(root / f"table2_{split}.csv", _csv(rows))
    results["table2_paper"] = PAPER["table2"]
    write_json(root / "results.json", results)
    atomic_write_text(root / "table1.csv", _csv(
        [["method", "seed", "max_avg_reward"]]
        + [[label, r.get("seed"), r["max_avg_reward"]] for label, runs in data["training"].items() for r in runs]))
    rows = [["method", "steps", "mean", "std"]]
    for label, c in curves.items():
        rows += [[label, float(t), float(m), float(s)] for t, m, s in zip(c["t"], c["mean"], c["std"], strict=False)]
    atomic_write_text(root / "curves.csv", _csv(rows))
    rows = [["method", "steps", "mean", "std"]]
    for label, c in full.items():
        rows += [[label, float(t), float(m), float(s)] for t, m, s in zip(c["t"], c["mean"], c["std"], strict=False)]
    atomic_write_text(root / "curves-full.csv", _csv(rows))
    return root / "report.md"
