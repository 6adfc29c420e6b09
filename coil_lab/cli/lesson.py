"""``python main.py lesson``: the classroom lessons.

    python main.py lesson                 # list the eight lessons
    python main.py lesson 3               # open the app in lesson 3's setting (no display: its headless steps)
    python main.py lesson 3 --headless    # the lesson's headless steps, printed (and figures in runs/lessons/03)
    python main.py lesson check 3         # is my exercise right? (lessons/03-the-guide/exercise.py)

``lesson check N`` runs the student's file in a child process with a time and a memory limit and makes the
verdict itself (coil_lab.lessons.sandbox). Its last line is ``lesson N: passed``, ``lesson N: not yet`` or
``lesson N: error``, and its exit code 0, 1 or 2 (TEACHER.md: auto-grading).
"""

from __future__ import annotations

import os
import shlex
import sys
import time
from pathlib import Path

from coil_lab.cli.app import options_from_args
from coil_lab.cli.entry import build_parser
from coil_lab.errors import UserError


def register(sub) -> None:
    p = sub.add_parser("lesson", help="the classroom lessons: list them, run one, check your exercise",
                       description="Without arguments: list the lessons. `lesson N`: open the app in lesson N's "
                                   "setting (its headless steps when there is no display). `lesson check N`: "
                                   "check your exercise for lesson N.")
    p.add_argument("what", nargs="*", metavar="N | check N",
                   help="a lesson number, or `check` and a lesson number")
    p.add_argument("--headless", action="store_true", help="run the lesson's headless steps, even with a display")
    p.add_argument("--app", action="store_true", help="open the app even without a detected display")
    p.add_argument("--quick", action="store_true", help="the tests' budget: a few seconds, tiny training runs")
    p.add_argument("--steps", type=int, help="training steps per run (lessons 5 and 6)")
    p.add_argument("--out", help="folder for the lesson's figures and runs (default runs/lessons/NN)")
    p.add_argument("--file", help="with `check`: the exercise file to check (default the lesson's exercise.py)")
    p.add_argument("--time-limit", type=float, default=20.0, metavar="S",
                   help="with `check`: seconds the student's code may take for its import or one call (default 20; "
                        "10 times that in all)")
    p.add_argument("--memory-mb", type=int, default=2048, metavar="MB",
                   help="with `check`: the memory the student's code may use (default 2048 MB)")
    p.set_defaults(func=cmd_lesson)


def _number(text: str) -> int:
    from coil_lab.lessons import LESSONS  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    try:
        n = int(text)
    except ValueError:
        raise UserError(f"{text!r} is not a lesson number: use 1 to {len(LESSONS)} (python main.py lesson)") from None
    if not 1 <= n <= len(LESSONS):
        raise UserError(f"there is no lesson {n}: the lessons are 1 to {len(LESSONS)} (python main.py lesson)")
    return n


def list_lessons() -> int:
    from coil_lab.lessons import LESSONS  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    print("COIL Lab lessons (lessons/README.md is the teacher's overview):\n")
    for lesson in LESSONS:
        print(f"  {lesson.number}. {lesson.title:<36} {lesson.minutes:>7}  lessons/{lesson.slug}/")
        print(f"     {lesson.summary}")
    print("\npython main.py lesson N          open lesson N (the app, or its headless steps without a display)")
    print("python main.py lesson N --headless   run its steps in the terminal")
    print("python main.py lesson check N    check your exercise (lessons/NN-name/exercise.py)")
    return 0


def has_display() -> bool:
    if sys.platform in ("win32", "darwin"):
        return True
    if os.environ.get("SDL_VIDEODRIVER") in ("dummy", "offscreen"):
        return False
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run_lesson(n: int, args) -> int:
    from coil_lab.lessons import get_lesson  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.lessons.steps import STEPS  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    lesson = get_lesson(n)
    print(f"Lesson {n}: {lesson.title} — {lesson.summary}")
    print(f"Read lessons/{lesson.slug}/README.md; your exercise is lessons/{lesson.slug}/{lesson.exercise}.\n")
    if lesson.app and not args.headless and (args.app or has_display()):
        argv = lesson.app_command()
        print("Opening the app: $ python main.py " + " ".join(argv) + f"  (with lesson {n}'s menu: F3)")
        return open_in_app(argv, n)
    if lesson.app and not args.headless:
        print("(No display found, so here are the lesson's headless steps; on a desktop this opens "
              f"`python main.py {' '.join(lesson.app)}`.)\n")
    out = Path(args.out) if args.out else Path("runs") / "lessons" / f"{n:02d}"
    t0 = time.monotonic()
    kwargs = {"steps": args.steps} if args.steps and n in (5, 6) else {}
    STEPS[n](out, args.quick, **kwargs)
    print(f"\nLesson {n}'s headless steps finished in {time.monotonic() - t0:.0f} s. "
          f"Next: edit lessons/{lesson.slug}/{lesson.exercise}, then python main.py lesson check {n}")
    return 0


def open_in_app(argv: list[str], n: int) -> int:
    """The app as ``python main.py ARGV`` opens it, with the lesson menu open on lesson ``n``."""
    from coil_lab.app.main import run_app  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    args = build_parser().parse_args(argv)
    options = options_from_args(args)
    options.lesson = n
    return run_app(options, getattr(args, "frames", None))


def check_lesson(n: int, file: str | None, time_limit: float = 20.0, memory_mb: int = 2048) -> int:
    """Check the exercise; 0 passed, 1 not yet, 2 the check could not run (the report's last line says which)."""
    from coil_lab.lessons import get_lesson  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.lessons.checks import CHECKS  # noqa: PLC0415 - start-up: -h builds every subcommand's parser
    from coil_lab.lessons.student import run_check  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    if not time_limit > 0 or not time_limit < 3600:
        raise UserError(f"--time-limit {time_limit:g}: give a number of seconds between 0 and 3600")
    if memory_mb < 256:
        raise UserError(f"--memory-mb {memory_mb}: give at least 256 (MB); numpy alone needs about 150")
    lesson = get_lesson(n)
    path = Path(file) if file else lesson.exercise_path
    command = f"python main.py lesson check {n}" + (f" --file {shlex.quote(file)}" if file else "")
    print(f"Checking lesson {n}'s exercise ({path}) ...", flush=True)
    report = run_check(n, path, CHECKS[n], time_limit=time_limit, memory_mb=memory_mb, command=command)
    print(report.text(), flush=True)
    return report.exit_code


def cmd_lesson(args) -> int:
    what = list(args.what)
    if not what:
        return list_lessons()
    if what[0] == "check":
        if len(what) != 2:
            raise UserError("usage: python main.py lesson check N (N = the lesson number, 1 to 8)")
        return check_lesson(_number(what[1]), args.file, args.time_limit, args.memory_mb)
    if len(what) != 1:
        raise UserError("usage: python main.py lesson [N | check N]")
    if args.file:
        raise UserError("--file goes with `lesson check N`")
    return run_lesson(_number(what[0]), args)
