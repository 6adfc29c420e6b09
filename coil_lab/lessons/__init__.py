"""Classroom lessons: the catalogue, each lesson's headless steps and the checks of its exercise.

The lesson texts, exercises and teacher notes live in the repository's
``lessons/NN-name/`` folders; this package is what ``python main.py lesson``
runs. Nothing here opens a window: ``lesson N`` with a display hands the
lesson's app command to the ordinary CLI.

* :mod:`coil_lab.lessons.catalog` — the eight lessons (title, app command, headless steps, check);
* :mod:`coil_lab.lessons.student` — checking a student's exercise file and reporting in plain words;
* :mod:`coil_lab.lessons.sandbox` — the student's file in a child process with a time and a memory limit;
* :mod:`coil_lab.lessons.checks` — ``lesson check N``;
* :mod:`coil_lab.lessons.steps` — ``lesson N --headless``.
"""

from coil_lab.lessons.catalog import LESSONS, Lesson, get_lesson, lessons_dir

__all__ = ["LESSONS", "Lesson", "get_lesson", "lessons_dir"]
