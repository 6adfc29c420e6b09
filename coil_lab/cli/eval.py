"""``python main.py eval``: seeded trials of a driver on tracks; the paper's Table 2 figures, ± std.

Beside them, the two listening figures in words (agreement and influence,
:mod:`coil_lab.agents.listening` and :mod:`coil_lab.agents.influence`); with
``--guide-input`` a COIL model's guide inputs are replaced at test time and
one table sets each replacement's completion and reward beside the real input's.
"""

from __future__ import annotations

import argparse
import json

from coil_lab.agents.modelfile import ModelFileError
from coil_lab.cli.args import check_output_file, positive_int, seed, track_spec
from coil_lab.errors import UserError
from coil_lab.fileio import atomic_write_text
from coil_lab.tracks import TrackError


def register(sub) -> None:
    p = sub.add_parser("eval", help="evaluate a driver: completion, crashes, lap time, smoothness, reward")
    p.add_argument("--policy", required=True, help="guide:NAME, bc:PATH or a model file (models/coil.zip)")
    p.add_argument("--tracks", type=track_spec, default="test",
                   help="track set, names or files (default: the 3 test tracks)")
    p.add_argument("--trials", type=positive_int, default=10)
    p.add_argument("--laps", type=positive_int, default=3)
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--workers", type=positive_int, default=2, help="parallel processes (default 2)")
    p.add_argument("--stochastic", action="store_true", help="sample a model's actions instead of its mean")
    p.add_argument("--world", choices=["paper", "classic"],
                   help="the world to drive in (default: a model's own world; guides: paper)")
    p.add_argument("--guide-input", type=guide_inputs, default=None, metavar="LIST",
                   help="replace a COIL model's guide inputs at test time: a comma-separated list of "
                        "real, zero, flip, noise:SIGMA, random, offset:DEG (degrees); one table of completion "
                        "and reward beside the real input's")
    p.add_argument("--json", metavar="OUT.json", help="also write the full result (every trial) as JSON")
    p.set_defaults(func=cmd_eval)


def guide_inputs(text: str) -> list[str]:
    """``--guide-input``'s argparse type: the canonical specs, in order."""
    from coil_lab.agents.guide_input import parse_guide_inputs  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    try:
        return [g.spec for g in parse_guide_inputs(text)]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--guide-input ")) from None


def _pm(stat, fmt="{:.2f}") -> str:
    if stat["mean"] is None:
        return "-"
    return f"{fmt.format(stat['mean'])} ± {fmt.format(stat['std'])}"


def _trials_note(result: dict) -> str:
    """How the trials of a track differ (or that they cannot)."""
    if result.get("identical_trials"):
        return "; the trials of each track are identical (a deterministic driver from a fixed start)"
    noise = result.get("start_noise") or {}
    if result.get("trials", 1) > 1 and any(noise.values()):
        return (f"; seeded starts within ±{noise.get('start_noise_m', 0):g} m, "
                f"±{noise.get('start_noise_deg', 0):g}°")
    return ""


def format_table(result: dict) -> str:
    clock = float(result.get("paper_clock", 1.0))
    head = (f"{'track':10s} {'complete':>8s} {'crash':>6s} {'lap time (s)':>16s} {'paper clock (s)':>16s} "
            f"{'smoothness':>16s} {'reward':>18s}")
    lines = [f"{result['policy']}: {result['trials']} trials x {result['laps']} laps, seed {result['seed']}, "
             f"{result.get('world', 'paper')} world" + _trials_note(result), head]
    rows = list(result["per_track"].items()) + [("overall", result["overall"])]
    for name, s in rows:
        lap = s["lap_time"]
        paper = {"mean": lap["mean"] * clock, "std": lap["std"] * clock} if lap["mean"] is not None else lap
        lines.append(f"{name:10s} {s['completion_rate']:8.0%} {s['crash_rate']:6.0%} {_pm(lap):>16s} "
                     f"{_pm(paper):>16s} {_pm(s['smoothness'], '{:.3f}'):>16s} {_pm(s['reward'], '{:.1f}'):>18s}")
    return "\n".join(lines)


def _pct(v) -> str:
    return "-" if v is None else f"{100 * v:.0f}%"


def _num(v, fmt="{:.2f}") -> str:
    return "-" if v is None else fmt.format(v)


def agreement_line(ls: dict | None) -> str:
    """Agreement in words: how often the steering is within the tolerance of the guide's suggestion."""
    if not ls or not ls["steps"]:
        return "agreement: no steps"
    guides = ", ".join(ls["guides"])
    return (f"agreement (steering within {ls['tolerance_deg']:g}° of the {guides} guide's suggestion; it says "
            f"whether the driver copies it): straights {_pct(ls['straights']['within'])}, "
            f"corners {_pct(ls['corners']['within'])}, all {_pct(ls['within'])}; "
            f"mean gap {_num(ls['mean_abs_deg'], '{:.1f}')}°")


def influence_lines(inf: dict | None) -> list[str]:
    """Influence in words: how much the steering depends on each guide's suggestion (or why it cannot)."""
    if not inf:
        return ["influence: no steps"]
    if not inf.get("applicable"):
        return [f"influence: not applicable — {inf['reason']}"]
    if not inf["steps"]:
        return ["influence: no steps"]
    out = []
    for g in inf["guides"]:
        a, s, c = inf["per_guide"][g], inf["straights"][g], inf["corners"][g]
        out.append(
            f"influence of the {g} guide (how far the steering moves when its suggestion moves; it says whether "
            f"the driver uses it): {_num(a['mean_abs_deg_per_deg'])}° per degree on average (straights "
            f"{_num(s['mean_abs_deg_per_deg'])}, corners {_num(c['mean_abs_deg_per_deg'])}); the steering depends "
            f"on it (≥ {inf['uses_threshold_deg_per_deg']:g}°/°) on {_pct(a['uses'])} of steps; replacing the "
            f"suggestion by 0 moves the steering {_num(a['neutral_mean_abs_deg'], '{:.1f}')}° on average "
            f"(more than {inf['moves_threshold_deg']:g}° on {_pct(a['neutral_moves'])} of steps)")
    return out


def listening_line(result: dict) -> str:
    """Both listening figures of the overall result (``listening.agreement`` and ``.influence`` of ``--json``)."""
    ls = result["overall"].get("listening") or {}
    return "\n".join([agreement_line(ls.get("agreement")), *influence_lines(ls.get("influence"))])


def ablation_table(results: dict) -> str:
    """One table: each guide input's completion and mean reward per track and overall, beside the real input's."""
    from coil_lab.agents.guide_input import parse_guide_input  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    first = next(iter(results.values()))
    tracks = list(first["per_track"])
    real = results.get("real")
    lines = [f"{first['policy']}: the guide's input replaced at test time, {first['trials']} trials x "
             f"{first['laps']} laps a track, seed {first['seed']} (completion, mean reward; crash causes)"]
    head = f"{'guide input':22s}" + "".join(f" {t:>22s}" for t in tracks) + f" {'overall':>22s} {'reward vs real':>15s}"
    lines.append(head)
    for spec, r in results.items():
        row = f"{parse_guide_input(spec).words:22s}"
        for t in tracks:
            row += f" {_cell(r['per_track'][t], [x for x in r['records'] if x['track'] == t]):>22s}"
        o = r["overall"]
        row += f" {_cell(o, r['records']):>22s}"
        if real is not None and spec != "real" and o["reward"]["mean"] is not None:
            row += f" {o['reward']['mean'] - real['overall']['reward']['mean']:>+15.1f}"
        else:
            row += f" {'':>15s}"
        lines.append(row)
    return "\n".join(lines)


def _cell(summary: dict, records: list[dict]) -> str:
    crashes = sorted({r["crash"] for r in records if r["crash"]})
    why = f" ({'/'.join(c.replace('_', ' ') for c in crashes)})" if crashes else ""
    return f"{_pct(summary['completion_rate'])} {_num(summary['reward']['mean'], '{:.1f}')}{why}"


def cmd_eval(args) -> int:
    from coil_lab.agents.evaluate import evaluate  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.agents.guide_input import parse_guide_input  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    if args.json:
        check_output_file(args.json, "--json")  # before the trials, not after
    specs = args.guide_input or ["real"]
    if len(specs) > 1 and "real" not in specs:
        specs = ["real", *specs]  # the reference every replacement is set beside
    results = {}
    try:
        for spec in specs:
            results[spec] = evaluate(args.policy, args.tracks, trials=args.trials, laps=args.laps, seed=args.seed,
                                     workers=args.workers, deterministic=not args.stochastic,
                                     config={"world": args.world} if args.world else None, guide_input=spec)
    except (ValueError, TrackError, ModelFileError) as exc:
        raise UserError(str(exc)) from None
    if len(results) == 1:
        result = results[specs[0]]
        if specs[0] != "real":
            print(f"guide input replaced at test time: {parse_guide_input(specs[0]).words}")
        print(format_table(result))
        print(listening_line(result))
    else:
        print(ablation_table(results))
        result = {"policy": args.policy, "guide_inputs": list(results), "results": results}
    if args.json:
        try:
            atomic_write_text(args.json, json.dumps(result, indent=1) + "\n")
        except OSError as exc:
            raise UserError(f"--json {args.json}: cannot write it ({exc.strerror or exc})") from None
        print(f"-> {args.json}")
    return 0
