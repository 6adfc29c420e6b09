"""``python main.py reproduce`` and ``python main.py report``: the paper's results section in one command."""

from __future__ import annotations

import os
from pathlib import Path

from coil_lab.cli.args import check_output_dir, positive_int, track_spec
from coil_lab.errors import UserError


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="run the paper's experiments (Tables 1-2, Figure 6) and write a report")
    p.add_argument("--scale", choices=["smoke", "quick", "paper"], default="quick",
                   help="smoke: seconds; quick: under 30 minutes on 2 cores; paper: the paper's 6 seeds x 2M steps")
    p.add_argument("--out", required=True, help="results folder (re-run the same command to continue it)")
    p.add_argument("--config", help="JSON file of sweep settings (applied over the scale's defaults)")
    p.add_argument("--seeds", type=positive_int, help="seeds per method")
    p.add_argument("--steps", type=positive_int, help="training steps per run")
    p.add_argument("--preset", choices=["paper", "fast"], help="PPO settings")
    p.add_argument("--world", choices=["paper", "classic"],
                   help="the car, dynamics and sensor (default paper: the original simulator's); classic also "
                        "needs --train-tracks classic-train --test-tracks classic-test")
    p.add_argument("--guides", help="COIL guides, comma-separated (default: centre)")
    p.add_argument("--methods", help="drivers to train and test beside the guide, comma-separated, of rl, coil, oil, "
                                     "bc-ppo, jsrl, residual, dagger (default rl,coil,oil)")
    p.add_argument("--trials", type=positive_int, help="evaluation trials per track")
    p.add_argument("--laps", type=positive_int, help="laps per evaluation trial")
    p.add_argument("--train-tracks", dest="train_tracks", type=track_spec, help="training track set or names")
    p.add_argument("--test-tracks", dest="test_tracks", type=track_spec, help="test track set or names")
    p.add_argument("--workers", type=positive_int, help="parallel runs (default: the number of cores)")
    p.add_argument("--backend", choices=["local", "ray"], default="local")
    p.add_argument("--ray-address", dest="ray_address", help="Ray cluster address for --backend ray (e.g. auto)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=cmd_reproduce)

    q = sub.add_parser("report", help="(re)build the report of a results folder, merging every finished run in it")
    q.add_argument("folder")
    q.set_defaults(func=cmd_report)


def cmd_reproduce(args) -> int:
    from coil_lab.experiments.backends import make_backend  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.experiments.config import build_config  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.experiments.manifest import FAILED  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.experiments.sweep import run_sweep  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    overrides = {k: getattr(args, k) for k in ("seeds", "steps", "preset", "world", "guides", "trials", "laps",
                                               "train_tracks", "test_tracks", "methods")}
    check_output_dir(args.out, "--out")  # before any run starts
    try:
        cfg = build_config(args.scale, overrides, args.config)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    except OSError as exc:
        raise UserError(f"--config {args.config}: cannot read it ({exc.strerror or exc})") from None
    try:
        backend = make_backend(args.backend, args.workers or os.cpu_count(), args.ray_address)
    except RuntimeError as exc:
        raise UserError(str(exc)) from None
    print(f"reproduce: scale {cfg.scale}, {cfg.seeds} seeds x {cfg.steps:,} steps, preset {cfg.preset}, "
          f"{backend.workers} {backend.name} workers -> {args.out}")
    from coil_lab.experiments.report import build_report_data  # noqa: PLC0415 - heavy: scipy.stats

    try:
        manifest = run_sweep(cfg, args.out, backend, progress=not args.quiet, on_invalid=_say_rerun)
        report, data = build_report_data(args.out)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    except OSError as exc:  # a full disk while a run or the report is written
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        raise UserError(f"--out {args.out}: cannot write the results{where}: {exc.strerror or exc}") from None
    failed = {k: v for k, v in manifest.state.items() if v["state"] == FAILED}
    for run_id, entry in failed.items():
        print(f"run {run_id} failed: {entry.get('error')}")
    _say_left_out(data)
    print(f"report: {report}")
    return 1 if failed else 0


def _say_rerun(run_id: str, problem: str) -> None:
    print(f"run {run_id}: its result.json is invalid ({problem}); running it again")


def _say_left_out(data: dict) -> None:
    for run_id, problem in sorted(data.get("left_out", {}).items()):
        print(f"left out {run_id}: invalid result.json ({problem})")
    for note in data.get("notes", []):
        print(f"note: {note}")


def cmd_report(args) -> int:
    if not (Path(args.folder) / "runs").is_dir():
        raise UserError(f"{args.folder}: not a results folder (no runs/ inside)")
    from coil_lab.experiments.report import build_report_data  # noqa: PLC0415 - heavy: scipy.stats

    try:
        report, data = build_report_data(args.folder)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    except OSError as exc:
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        raise UserError(f"{args.folder}: cannot write the report{where}: {exc.strerror or exc}") from None
    _say_left_out(data)
    print(f"report: {report}")
    return 0
