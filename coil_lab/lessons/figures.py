"""The figures a lesson's headless steps print, as text that can be compared run to run.

``lesson N --headless --quick`` is deterministic on a given machine (seeded
tracks, guides and training), so its figures are recorded in
``lessons/NN-name/quick-figures.txt`` (``python benchmarks/lesson_figures.py``)
and ``tests/test_lessons.py`` reruns each lesson's quick budget and compares:
a change in training, the environment or a guide shows up there as a failing
test rather than as a lesson whose numbers no longer hold. :func:`figure_lines`
keeps the lines that carry numbers and removes what may differ between runs
(the output folder, wall-clock times).
"""

from __future__ import annotations

import re
from pathlib import Path

FILE = "quick-figures.txt"
_WALL = [re.compile(p) for p in (r" in \d+(\.\d+)? (min|s)\b", r"\(\d+(\.\d+)? s of wall[^)]*\)")]
_SKIP = ("$ python main.py", "Figure:", "headless steps finished", "Read lessons/", "Opening the app", "wrote ")


def figure_lines(output: str, out_dir: str | Path | None = None) -> list[str]:
    """The lines of a headless run's ``output`` that carry figures, with ``out_dir`` shown as ``<out>`` and
    wall-clock times removed."""
    lines = []
    for line in output.splitlines():
        if out_dir is not None:
            line = line.replace(str(out_dir), "<out>")
        if not re.search(r"\d", line) or any(s in line for s in _SKIP):
            continue
        for pattern in _WALL:
            line = pattern.sub("", line)
        lines.append(line.rstrip())
    return lines


def recorded(lesson) -> list[str] | None:
    """The figures recorded for ``lesson`` (a :class:`~coil_lab.lessons.catalog.Lesson`), or None."""
    path = lesson.folder / FILE
    try:
        return path.read_text(encoding="utf-8").splitlines()
    except OSError:
        return None
