"""Outputs go only where they are asked to, and names are data (issue 21, items 6, 8 and 10)."""

import json
import os
from pathlib import Path

import pytest

from coil_lab.fileio import NotARegularFile, atomic_write_text, csv_cell, output_target, safe_filename


def _track_file(path: Path, name: str) -> Path:
    from coil_lab.tracks import load_track
    from coil_lab.tracks.io import track_to_dict

    data = track_to_dict(load_track("kidney"))
    data["name"] = name
    path.write_text(json.dumps(data))
    return path


# ---------------------------------------------------------------------- writing
def test_an_atomic_write_replaces_a_regular_file_and_writes_through_a_link_to_one(tmp_path):
    target = tmp_path / "real.json"
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    atomic_write_text(link, "new")
    assert link.is_symlink() and target.read_text() == "new"  # the link stays; its file has the new text
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary file left


@pytest.mark.parametrize("kind", ["fifo", "devnull-link", "dev-stdout", "stdout-link", "proc-fd", "directory"])
def test_an_atomic_write_never_replaces_what_is_not_a_regular_file(tmp_path, kind):
    path = tmp_path / "out.json"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "devnull-link":
        path.symlink_to("/dev/null")
    elif kind == "dev-stdout":
        path = Path("/dev/stdout")
    elif kind == "stdout-link":
        path.symlink_to("/dev/stdout")
    elif kind == "proc-fd":
        path = Path("/proc/self/fd/1")
    else:
        path.mkdir()
    before = os.lstat(path)
    with pytest.raises(NotARegularFile) as err:
        atomic_write_text(path, "x")
    assert "refusing to replace it" in str(err.value) and "\n" not in str(err.value)
    after = os.lstat(path)
    assert (after.st_ino, after.st_mode) == (before.st_ino, before.st_mode)


def test_cli_outputs_onto_a_fifo_or_a_device_are_refused_before_any_work(tmp_path, capsys):
    from coil_lab.cli import main

    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    null = tmp_path / "null.csv"
    null.symlink_to("/dev/null")
    for argv in (["eval", "--policy", "guide:centre", "--tracks", "kidney", "--trials", "1", "--laps", "1",
                  "--json", str(fifo)],
                 ["tracks", "export", "kidney", "-o", str(null)],
                 ["tracks", "export", "kidney", "-o", "/dev/stdout"],
                 ["train", "--method", "ppo", "-o", "", "--steps", "64"]):
        rc = main(argv)
        err = capsys.readouterr().err.strip()
        assert rc == 2 and err.startswith("error") and "\n" not in err, (argv, err)
    assert fifo.is_fifo() and null.is_symlink() and os.readlink(null) == "/dev/null"


@pytest.mark.slow
def test_eval_json_through_a_symlink_writes_the_linked_file(tmp_path, capsys):
    from coil_lab.cli import main

    target = tmp_path / "result.json"
    target.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    rc = main(["eval", "--policy", "guide:centre", "--tracks", "kidney", "--trials", "1", "--laps", "1",
               "--json", str(link)])
    capsys.readouterr()
    assert rc == 0 and link.is_symlink() and json.loads(target.read_text())["trials"] == 1


# ---------------------------------------------------------------------- names
@pytest.mark.parametrize("name", ["../../../x", "/etc/passwd", "a/b\\c", "..", "", ".hidden", "=cmd|x",
                                  "tab\tname", "C:\\x", "a\x00b"])
def test_a_safe_filename_is_one_component_inside_the_folder(tmp_path, name):
    out = safe_filename(name, "track")
    assert out and "/" not in out and "\\" not in out and ".." not in out and not out.startswith(".")
    assert "\x00" not in out and os.path.dirname(os.path.normpath(tmp_path / out)) == str(tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["../../../escaped", "/tmp/escaped-abs", "sub/dir/escaped"])
def test_demo_frame_writes_only_inside_the_folder_asked_for(tmp_path, name, capsys):
    from coil_lab.cli import main

    outdir = tmp_path / "a" / "b" / "frames"
    outdir.mkdir(parents=True)
    track = _track_file(tmp_path / "t.json", name)
    before = set(Path("/tmp").glob("escaped*"))
    rc = main(["demo", "--track", str(track), "--laps", "1", "--frame", f"{outdir}/"])
    capsys.readouterr()
    assert rc == 0
    written = [p for p in tmp_path.rglob("*.png")]
    assert len(written) == 1 and written[0].parent == outdir, written
    assert set(Path("/tmp").glob("escaped*")) == before


def test_csv_cells_that_look_like_formulas_are_escaped():
    assert [csv_cell(v) for v in ("=cmd", "+1+1", "-x", "@SUM", "-1.5", "kidney", 3, "\tx")] == \
        ["'=cmd", "'+1+1", "'-x", "'@SUM", "-1.5", "kidney", 3, "'\tx"]


@pytest.mark.slow
def test_training_logs_escape_formula_names(tmp_path):
    from coil_lab.agents.callbacks import append_csv

    path = tmp_path / "episodes.csv"
    append_csv(path, ["track", "reward"], [{"track": "=HYPERLINK(1)", "reward": -3.0}])
    assert path.read_text().splitlines()[1] == "'=HYPERLINK(1),-3.0"


@pytest.mark.slow
def test_two_tracks_of_one_name_are_two_eval_rows(tmp_path):
    from coil_lab.agents.evaluate import evaluate

    a = _track_file(tmp_path / "a.json", "same")
    b = _track_file(tmp_path / "b.json", "same")
    result = evaluate("guide:centre", tracks=f"{a},{b}", trials=1, laps=1)
    assert result["tracks"] == ["same", "same#2"] and list(result["per_track"]) == ["same", "same#2"]
    assert [r["track"] for r in result["records"]] == ["same", "same#2"]


def test_output_target_of_a_new_file_is_itself(tmp_path):
    assert output_target(tmp_path / "new.json") == tmp_path / "new.json"


def test_publishing_through_a_link_to_another_file_system_still_ends_in_a_rename(tmp_path):
    import shutil
    import tempfile

    from coil_lab.fileio import publish

    if not os.path.isdir("/dev/shm") or os.stat("/dev/shm").st_dev == os.stat(tmp_path).st_dev:
        pytest.skip("no second file system at /dev/shm")
    other = Path(tempfile.mkdtemp(dir="/dev/shm"))
    try:
        (other / "real.npz").write_text("old")
        (tmp_path / "link.npz").symlink_to(other / "real.npz")
        tmp = tmp_path / ".link.npz.tmp"
        tmp.write_text("new")
        publish(tmp, tmp_path / "link.npz")  # save_demos and train_bc write their temporary file beside the link
        assert (other / "real.npz").read_text() == "new" and (tmp_path / "link.npz").is_symlink()
        assert not tmp.exists() and os.listdir(other) == ["real.npz"]
    finally:
        shutil.rmtree(other)
