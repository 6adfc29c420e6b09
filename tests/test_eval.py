import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

from coil_lab.agents import load_policy
from coil_lab.agents.evaluate import EVAL_START_NOISE, evaluate
from coil_lab.env import ConeTrackEnv, EnvConfig
from tests.helpers import make_env, run_episode

ROOT = Path(__file__).resolve().parents[1]


def test_eval_cli_for_a_guide_is_reproducible(tmp_path):
    outs = []
    for i in range(2):
        path = tmp_path / f"e{i}.json"
        cmd = [sys.executable, str(ROOT / "main.py"), "eval", "--policy", "guide:centre", "--tracks", "kidney,oval",
               "--trials", "2", "--laps", "1", "--workers", "2", "--json", str(path)]
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        outs.append((done.stdout.replace(str(path), ""), json.loads(path.read_text())))
    assert outs[0] == outs[1]
    text, result = outs[0]
    assert "kidney" in text and "overall" in text and "±" in text
    assert result["overall"]["completion_rate"] == 1.0 and result["overall"]["crash_rate"] == 0.0
    assert set(result["per_track"]) == {"kidney", "oval"} and len(result["records"]) == 4
    kidney = result["per_track"]["kidney"]
    assert kidney["lap_time"]["n"] == 2 and kidney["lap_time"]["mean"] > 0
    # trials start from seeded perturbed poses, so they differ; each is what driving it by hand gives
    assert result["start_noise"] == EVAL_START_NOISE and not result["identical_trials"]
    assert kidney["reward"]["std"] > 0
    record = result["records"][0]
    config = dataclasses.replace(EnvConfig.from_dict(EVAL_START_NOISE), laps=1)
    _, total, info, _ = run_episode(ConeTrackEnv(tracks="kidney", config=config), load_policy("guide:centre"),
                                    seed=record["seed"], options={"track": "kidney"})
    assert record["track"] == "kidney" and record["reward"] == total and record["lap_times"][0] == pytest.approx(
        info["lap_times"][0], abs=1e-4)


@pytest.mark.slow
def test_identical_trials_are_said_to_be_identical():
    r = evaluate("guide:centre", "kidney", trials=2, laps=1, start_noise=False)
    assert r["identical_trials"] and r["records"][0]["reward"] == r["records"][1]["reward"]


@pytest.mark.slow
def test_noisy_trials_differ_but_are_seeded_and_independent_of_workers():
    a = evaluate("guide:noisy:0.05", "kidney", trials=3, laps=1, seed=4, workers=1)
    b = evaluate("guide:noisy:0.05", "kidney", trials=3, laps=1, seed=4, workers=3)
    assert a["records"] == b["records"]
    assert len({r["reward"] for r in a["records"]}) == 3
    c = evaluate("guide:noisy:0.05", "kidney", trials=3, laps=1, seed=5, workers=1)
    assert c["records"] != a["records"]


@pytest.mark.slow
def test_eval_errors_are_one_line(tmp_path):
    cmd = [sys.executable, str(ROOT / "main.py"), "eval", "--policy", str(tmp_path / "missing.zip")]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stderr.startswith("error:") and len(done.stderr.splitlines()) == 1


@pytest.mark.parametrize("name", ["coil", "ppo", "bc"])
def test_shipped_models_load_and_lap_a_test_track(name):
    path = {"coil": "models/coil.zip", "ppo": "models/ppo.zip", "bc": "models/bc.skops"}[name]
    if not (ROOT / path).exists():
        pytest.skip(f"{path} not shipped yet")
    driver = load_policy(str(ROOT / path))
    _, _, info, _ = run_episode(make_env(tracks="clover", laps=1), driver)
    assert info["is_success"], info["crash"]
