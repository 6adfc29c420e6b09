"""One run folder, one writer (issue 21, item 7): the lock, its stale take-over, and two real trainings."""

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from coil_lab.agents.runlock import RunLock, RunLocked

ROOT = Path(__file__).resolve().parents[1]


def test_a_held_lock_refuses_a_second_holder_in_one_line(tmp_path):
    with RunLock(tmp_path / "m.run"):
        text = (tmp_path / "m.run" / "lock").read_text()
        assert text.split()[:2] == [str(os.getpid()), socket.gethostname()]
        with pytest.raises(RunLocked) as err:
            RunLock(tmp_path / "m.run").acquire()
        assert f"pid {os.getpid()}" in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "m.run" / "lock").exists()  # released: removed
    with RunLock(tmp_path / "m.run"):  # and free again
        pass


def test_a_stale_lock_of_a_dead_process_is_taken_over_with_a_message(tmp_path, capsys):
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    run = tmp_path / "m.run"
    run.mkdir()
    (run / "lock").write_text(f"{proc.pid} {socket.gethostname()} 2026-01-01T00:00:00Z\n")
    with RunLock(run):
        assert (run / "lock").read_text().split()[0] == str(os.getpid())
    assert f"taking over the lock left by pid {proc.pid} (no longer running)" in capsys.readouterr().err


def test_a_lock_naming_another_host_is_refused(tmp_path):
    run = tmp_path / "m.run"
    run.mkdir()
    (run / "lock").write_text("4242 some-other-host 2026-01-01T00:00:00Z\n")
    with pytest.raises(RunLocked, match="names a training on host some-other-host"):
        RunLock(run).acquire()


def _train(out, seed, steps):
    return [sys.executable, "main.py", "train", "--method", "ppo", "-o", str(out), "--steps", str(steps),
            "--seed", str(seed), "--n-envs", "1", "--eval-tracks", "none", "--no-progress", "--vec", "dummy",
            "--set", "n_steps=64", "--set", "batch_size=64", "--set", "n_epochs=1"]


@pytest.mark.slow
def test_two_trainings_into_one_folder_the_second_refuses_and_the_first_finishes_untouched(tmp_path):
    out = tmp_path / "m"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    first = subprocess.Popen(_train(out, 1, 6000), cwd=ROOT, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    lock = Path(str(out) + ".run") / "lock"
    deadline = time.time() + 120
    while not (lock.exists() and lock.read_text().startswith(f"{first.pid} ")):
        assert first.poll() is None, first.communicate()
        assert time.time() < deadline, "the first training never took the lock"
        time.sleep(0.05)
    second = subprocess.run(_train(out, 2, 64), cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    err = second.stderr.strip()
    assert second.returncode == 2 and "\n" not in err, err
    assert "is being written by another training" in err and f"pid {first.pid}" in err, err
    stdout, stderr = first.communicate(timeout=600)
    assert first.returncode == 0, stderr[-2000:]
    run = Path(str(out) + ".run")
    config = json.loads((run / "config.json").read_text())
    assert config["config"]["seed"] == 1 if "config" in config else config["seed"] == 1
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["seed"] == 1 and meta["trained_steps"] >= 6000
    header = (run / "episodes.csv").read_text().splitlines()[0]
    assert (run / "episodes.csv").read_text().count(header) == 1  # one writer: one header, no interleaving
    assert not lock.exists()


def test_a_folder_made_for_the_lock_goes_again_when_nothing_was_written(tmp_path):
    with RunLock(tmp_path / "m.run"):
        assert (tmp_path / "m.run").is_dir()
    assert not (tmp_path / "m.run").exists()
    (tmp_path / "kept.run").mkdir()
    with RunLock(tmp_path / "kept.run"):
        pass
    assert (tmp_path / "kept.run").is_dir()  # a folder that was there stays
