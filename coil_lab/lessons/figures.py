"""The figures a lesson's headless steps print, as text that can be compared run to run.

``lesson N --headless --quick`` is deterministic on a given machine (seeded
tracks, guides and training), so its figures are recorded in
``lessons/NN-name/quick-figures.txt`` (``python benchmarks/lesson_figures.py``)
and ``tests/test_lessons.py`` reruns each lesson's quick budget and compares:
a change in training, the environment or a guide shows up there as a failing
test rather than as a lesson whose numbers no longer hold. :func:`figure_lines`
keeps the lines that carry numbers and removes what may differ between runs
(the output folder, wall-clock times).

A lesson's README quotes its full budget (``lesson N --headless``): those
runs take minutes, so their figures are recorded too, in
``lessons/NN-name/full-figures.txt`` (``python benchmarks/lesson_figures.py
--full``), and every number the README marks as measured — between
``<!-- measured: lesson N --headless -->`` and ``<!-- /measured -->`` — must
be one of them (:func:`unrecorded_numbers`; a test checks it). A change in
training fails the quick test; the message asks for both to be recorded
again and the README to be read against them.
"""

from __future__ import annotations

import re
from pathlib import Path

FILE = "quick-figures.txt"
FULL_FILE = "full-figures.txt"
MEASURED = re.compile(r"<!-- measured: lesson \d+ --headless -->(.*?)<!-- /measured -->", re.S)
# A number as a lesson prints or quotes it: thousands separators, a sign (ASCII or typographic minus).
_NUMBER = re.compile(r"(?<![\w.])[+\-\u2212]?\d[\d,]*(?:\.\d+)?(?:e[+\-]?\d+)?")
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


def recorded(lesson, name: str = FILE) -> list[str] | None:
    """The figures recorded for ``lesson`` (a :class:`~coil_lab.lessons.catalog.Lesson`) in ``name`` (the quick
    budget's, or :data:`FULL_FILE`), or None."""
    path = lesson.folder / name
    try:
        return path.read_text(encoding="utf-8").splitlines()
    except OSError:
        return None


def numbers(text: str) -> list[str]:
    """The numbers in ``text``, normalised: no thousands separators, no plus sign, an ASCII minus."""
    return [m.group(0).replace(",", "").replace("\u2212", "-").lstrip("+") for m in _NUMBER.finditer(text)]


def measured_blocks(readme: str) -> list[str]:
    """The parts of a lesson README marked as measured by its headless run."""
    return [m.group(1) for m in MEASURED.finditer(readme)]


# A block that quotes a committed report (a study's or the reproduction's), marked with that report's path.
REPORTED = re.compile(r"<!-- reported: (docs/results/\S+?/report\.md) -->(.*?)<!-- /reported -->", re.S)


def reported_blocks(text: str) -> list[tuple[str, str]]:
    """(report path from the project root, the block) for each part of ``text`` marked as quoting a report."""
    return [(m.group(1), m.group(2)) for m in REPORTED.finditer(text)]


def unreported_numbers(block: str, report: str) -> list[str]:
    """The numbers of ``block`` that ``report``'s text does not hold (none: the block agrees with it)."""
    have = set(numbers(report))
    return [v for v in numbers(block) if v not in have]


def unrecorded_numbers(readme: str, figures: list[str]) -> list[str]:
    """The numbers of ``readme``'s measured blocks that the recorded ``figures`` do not hold (none: it agrees)."""
    have = set(numbers("\n".join(figures)))
    return [v for block in measured_blocks(readme) for v in numbers(block) if v not in have]
