"""Every writing command × every kind of bad output path: refused in one line, before anything runs.

The bad paths: an existing file where a folder goes, a read-only folder, a /proc path, a path with a newline.
"Nothing run" is what the command left: no output on stdout (each command prints as its work starts), no file
made anywhere, and the refusal on stderr alone.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

from coil_lab.cli import main
from coil_lab.cli.args import OUTPUTS

# (name, argv with {p} for the output path, "file" or "dir", the suffix a file output takes)
COMMANDS = [
    ("train", ["train", "--method", "coil", "--steps", "64", "--no-progress", "-o", "{p}"], "file", ""),
    ("demos", ["demos", "--tracks", "lagoon", "--laps", "1", "-o", "{p}"], "file", ".npz"),
    ("eval --json", ["eval", "--policy", "guide:centre", "--tracks", "lagoon", "--trials", "1", "--laps", "1",
                     "--json", "{p}"], "file", ".json"),
    ("tracks generate", ["tracks", "generate", "--seed", "1", "-o", "{p}"], "file", ".json"),
    ("tracks import", ["tracks", "import", "{src}", "-o", "{p}"], "file", ".json"),
    ("tracks export", ["tracks", "export", "lagoon", "-o", "{p}"], "file", ".csv"),
    ("demo --frame", ["demo", "--track", "lagoon", "--laps", "1", "--frame", "{p}"], "file", "-"),
    ("watch --record", ["watch", "--policy", "guide:centre", "--track", "lagoon", "--record", "{p}"], "file", ".gif"),
    ("watch --screenshot", ["watch", "--policy", "guide:centre", "--track", "lagoon", "--record", "{ok}/run.gif",
                            "--screenshot", "{p}"], "file", ".png"),
    ("compare --record", ["compare", "guide:centre", "--track", "lagoon", "--record", "{p}"], "file", ".gif"),
    ("editor --screenshot", ["editor", "--screenshot", "{p}"], "file", ".png"),
    ("reproduce", ["reproduce", "--scale", "smoke", "--quiet", "--out", "{p}"], "dir", ""),
    ("report", ["report", "{p}"], "dir", ""),
    ("study", ["study", "ablation", "--scale", "smoke", "--out", "{p}"], "dir", ""),
    ("lesson --out", ["lesson", "2", "--headless", "--quick", "--out", "{p}"], "dir", ""),
    ("learn", ["learn", "--headless", "--steps", "64", "--out", "{p}"], "dir", ""),
    ("leaderboard --csv", ["leaderboard", "--csv", "{p}"], "file", ".csv"),
]
BAD = ("a file where a folder goes", "a read-only folder", "a /proc path", "a path with a newline")


def _read_only_folder(tmp: Path) -> Path:
    ro = tmp / "ro"
    ro.mkdir()
    os.chmod(ro, 0o555)
    try:  # root writes in any folder: then a folder of a read-only file system, if there is one
        os.close(tempfile.mkstemp(dir=ro)[0])
    except OSError:
        return ro
    for candidate in ("/sys", "/proc/1"):
        try:
            fd, probe = tempfile.mkstemp(dir=candidate)
        except OSError:
            return Path(candidate)
        os.close(fd)
        os.unlink(probe)
    pytest.skip("no read-only folder on this machine")


def _path(bad: str, kind: str, suffix: str, tmp: Path, afile: Path, ro: Path) -> str:
    if bad == BAD[0]:
        return str(afile) if kind == "dir" else f"{afile}/out{suffix}"
    if bad == BAD[1]:
        return f"{ro}/out{suffix}"
    if bad == BAD[2]:
        return f"/proc/self/nope{suffix}"
    return f"{tmp}/bad\nname{suffix}"


def _files(root: Path) -> set:
    return {p for p in root.rglob("*")}


def test_the_table_names_every_command_the_entry_point_checks():
    named = {argv[0] for _, argv, _, _ in COMMANDS}
    assert set(OUTPUTS) <= named, set(OUTPUTS) - named
    assert "train" in named  # train checks its own -o (the stem and its suffixes), with the same rules


@pytest.mark.parametrize("bad", BAD)
@pytest.mark.parametrize("command", COMMANDS, ids=[c[0] for c in COMMANDS])
def test_a_bad_output_path_is_refused_in_one_line_before_anything_runs(command, bad, tmp_path, capsys):
    name, argv, kind, suffix = command
    afile = tmp_path / "afile"
    afile.write_text("x")
    src = tmp_path / "src.csv"
    src.write_text("tag,x,y\nblue,0,0\n")
    ok = tmp_path / "ok"
    ok.mkdir()
    ro = _read_only_folder(tmp_path)
    before = _files(tmp_path)
    path = _path(bad, kind, suffix, tmp_path, afile, ro)
    rc = main([a.replace("{p}", path).replace("{src}", str(src)).replace("{ok}", str(ok)) for a in argv])
    out, err = capsys.readouterr()
    assert rc == 2, (name, bad, rc, out, err)
    assert out == "", (name, bad, out)
    assert err.count("\n") == 1 and err.startswith("error: "), (name, bad, err)
    assert _files(tmp_path) == before, (name, bad, _files(tmp_path) - before)
    assert not Path(path).exists() or bad == BAD[0]
