"""Checking a student's exercise file and telling them, in plain words, how it went.

The student's file runs in a child process (:mod:`coil_lab.lessons.sandbox`); the check itself, and its
verdict, stay here. :func:`run_check` reads the file (a missing file, a folder, UTF-16 or a NUL byte are
named as such), starts the child, runs the lesson's check against it and returns a :class:`CheckReport`
whose last line a program can read: ``lesson N: passed``, ``lesson N: not yet`` or ``lesson N: error``.
"""

from __future__ import annotations

import importlib.util
import math
import numbers
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from coil_lab.lessons.sandbox import BigInt, Opaque, SandboxError, Student, StudentFault

PASSED, NOT_YET, ERROR = "passed", "not yet", "error"
EXIT_CODES = {PASSED: 0, NOT_YET: 1, ERROR: 2}


class NotYet(Exception):
    """The exercise does not work yet; the message says what is wrong and what to try."""


class CheckError(Exception):
    """The check could not be run (no such file, a folder): neither a pass nor a fail."""


@dataclass
class CheckReport:
    lesson: int
    file: Path
    status: str = NOT_YET
    lines: list[str] = field(default_factory=list)  # what was checked, one line each (passed parts)
    problem: str = ""  # the first thing that is wrong, in plain words
    printed: list[str] = field(default_factory=list)  # the last lines the student's code printed
    command: str = ""  # the command that runs this check again

    @property
    def passed(self) -> bool:
        return self.status == PASSED

    @property
    def exit_code(self) -> int:
        return EXIT_CODES[self.status]

    def text(self) -> str:
        head = f"Lesson {self.lesson} exercise ({self.file}):"
        body = [f"  ok   {line}" for line in self.lines]
        if self.printed:
            body.append("  your code printed (the last lines):")
            body += [f"    | {line}" for line in self.printed]
        again = self.command or f"python main.py lesson check {self.lesson}"
        if self.status == PASSED:
            tail = ["PASSED: your solution works. Well done!"]
        elif self.status == NOT_YET:
            tail = [f"  NOT YET  {self.problem}", f"NOT PASSED yet: fix the point above and run `{again}` again."]
        else:
            tail = [f"  ERROR  {self.problem}", "The check could not run: fix the point above and run "
                    f"`{again}` again."]
        return "\n".join([head, *body, *tail, f"lesson {self.lesson}: {self.status}"])


# ----------------------------------------------------------------------------------------- the file
def read_source(path: Path) -> str:
    """The file's text; a CheckError when it cannot be read at all, a NotYet when it is not UTF-8 Python."""
    path = Path(path)
    if path.is_dir():
        raise CheckError(f"{path} is a folder, not a file: name the exercise file itself (for example "
                         f"{path / 'exercise.py'})")
    if not path.exists():
        raise CheckError(f"the file {path} does not exist (did you move or rename it?)")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CheckError(f"cannot read {path}: {exc.strerror or exc}") from None
    if data.startswith((b"\xff\xfe", b"\xfe\xff")) or (len(data) > 1 and data.count(b"\x00") > len(data) // 4):
        raise NotYet(f"your file is saved as UTF-16 (Unicode), which Python cannot read: save {path.name} as UTF-8 "
                     "(in your editor: Save As / Save with Encoding → UTF-8)")
    if b"\x00" in data:
        before = data[: data.index(b"\x00")]
        line, col = before.count(b"\n") + 1, len(before) - (before.rfind(b"\n") + 1) + 1
        raise NotYet(f"your file contains a NUL byte (an invisible character 0x00) on line {line}, column {col}, "
                     "which Python cannot read: delete that character (it often comes from copying out of a PDF "
                     "or a word processor), or retype the line")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        before = data[: exc.start]
        line = before.count(b"\n") + 1
        raise NotYet(f"your file is not UTF-8: byte 0x{data[exc.start]:02x} on line {line} cannot be read. Save "
                     f"{path.name} as UTF-8 (in your editor: Save with Encoding → UTF-8)") from None


def load_exercise(path: Path):
    """Import the student's file in this process, for a lesson's headless steps (never for a verdict)."""
    read_source(path)
    name = f"coil_lab_lesson_exercise_{abs(hash(str(Path(path).resolve())))}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except SyntaxError as exc:
        raise NotYet(f"Python cannot read your file: {exc.msg} on line {exc.lineno}") from None
    except Exception as exc:  # noqa: BLE001 - a student's file may raise anything
        raise NotYet(f"your file raised an error as it was loaded: {type(exc).__name__}: {exc}") from None
    finally:
        sys.modules.pop(name, None)
    return module


# ----------------------------------------------------------------------------------------- values
def call(fn, *args, what: str = "", **kwargs):
    """Call the student's function (a sandbox Remote); its faults are StudentFaults, reported as not yet."""
    if hasattr(fn, "call"):
        return fn.call(*args, what=what or fn.__name__, **kwargs)
    return fn(*args, **kwargs)


def is_number(value) -> bool:
    """A real number: an int or a float (Python's or numpy's), not a bool, a str or an array."""
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "iuf"
    return isinstance(value, (int, float, np.integer, np.floating)) and isinstance(value, numbers.Real)


def _kind(value) -> str:
    """What a returned value is, in words."""
    if isinstance(value, (bool, np.bool_)):
        return f"{value!r}, a truth value (True/False)"
    if isinstance(value, str):
        return f"{value!r}, a piece of text (str)"
    if isinstance(value, BigInt):
        return f"{value!r}"
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape}"
    if isinstance(value, (list, tuple)):
        return f"a {type(value).__name__} of {len(value)} item(s)"
    if isinstance(value, dict):
        return f"a dict of {len(value)} item(s)"
    if isinstance(value, Opaque):
        return f"an object of type {value.type} ({value.repr})"
    if value is None:
        return "None (did you forget `return`?)"
    return repr(value)


def as_float(value, what: str) -> float:
    """A finite real number, or a NotYet saying what came back instead (a str, True, an array, 10**400, ...)."""
    if isinstance(value, BigInt):
        raise NotYet(f"{what} returned {value!r}, too large for a float: it should return a finite number")
    if not is_number(value):
        raise NotYet(f"{what} returned {_kind(value)}; it should return a number (a float)")
    try:
        out = float(value)
    except OverflowError:
        raise NotYet(f"{what} returned a number too large for a float: it should return a finite number") from None
    if not math.isfinite(out):
        raise NotYet(f"{what} returned {out}; it should return a finite number")
    return out


def as_vector(value, what: str, size: int | None = None, shape_hint: str = "") -> np.ndarray:
    """A 1-D float array from a 1-D numeric array or a flat list of numbers; anything else a NotYet."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "iuf":
            raise NotYet(f"{what} returned an array of {value.dtype} values; it should return numbers")
        if value.ndim != 1:
            raise NotYet(f"{what} returned an array of shape {value.shape}; it should return a flat (1-D) array"
                         + (f" of {size} numbers" if size else "") + (shape_hint or " (.ravel() flattens it)"))
        arr = value.astype(float)
    elif isinstance(value, (list, tuple)):
        bad = next((v for v in value if not is_number(v)), None) if len(value) < 100_000 else value[0]
        if bad is not None or len(value) >= 100_000:
            raise NotYet(f"{what} returned a {type(value).__name__} holding {_kind(bad)}; it should return a flat "
                         "array of numbers (np.concatenate joins arrays into one)")
        arr = np.array([float(v) for v in value], dtype=float)
    else:
        raise NotYet(f"{what} returned {_kind(value)}; it should return an array of numbers")
    if size is not None and arr.shape != (size,):
        raise NotYet(f"{what} returned {arr.size} numbers; it should return {size}{shape_hint}")
    if not np.all(np.isfinite(arr)):
        raise NotYet(f"{what} returned a NaN or an infinite number")
    return arr


def as_points(value, what: str) -> np.ndarray:
    """An (n, 2) float array from an (n, 2) array (or an empty one) or a list of (x, y) pairs."""
    if isinstance(value, (list, tuple)) and all(isinstance(v, (list, tuple, np.ndarray)) for v in value):
        rows = [as_vector(v if isinstance(v, np.ndarray) else list(v), f"{what} (one centre)") for v in value]
        value = np.array(rows) if rows else np.empty((0, 2))
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "iuf":
        raise NotYet(f"{what} returned {_kind(value)}; it should return an (n, 2) array of centres (x, y)")
    if value.size == 0:
        return np.empty((0, 2))
    if value.ndim != 2 or value.shape[1] != 2:
        raise NotYet(f"{what} returned an array of shape {value.shape}; it should return one row (x, y) per cone: "
                     "shape (n, 2)")
    if not np.all(np.isfinite(value)):
        raise NotYet(f"{what} returned a NaN or an infinite number")
    return value.astype(float)


# ----------------------------------------------------------------------------------------- running
def run_check(lesson: int, file: Path, check, time_limit: float = 20.0, memory_mb: int = 2048,
              command: str = "") -> CheckReport:
    """Run ``check(student, report)`` against the student's file in a child process.

    The check appends passed parts to ``report.lines`` and raises NotYet on the first problem; only a check
    that returns passes. The student's faults (an exception, a hang, an exit) are not yet; a file that cannot
    be found, or a fault of the grader itself, is an error.
    """
    report = CheckReport(lesson, Path(file), command=command)
    student = None
    try:
        read_source(file)
        student = Student(Path(file), time_limit=time_limit, memory_mb=memory_mb)
        student.start()
        check(student, report)
    except (NotYet, StudentFault) as exc:
        report.problem = str(exc)
    except CheckError as exc:
        report.status, report.problem = ERROR, str(exc)
    except SandboxError as exc:
        report.status, report.problem = ERROR, str(exc)
    except Exception as exc:  # noqa: BLE001 - a fault of the check itself must not look like the student's
        report.status = ERROR
        report.problem = f"the check itself failed ({type(exc).__name__}: {exc}); this is a fault in COIL Lab"
    else:
        report.status = PASSED
    finally:
        if student is not None:
            student.close()
            report.printed = student.printed()
    return report
