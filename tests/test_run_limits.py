"""Settings bounded by what can run: one table for the command line and the API, refusals in one line with
their reason, workers that never outlive their trainer, and sweep settings checked before the sweep starts."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from coil_lab.agents import hyperparams
from coil_lab.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("argv, message", [
    (["--set", "n_epochs=1e12"], "--set n_epochs=1e+12: for ppo, n_epochs must be at most 1,000: each epoch is a pass"),
    (["--set", "n_steps=1e12"], "--set n_steps=1e+12: for ppo, n_steps must be at most 65,536: a rollout holds "
                                "n_steps × n_envs transitions"),
    (["--n-envs", "1000"], "--n-envs 1000: n_envs must be a whole number 1..64: each environment is a worker"),
    (["--n-envs", "0"], "--n-envs 0: n_envs must be a whole number 1..64"),
    (["--set", "batch_size=1e9"], "batch_size must be at most 65,536: a minibatch"),
    (["--algo", "sac", "--set", "gradient_steps=1e9"], "for sac, gradient_steps must be at most 1,000"),
    (["--algo", "sac", "--set", "buffer_size=1e9"], "buffer_size must be at most 10,000,000: the replay buffer"),
])
def test_settings_beyond_what_can_run_are_refused_in_one_line_before_anything_runs(argv, message, tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["train", "--method", "coil", "-o", str(out), "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and message in err, err
    assert list(tmp_path.iterdir()) == []


def test_the_api_reads_the_same_table():
    from coil_lab.agents.training import hyperparameters

    for key, value in (("n_epochs", 1e12), ("n_steps", 10**12), ("batch_size", 10**9)):
        with pytest.raises(hyperparams.HyperparameterError, match=f"{key} must be at most"):
            hyperparameters("ppo", "paper", {key: value})
    assert hyperparameters("ppo", "paper", {"n_epochs": 1000, "n_steps": 65_536})["n_epochs"] == 1000
    # every preset's own values are within the table's ranges
    for preset in ("paper", "fast"):
        hp = hyperparameters("ppo", preset)
        for key in ("n_steps", "batch_size", "n_epochs"):
            assert hyperparams.check_override(key, hp[key], "ppo") == hp[key]
    with pytest.raises(hyperparams.HyperparameterError, match="1..64"):
        hyperparams.check_n_envs(65)


@pytest.mark.parametrize("key, low, high", [("seed", -1, 2**32), ("steps", 0, 10**10 + 1), ("n_envs", 0, 65),
                                            ("best_window", 0, None), ("checkpoint_every", -1, None)])
def test_the_cli_and_the_api_share_each_settings_range(key, low, high, tmp_path, capsys):
    """One range per TrainConfig setting (its field): the API refuses just outside it in one line, and so does the
    CLI's flag, before anything runs; the ends of the range are accepted by both checks."""
    from coil_lab.agents.train_config import TrainConfig, in_range, normalise, setting_range

    lo, hi = setting_range(key)
    assert in_range(key, lo) and (hi is None or in_range(key, hi))
    for bad in (low, high, True, 1.5):
        if bad is None:
            continue
        assert not in_range(key, bad)
        with pytest.raises(ValueError, match=key) as caught:
            normalise(TrainConfig(method="ppo", guides=(), tracks="lagoon", eval_tracks=None, **{key: bad}))
        assert "\n" not in str(caught.value)
    flag = "--" + key.replace("_", "-")
    for bad in (low, high):
        if bad is None:
            continue
        rc = main(["train", "--method", "ppo", "-o", str(tmp_path / "m"), "--no-progress", flag, str(bad)])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and err.count("\n") <= 1 and (flag in err or key in err), err
    assert not (tmp_path / "m.run").exists()


def test_make_vec_env_refuses_1000_environments_before_any_worker_starts():
    import multiprocessing

    from coil_lab.agents.envs import make_vec_env
    from coil_lab.env import EnvConfig

    before = set(multiprocessing.active_children())
    with pytest.raises(ValueError, match=r"n_envs=1000: n_envs must be a whole number 1\.\.64"):
        make_vec_env(1000, "lagoon", (), EnvConfig(), vec="subproc")
    assert set(multiprocessing.active_children()) == before


def _gone(pids, within: float) -> list[int]:
    """The pids of ``pids`` still alive after ``within`` seconds."""
    deadline = time.monotonic() + within
    alive = list(pids)
    while alive and time.monotonic() < deadline:
        alive = [p for p in alive if Path(f"/proc/{p}").exists()
                 and "zombie" not in Path(f"/proc/{p}/status").read_text(errors="replace").lower()]
        time.sleep(0.2)
    return alive


TRAINER = """
import os, sys, time
sys.path.insert(0, {root!r})
from coil_lab.agents.envs import EnvFactory, start_workers


class Busy(EnvFactory):  # a worker still building its environment (a slow start under load) when the trainer dies
    def __call__(self):
        env = super().__call__()
        open(os.path.join({folder!r}, str(os.getpid())), "w").close()
        time.sleep(120)
        return env


start_workers([Busy("lagoon", (), {{}}, None, True) for _ in range(2)])
"""


@pytest.mark.slow  # starts two environment workers
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_trainer_leaves_no_worker(tmp_path):
    """SIGKILL, so nothing runs in the trainer: its workers, busy building their environments (not waiting on
    its pipe, whose end would stop them anyway), end within seconds, not when their work is done."""
    proc = subprocess.Popen([sys.executable, "-c", TRAINER.format(root=str(ROOT), folder=str(tmp_path))],
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while len(list(tmp_path.iterdir())) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        pids = [int(p.name) for p in tmp_path.iterdir()]
        assert len(pids) == 2 and all(Path(f"/proc/{p}").exists() for p in pids)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        assert _gone(pids, 10.0) == [], "workers outlived their trainer"
    finally:
        if proc.poll() is None:
            proc.kill()
        for p in tmp_path.iterdir():
            if p.name.isdigit():
                try:
                    os.kill(int(p.name), signal.SIGKILL)
                except ProcessLookupError:
                    pass


@pytest.mark.slow  # starts environment workers
def test_workers_that_did_start_are_stopped_when_the_others_cannot(monkeypatch):
    """A process limit reached at the third worker: the two that started are killed, one line says why."""
    import errno
    import multiprocessing.process

    from coil_lab.agents.envs import EnvFactory, start_workers

    started = []
    real_start = multiprocessing.process.BaseProcess.start

    def start(self):
        if len(started) == 2:
            raise OSError(errno.EAGAIN, "Resource temporarily unavailable")
        real_start(self)
        started.append(self)

    monkeypatch.setattr(multiprocessing.process.BaseProcess, "start", start)
    fns = [EnvFactory("lagoon", (), {}, None, True) for _ in range(4)]
    with pytest.raises(ValueError) as info:
        start_workers(fns)
    assert str(info.value) == ("could not start the 4 environment workers (Resource temporarily unavailable); those "
                               "that started were stopped: use fewer environments (--n-envs)")
    assert len(started) == 2 and not any(p.is_alive() for p in started)


@pytest.mark.parametrize("config, message", [
    ({"methods": [1]}, "methods = '[1]': expected a comma-separated list (or a list) of rl, coil, oil"),
    ({"methods": None}, "methods = 'None': expected a comma-separated list"),
    ({"methods": []}, "methods = '': expected a comma-separated list"),
    ({"methods": "rl,sarsa"}, "methods = 'rl,sarsa': expected"),
    ({"train_tracks": "lagoon,nowhere"}, "sweep setting train_tracks = 'lagoon,nowhere': nowhere: no such track"),
    ({"test_tracks": "nowhere"}, "sweep setting test_tracks = 'nowhere': nowhere: no such track"),
    ({"guides": ["nosuch"]}, "sweep setting guides: unknown guide 'nosuch'"),
])
def test_reproduce_refuses_a_bad_config_before_the_sweep_starts(config, message, tmp_path, capsys):
    cfg = tmp_path / "sweep.json"
    cfg.write_text(json.dumps(config), encoding="utf-8")
    out = tmp_path / "results"
    assert main(["reproduce", "--scale", "smoke", "--config", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {cfg}: ") and message in err, err
    assert not out.exists()  # the folder is not bound to these settings
