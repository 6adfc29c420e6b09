"""Loading a student's exercise file and telling them, in plain words, how it went."""

from __future__ import annotations

import importlib.util
import sys
import traceback
from dataclasses import dataclass, field
from pathlib import Path


class NotYet(Exception):
    """The exercise does not work yet; the message says what is wrong and what to try."""


@dataclass
class CheckReport:
    lesson: int
    file: Path
    passed: bool = False
    lines: list[str] = field(default_factory=list)  # what was checked, one line each (passed parts)
    problem: str = ""  # the first thing that is wrong, in plain words

    def text(self) -> str:
        head = f"Lesson {self.lesson} exercise ({self.file}):"
        body = [f"  ok   {line}" for line in self.lines]
        if self.passed:
            return "\n".join([head, *body, "PASSED: your solution works. Well done!"])
        return "\n".join([head, *body, f"  NOT YET  {self.problem}", "NOT PASSED yet: fix the point above and "
                          f"run `python main.py lesson check {self.lesson}` again."])


def load_exercise(path: Path):
    """Import the student's file as a fresh module; a syntax error or an exception at import is a NotYet."""
    path = Path(path)
    if not path.is_file():
        raise NotYet(f"the file {path} does not exist (did you move or rename it?)")
    name = f"coil_lab_lesson_exercise_{abs(hash(str(path.resolve())))}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except SyntaxError as exc:
        raise NotYet(f"Python cannot read your file: {exc.msg} on line {exc.lineno}. "
                     "Look at that line (and the one before it) for a missing bracket, colon or quote.") from None
    except Exception as exc:  # noqa: BLE001 - a student's file may raise anything
        raise NotYet(f"your file raised an error as it was loaded: {where(exc)}") from None
    finally:
        sys.modules.pop(name, None)
    return module


def function_of(module, name: str):
    fn = getattr(module, name, None)
    if not callable(fn):
        raise NotYet(f"your file has no function (or class) called {name!r}; keep the name the exercise gave it")
    return fn


def where(exc: BaseException) -> str:
    """`ValueError: ... (line 12 of exercise.py)`: the exception and the student's line that raised it."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if "exercise" in Path(f.filename).name
              or "/solution/" in f.filename]
    text = f"{type(exc).__name__}: {exc}"
    if isinstance(exc, NotImplementedError):
        text = "it still raises NotImplementedError: replace that line with your code"
    if frames:
        f = frames[-1]
        text += f" (line {f.lineno} of {Path(f.filename).name}: `{(f.line or '').strip()}`)"
    return text


def call(fn, *args, what: str = "", **kwargs):
    """Call the student's function; an exception becomes a NotYet naming the call and the line."""
    try:
        return fn(*args, **kwargs)
    except NotYet:
        raise
    except Exception as exc:  # noqa: BLE001
        label = what or getattr(fn, "__name__", "your function")
        raise NotYet(f"{label} failed: {where(exc)}") from None


def as_float(value, what: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise NotYet(f"{what} returned {value!r}; it should return a number") from None
    if out != out or out in (float("inf"), float("-inf")):
        raise NotYet(f"{what} returned {out}; it should return a finite number")
    return out


def run_check(lesson: int, file: Path, check) -> CheckReport:
    """Run ``check(module, report)``: it appends passed parts to ``report.lines`` and raises NotYet on the first problem."""
    report = CheckReport(lesson, Path(file))
    try:
        module = load_exercise(file)
        check(module, report)
    except NotYet as exc:
        report.problem = str(exc)
        return report
    report.passed = True
    return report
