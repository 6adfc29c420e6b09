"""The reproduction sweep end to end at smoke scale: every table, the figure, verdicts; kill and resume; Ray."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _reproduce(out, *extra, **popen):
    cmd = [sys.executable, str(ROOT / "main.py"), "reproduce", "--scale", "smoke", "--out", str(out),
           "--workers", "2", "--quiet", *extra]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True, **popen)


def _states(out):
    try:
        return json.loads((Path(out) / "manifest.json").read_text())["state"]
    except (OSError, json.JSONDecodeError):
        return {}


def _as_if_killed(out):
    """What a SIGKILL leaves when the sweep was faster than the test: results of the later half gone, their
    runs marked running in the manifest (as a killed sweep leaves them)."""
    manifest = json.loads((Path(out) / "manifest.json").read_text())
    runs = sorted((k for k in manifest["state"] if (Path(out) / "runs" / k / "result.json").exists()),
                  key=lambda k: (Path(out) / "runs" / k / "result.json").stat().st_mtime_ns)
    for k in runs[len(runs) // 2:]:
        (Path(out) / "runs" / k / "result.json").unlink()
        manifest["state"][k]["state"] = "running"
    (Path(out) / "manifest.json").write_text(json.dumps(manifest))


@pytest.mark.slow
def test_smoke_sweep_killed_midway_then_completed_without_redoing_runs(tmp_path):
    out = tmp_path / "smoke"
    proc = _reproduce(out)
    deadline = time.time() + 240
    while time.time() < deadline:  # kill as soon as one run is done (not at a count a fast machine may pass)
        if any(v["state"] == "done" for v in _states(out).values()) or proc.poll() is not None:
            break
        time.sleep(0.05)
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)  # the whole process group, workers included
        proc.wait()
    else:  # the sweep finished between two looks: leave the folder as a kill would have
        assert proc.returncode == 0, proc.stdout.read()
        _as_if_killed(out)
    finished = {k: (out / "runs" / k / "result.json").stat().st_mtime_ns
                for k, v in _states(out).items() if (out / "runs" / k / "result.json").exists()}
    assert finished and len(finished) < len(_states(out))

    proc = _reproduce(out)
    output, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, output
    states = _states(out)
    assert all(v["state"] == "done" for v in states.values()), states
    for run_id, mtime in finished.items():  # finished runs were not redone
        assert (out / "runs" / run_id / "result.json").stat().st_mtime_ns == mtime, run_id
        assert states[run_id]["attempts"] == 1

    report = (out / "report.md").read_text()
    for heading in ("## Table 1", "## Table 2", "## Figure 6", "## Behavioral Cloning", "## Verdicts",
                    "## Steps to the first 3-lap episode", "| leave one training track out (mean over 2 tracks) |",
                    "| random 20 % of the pairs |", "![Figure 6 over the whole run](figure6-full.png)",
                    "| claim of the paper | verdict | evidence | the paper |"):
        assert heading in report
    from coil_lab.experiments.verdicts import CLAIM_BC, CLAIM_FIRST

    for claim in (CLAIM_FIRST, CLAIM_BC):
        assert f"| {claim} | **" in report
    for driver in ("Guide policy", "OIL (BC)", "RL (PPO)", "| COIL |"):
        assert driver in report
    assert "| COIL reaches a higher max average episode reward than RL in training (Table 1) | **" in report
    assert (out / "figure6.png").stat().st_size > 1000
    # PPO's diagnostics beside Figure 6, from each training run's iterations.csv (issue 29)
    assert "![PPO's diagnostics per update](diagnostics.png)" in report
    assert (out / "diagnostics.png").stat().st_size > 1000
    results = json.loads((out / "results.json").read_text())
    assert len(results["table1"]["rl_values"]) == 2 and len(results["table1"]["coil_values"]) == 2
    assert set(results["table2_test"]["rows"]) == {"guide", "oil", "rl", "coil"}
    assert results["config"]["scale"] == "smoke" and "torch" in results["config"]["versions"]

    # The report command rebuilds the same report from the folder alone.
    subprocess.run([sys.executable, str(ROOT / "main.py"), "report", str(out)], check=True, cwd=ROOT,
                   capture_output=True)
    assert (out / "report.md").read_text() == report


def test_changed_settings_are_refused_for_an_existing_folder(tmp_path):
    from coil_lab.experiments.config import build_config
    from coil_lab.experiments.manifest import Manifest
    from coil_lab.experiments.sweep import plan

    cfg = build_config("smoke")
    Manifest(tmp_path, cfg.to_dict(), plan(cfg))
    other = build_config("smoke", {"seeds": 3})
    with pytest.raises(ValueError, match=r"different settings \(seeds: 2 -> 3\)"):
        Manifest(tmp_path, other.to_dict(), plan(other))


def test_config_overrides_and_errors(tmp_path):
    from coil_lab.experiments.config import build_config

    f = tmp_path / "sweep.json"
    f.write_text(json.dumps({"seeds": 4, "trials": 3}))
    cfg = build_config("quick", {"trials": 7}, str(f))
    assert (cfg.seeds, cfg.trials, cfg.preset) == (4, 7, "fast")
    f.write_text(json.dumps({"seedz": 4}))
    with pytest.raises(ValueError, match="unknown sweep setting.*seedz"):
        build_config("quick", None, str(f))
    assert build_config("paper").steps == 2_000_000 and build_config("paper").seeds == 6


@pytest.mark.slow
def test_ray_backend_smoke_sweep(tmp_path):
    pytest.importorskip("ray", reason="Ray is optional (requirements-cluster.txt); the Ray backend is not installed")
    from coil_lab.experiments.backends import RayBackend
    from coil_lab.experiments.config import build_config
    from coil_lab.experiments.sweep import run_sweep

    cfg = build_config("smoke", {"trials": 1})
    manifest = run_sweep(cfg, tmp_path / "ray", RayBackend(workers=2), progress=False)
    assert all(v["state"] == "done" for v in manifest.state.values()), manifest.state
    assert len(list((tmp_path / "ray" / "runs").glob("train-*/result.json"))) == 4


def test_iteration_rewards_average_per_iteration_and_drop_superseded_rows(tmp_path):
    from coil_lab.experiments.tasks import iteration_rewards

    log = tmp_path / "episodes.csv"
    rows = [(50, 1.0), (90, 3.0), (120, 5.0), (190, 7.0),  # first attempt, killed after step 190
            (150, 6.0), (200, 8.0), (260, 10.0)]  # resumed from the checkpoint at 100
    log.write_text("step,reward\n" + "".join(f"{s},{r}\n" for s, r in rows))
    t, r = iteration_rewards(log, 100)
    assert t == [100, 200, 300]
    # 190 is superseded by the resumed attempt's 150; 120 (before the first new row) is kept.
    assert r == pytest.approx([2.0, (5.0 + 6.0 + 8.0) / 3, 10.0])


def test_a_second_sweep_into_a_folder_being_written_is_refused_in_one_line_before_it_reads_anything(tmp_path, capsys):
    from coil_lab.agents.runlock import RunLock
    from coil_lab.cli import main

    with RunLock(tmp_path, what="sweep"):  # the first sweep (its lock is all that matters here)
        assert main(["reproduce", "--scale", "smoke", "--out", str(tmp_path), "--workers", "1"]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "is being written by another sweep" in err and f"pid {os.getpid()}" in err, err
        assert not (tmp_path / "manifest.json").exists()
    assert not (tmp_path / "lock").exists()  # released: the next sweep may start
