"""A plain verdict for each claim of the paper, with the evidence and the paper's own value beside it."""

from __future__ import annotations

import math

import numpy as np

from coil_lab.experiments.config import PAPER
from coil_lab.experiments.stats import fmt_p, summarise, welch_greater
from coil_lab.experiments.tables import DRIVER_NAMES, early_areas, first_success, paper_clock, table1, table2

ALPHA = 0.05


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
    return (_table1_verdict(data) + _table2_verdicts(data) + _curve_verdicts(data, window)
            + _first_success_verdict(data) + _bc_verdict(data))


def _table1_verdict(data: dict) -> list[tuple[str, str, str, str]]:
    """Table 1: COIL's best average training reward above RL's."""
    out = []
    t1 = table1(data)
    better = t1["coil"].n and t1["rl"].n and t1["coil"].mean > t1["rl"].mean
    p1 = PAPER["table1"]
    out.append((CLAIM_TABLE1, _verdict(bool(better), t1["p"]) if t1["coil"].n and t1["rl"].n else NOT_RUN,
                f"COIL {t1['coil'].fmt()} vs RL {t1['rl'].fmt()} ({t1['coil'].n} and {t1['rl'].n} seeds), "
                f"one-sided Welch p = {fmt_p(t1['p'])}",
                f"COIL {p1['coil']} vs RL {p1['rl']} (6 seeds each), p = {p1['p']}"))
    return out


def _table2_verdicts(data: dict) -> list[tuple[str, str, str, str]]:
    """Table 2 on the test tracks: the highest reward, the fastest lap."""
    out = []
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
    return out


def _curve_verdicts(data: dict, window: int | None) -> list[tuple[str, str, str, str]]:
    """Figure 6: COIL above RL over the plotted window and over the whole run."""
    out = []
    for claim, win, paper in ((CLAIM_CURVE, window, "COIL above RL over the first 200,000 steps (a figure, no test)"),
                              (CLAIM_CURVE_FULL, None, "not shown (the paper plots the first 200,000 steps)")):
        areas = {k: [a for a in v if not math.isnan(a)] for k, v in early_areas(data, win).items()}
        if "coil" in areas and "rl" in areas:  # a seed with no episode ended in the window has no value
            c, r = summarise(areas["coil"]), summarise(areas["rl"])
            p = welch_greater(areas["coil"], areas["rl"])
            span = "the plotted window" if win else "the whole run"
            testable = bool(areas["coil"]) and bool(areas["rl"])
            out.append((claim, _verdict(c.mean > r.mean, p) if testable else "not testable at this scale",
                        f"mean average episode reward over {span}: COIL {c.fmt()} vs RL {r.fmt()}, p = {fmt_p(p)}",
                        paper))
    return out


def _first_success_verdict(data: dict) -> list[tuple[str, str, str, str]]:
    """The first 3-lap episode: COIL gets there sooner."""
    out = []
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
    return out


def _bc_verdict(data: dict) -> list[tuple[str, str, str, str]]:
    """Behavioral Cloning's error against the paper's."""
    out = []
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

