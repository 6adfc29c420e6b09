"""Record each lesson's figures: ``lessons/NN-name/quick-figures.txt`` (and with ``--full``, ``full-figures.txt``).

    python benchmarks/lesson_figures.py [--lessons 1,2,3,4,5,6,7,8] [--full]

Runs ``python main.py lesson N --headless --quick`` (``--full``: without
``--quick``, the budget the READMEs quote) for each lesson and keeps the lines
that carry figures (:func:`coil_lab.lessons.figures.figure_lines`).
``tests/test_lessons.py`` reruns the quick budget and compares, and checks
that every number a README marks as measured is among the full figures; so
after a deliberate change to training, the environment or the guides, rerun
both and read the lesson's README against the new figures. Prints each
lesson's wall time.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OMP_NUM_THREADS", "1")

from coil_lab.cli import main  # noqa: E402
from coil_lab.lessons import get_lesson  # noqa: E402
from coil_lab.lessons.figures import FILE, FULL_FILE, figure_lines  # noqa: E402


def run(n: int, full: bool = False) -> tuple[list[str], float]:
    budget = [] if full else ["--quick"]
    with tempfile.TemporaryDirectory(prefix=f"lesson{n}-") as out:
        buf = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(buf):
            code = main(["lesson", str(n), "--headless", *budget, "--out", out])
        if code:
            raise SystemExit(f"lesson {n} --headless {' '.join(budget)} failed with exit code {code}")
        return figure_lines(buf.getvalue(), out), time.perf_counter() - t0


def main_(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lessons", default="1,2,3,4,5,6,7,8", help="comma list (default: every lesson)")
    ap.add_argument("--full", action="store_true",
                    help="the full budget (lesson N --headless, minutes each): full-figures.txt, what READMEs quote")
    args = ap.parse_args(argv)
    for n in (int(v) for v in args.lessons.split(",")):
        lines, seconds = run(n, args.full)
        path = get_lesson(n).folder / (FULL_FILE if args.full else FILE)
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        print(f"lesson {n}: {len(lines)} lines of figures -> {path} ({seconds:.0f} s)", flush=True)
    try:
        print(f"load average {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    except OSError:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main_())
