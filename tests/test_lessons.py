"""The classroom lessons: every lesson runs headless, every check tells right from wrong, every command exists.

For each of the 8 lessons: ``lesson N --headless --quick`` runs to the end; ``lesson check N`` passes on
the reference solution (``lessons/NN-name/solution/exercise.py``) and fails, saying what is wrong, on the
untouched exercise; every ``python main.py ...`` line in a lesson's README (and the overview) parses with
the real command line, its subcommand's ``--help`` runs, and the tracks and model files it names exist.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from coil_lab.cli import build_parser, main
from coil_lab.lessons import LESSONS, get_lesson, lessons_dir

ROOT = Path(__file__).resolve().parents[1]
NUMBERS = [lesson.number for lesson in LESSONS]


def test_there_are_eight_lessons_each_with_its_files():
    assert NUMBERS == list(range(1, 9))
    for lesson in LESSONS:
        folder = lessons_dir() / lesson.slug
        for name in ("README.md", "TEACHER.md", lesson.exercise, f"solution/{lesson.exercise}"):
            assert (folder / name).is_file(), f"{lesson.slug}/{name} is missing"
        text = lesson.exercise_path.read_text()
        assert "EXERCISE: write your code below this line" in text, f"{lesson.slug}: no marked exercise"
        readme = (folder / "README.md").read_text()
        for heading in ("Goals", "The idea", "Steps", "What you should see", "Questions", "Exercise"):
            assert heading.lower() in readme.lower(), f"{lesson.slug}/README.md has no '{heading}' section"
        assert re.search(r"!\[[^\]]*\]\(([^)]+)\)", readme), f"{lesson.slug}/README.md has no figure"
        for target in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", readme):
            assert (folder / target).resolve().is_file(), f"{lesson.slug}/README.md: figure {target} is missing"
        assert re.search(r"measured", readme, re.I), f"{lesson.slug}/README.md does not give its measured time"
    assert (lessons_dir() / "README.md").is_file()


def test_lesson_lists_the_lessons(capsys):
    assert main(["lesson"]) == 0
    out = capsys.readouterr().out
    for lesson in LESSONS:
        assert lesson.title in out and lesson.slug in out


@pytest.mark.parametrize("n", NUMBERS)
def test_check_fails_on_the_untouched_exercise_with_a_message(n, capsys):
    assert main(["lesson", "check", str(n)]) == 1
    out = capsys.readouterr().out
    assert "NOT YET" in out and "NOT PASSED" in out
    problem = out.split("NOT YET", 1)[1].split("\n", 1)[0].strip()
    assert len(problem) > 40, f"lesson {n}: the message says too little: {problem!r}"
    assert "Traceback" not in out


@pytest.mark.parametrize("n", NUMBERS)
def test_check_passes_on_the_reference_solution(n, capsys):
    lesson = get_lesson(n)
    assert main(["lesson", "check", str(n), "--file", str(lesson.solution_path)]) == 0, capsys.readouterr().out
    assert "PASSED: your solution works" in capsys.readouterr().out


def test_check_reports_a_broken_file_in_plain_words(tmp_path, capsys):
    bad = tmp_path / "exercise.py"
    bad.write_text("def steer(observation)\n    return 0.0\n")
    assert main(["lesson", "check", "3", "--file", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "Python cannot read your file" in out and "line 1" in out
    bad.write_text("def steer(observation):\n    return observation[99]\n")
    assert main(["lesson", "check", "3", "--file", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "IndexError" in out and "line 2" in out


def test_a_wrong_answer_is_explained():
    """Typical mistakes get a specific hint (not only 'wrong')."""
    from coil_lab.lessons.checks import CHECKS
    from coil_lab.lessons.student import run_check

    sol = get_lesson(5).solution_path.read_text()
    wrong = sol.replace("penalty = -abs(theta - theta_bar)", "penalty = -(theta - theta_bar)")
    path = ROOT / "runs" / "test_lessons_wrong_5.py"
    path.parent.mkdir(exist_ok=True)
    try:
        path.write_text(wrong)
        report = run_check(5, path, CHECKS[5])
    finally:
        path.unlink(missing_ok=True)
    assert not report.passed and "abs" in report.problem


@pytest.mark.slow
@pytest.mark.parametrize("n", NUMBERS)
def test_headless_steps_run_to_the_end(n, tmp_path, capsys):
    """Each lesson's quick budget runs to the end and prints the figures recorded for it
    (lessons/NN-name/quick-figures.txt, by benchmarks/lesson_figures.py): a change in training, the
    environment or a guide fails here instead of leaving a lesson whose numbers no longer hold."""
    from coil_lab.lessons.figures import FILE, figure_lines, recorded

    assert main(["lesson", str(n), "--headless", "--quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "headless steps finished" in out
    want = recorded(get_lesson(n))
    if want is not None:
        got = figure_lines(out, tmp_path)
        assert got == want, (f"lesson {n}'s quick-budget figures differ from {get_lesson(n).slug}/{FILE}: "
                             "if the change is deliberate, run python benchmarks/lesson_figures.py "
                             f"--lessons {n} and again with --full (the budget its README quotes), then read "
                             "the README's measured blocks against the new full-figures.txt")


@pytest.mark.parametrize("n", NUMBERS)
def test_every_number_a_readme_marks_as_measured_is_among_its_full_budget_figures(n):
    """What a lesson's README quotes from `lesson N --headless` (between <!-- measured: lesson N --headless -->
    and <!-- /measured -->) is what that run prints: full-figures.txt, recorded by
    python benchmarks/lesson_figures.py --full from the code as it is (the quick test above notices when
    training changes, and asks for both to be recorded again)."""
    from coil_lab.lessons.figures import FULL_FILE, measured_blocks, recorded, unrecorded_numbers

    lesson = get_lesson(n)
    readme = (lesson.folder / "README.md").read_text(encoding="utf-8")
    for block in re.findall(r"<!-- measured: lesson (\d+) --headless -->", readme):
        assert int(block) == n, f"{lesson.slug}/README.md marks a block as measured by lesson {block}"
    assert readme.count("<!-- measured:") == readme.count("<!-- /measured -->") == len(measured_blocks(readme))
    if n in (5, 6):  # the learning curves the issue found drifting: they must be marked
        assert measured_blocks(readme), f"{lesson.slug}/README.md marks no block as measured"
    if not measured_blocks(readme):
        return
    full = recorded(lesson, FULL_FILE)
    assert full is not None, f"{lesson.slug}/{FULL_FILE} is missing: python benchmarks/lesson_figures.py --full"
    missing = unrecorded_numbers(readme, full)
    assert not missing, (f"{lesson.slug}/README.md quotes {', '.join(missing)} as measured, which "
                         f"{lesson.slug}/{FULL_FILE} does not print")


def test_a_quoted_number_the_run_does_not_print_is_named():
    from coil_lab.lessons.figures import unrecorded_numbers

    figures = ["   16,384     -82.5       214    0", "   98,304      80.5      2069    0",
               "<out>/ppo.zip    finished                69.3 m    34.4 s     202.8"]
    readme = ("Intro 1,000 steps (not marked).\n<!-- measured: lesson 5 --headless -->\n| 16,384 | \u221282.5 | 214 | 0 |\n"
              "| 98,304 | +80.5 | 2,069 | 0 |\nit laps in 34.4 s<!-- /measured -->")
    assert unrecorded_numbers(readme, figures) == []
    assert unrecorded_numbers(readme.replace("34.4 s", "34.6 s"), figures) == ["34.6"]
    assert unrecorded_numbers(readme.replace("\u221282.5", "\u221282.4"), figures) == ["-82.4"]


def test_figure_lines_keep_the_numbers_and_drop_paths_and_wall_clock():
    from coil_lab.lessons.figures import figure_lines

    out = ("$ python main.py train --steps 2048 -o /tmp/x/ppo\n"
           "trained 2048 steps in 0.3 min; best average episode reward -83.4 at step 2048; model /tmp/x/ppo.zip\n"
           "no numbers here\n"
           "    2,048     -83.4       199    0\n"
           "Lesson 5's headless steps finished in 93 s. Next: ...\n")
    assert figure_lines(out, "/tmp/x") == [
        "trained 2048 steps; best average episode reward -83.4 at step 2048; model <out>/ppo.zip",
        "    2,048     -83.4       199    0"]


def test_lesson_refuses_a_bad_number(capsys):
    assert main(["lesson", "9"]) == 2
    assert main(["lesson", "check", "x"]) == 2
    assert "lesson" in capsys.readouterr().err


def readme_commands() -> list[tuple[str, str]]:
    """(file, command) for every `python main.py ...` line in a sh block of the lessons' READMEs."""
    found = []
    for path in sorted(lessons_dir().glob("**/README.md")):
        for block in re.findall(r"```sh\n(.*?)```", path.read_text(), re.S):
            for line in block.splitlines():
                line = line.split("  #")[0].strip()
                if line.startswith("python main.py"):
                    found.append((str(path.relative_to(ROOT)), line))
    return found


COMMANDS = readme_commands()


def test_the_readmes_have_commands():
    assert len(COMMANDS) >= 30
    for lesson in LESSONS:
        assert any(lesson.slug in f for f, _ in COMMANDS), f"{lesson.slug}/README.md has no command"


@pytest.mark.parametrize("file,command", COMMANDS, ids=[f"{Path(f).parent.name}:{c[15:60]}" for f, c in COMMANDS])
def test_every_readme_command_exists(file, command, capsys):
    from coil_lab.tracks import load_track

    argv = shlex.split(command)[2:]
    args = build_parser().parse_args(argv)  # SystemExit (a failure) on an unknown command or option
    assert args.command, f"{file}: `{command}` names no subcommand"
    with pytest.raises(SystemExit) as exc:
        main([args.command, "--help"])
    assert exc.value.code == 0
    for option in ("track", "policy"):
        value = getattr(args, option, None)
        if option == "track" and value and not value.startswith(("runs/", "my")):
            load_track(value)
        path = (value or "").removeprefix("bc:")
        if option == "policy" and path.endswith((".zip", ".skops")) and not path.startswith("runs/"):
            assert (ROOT / path).is_file(), f"{file}: {value} does not exist"
    capsys.readouterr()


@pytest.mark.parametrize("n", NUMBERS)
def test_lesson_opens_the_app_with_a_real_command_line(n, monkeypatch, capsys):
    """`lesson N` with a display opens the app as the lesson's app command (which the real parser accepts) would,
    with the lesson menu open on lesson N."""
    import coil_lab.app.main

    lesson = get_lesson(n)
    if not lesson.app:
        pytest.skip(f"lesson {n} has no app setting (terminal only)")
    args = build_parser().parse_args(list(lesson.app_command()))
    assert args.command in ("watch", "drive", "compare")
    called = []
    monkeypatch.setattr(coil_lab.app.main, "run_app", lambda options, frames=None: called.append(options) or 0)
    from coil_lab.cli.lesson import cmd_lesson

    assert cmd_lesson(build_parser().parse_args(["lesson", str(n), "--app"])) == 0
    (options,) = called
    assert options.lesson == n and options.mode == args.command
    assert "Opening the app" in capsys.readouterr().out


def _check_variant(n, old, new):
    from coil_lab.lessons.checks import CHECKS
    from coil_lab.lessons.student import run_check

    sol = get_lesson(n).solution_path.read_text()
    assert old in sol, old
    path = ROOT / "runs" / f"test_lessons_variant_{n}_{abs(hash(new)) % 10**8}.py"
    path.parent.mkdir(exist_ok=True)
    try:
        path.write_text(sol.replace(old, new))
        return run_check(n, path, CHECKS[n])
    finally:
        path.unlink(missing_ok=True)


@pytest.mark.parametrize("old, new, words", [
    ("np.arctan2(points[:, 1], points[:, 0])", "np.arctan(points[:, 1] / points[:, 0])", "arctan2"),
    ("np.arctan2(points[:, 1], points[:, 0])", "np.arctan2(-points[:, 1], points[:, 0])", "wrong sign"),
    ("np.column_stack([r_n, theta_n]).ravel()", "np.concatenate([r_n, theta_n])", "wrong order"),
    ("np.degrees(np.arctan2(points[:, 1], points[:, 0]))", "np.arctan2(points[:, 1], points[:, 0])", "radians"),
    ("return np.clip(np.column_stack([r_n, theta_n]).ravel(), -1.0, 1.0)",
     "return np.column_stack([r_n, theta_n]).ravel()", "clip"),
])
def test_lesson_2_names_each_typical_mistake(old, new, words):
    report = _check_variant(2, old, new)
    assert not report.passed and words in report.problem, report.problem


@pytest.mark.slow
def test_lesson_4_fails_a_clone_that_sees_one_side_only_and_says_so():
    report = _check_variant(4, "return np.concatenate([theta, middle])", "return theta[:5]")
    assert not report.passed and "ignore the right side" in report.problem, report.problem
    assert "summit" in report.problem and "it lapped lagoon" in report.problem


def test_lesson_7_counts_a_gap_of_exactly_the_tolerance():
    report = _check_variant(7, "<= tolerance", "< tolerance")
    assert not report.passed and "use <=" in report.problem, report.problem


@pytest.mark.slow
@pytest.mark.parametrize("new", ["return float(np.clip(30.0 * angle, -80.0, 80.0))",
                                 "return 80.0 if angle > 0 else -80.0"])
def test_lesson_3_fails_a_rule_that_laps_but_zig_zags(new):
    report = _check_variant(3, "return float(np.clip(2.5 * angle, -80.0, 80.0))", new)
    assert not report.passed and "jumps" in report.problem and "smoothness" in report.problem, report.problem


ROOT = Path(__file__).resolve().parent.parent
QUOTING = sorted([*ROOT.glob("lessons/*/*.md"), ROOT / "README.md", *ROOT.glob("docs/*.md")])


@pytest.mark.parametrize("page", [p.relative_to(ROOT).as_posix() for p in QUOTING])
def test_every_number_a_page_quotes_from_a_committed_report_is_in_that_report(page):
    """A block marked <!-- reported: docs/results/.../report.md --> ... <!-- /reported --> quotes that report
    (which tests/test_studies.py rebuilds from its runs' results): each of its numbers is in the report."""
    from coil_lab.lessons.figures import reported_blocks, unreported_numbers

    text = (ROOT / page).read_text(encoding="utf-8")
    assert text.count("<!-- reported:") == text.count("<!-- /reported -->") == len(reported_blocks(text)), \
        f"{page}: a <!-- reported: ... --> block is not closed, or names no docs/results/.../report.md"
    for report, block in reported_blocks(text):
        assert (ROOT / report).is_file(), f"{page} quotes {report}, which does not exist"
        missing = unreported_numbers(block, (ROOT / report).read_text(encoding="utf-8"))
        assert not missing, f"{page} quotes {', '.join(missing)} from {report}, which does not hold them"


def test_a_number_a_report_does_not_hold_is_named():
    from coil_lab.lessons.figures import reported_blocks, unreported_numbers

    text = "x <!-- reported: docs/results/studies/a/report.md -->reward 697.3 in 3 seeds<!-- /reported --> 5"
    (report, block), = reported_blocks(text)
    assert report == "docs/results/studies/a/report.md"
    assert unreported_numbers(block, "| 697.3 | 3 seeds |") == []
    assert unreported_numbers(block, "| 697.4 | 3 seeds |") == ["697.3"]
