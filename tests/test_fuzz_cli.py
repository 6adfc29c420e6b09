"""Wrong command lines: each is refused in one line before any work starts (the corpus of benchmarks/fuzz_inputs.py)."""

import importlib.util
from pathlib import Path

import pytest

from coil_lab.cli import main

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("fuzz_inputs", ROOT / "benchmarks" / "fuzz_inputs.py")
fuzz = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fuzz)

# cases that open the app (pygame) or run for real are left to the benchmark; the rest take milliseconds
SLOW = {"eval-ok", "watch-ok", "no-args-help", "unknown-command"}

def _cases(tmp):
    return [(n, a) for n, a, e in fuzz.cli_cases(tmp) if e == "refuse" and n not in SLOW
            and not n.startswith(("watch-", "compare-", "editor-"))]


@pytest.mark.slow
def test_every_wrong_command_line_is_refused_in_one_line(tmp_path, capsys):
    cases = _cases(tmp_path / "cli")
    assert len(cases) > 50
    wrong = []
    for name, argv in cases:
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse: usage + one error line
            rc = exc.code
            err = capsys.readouterr().err.strip().splitlines()
            if rc != 2 or "error:" not in err[-1]:
                wrong.append(f"{name}: argparse exit {rc}: {err[-1:]}")
            continue
        out = capsys.readouterr()
        lines = [line for line in out.err.splitlines() if line.strip()]
        if rc != 2 or len(lines) != 1 or not lines[0].startswith("error: "):
            wrong.append(f"{name}: rc {rc}, stderr {lines[:3]}")
    assert not wrong, "\n".join(wrong)
    assert not (tmp_path / "cli" / "m.zip").exists() and not (tmp_path / "cli" / "m.run").exists()


@pytest.mark.parametrize("argv, message", [
    (["eval", "--policy", "guide:centre", "--json", "{ro}/out.json"], "--json"),
    (["tracks", "generate", "--seed", "1", "-o", "{file}/g.json"], "is not a directory"),
    (["train", "--method", "coil", "-o", "{ro}/m", "--steps", "64"], "cannot write"),
    (["reproduce", "--scale", "smoke", "--out", "{file}"], "not a directory"),
    (["train", "--method", "coil", "-o", "{tmp}/m", "--set", "batch_size=-1"], "batch_size must be at least 2"),
    (["train", "--method", "coil", "-o", "{tmp}/m", "--set", "learning_rate=abc"], "must be a number"),
])
def test_output_paths_and_settings_are_checked_before_any_work(tmp_path, capsys, argv, message):
    import os

    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o555)
    if os.geteuid() == 0:
        ro = Path("/proc/coil-lab-readonly")
    afile = tmp_path / "afile"
    afile.write_text("x")
    argv = [a.format(ro=ro, file=afile, tmp=tmp_path) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
