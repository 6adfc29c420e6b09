"""Record each lesson's quick-budget figures: ``lessons/NN-name/quick-figures.txt``.

    python benchmarks/lesson_figures.py [--lessons 1,2,3,4,5,7,8]

Runs ``python main.py lesson N --headless --quick`` for each lesson and keeps
the lines that carry figures (:func:`coil_lab.lessons.figures.figure_lines`).
``tests/test_lessons.py`` reruns the same and compares, so rerun this after a
deliberate change to training, the environment or the guides (and check the
lesson's README against the new figures). Prints each lesson's wall time.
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
from coil_lab.lessons.figures import FILE, figure_lines  # noqa: E402


def run(n: int) -> tuple[list[str], float]:
    with tempfile.TemporaryDirectory(prefix=f"lesson{n}-") as out:
        buf = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(buf):
            code = main(["lesson", str(n), "--headless", "--quick", "--out", out])
        if code:
            raise SystemExit(f"lesson {n} --headless --quick failed with exit code {code}")
        return figure_lines(buf.getvalue(), out), time.perf_counter() - t0


def main_(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lessons", default="1,2,3,4,5,7,8", help="comma list (lesson 6's figures are its owner's)")
    args = ap.parse_args(argv)
    for n in (int(v) for v in args.lessons.split(",")):
        lines, seconds = run(n)
        path = get_lesson(n).folder / FILE
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        print(f"lesson {n}: {len(lines)} lines of figures -> {path} ({seconds:.0f} s)", flush=True)
    try:
        print(f"load average {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    except OSError:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main_())
