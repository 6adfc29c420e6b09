"""The reproduction report: Tables 1 and 2, Figure 6 (the paper's window and the whole run), the BC
errors (random and track-wise splits) and a verdict per claim, beside the paper.

``build_report(root)`` writes ``report.md``, ``results.json``, the CSVs, ``figure6.png`` and
``figure6-full.png`` from every finished run under ``root/runs/`` (runs from several machines can be
merged by copying their folders there); the numbers come from :mod:`coil_lab.experiments.tables`, the
verdicts from :mod:`coil_lab.experiments.verdicts`.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from coil_lab.experiments import diagnostics
from coil_lab.experiments.config import PAPER
from coil_lab.experiments.manifest import write_json
from coil_lab.experiments.stats import Summary, fmt_p, welch_greater
from coil_lab.experiments.tables import (
    DRIVER_NAMES,
    DRIVERS,
    coil_vs_rl,
    collect,
    eval_left_out_of,
    first_success,
    learning_curves,
    left_out_of,
    paper_clock,
    table1,
    table2,
)
from coil_lab.experiments.verdicts import verdicts
from coil_lab.fileio import atomic_output, atomic_write_text, csv_cell

# the names other modules and tests import from here
__all__ = ["DRIVERS", "DRIVER_NAMES", "build_report", "coil_vs_rl", "collect", "render_markdown", "table1",
           "table2", "verdicts"]


# ---------------------------------------------------------------------------- writing
def _figure(curves: dict, path: Path, title: str) -> bool:
    if not curves:
        return False
    import matplotlib  # noqa: PLC0415 - heavy: matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - heavy: matplotlib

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
    with atomic_output(path, ".tmp.png") as tmp:
        fig.savefig(tmp)
    plt.close(fig)
    return True


def _csv(rows: list[list]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([csv_cell(c) for c in row] for row in rows)
    return buf.getvalue()


def _plan_notes(rows: list[tuple[str, int, list[str]]], what: str) -> list[str]:
    """A line per table row whose runs differ from the plan (none when every row holds what was planned)."""
    lines = [f"- {name}: {planned - sum(1 for r in reasons if not r.endswith('(not in the plan, included)'))} of "
             f"the {planned} planned {what}; " + "; ".join(reasons) + "."
             for name, planned, reasons in rows if reasons]
    return (["**n differs from the plan** in this table:", ""] + lines + [""]) if lines else []


def _table2_md(t2: dict, paper: bool, clock: float = 0.5, data: dict | None = None, split: str = "test") -> list[str]:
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
    if data is not None:
        notes = _plan_notes([(DRIVER_NAMES.get(d, d), *eval_left_out_of(data, split, d)) for d in DRIVERS],
                            "evaluations")
        if notes:
            lines += [""] + notes[:-1]
    return lines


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


def _left_out_md(data: dict) -> list[str]:
    """The runs whose files failed their check, each with the field and the reason (none: no lines)."""
    left = data.get("left_out") or {}
    notes = data.get("notes") or []
    if not left and not notes:
        return []
    lines = ["## Runs left out", ""]
    if left:
        lines += [f"{len(left)} run{'s' if len(left) != 1 else ''} of this folder ha{'ve' if len(left) != 1 else 's'} "
                  "a result.json that fails its check, and no table below holds "
                  f"{'them' if len(left) != 1 else 'it'} (`reproduce` runs {'them' if len(left) != 1 else 'it'} "
                  "again):", ""]
        lines += [f"- `{run_id}`: {reason}" for run_id, reason in sorted(left.items())]
        lines.append("")
    lines += [f"- {note}" for note in notes] + ([""] if notes else [])
    return lines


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
    lines += _left_out_md(data)
    lines += ["## Table 1: training (max average episode reward, mean ± std over seeds)", "",
              "| method | ours | seeds | per seed | paper |", "| --- | --- | --- | --- | --- |",
              f"| COIL | {t1['coil'].fmt()} | {t1['coil'].n} | {_per_seed(data, 'coil')} | {PAPER['table1']['coil']} |",
              f"| RL (PPO) | {t1['rl'].fmt()} | {t1['rl'].n} | {_per_seed(data, 'rl')} | {PAPER['table1']['rl']} |",
              "",
              f"One-sided Welch t-test, COIL > RL: p = {fmt_p(t1['p'])} (paper: p = {PAPER['table1']['p']}).", ""]
    lines += _plan_notes([(DRIVER_NAMES[label], *left_out_of(data, label)) for label in ("coil", "rl")], "seeds")
    clock = paper_clock(cfg)
    lines += ["## Table 2: the unseen test tracks", "",
              f"Lap times are simulated seconds and, for comparison with the paper's Table 2, seconds on the "
              f"paper's clock (× {clock:g}: the original simulator's simulated time ran at twice its wall clock).",
              ""] + _table2_md(table2(data, "test"), paper=True, clock=clock, data=data,
                                                   split="test") + [""]
    if data["eval"].get("train"):
        lines += ["## The same on the training tracks (generalisation gap)", ""]
        lines += _table2_md(table2(data, "train"), paper=False, clock=clock, data=data, split="train") + [""]
    lines += ["## Steps to the first 3-lap episode", ""] + _first_success_md(data) + [""]
    lines += ["## Figure 6: learning curves", ""]
    if data.get("figure"):
        lines += ["![Figure 6](figure6.png)", "",
                  f"Average episode reward of each PPO iteration over the first "
                  f"{int(data['curve_horizon']):,} steps (`curve_steps` {int(window or 0):,}; the paper's "
                  f"Figure 6 shows the first 200,000), mean ± std over seeds.", ""]
        if data.get("figure_full"):
            lines += ["![Figure 6 over the whole run](figure6-full.png)", "",
                      f"The same over the whole run: to {int(data['curve_horizon_full']):,} steps "
                      f"(where every run has reached; each run has {cfg.get('steps', 0):,} steps when done).", ""]
        if data.get("diagnostics_figure"):
            lines += [f"![PPO's diagnostics per update]({data['diagnostics_figure']})", "",
                      "What PPO did, per update, beside Figure 6 (each training run's `iterations.csv`, mean over "
                      "seeds): σ, the policy's exploration noise in degrees of steering; the share of sampled "
                      "actions clipped at ±1; approx KL; the value function's explained variance.", ""]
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


def _diagnostics_figure(root: Path, data: dict) -> str | None:
    """``diagnostics.png`` from the training runs' ``iterations.csv`` (runs made before it existed have none:
    then no figure), a line per method; its file name, or None."""
    groups = {}
    for label, runs in data["training"].items():
        found = [diagnostics.read_iterations(root / "runs" / str(r.get("id")) / "model.run" / "iterations.csv")
                 for r in runs]
        found = [f for f in found if f]
        if found:
            groups[DRIVER_NAMES.get(label, label)] = found
    if not groups:
        return None
    return diagnostics.draw(root / "diagnostics.png", groups, "PPO's diagnostics per update, mean over seeds")


def _summary_json(s: Summary) -> dict:
    return {"mean": None if math.isnan(s.mean) else s.mean, "std": None if math.isnan(s.std) else s.std, "n": s.n}


def build_report(root: str | Path) -> Path:
    """Write report.md, results.json, the CSVs and figure6.png into ``root``; returns the report's path."""
    return build_report_data(root)[0]


def build_report_data(root: str | Path) -> tuple[Path, dict]:
    """:func:`build_report`, also returning what it read (:func:`~coil_lab.experiments.tables.collect`'s
    ``left_out`` and ``notes`` say which runs it left out and why). A manifest that fails its check is a
    one-line ``ValueError``, before anything is written."""
    root = Path(root)
    data = collect(root)
    cfg = data.get("config", {})
    curves = learning_curves(data, cfg.get("curve_steps"))
    data["figure"] = _figure(curves, root / "figure6.png", "Figure 6: early training")
    data["curve_horizon"] = float(max((c["t"][-1] for c in curves.values()), default=0.0))
    full = learning_curves(data, None, points=200)  # 2M steps: a point every 10k
    data["figure_full"] = _figure(full, root / "figure6-full.png", "Figure 6 over the whole run")
    data["curve_horizon_full"] = float(max((c["t"][-1] for c in full.values()), default=0.0))
    data["diagnostics_figure"] = _diagnostics_figure(root, data)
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
    if data["left_out"]:
        results["left_out"] = data["left_out"]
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
    return root / "report.md", data

