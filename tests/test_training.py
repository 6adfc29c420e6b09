"""Tiny PPO / COIL runs: they train, checkpoint, stop on SIGTERM, resume with the right step count, and load."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coil_lab.agents import load_policy
from coil_lab.agents.training import train_ppo
from coil_lab.env import ConeTrackEnv, GuideObservation, LayoutMismatch

ROOT = Path(__file__).resolve().parents[1]
TINY = {"n_steps": 64, "batch_size": 64, "n_epochs": 2}


def tiny(method, out, steps, guides=None, resume=False, **kw):
    guides = guides if guides is not None else (["centre"] if method == "coil" else [])
    return train_ppo(method, guides, steps=steps, seed=0, n_envs=1, out=out, resume=resume, vec="dummy",
                     overrides=TINY, checkpoint_every=64, best_window=2, eval_tracks="kidney", eval_laps=1,
                     progress=False, tensorboard=False, **kw)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("train")
    out = {}
    for method in ("ppo", "coil"):
        first = tiny(method, base / method, 256)
        second = tiny(method, base / method, 384, resume=True)
        out[method] = (base / method, first, second)
    return out


@pytest.mark.parametrize("method", ["ppo", "coil"])
def test_tiny_run_writes_model_logs_checkpoints_and_resumes(runs, method):
    stem, first, second = runs[method]
    assert first.steps == 256 and second.steps == 384
    run = Path(str(stem) + ".run")
    for name in ("config.json", "state.json", "episodes.csv", "evals.csv", "checkpoints/last.zip",
                 "checkpoints/last.json", "checkpoints/best.zip"):
        assert (run / name).exists(), name
    state = json.loads((run / "state.json").read_text())
    assert state["steps"] == 384 and state["best_step"] is not None
    meta = json.loads(stem.with_suffix(".json").read_text())
    assert meta["method"] == method and meta["checkpoint"] == "best" and meta["trained_steps"] == 384
    assert meta["observation"]["guides"] == (["centre"] if method == "coil" else [])
    assert meta["action"] == {"kind": "box", "low": -1.0, "high": 1.0, "low_deg": -80.0, "high_deg": 80.0}
    assert meta["versions"]["stable-baselines3"] and meta["hyperparameters"]["n_steps"] == 64
    last = json.loads((run / "checkpoints/last.json").read_text())
    assert last["steps"] == 384
    with open(run / "episodes.csv") as fh:
        rows = list(csv.DictReader(fh))
    steps = [int(r["step"]) for r in rows]
    assert steps and steps == sorted(steps) and steps[-1] <= 384  # resumed rows follow on, none repeated
    assert {"track", "reward", "laps", "crash", "success"} <= set(rows[0])


@pytest.mark.parametrize("method", ["ppo", "coil"])
def test_loaded_model_drives_in_degrees_from_plain_observations(runs, method):
    stem, _, _ = runs[method]
    driver = load_policy(str(stem) + ".zip")
    env = ConeTrackEnv(tracks="kidney")
    obs, info = env.reset(seed=0)
    for _ in range(5):
        a = driver.act(obs, info)
        assert isinstance(a, float) and -80 <= a <= 80
        obs, _, te, tr, info = env.step([a])
        if te or tr:
            break
    # what the trained network (SB3's own loader, on the training stack's observation) says, in degrees
    from stable_baselines3 import PPO

    from coil_lab.agents.envs import make_policy_env

    trained = PPO.load(str(stem) + ".zip", device="cpu")
    train_env = make_policy_env("kidney", ["centre"] if method == "coil" else [])
    wrapped, _ = train_env.reset(seed=0)
    obs, info = env.reset(seed=0)
    raw, _ = trained.predict(wrapped, deterministic=True)
    assert driver.act(obs, info) == pytest.approx(80.0 * float(np.clip(raw[0], -1, 1)), abs=1e-4)


def test_layout_mismatches_state_both_layouts(runs, tmp_path):
    ppo, coil = runs["ppo"][0], runs["coil"][0]
    coil_env = GuideObservation(ConeTrackEnv(tracks="oval"), ["centre"])
    two_env = GuideObservation(ConeTrackEnv(tracks="oval"), ["centre", "racing"])
    with pytest.raises(LayoutMismatch) as exc:
        load_policy(str(ppo) + ".zip", env=coil_env)
    assert "no guide" in str(exc.value) and "1 guide suggestion (centre)" in str(exc.value)
    with pytest.raises(LayoutMismatch) as exc:
        load_policy(str(coil) + ".zip", env=two_env)
    assert "1 guide suggestion (centre)" in str(exc.value) and "2 guide suggestions (centre, racing)" in str(exc.value)
    load_policy(str(coil) + ".zip", env=coil_env)  # the matching layout loads
    obs, info = coil_env.reset(seed=0)
    with pytest.raises(LayoutMismatch, match="21 numbers"):
        load_policy(str(coil) + ".zip").act(obs, info)  # an already-augmented observation
    with pytest.raises(LayoutMismatch) as exc:
        tiny("coil", coil, 512, guides=["centre", "racing"], resume=True)
    assert "(centre)" in str(exc.value) and "(centre, racing)" in str(exc.value)


def test_sigterm_writes_a_checkpoint_and_resume_keeps_the_step_count(tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, str(ROOT / "main.py"), "train", "--method", "coil", "--steps", "1000000", "--n-envs", "1",
           "--vec", "dummy", "--checkpoint-every", "128", "--set", "n_steps=64", "--set", "batch_size=64",
           "--set", "n_epochs=1", "--eval-tracks", "none", "--no-progress", "-o", str(out)]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ckpt = Path(str(out) + ".run") / "checkpoints" / "last.json"
    deadline = time.time() + 120
    while not ckpt.exists():
        assert proc.poll() is None, proc.communicate()[0]
        assert time.time() < deadline, "no checkpoint within 120 s"
        time.sleep(0.2)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    output = proc.communicate(timeout=60)[0]
    assert proc.returncode == 143, output
    assert "SIGTERM" in output and "--resume" in output
    state = json.loads((Path(str(out) + ".run") / "state.json").read_text())
    stopped = state["steps"]
    assert 0 < stopped < 1_000_000
    assert json.loads(ckpt.read_text())["steps"] == stopped
    assert not out.with_suffix(".zip").exists()  # no final model from an interrupted run
    cmd[cmd.index("1000000")] = str(stopped + 128)
    done = subprocess.run(cmd + ["--resume"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    state = json.loads((Path(str(out) + ".run") / "state.json").read_text())
    assert state["steps"] == stopped + 128
    assert json.loads(out.with_suffix(".json").read_text())["trained_steps"] == stopped + 128


def test_fresh_run_refuses_to_overwrite_and_resume_needs_a_run(runs, tmp_path):
    with pytest.raises(FileExistsError, match="--resume"):
        tiny("ppo", runs["ppo"][0], 256)
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        tiny("ppo", tmp_path / "nothing", 256, resume=True)
    with pytest.raises(ValueError, match="without a guide"):
        tiny("ppo", tmp_path / "x", 256, guides=["centre"])


def test_fast_preset_coil_learns_to_lap_an_unseen_track(tmp_path):
    """The fast preset's promise, on a small budget: COIL's best checkpoint laps a test track within 12k steps.

    In the classic world (5 m/s, 0.1 s steps: a lap is a few hundred steps), where 12k steps
    hold dozens of episodes. In the paper world a 3-lap episode alone is ~9,000 steps and COIL's first
    3-lap episode comes after ~80k steps (README), beyond a test's budget.
    """
    r = train_ppo("coil", ["centre"], steps=12288, seed=0, n_envs=2, out=tmp_path / "coil", vec="dummy",
                  tracks="classic-train", env_config={"world": "classic"},
                  eval_tracks="clover", eval_laps=1, stop_when_solved=True, progress=False, tensorboard=False)
    assert r.solved is not None, r.evals
    assert r.solved["step"] <= 12288 and r.steps < 12288 + 2048
    driver = load_policy(str(r.model_path))
    from tests.helpers import make_env, run_episode

    _, _, info, _ = run_episode(make_env(tracks="clover", laps=1, world="classic"), driver)
    assert info["is_success"]
    from coil_lab.env import GuideObservation

    with pytest.raises(ValueError, match="trained in the classic world and this is the paper world"):
        load_policy(str(r.model_path), env=GuideObservation(make_env(tracks="lagoon"), ["centre"]))


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3", "dqn"])
def test_a_drivers_own_predict_is_sb3s_predict_bit_for_bit(algo, tmp_path):
    """ModelDriver.predict skips what SB3's predict repeats every call; its actions are SB3's, exactly, for the
    shipped PPO-based models and tiny SAC, TD3 and DQN ones, deterministic and sampled."""
    import numpy as np
    import torch

    from coil_lab.agents.model_driver import ModelDriver
    from coil_lab.cli import main

    if algo == "ppo":
        paths = ["models/ppo.zip", "models/coil.zip"]
    else:
        out = tmp_path / algo
        assert main(["train", "--method", "coil", "--algo", algo, "--set", "learning_starts=20", "--steps", "40",
                     "--n-envs", "1", "--vec", "dummy", "--eval-tracks", "none", "--no-progress", "-o", str(out)]) == 0
        paths = [str(out) + ".zip"]
    rng = np.random.default_rng(0)
    for path in paths:
        for deterministic in (True, False):
            driver = ModelDriver.load(path, deterministic=deterministic)
            xs = rng.uniform(-1, 1, (50, driver.layout.size)).astype(np.float32)
            torch.manual_seed(1)
            ours = [driver.predict(x) for x in xs]
            torch.manual_seed(1)
            theirs = [driver.model.predict(x, deterministic=deterministic)[0] for x in xs]
            for a, b in zip(ours, theirs, strict=True):
                assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b), (path, deterministic)
