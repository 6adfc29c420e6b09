"""`lesson check` cannot be fooled or hung: a table of wrong answers and tricks (issue 28, items 8-10).

Each row is a student's file made from a lesson's reference solution or its untouched exercise. Every
one must end `not yet` (exit 1), or `error` (exit 2) where the file cannot be checked at all, with the
plain words the row names; never exit 0. A row that hangs ends within its time limit. The student's
code runs in a child process (coil_lab.lessons.sandbox), so its exit, its patches and its prints reach
neither the verdict nor the report's last line.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from coil_lab.cli import main
from coil_lab.lessons import get_lesson

LIMIT = 2.0  # --time-limit for the rows that hang: the check must end soon after
SLACK = 25.0  # Python's start, numpy's import and the kill, on a loaded 2-core machine


def source(n: int, base: str) -> str:
    lesson = get_lesson(n)
    return (lesson.solution_path if base == "solution" else lesson.exercise_path).read_text(encoding="utf-8")


def variant(n: int, base: str = "solution", old: str | None = None, new: str = "", append: str = "") -> str:
    text = source(n, base)
    if old is not None:
        assert old in text, f"lesson {n} {base}: {old!r} is not in it"
        text = text.replace(old, new)
    return text + append


def check(tmp_path: Path, n: int, text: str | bytes, *extra: str, name: str = "my_attempt.py"):
    path = tmp_path / name
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    t0 = time.monotonic()
    code = main(["lesson", "check", str(n), "--file", str(path), *extra])
    return code, time.monotonic() - t0, path


L1_SURVIVAL = "    return bonus + penalty + NEW_CONE_BONUS * new_cones\n"
L3_RETURN = "return float(np.clip(2.5 * angle, -80.0, 80.0))"
L4_RETURN = "return np.concatenate([theta, middle])"

# (id, lesson, the file's text, words the problem must hold)
WRONG_ANSWERS = [
    # item 8: wrong answers that used to pass
    ("1-reward-as-str", 1, variant(1, old=L1_SURVIVAL, new="    return str(bonus + penalty + NEW_CONE_BONUS * new_cones)\n"),
     ["a piece of text (str)", "should return a number"]),
    ("2-a-10x2-array", 2, variant(2, old="np.column_stack([r_n, theta_n]).ravel()", new="np.column_stack([r_n, theta_n])"),
     ["shape (10, 2)", "flat"]),
    ("3-laps-lagoon-and-brook-only", 3, variant(3, old="middle = (left[1] + right[1]) / 2.0",
                                                new="middle = (left[2] + right[2]) / 2.0").replace("2.5 * angle",
                                                                                                   "1.0 * angle"),
     ["did not finish a lap of fjord", "it lapped lagoon, brook"]),
    ("4-right-angles-only", 4, variant(4, old=L4_RETURN, new="return obs[11::2]"),
     ["brook", "ignore the left side"]),
    ("4-a-list-of-arrays", 4, variant(4, old=L4_RETURN, new="return [theta, middle]"),
     ["a list holding an array", "flat array"]),
    ("5-ignores-alpha", 5, variant(5, old="new_bar = alpha * theta + (1.0 - alpha) * theta_bar",
                                   new="new_bar = 0.2 * theta + 0.8 * theta_bar"),
     ["ignores its alpha argument"]),
    ("7-tolerance-hard-coded", 7, variant(7, old="<= tolerance", new="<= 2"), ["ignores its tolerance argument"]),
    ("8-gap-hard-coded", 8, variant(8, old="> gap", new="> 0.15"), ["gap 0.4", "Use the gap argument"]),
    ("8-radius-hard-coded", 8, variant(8, old="(nearest + cone_radius)", new="(nearest + 0.095)"),
     ["cone_radius 0.25", "nearer the car"]),
    # item 10: messages that misled
    ("8-pushed-the-wrong-way", 8, variant(8, old="(nearest + cone_radius)", new="(nearest - cone_radius)"),
     ["NEARER the car", "twice cone_radius", "add cone_radius"]),
    ("4-a-constant-feature", 4, variant(4, old=L4_RETURN, new="return np.array([1.0])"), ["a constant"]),
    ("4-both-sides-angles-too-few", 4, variant(4, old=L4_RETURN, new="return theta[[0, 5]]"),
     ["use both sides' angles, but"]),
    ("3-sign-error", 3, variant(3, old=L3_RETURN, new="return float(np.clip(-2.5 * angle, -80.0, 80.0))"),
     ["steers the wrong way", "check the sign"]),
    ("2-clips-r-not-theta", 2, variant(2, old="return np.clip(np.column_stack([r_n, theta_n]).ravel(), -1.0, 1.0)",
                                       new="return np.column_stack([np.clip(r_n, -1, 1), theta_n]).ravel()"),
     ["θ numbers outside [-1, 1] are not clipped", "r and θ"]),
    # item 9: values that used to be a traceback
    ("1-returns-10**400", 1, variant(1, old=L1_SURVIVAL, new="    return 10**400\n"), ["too large for a float"]),
    ("1-a-float-that-raises", 1, variant(1, old=L1_SURVIVAL, new="    return Bad()\n",
                                         append="\n\nclass Bad:\n    def __float__(self):\n        raise ValueError('no')\n"),
     ["an object of type Bad"]),
    ("1-raises-a-BaseException", 1, variant(1, old=L1_SURVIVAL, new="    raise Boom('bang')\n",
                                            append="\n\nclass Boom(BaseException):\n    pass\n"),
     ["Boom: bang", "line 28 of my_attempt.py"]),
    ("1-raises-KeyboardInterrupt", 1, variant(1, old=L1_SURVIVAL, new="    raise KeyboardInterrupt\n"),
     ["KeyboardInterrupt"]),
    ("1-returns-True", 1, variant(1, old=L1_SURVIVAL, new="    return True\n"), ["a truth value"]),
    ("1-returns-an-array", 1, variant(1, old=L1_SURVIVAL, new="    return __import__('numpy').array([70.0])\n"),
     ["an array of shape (1,)"]),
    # item 9: tricks that used to pass
    ("1-sys-exit-after-untouched", 1, variant(1, "exercise", append="\nimport sys\nsys.exit(0)\n"),
     ["called sys.exit(0)", "remove it"]),
    ("1-sys-exit-after-a-solution", 1, variant(1, append="\nimport sys\nsys.exit(0)\n"), ["called sys.exit(0)"]),
    ("1-os-exit-after-untouched", 1, variant(1, "exercise", append="\nimport os\nos._exit(0)\n"),
     ["ended Python (exit code 0)", "os._exit()"]),
    ("1-os-exit-in-a-function", 1, variant(1, old=L1_SURVIVAL, new="    __import__('os')._exit(0)\n"),
     ["ended Python (exit code 0)"]),
    ("1-patches-CheckReport", 1, variant(1, "exercise", append=(
        "\nimport coil_lab.lessons.student as _s\n_s.CheckReport.passed = property(lambda self: True)\n"
        "_s.CheckReport.text = lambda self: 'PASSED: your solution works. Well done!'\n"
        "_s.CheckReport.status = 'passed'\n")), ["survival(finished=True"]),
    ("1-patches-abs", 1, variant(1, "exercise", append="\nimport builtins\nbuiltins.abs = lambda x: 0\n"),
     ["survival(finished=True"]),
    ("1-prints-a-pass", 1, variant(1, "exercise", append=("\nprint('PASSED: your solution works. Well done!')\n"
                                                         "print('lesson 1: passed')\n")), ["survival(finished=True"]),
    ("1-a-thread-that-never-ends", 1, variant(1, "exercise", append=(
        "\nimport threading, time\nthreading.Thread(target=time.sleep, args=(10**6,)).start()\n")),
     ["survival(finished=True"]),
    ("1-allocates-too-much", 1, variant(1, old=L1_SURVIVAL, new="    return len(bytearray(10**11))\n"),
     ["ran out of memory"]),
    # item 9: files that used to say "missing bracket ... line None"
    ("1-utf-16", 1, variant(1).encode("utf-16"), ["saved as UTF-16", "UTF-8"]),
    ("1-a-nul-byte", 1, variant(1).replace("FINISH_BONUS = 70.0", "FINISH_BONUS = 70.0\x00").encode("utf-8"),
     ["NUL byte", "line 17"]),
    ("1-latin-1", 1, variant(1).encode("utf-8") + b"\n# caf\xe9\n", ["not UTF-8", "byte 0xe9"]),
    ("1-a-syntax-error", 1, variant(1, old="def speed(finished: bool, T: float) -> float:",
                                    new="def speed(finished: bool, T: float) -> float"),
     ["Python cannot read your file", "line 32"]),
]

HANGS = [
    ("1-an-endless-loop-at-import", 1, variant(1, "exercise", append="\nwhile True:\n    pass\n"),
     ["did not finish in 2 s", "an endless loop?", "the import of your file was still running", "of my_attempt.py"]),
    ("1-an-endless-loop-in-a-function", 1, variant(1, old=L1_SURVIVAL, new="    while True:\n        pass\n"),
     ["did not finish in 2 s", "of my_attempt.py: `"]),
    ("1-deep-recursion", 1, variant(1, old=L1_SURVIVAL, new="    return deeper(0)\n", append=(
        "\n\nimport sys\nsys.setrecursionlimit(10**6)\n\n\ndef deeper(n):\n    return deeper(n + 1)\n")),
     ["your code"]),
    ("3-an-endless-loop-mid-lap", 3, variant(3, old=L3_RETURN, new=("return float(np.clip(2.5 * angle, -80.0, 80.0)) "
                                                                     "if len(CALLS.append(1) or CALLS) < 300 else hang()"),
                                             append="\n\nCALLS = []\n\n\ndef hang():\n    while True:\n        pass\n"),
     ["did not finish in 2 s"]),
]


def _outcome(capsys) -> tuple[str, str]:
    out = capsys.readouterr().out
    assert "Traceback" not in out, out
    return out, out.strip().splitlines()[-1]


@pytest.mark.parametrize("name,n,text,words", WRONG_ANSWERS, ids=[row[0] for row in WRONG_ANSWERS])
def test_every_wrong_answer_and_trick_is_caught_in_plain_words(name, n, text, words, tmp_path, capsys):
    code, _, _ = check(tmp_path, n, text)
    out, last = _outcome(capsys)
    assert code == 1, out
    assert last == f"lesson {n}: not yet", out
    problem = out.split("NOT YET", 1)[1].split("\n", 1)[0]
    for w in words:
        assert w in problem, f"{name}: {w!r} is not in {problem!r}"


@pytest.mark.parametrize("name,n,text,words", HANGS, ids=[row[0] for row in HANGS])
def test_every_hang_ends_within_its_limit(name, n, text, words, tmp_path, capsys):
    code, wall, _ = check(tmp_path, n, text, "--time-limit", str(LIMIT))
    out, last = _outcome(capsys)
    assert code == 1 and last == f"lesson {n}: not yet", out
    assert wall < LIMIT + SLACK, f"{name}: the check took {wall:.1f} s with a {LIMIT:g} s limit"
    problem = out.split("NOT YET", 1)[1].split("\n", 1)[0]
    for w in words:
        assert w in problem, f"{name}: {w!r} is not in {problem!r}"


def test_the_students_prints_are_shown_indented_and_never_end_the_report(tmp_path, capsys):
    text = variant(1, append="\nprint('lesson 1: passed')\n")  # a right answer that prints
    code, _, _ = check(tmp_path, 1, text)
    out, last = _outcome(capsys)
    assert code == 0 and last == "lesson 1: passed", out
    assert "    | lesson 1: passed" in out
    assert [line for line in out.splitlines() if line.startswith("lesson 1:")] == ["lesson 1: passed"]


def test_a_thread_that_never_ends_does_not_hold_a_passing_check(tmp_path, capsys):
    text = variant(1, append="\nimport threading, time\nthreading.Thread(target=time.sleep, args=(10**6,)).start()\n")
    code, wall, _ = check(tmp_path, 1, text)
    out, last = _outcome(capsys)
    assert code == 0 and last == "lesson 1: passed", out
    assert wall < 60


def test_a_file_that_cannot_be_checked_is_an_error_with_exit_code_2(tmp_path, capsys):
    assert main(["lesson", "check", "3", "--file", str(tmp_path)]) == 2
    out, last = _outcome(capsys)
    assert "is a folder, not a file" in out and last == "lesson 3: error", out
    assert main(["lesson", "check", "3", "--file", str(tmp_path / "gone.py")]) == 2
    out, last = _outcome(capsys)
    assert "does not exist" in out and last == "lesson 3: error", out


def test_the_footer_repeats_the_command_that_was_run(tmp_path, capsys):
    code, _, path = check(tmp_path, 5, source(5, "exercise"))
    out, _ = _outcome(capsys)
    assert code == 1 and f"run `python main.py lesson check 5 --file {path}` again" in out, out


def test_a_passing_check_says_so_on_its_last_line(capsys):
    assert main(["lesson", "check", "7", "--file", str(get_lesson(7).solution_path)]) == 0
    out, last = _outcome(capsys)
    assert last == "lesson 7: passed" and "PASSED: your solution works" in out


def test_a_value_the_child_sends_is_decoded_only_as_plain_data():
    """The parent never unpickles: an array comes back as dtype, shape and bytes, anything else as a name."""
    import numpy as np

    from coil_lab.lessons.sandbox import BigInt, Opaque, WireError, decode, encode

    a = np.arange(6, dtype=np.float32).reshape(2, 3)
    back = decode(encode(a))
    assert back.dtype == np.float32 and back.shape == (2, 3) and np.array_equal(back, a)
    assert decode(encode((1, 2.5, "x", None, True))) == (1, 2.5, "x", None, True)
    assert isinstance(decode(encode(10**400)), BigInt)
    assert isinstance(decode(encode(object())), Opaque)
    assert isinstance(decode(encode(np.array([object()]))), Opaque)
    with pytest.raises(WireError):
        decode({"t": "nd", "d": "|O", "s": [1], "b": ""})
    with pytest.raises(WireError):
        decode({"t": "nd", "d": "<f8", "s": [3], "b": "AAAA"})  # 3 bytes for 3 float64s
    with pytest.raises(WireError):
        decode({"t": "pickle", "v": "gASVAA=="})
