"""``python main.py study NAME``: one of the studies beyond the paper (``study list`` names them all)."""

from __future__ import annotations

import os

from coil_lab.cli.args import check_output_dir, positive_int
from coil_lab.errors import UserError
from coil_lab.experiments.studies import SCALE_NAMES, STUDIES, available, load_study


def register(sub) -> None:
    p = sub.add_parser("study", help="run a study (guide ablation, listening, guide quality, methods, ...) "
                                     "and write its report; `study list` names them")
    p.add_argument("name", choices=["list", *STUDIES], metavar="NAME",
                   help="list, or one of: " + ", ".join(STUDIES))
    p.add_argument("--scale", choices=list(SCALE_NAMES), default="smoke",
                   help="smoke: seconds (CI); quick: minutes on 2 cores; full: hours (default smoke)")
    p.add_argument("--out", help="results folder (re-run the same command to continue it); "
                                 "default runs/studies/NAME-SCALE")
    p.add_argument("--workers", type=positive_int, help="parallel runs (default: the number of cores)")
    p.set_defaults(func=cmd_study)


def cmd_study(args) -> int:
    if args.name == "list":
        studies = available()
        width = max(len(n) for n in studies)
        for name, text in studies.items():
            print(f"{name.ljust(width)}  {text}")
        return 0
    out = args.out or os.path.join("runs", "studies", f"{args.name}-{args.scale}")
    check_output_dir(out, "--out")
    try:
        module = load_study(args.name)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    workers = args.workers or os.cpu_count() or 1
    print(f"study {args.name}: scale {args.scale}, {workers} workers -> {out}")
    try:
        report = module.run(args.scale, out, workers)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    print(f"report: {report}")
    return 0
