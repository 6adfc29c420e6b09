"""``python main.py eval``: seeded trials of a driver on tracks; the paper's Table 2 figures, ± std."""

from __future__ import annotations

import json

from coil_lab.cli import UserError
from coil_lab.cli.args import check_output_file, positive_int, seed, track_spec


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
    p.add_argument("--json", metavar="OUT.json", help="also write the full result (every trial) as JSON")
    p.set_defaults(func=cmd_eval)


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


def listening_line(result: dict) -> str:
    """How closely the driver followed its guide overall (the listening figures of ``--json``)."""
    ls = result["overall"].get("listening")
    if not ls or not ls["steps"]:
        return "listening: no steps"

    def pct(v):
        return "-" if v is None else f"{100 * v:.0f}%"

    return (f"listening (within {ls['tolerance_deg']:g}° of {', '.join(ls['guides'])}): "
            f"straights {pct(ls['straights']['within'])}, corners {pct(ls['corners']['within'])}, "
            f"all {pct(ls['within'])}")


def cmd_eval(args) -> int:
    from coil_lab.agents.evaluate import evaluate
    from coil_lab.agents.modelfile import ModelFileError
    from coil_lab.tracks import TrackError

    if args.json:
        check_output_file(args.json, "--json")  # before the trials, not after
    try:
        result = evaluate(args.policy, args.tracks, trials=args.trials, laps=args.laps, seed=args.seed,
                          workers=args.workers, deterministic=not args.stochastic,
                          config={"world": args.world} if args.world else None)
    except (ValueError, TrackError, ModelFileError) as exc:
        raise UserError(str(exc)) from None
    print(format_table(result))
    print(listening_line(result))
    if args.json:
        from coil_lab.tracks.io import atomic_write_text

        try:
            atomic_write_text(args.json, json.dumps(result, indent=1) + "\n")
        except OSError as exc:
            raise UserError(f"--json {args.json}: cannot write it ({exc.strerror or exc})") from None
        print(f"-> {args.json}")
    return 0
