"""Issue 21, item 10's smaller points, each refused in one line (no traceback)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _one_line_error(capsys, rc):
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("error") and "\n" not in err and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("config", [{"seeds": "x"}, {"steps": 1.5}, {"guides": 3}, {"ppo_overrides": "x"},
                                    {"trials": [1]}, {"eval_on_train": "yes"}, {"seeds": True},
                                    {"ppo_overrides": {"learning_rate": 1e300}}, [1]])
def test_reproduce_config_of_the_wrong_types_is_one_line_before_any_run(tmp_path, capsys, config):
    from coil_lab.cli import main

    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(config))
    out = tmp_path / "out"
    rc = main(["reproduce", "--scale", "smoke", "--config", str(path), "--out", str(out), "--quiet"])
    err = _one_line_error(capsys, rc)
    assert str(path) in err
    assert not (out / "manifest.json").exists()


def test_train_set_learning_rate_1e300_is_one_line(tmp_path, capsys):
    from coil_lab.cli import main

    rc = main(["train", "--method", "ppo", "-o", str(tmp_path / "m"), "--steps", "64",
               "--set", "learning_rate=1e300"])
    assert "learning_rate" in _one_line_error(capsys, rc)


@pytest.mark.parametrize("output", ["", " ", ".", ".."])
def test_train_with_an_empty_output_is_refused_before_training(tmp_path, capsys, output, monkeypatch):
    from coil_lab.cli import main

    monkeypatch.chdir(tmp_path)  # were it accepted, its files would land here, not in the checkout
    rc = main(["train", "--method", "ppo", "-o", output, "--steps", "64"])
    assert "name the model" in _one_line_error(capsys, rc)


def test_record_fps_1e_300_is_refused_and_no_gif_is_claimed(tmp_path, capsys):
    from coil_lab.cli import main

    gif = tmp_path / "w.gif"
    rc = main(["watch", "--record", str(gif), "--fps", "1e-300", "--frames", "2"])
    assert "--fps" in _one_line_error(capsys, rc) and not gif.exists()


def test_a_torch_save_onto_a_full_disk_is_an_os_error(tmp_path):
    import torch

    from coil_lab.agents.resume_state import torch_save

    with pytest.raises(OSError) as err:
        torch_save({"x": torch.zeros(100_000)}, "/dev/full")
    assert "\n" not in str(err.value.strerror)


@pytest.fixture
def full_disk(tmp_path):
    """A 2 MiB tmpfs (root only; skipped elsewhere)."""
    mount = tmp_path / "small"
    mount.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mount)],
                                           capture_output=True).returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], capture_output=True)


@pytest.mark.slow
def test_training_onto_a_full_disk_stops_in_one_line(full_disk):
    (full_disk / "filler").write_bytes(b"\0" * (2 * 2**20 - 300 * 2**10))  # leave 300 KiB: config, logs, no model
    proc = subprocess.run([sys.executable, "main.py", "train", "--method", "ppo", "-o", str(full_disk / "m"),
                           "--steps", "128", "--n-envs", "1", "--eval-tracks", "none", "--no-progress", "--vec",
                           "dummy", "--set", "n_steps=64", "--set", "batch_size=64", "--set", "n_epochs=1"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    err = [line for line in proc.stderr.splitlines() if line.strip() and "Warning" not in line
           and not line.startswith(" ")]
    assert proc.returncode == 2 and len(err) == 1 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    assert "no space left" in err[0].lower() or "cannot write" in err[0], err


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/urandom", "fifo"])
def test_config_files_that_are_special_files_are_refused_without_blocking(tmp_path, special):
    from coil_lab.experiments.config import build_config
    from coil_lab.robot.config import load_robot_config

    if special == "fifo":
        special = str(tmp_path / "fifo.json")
        os.mkfifo(special)
    for load in (lambda p: build_config("smoke", None, p), load_robot_config):
        with pytest.raises(ValueError, match="not a regular file"):
            load(special)


def test_reproduce_on_a_full_disk_is_one_line(tmp_path, capsys, monkeypatch):
    """The sweep's writers raise OSError(ENOSPC) on a full disk (a real one: the tmpfs test above for
    train); reproduce turns it into one line rather than a traceback."""
    import errno

    import coil_lab.experiments.sweep as sweep
    from coil_lab.cli import main

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "out" / "manifest.json"))

    monkeypatch.setattr(sweep, "run_sweep", full)
    rc = main(["reproduce", "--scale", "smoke", "--out", str(tmp_path / "out"), "--quiet"])
    assert "No space left on device" in _one_line_error(capsys, rc)


@pytest.mark.slow
def test_a_closed_pipe_ends_a_listing_quietly():
    """`tracks list | head -1`: no BrokenPipeError traceback, the shell's SIGPIPE status (128 + 13)."""
    proc = subprocess.Popen([sys.executable, "main.py", "tracks", "list"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=str(Path(__file__).resolve().parents[1]))
    proc.stdout.close()  # the reader is gone before the listing starts (the imports take a second)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141, err
    assert "Traceback" not in err and "BrokenPipe" not in err, err
