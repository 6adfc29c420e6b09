"""Resume is exact: an interrupted and resumed run gives the numbers of an uninterrupted one.

Also: checkpoints at every rollout (a short killed run keeps its progress), the logs truncated to the
checkpoint resumed, other settings refused, SubprocVecEnv workers that die with their trainer, and a
full disk that ends the run with one line.
"""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from coil_lab.agents.callbacks import RunCallback
from coil_lab.agents.resume_state import load_resume_state
from coil_lab.agents.training import train_ppo
from tests.helpers.processes import child_pids, process_alive

ROOT = Path(__file__).resolve().parents[1]
# Two environments, a noisy guide and random starts: every random generator a run has takes part.
SETTINGS = dict(seed=3, n_envs=2, vec="dummy", overrides={"n_steps": 64, "batch_size": 64, "n_epochs": 2},
                best_window=2, eval_tracks="kidney", eval_laps=1, progress=False, tensorboard=False,
                env_config={"start_noise_m": 0.2, "start_noise_deg": 3.0})
GUIDES = ["noisy:0.1"]


def _rows(path, drop=("wall_s", "eval_s")):
    with open(path, newline="") as fh:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(fh)]


def _same_run(a: Path, b: Path):
    ra, rb = Path(str(a) + ".run"), Path(str(b) + ".run")
    assert _rows(ra / "episodes.csv") == _rows(rb / "episodes.csv")
    assert _rows(ra / "evals.csv") == _rows(rb / "evals.csv")
    _same_iterations(ra, rb)
    sa, sb = (load_resume_state(r / "checkpoints" / "last.resume.pt") for r in (ra, rb))
    for part in ("policy", "optimizers", "variables"):
        flat_a, flat_b = _flatten(sa[part]), _flatten(sb[part])
        assert flat_a.keys() == flat_b.keys()
        for k in flat_a:
            assert _equal(flat_a[k], flat_b[k]), (part, k)
    assert torch.equal(sa["torch_rng"], sb["torch_rng"]) and torch.equal(sa["last_obs"], sb["last_obs"])
    meta_a, meta_b = ({k: v for k, v in s["meta"].items() if k not in ("wall_s", "run", "ep_info_buffer")}
                      for s in (sa, sb))
    assert meta_a == meta_b
    state_a, state_b = (json.loads((r / "state.json").read_text()) for r in (ra, rb))
    assert {k: v for k, v in state_a.items() if k != "wall_s"} == {k: v for k, v in state_b.items() if k != "wall_s"}


def _same_iterations(ra: Path, rb: Path):
    """PPO's diagnostics (on-policy runs only): one row per update, every update once, the same but for wall_s."""
    assert (ra / "iterations.csv").exists() == (rb / "iterations.csv").exists()
    if not (ra / "iterations.csv").exists():
        assert not (ra / "checkpoints" / "best-iteration.zip").exists()  # off-policy: neither
        return
    iterations = _rows(ra / "iterations.csv")
    updates = [int(r["update"]) for r in iterations]
    assert len(updates) >= 2 and updates == list(range(1, len(updates) + 1))
    rollout = int(iterations[0]["step"])
    assert [int(r["step"]) for r in iterations] == [rollout * u for u in updates]
    assert all(r["approx_kl"] and r["value_loss"] and r["sigma_deg"] for r in iterations)
    assert iterations == _rows(rb / "iterations.csv")
    assert (ra / "checkpoints" / "best-iteration.zip").exists() and (rb / "checkpoints" / "best-iteration.zip").exists()


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _equal(x, y):
    if isinstance(x, torch.Tensor):
        return torch.equal(x, y)
    return x == y


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    out = tmp_path_factory.mktemp("straight") / "run"
    result = train_ppo("coil", GUIDES, steps=768, out=out, **SETTINGS)
    assert result.steps == 768 and result.interrupted is None
    return out


def test_a_run_continued_from_a_finished_shorter_run_equals_the_uninterrupted_run(straight, tmp_path):
    out = tmp_path / "run"
    assert train_ppo("coil", GUIDES, steps=384, out=out, **SETTINGS).steps == 384
    assert train_ppo("coil", GUIDES, steps=768, out=out, resume=True, **SETTINGS).steps == 768
    _same_run(straight, out)


def test_a_run_stopped_inside_a_rollout_resumes_exactly(straight, tmp_path, monkeypatch):
    """SIGTERM's path (the flag the signal handler sets), arriving at step 300: inside the third rollout."""
    original = RunCallback._on_step

    def on_step(self):
        if self.num_timesteps >= 300 and self.stop is not None:
            self.stop.signal = signal.SIGTERM
        return original(self)

    out = tmp_path / "run"
    monkeypatch.setattr(RunCallback, "_on_step", on_step)
    first = train_ppo("coil", GUIDES, steps=768, out=out, **SETTINGS)
    monkeypatch.setattr(RunCallback, "_on_step", original)
    assert first.interrupted == "SIGTERM" and first.steps == 256  # the last rollout boundary
    run = Path(str(out) + ".run")
    assert json.loads((run / "state.json").read_text())["steps"] == 256
    assert max(int(r["step"]) for r in _rows(run / "episodes.csv")) <= 300
    second = train_ppo("coil", GUIDES, steps=768, out=out, resume=True, **SETTINGS)
    assert second.steps == 768 and second.interrupted is None
    _same_run(straight, out)  # episodes.csv holds no row of the stopped attempt after step 256


def test_resume_with_other_settings_is_refused_listing_every_difference(straight, tmp_path):
    changed = dict(SETTINGS, seed=4, n_envs=1, tracks="oval")
    with pytest.raises(ValueError) as exc:
        train_ppo("coil", GUIDES, steps=1024, out=straight, resume=True, **changed)
    text = str(exc.value)
    assert "different settings" in text and "seed: 3 -> 4" in text and "n_envs: 2 -> 1" in text
    assert "tracks: 'train' -> 'oval'" in text and "\n" not in text


def test_a_short_run_checkpoints_every_rollout_by_default(tmp_path):
    steps = []
    original = RunCallback._on_rollout_start

    def spy(self):
        original(self)
        steps.append(self.checkpoint_steps)

    RunCallback._on_rollout_start = spy
    try:
        train_ppo("ppo", [], steps=256, out=tmp_path / "r", **dict(SETTINGS, eval_tracks=None))
    finally:
        RunCallback._on_rollout_start = original
    assert steps == [0, 128]  # every boundary (n_steps 64 x 2 envs), the first before any step


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_subprocess_workers_exit_when_the_trainer_is_killed(tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, str(ROOT / "main.py"), "train", "--method", "ppo", "--steps", "1000000", "--n-envs", "2",
           "--vec", "subproc", "--set", "n_steps=64", "--set", "batch_size=64", "--set", "n_epochs=1",
           "--eval-tracks", "none", "--no-progress", "-o", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = Path(str(out) + ".run") / "checkpoints" / "last.resume.pt"
    deadline = time.time() + 120
    while not ckpt.exists():
        assert proc.poll() is None and time.time() < deadline
        time.sleep(0.2)
    workers = child_pids(proc.pid)
    assert len(workers) >= 2
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10
    while any(process_alive(w) for w in workers) and time.time() < deadline:
        time.sleep(0.1)
    left = [w for w in workers if process_alive(w)]
    for w in left:
        os.kill(w, signal.SIGKILL)
    assert not left, "workers outlived their trainer"


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux") or os.geteuid() != 0, reason="mounts a small tmpfs")
def test_a_full_disk_ends_the_run_with_one_line(tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(disk)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        cmd = [sys.executable, str(ROOT / "main.py"), "train", "--method", "coil", "--steps", "100000",
               "--n-envs", "1", "--vec", "dummy", "--set", "n_steps=64", "--set", "batch_size=64",
               "--set", "n_epochs=1", "--eval-tracks", "none", "--no-progress", "-o", str(disk / "run")]
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert done.returncode == 2, done.stdout + done.stderr
        assert done.stderr.startswith("error: no space left") and len(done.stderr.splitlines()) == 1, done.stderr
        assert "Traceback" not in done.stdout + done.stderr
        leftovers = [p.name for p in (disk / "run.run" / "checkpoints").iterdir() if ".tmp" in p.name]
        assert not leftovers
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


@pytest.mark.slow
def test_jsrl_resumes_exactly_with_its_curriculum_where_it_stopped(tmp_path, monkeypatch):
    """A curriculum that moves within the run (the guide's horizon shrinks every 2 episodes): a run continued
    from a shorter one hands over where the uninterrupted run does."""
    from coil_lab.agents.jsrl import JumpStart

    monkeypatch.setattr(JumpStart.__init__, "__defaults__", (40, 4, 2, 0.0))  # start 40 steps, -10 every 2
    settings = {**SETTINGS, "n_envs": 1}
    straight = tmp_path / "straight"
    train_ppo("jsrl", ["centre"], steps=768, out=straight, **settings)
    out = tmp_path / "run"
    train_ppo("jsrl", ["centre"], steps=384, out=out, **settings)
    state = load_resume_state(Path(str(out) + ".run") / "checkpoints" / "last.resume.pt")
    (curriculum,) = [w for _i, w in state["meta"]["envs"][0]["wrappers"]]
    assert curriculum["horizon"] < 40  # it moved before the stop: a restart at 40 would differ
    train_ppo("jsrl", ["centre"], steps=768, out=out, resume=True, **settings)
    _same_run(straight, out)


def test_an_episode_start_does_not_walk_the_monitors_growing_episode_records():
    """Resumable looks for random generators at every reset; SB3's Monitor keeps a list entry per episode,
    and walking those made each reset of a long run cost more than the last."""
    from coil_lab.agents.envs import _generators, make_policy_env

    class Untouchable(list):
        def __iter__(self):
            raise AssertionError("the Monitor's episode records were walked")

    env = make_policy_env("kidney", ["centre", "noisy:0.2"], training=True)
    env.reset(seed=1)
    monitor = env.env
    for name in ("episode_returns", "episode_lengths", "episode_times"):
        setattr(monitor, name, Untouchable([1.0] * 1000))
    env.reset(seed=2)  # would raise if the walk went into the records
    assert sorted(p[-1] for p in _generators(env.env)) == ["_np_random", "_rng"]


# Off-policy: SAC and DQN keep a replay buffer, DQN a step counter and an exploration rate, and both sample
# random actions from the action space's own generator; the checkpoint holds all of it.
OFF_POLICY = dict(SETTINGS, overrides={"learning_starts": 40, "batch_size": 16, "buffer_size": 5000})


@pytest.mark.parametrize("algo", ["sac", "dqn"])
def test_an_off_policy_run_stopped_midway_resumes_exactly_with_its_replay_buffer(algo, tmp_path, monkeypatch):
    original = RunCallback._on_step

    def on_step(self):
        if self.num_timesteps >= 230 and self.stop is not None:
            self.stop.signal = signal.SIGTERM
        return original(self)

    straight = tmp_path / "straight"
    train_ppo("coil", GUIDES, steps=400, out=straight, algo=algo, checkpoint_every=100, **OFF_POLICY)
    out = tmp_path / "run"
    monkeypatch.setattr(RunCallback, "_on_step", on_step)
    first = train_ppo("coil", GUIDES, steps=400, out=out, algo=algo, checkpoint_every=100, **OFF_POLICY)
    monkeypatch.setattr(RunCallback, "_on_step", original)
    # the checkpoint before the stop: the first rollout boundary 100 steps after the last (SAC's rollouts
    # are 1 step x 2 envs, DQN's 4)
    assert first.interrupted == "SIGTERM" and first.steps == {"sac": 200, "dqn": 208}[algo]
    saved = load_resume_state(Path(str(out) + ".run") / "checkpoints" / "last.resume.pt")
    assert saved["meta"]["replay_buffer"]["pos"] == first.steps // 2  # a slot holds both environments' step
    assert saved["replay_buffer"]["observations"].shape[:2] == (first.steps // 2, 2)
    second = train_ppo("coil", GUIDES, steps=400, out=out, algo=algo, checkpoint_every=100, resume=True,
                       **OFF_POLICY)
    assert second.steps == 400
    _same_run(straight, out)
    sa, sb = (load_resume_state(Path(str(r) + ".run") / "checkpoints" / "last.resume.pt") for r in (straight, out))
    assert sa["replay_buffer"].keys() == sb["replay_buffer"].keys()
    for name, tensor in sa["replay_buffer"].items():
        assert torch.equal(tensor, sb["replay_buffer"][name]), name


def test_an_off_policy_run_checkpoints_every_10000_steps_by_default_not_every_single_step_rollout(tmp_path):
    from coil_lab.agents.run_folder import Run
    from coil_lab.agents.train_config import OFF_POLICY_CHECKPOINT_EVERY, TrainConfig, normalise

    config, derived = normalise(TrainConfig(method="coil", algo="sac", eval_tracks=None))
    assert Run(tmp_path / "r", config, derived).checkpoint_every == OFF_POLICY_CHECKPOINT_EVERY == 10_000
    config, derived = normalise(TrainConfig(method="coil", algo="ppo", eval_tracks=None))
    assert Run(tmp_path / "r", config, derived).checkpoint_every == 0  # every rollout


def test_a_resume_file_whose_replay_buffer_does_not_fit_is_one_line(tmp_path):
    out = tmp_path / "run"
    train_ppo("coil", GUIDES, steps=120, out=out, algo="sac", **OFF_POLICY)
    path = Path(str(out) + ".run") / "checkpoints" / "last.resume.pt"
    data = torch.load(path, weights_only=True)
    data["replay_buffer"]["actions"] = data["replay_buffer"]["actions"][:3]
    torch.save(data, path)
    with pytest.raises(ValueError) as exc:
        train_ppo("coil", GUIDES, steps=200, out=out, algo="sac", resume=True, **OFF_POLICY)
    text = str(exc.value)
    assert "\n" not in text and "last.resume.pt" in text and "actions" in text and "expected 60x2x1" in text


def _folder_bytes(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_a_foreign_resume_file_is_refused_in_one_line_and_the_run_folder_is_untouched(tmp_path):
    """A resume file copied from a run with another seed, or from another algorithm's run, is refused before
    anything in the run folder changes (issue 27)."""
    import shutil

    fast = dict(vec="dummy", n_envs=1, progress=False, tensorboard=False, eval_tracks=None)
    ppo = {"n_steps": 64, "batch_size": 64, "n_epochs": 1}
    train_ppo("coil", ["centre"], steps=192, out=tmp_path / "mine", seed=1, overrides=ppo, **fast)
    train_ppo("coil", ["centre"], steps=192, out=tmp_path / "other", seed=2, overrides=ppo, **fast)
    train_ppo("coil", ["centre"], steps=192, out=tmp_path / "sac", seed=1, algo="sac",
              overrides={"learning_starts": 32}, checkpoint_every=64, **fast)
    mine = tmp_path / "mine.run"
    for source, what in (("other", "seed 2, this run's 1"), ("sac", "algorithm 'sac', this run's 'ppo'")):
        shutil.copyfile(tmp_path / f"{source}.run" / "checkpoints" / "last.resume.pt",
                        mine / "checkpoints" / "last.resume.pt")
        before = _folder_bytes(mine)
        with pytest.raises(ValueError) as info:
            train_ppo("coil", ["centre"], steps=384, out=tmp_path / "mine", seed=1, overrides=ppo, resume=True,
                      **fast)
        message = str(info.value)
        assert "belongs to another run" in message and what in message and "\n" not in message
        assert _folder_bytes(mine) == before  # nothing written, nothing cut


def test_the_api_refuses_too_many_envs_and_steps_before_the_run_folder_exists(tmp_path):
    """``train_ppo(n_envs=1000)`` and a step count beyond the table's are refused before anything is written."""
    with pytest.raises(ValueError, match="n_envs must be a whole number 1..64"):
        train_ppo("ppo", [], steps=1000, n_envs=1000, out=tmp_path / "many", progress=False, tensorboard=False)
    with pytest.raises(ValueError, match="steps=100000000000: at most"):
        train_ppo("ppo", [], steps=10**11, out=tmp_path / "long", progress=False, tensorboard=False)
    assert not list(tmp_path.iterdir())


def test_sigterm_inside_a_long_update_stops_within_a_minibatch_and_the_run_resumes(tmp_path):
    """An update of 1000 epochs (about 40 s here; without the check between minibatches SIGTERM waited for all of
    it) answers SIGTERM between two minibatches: the trainer exits with 143 in seconds, at its last checkpoint
    (issue 27)."""
    out = tmp_path / "long"
    cmd = [sys.executable, "main.py", "train", "--method", "ppo", "--steps", "4096", "--n-envs", "1", "--vec", "dummy",
           "--eval-tracks", "none", "--set", "n_steps=1024", "--set", "batch_size=64", "--set", "n_epochs=1000",
           "-o", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    run = Path(str(out) + ".run")
    deadline = time.monotonic() + 120
    while not (run / "episodes.csv").exists():  # written at the first rollout's end: its update starts then
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()[-2000:]
        time.sleep(0.1)
    time.sleep(1.0)
    assert proc.poll() is None
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    code = proc.wait(timeout=60)
    took = time.monotonic() - t0
    assert code == 143, proc.stderr.read()[-2000:]
    assert took < 10.0, f"SIGTERM took {took:.1f} s to stop the update"
    assert json.loads((run / "state.json").read_text())["steps"] == 0  # the checkpoint before the first update
