"""``python main.py learn``: learners that are ``train`` itself, a window that drives their newest weights, and
no learner process that outlives the window (issue 25)."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pygame
import pytest

from coil_lab.cli import main
from tests.helpers.processes import descendant_pids, process_alive

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]
SMALL = ["--steps", "4096", "--seed", "0", "--eval-tracks", "none"]  # 2 updates of the fast preset's 2 x 1024


def _rows(path: Path, drop=("wall_s",)) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as fh:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(fh)]


def _gone(pids, timeout: float = 20.0) -> set[int]:
    deadline = time.monotonic() + timeout
    left = set(pids)
    while left and time.monotonic() < deadline:
        left = {p for p in left if process_alive(p)}
        time.sleep(0.1)
    return left


def _env():
    return {**os.environ, "SDL_VIDEODRIVER": "dummy", "PYTHONPATH": str(ROOT)}


def test_a_learners_logs_and_model_are_trains_own_and_the_app_drove_at_least_two_updates(tmp_path):
    out = tmp_path / "learn"
    proc = subprocess.run([sys.executable, "main.py", "learn", "--methods", "coil,ppo", *SMALL, "--out", str(out),
                           "--quit-when-done"], cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for method in ("coil", "ppo"):
        assert main(["train", "--method", method, *SMALL, "-o", str(tmp_path / "train" / method),
                     "--no-progress"]) == 0
        live, alone = out / f"{method}.run", tmp_path / "train" / f"{method}.run"
        assert (out / f"{method}.zip").exists()
        assert _rows(live / "episodes.csv") == _rows(alone / "episodes.csv") and _rows(live / "episodes.csv")
        assert _rows(live / "iterations.csv") == _rows(alone / "iterations.csv")
        with zipfile.ZipFile(out / f"{method}.zip") as a, zipfile.ZipFile(tmp_path / "train" / f"{method}.zip") as b:
            for name in ("policy.pth", "policy.optimizer.pth", "pytorch_variables.pth"):
                assert a.read(name) == b.read(name), (method, name)
        line = next(x for x in proc.stdout.splitlines() if x.startswith(f"learn: {method}:"))
        driven = [int(u) for u in line.split("updates driven: ")[1].split(";")[0].split(",")]
        assert {1, 2} <= set(driven), line  # the display car drove the weights of both updates


def _app(tmp_path, steps=200_000, methods="coil,ppo"):
    from coil_lab.app.learn_mode import LearnApp, LearnOptions
    from coil_lab.cli.entry import build_parser
    from coil_lab.cli.learn import learner_specs

    args = build_parser().parse_args(["learn", "--methods", methods, "--steps", str(steps), "--out",
                                      str(tmp_path / "live"), "--eval-tracks", "none"])
    return LearnApp(LearnOptions(specs=learner_specs(args), size=(960, 540)))


def _until(app, condition, timeout=120.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        app.frame(1 / 30)
        time.sleep(0.02)


def test_closing_the_window_asks_first_then_leaves_no_learner_process(tmp_path):
    app = _app(tmp_path)
    _until(app, lambda: all(h.state == "training" for h in app.handles))
    learners = {h.process.pid for h in app.handles}
    assert learners <= descendant_pids(os.getpid())
    family = learners.union(*(descendant_pids(p) for p in learners))  # the learners and their environment workers
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    app.frame(1 / 30)
    assert app.running and app.question == "quit"  # learners are training: it asks
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_n, mod=0, unicode="n"))
    app.frame(1 / 30)
    assert app.running and app.question is None
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_y, mod=0, unicode="y"))
    assert app.run_loop(max_frames=None) == 0
    assert not _gone(family), "a learner process outlived the window"


def test_a_killed_learner_shows_its_error_in_one_line_and_the_other_goes_on(tmp_path):
    app = _app(tmp_path)
    try:
        _until(app, lambda: all(h.state == "training" for h in app.handles) and app.handles[1].weights is not None)
        os.kill(app.handles[0].process.pid, signal.SIGKILL)
        _until(app, lambda: app.handles[0].state == "failed", timeout=30)
        assert app.handles[0].error == "the learner process ended (killed by signal 9)"
        steps = app.handles[1].steps
        _until(app, lambda: app.handles[1].steps > steps, timeout=120)
        assert app.handles[1].state == "training" and app.running
        app.draw()  # the error is drawn in the learner's lines: one line, red
    finally:
        app.close()


def test_sigterm_to_the_app_and_quitting_mid_training_leave_no_learner_process(tmp_path):
    for how in ("sigterm", "frames"):
        out = tmp_path / how
        extra = ["--frames", "1500"] if how == "frames" else []
        proc = subprocess.Popen([sys.executable, "main.py", "learn", "--steps", "200000", "--out", str(out),
                                 "--eval-tracks", "none", *extra], cwd=ROOT, env=_env(),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 120
            while not all((out / f"{m}.run" / "config.json").exists() for m in ("coil", "ppo")):
                assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()[-2000:]
                time.sleep(0.2)
            family = descendant_pids(proc.pid)
            assert len(family) >= 2  # the two learners (and their environment workers)
            if how == "sigterm":
                proc.send_signal(signal.SIGTERM)
            code = proc.wait(timeout=60)
            assert code == (143 if how == "sigterm" else 0)
            assert not _gone(family), "a learner process outlived the app"
        finally:
            if proc.poll() is None:
                proc.kill()


def test_the_numpy_actor_gives_sb3s_deterministic_action(tmp_path):
    import numpy as np

    from coil_lab.agents.learner import _actor_weights
    from coil_lab.agents.model_driver import ModelDriver
    from coil_lab.agents.numpy_actor import NumpyActor

    driver = ModelDriver.load(ROOT / "models" / "coil.zip")
    actor = NumpyActor(driver.layout.size)
    actor.load(_actor_weights(driver.model))
    x = np.random.default_rng(0).normal(size=(300, driver.layout.size)).astype(np.float32) * 2
    ref, _ = driver.model.predict(x, deterministic=True)
    got, _ = actor.predict(x)
    assert np.abs(ref - got).max() < 1e-5
    other = driver.layout.size + 1  # another observation layout: refused, not driven
    with pytest.raises(ValueError, match=f"does not take {other} inputs"):
        NumpyActor(other).load(_actor_weights(driver.model))
