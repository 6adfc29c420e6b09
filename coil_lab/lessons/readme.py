"""A lesson's README as data: its goals and its numbered steps with the commands each step runs (no display).

The app's lesson menu (:mod:`coil_lab.app.lesson_menu`) shows these, so the
window and the README never disagree: the README is the one text.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

_STEP = re.compile(r"^(\d+)\.\s+(.*)")


@dataclass
class Step:
    text: str  # the step's first paragraph
    commands: list = field(default_factory=list)  # argv lists after ``python main.py``


@dataclass
class LessonText:
    goals: list
    steps: list


def _section(lines: list[str], title: str) -> list[str]:
    out, inside = [], False
    for line in lines:
        if line.startswith("## "):
            inside = line[3:].strip().lower() == title
            continue
        if inside:
            out.append(line)
    return out


def _plain(text: str) -> str:
    return re.sub(r"\*\*|`", "", text).strip()


def lesson_text(lesson) -> LessonText:
    """The goals and steps of ``lesson`` (a :class:`~coil_lab.lessons.catalog.Lesson`) from its README."""
    try:
        lines = (lesson.folder / "README.md").read_text(encoding="utf-8").splitlines()
    except OSError:
        return LessonText([], [])
    goals = [_plain(line[2:]) for line in _section(lines, "goals") if line.startswith("- ")]
    steps: list[Step] = []
    para_open = False
    for line in _section(lines, "steps"):
        m = _STEP.match(line)
        if m:
            steps.append(Step(_plain(m.group(2))))
            para_open = True
            continue
        stripped = line.strip()
        if not steps:
            continue
        if stripped.startswith("python main.py"):
            steps[-1].commands.append(stripped.split()[2:])
            para_open = False
        elif stripped.startswith("```") or not stripped:
            para_open = False
        elif para_open:
            steps[-1].text += " " + _plain(stripped)
    return LessonText(goals, steps)
