"""Loading a model file never runs code, and every bad model file is refused with one line.

The crafted files come from ``benchmarks/fuzz_inputs.py`` (the same generators
the fuzzing benchmark uses), made from a model freshly trained here.
"""

import importlib.util
import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from coil_lab.agents import load_policy
from coil_lab.agents.modelfile import ModelFileError

ROOT = Path(__file__).resolve().parents[1]


def _fuzz():
    spec = importlib.util.spec_from_file_location("fuzz_inputs", ROOT / "benchmarks" / "fuzz_inputs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


fuzz = _fuzz()


@pytest.fixture(scope="module")
def crafted(tmp_path_factory):
    base = tmp_path_factory.mktemp("models")
    model = fuzz.tiny_model(base / "base" / "coil")
    forest = fuzz.tiny_forest(base / "base" / "bc")
    marker = base / "PWNED"
    return model, forest, marker, fuzz.craft_models(model, forest, base / "crafted", marker)


@pytest.mark.slow
def test_a_freshly_trained_model_loads_without_sb3_and_predicts_as_sb3_does(crafted):
    from stable_baselines3 import PPO

    model, _, _, _ = crafted
    driver = load_policy(str(model))
    assert type(driver.model).__name__ == "ActorCriticPolicy"  # a policy, not an unpickled algorithm
    sb3 = PPO.load(str(model), device="cpu")  # our own file, so trusted here: the reference
    x = np.random.default_rng(0).uniform(-1, 1, (40, driver.layout.size)).astype(np.float32)
    ours = np.array([driver.model.predict(v, deterministic=True)[0] for v in x])
    theirs = np.array([sb3.predict(v, deterministic=True)[0] for v in x])
    np.testing.assert_array_equal(ours, theirs)


def test_the_payload_is_real_plain_sb3_would_run_it(crafted):
    from stable_baselines3 import PPO

    _, _, marker, cases = crafted
    path = next(p for name, p, _ in cases if name == "payload-data-lr_schedule")
    marker.unlink(missing_ok=True)
    try:
        PPO.load(str(path), device="cpu")
    except Exception:  # noqa: BLE001 - the payload returns None in place of a schedule; it has run by then
        pass
    assert marker.exists(), "the crafted pickle did not run under SB3's own load: the other tests prove nothing"
    marker.unlink()


def test_every_crafted_model_is_refused_in_one_line_or_loads_without_running_anything(crafted):
    _, _, marker, cases = crafted
    assert len(cases) > 80
    wrong = []
    for name, path, expect in cases:
        marker.unlink(missing_ok=True)
        try:
            load_policy(str(path))
            got, message = "load", ""
        except ValueError as exc:  # ModelFileError, LayoutMismatch: the one-line kinds
            got, message = "refuse", str(exc)
        if marker.exists():
            wrong.append(f"{name}: THE PAYLOAD RAN")
        if got != expect:
            wrong.append(f"{name}: expected {expect}, got {got}")
        if got == "refuse" and ("\n" in message or str(path.stem) not in message and "nonexistent" not in message):
            wrong.append(f"{name}: message is not one line naming the file: {message!r}")
    assert not wrong, "\n".join(wrong)


def test_eval_and_watch_give_one_line_for_a_lying_model(crafted, tmp_path, capsys):
    from coil_lab.cli import main

    _, _, marker, cases = crafted
    for name in ("meta-action-low-eq-high", "payload-extra-key-evil", "shape-mismatch", "bc-forest-40-inputs"):
        path = next(p for n, p, _ in cases if n == name)
        rc = main(["eval", "--policy", str(path), "--tracks", "kidney", "--trials", "1", "--laps", "1",
                   "--workers", "1"])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and err.startswith("error: ") and "\n" not in err, (name, err)
    assert not marker.exists()


def test_watch_never_stops_on_a_bad_model(crafted, tmp_path, capsys):
    from coil_lab.app.driver_choices import load_driver
    from coil_lab.cli import main

    _, _, _, cases = crafted
    path = next(p for n, p, _ in cases if n == "bc-forest-40-inputs")
    choice = load_driver(str(path))  # what the app does with --policy: a note, and the centre guide drives
    assert choice.driver is not None and "40 inputs" in choice.note and "centre guide" in choice.note
    rc = main(["watch", "--policy", str(path), "--track", "kidney", "--record", str(tmp_path / "w.gif"),
               "--frames", "2"])
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error")]
    assert rc == 2 and len(err) == 1 and "40 inputs" in err[0]  # a recording refuses rather than misleads


def test_saved_files_are_still_plain_sb3_files(crafted):
    model, _, _, _ = crafted
    with zipfile.ZipFile(model) as zf:
        data = json.loads(zf.read("data"))
        assert "policy.pth" in zf.namelist() and ":serialized:" in json.dumps(data["lr_schedule"])
    import torch

    with zipfile.ZipFile(model) as zf:
        state = torch.load(io.BytesIO(zf.read("policy.pth")), weights_only=True)
    assert all(isinstance(v, torch.Tensor) for v in state.values())


@pytest.mark.parametrize("name", ["coil", "ppo", "bc"])
def test_shipped_models_load_safely(name):
    path = ROOT / "models" / (f"{name}.skops" if name == "bc" else f"{name}.zip")
    if not path.exists():
        pytest.skip(f"{path} not shipped")
    driver = load_policy(str(path))
    if name == "bc":
        assert -80 <= driver.act(np.zeros(20, np.float32), {}) <= 80
    else:
        x = np.zeros(driver.layout.size, np.float32)
        assert -1 <= float(driver.model.predict(x, deterministic=True)[0][0]) <= 1


def test_refusal_is_a_model_file_error_naming_the_file(tmp_path):
    bad = tmp_path / "x.zip"
    bad.write_bytes(b"PK\x03\x04 not really")
    (tmp_path / "x.json").write_text(json.dumps({"format": "coil-lab-model", "version": 1, "method": "ppo",
                                                 "algorithm": "PPO", "observation": {"base_size": 20, "guides": []},
                                                 "action": {"kind": "box", "low": -1, "high": 1, "low_deg": -80,
                                                            "high_deg": 80}}))
    with pytest.raises(ModelFileError, match=r"x\.zip: not a model zip"):
        load_policy(str(bad))


# ---------------------------------------------------------------------- issue 21: hostile files (the corpus)
CORPUS = ROOT / "tests" / "corpus" / "models"
MANIFEST = json.loads((CORPUS / "manifest.json").read_text())


def _hostile():
    spec = importlib.util.spec_from_file_location("make_hostile", ROOT / "tests" / "corpus" / "make_hostile.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("case", MANIFEST, ids=[c["name"] for c in MANIFEST])
def test_hostile_corpus_each_refused_in_one_line(case):
    path = CORPUS / case["file"]
    if case["expect"] == "load":
        driver = load_policy(str(path))
        x = np.zeros(20, np.float32)
        act = driver.act(x, {}) if hasattr(driver, "forest") else driver.model.predict(x, deterministic=True)[0]
        assert np.all(np.isfinite(act))
        return
    with pytest.raises(ModelFileError) as err:
        load_policy(str(path))
    message = str(err.value)
    assert "\n" not in message and case["file"] in message and case["expect"] in message, message


def test_the_corpus_lists_every_kind_the_issue_names():
    names = {c["name"] for c in MANIFEST}
    for kind in ("deflated-storage", "pickle-opcode-flood", "sac-net-arch-bomb", "tensor-float8", "tensor-meta",
                 "tensor-nested", "tensor-sparse-coo", "tensor-sparse-csr", "tensor-float64-1e300",
                 "schema-bomb", "tree-too-deep", "max-depth-0"):
        assert any(kind in n for n in names), kind


def test_a_skops_file_with_thousands_of_members_is_refused_before_skops_reads_it(tmp_path):
    path = _hostile().many_members_skops(CORPUS / "bc-base.skops", tmp_path / "many.skops")
    path.with_suffix(".json").write_text((CORPUS / "bc-base.json").read_text())
    with pytest.raises(ModelFileError, match=r"many\.skops: refusing the BC model file: the archive lists 5\d+ "
                                             r"members; at most 4096"):
        load_policy(str(path))


def test_the_walker_is_sized_per_tree_and_predicts_as_sklearn():
    from coil_lab.agents.bc import BCDriver, ForestWalker

    driver = BCDriver.load(CORPUS / "bc-base")
    walker = ForestWalker(driver.forest)
    assert walker.left.shape == (sum(e.tree_.node_count for e in driver.forest.estimators_),)
    x = np.random.default_rng(1).uniform(-1, 1, (30, 20)).astype(np.float32)
    np.testing.assert_allclose([walker.predict_one(v) for v in x], driver.forest.predict(x.astype(np.float64)))


# ---------------------------------------------------------------------- special files: refused, never blocking
@pytest.fixture
def no_hang():
    import signal

    def alarm(*_):
        raise AssertionError("blocked: a special file was opened for reading and waited")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(60)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def _specials(tmp_path):
    import os
    import socket

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(tmp_path / "sock"))
    return {"fifo": fifo, "zero": Path("/dev/zero"), "urandom": Path("/dev/urandom"), "sock": tmp_path / "sock"}, sock


@pytest.mark.parametrize("target", ["fifo", "zero", "urandom", "sock"])
def test_model_metadata_that_is_a_special_file_is_refused_in_one_line(tmp_path, target, no_hang):
    import shutil

    specials, sock = _specials(tmp_path)
    model = tmp_path / "m.zip"
    shutil.copyfile(CORPUS / "sb3-base.zip", model)
    (tmp_path / "m.json").symlink_to(specials[target])
    with pytest.raises(ModelFileError) as err:
        load_policy(str(model))
    sock.close()
    assert "not a regular file" in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("suffix", [".zip", ".skops"])
@pytest.mark.parametrize("target", ["fifo", "zero"])
def test_a_model_file_that_is_a_special_file_is_refused(tmp_path, suffix, target, no_hang):
    specials, sock = _specials(tmp_path)
    (tmp_path / f"m{suffix}").symlink_to(specials[target])
    base = "sb3-base.json" if suffix == ".zip" else "bc-base.json"
    (tmp_path / "m.json").write_text((CORPUS / base).read_text())
    with pytest.raises(ModelFileError, match="regular file"):
        load_policy(str(tmp_path / f"m{suffix}"))
    sock.close()


def test_cli_refuses_fifo_track_and_demos_and_policy_in_one_line(tmp_path, capsys, no_hang):
    import os

    from coil_lab.cli import main

    fifo = tmp_path / "track.json"
    os.mkfifo(fifo)
    demos = tmp_path / "demos.npz"
    os.mkfifo(demos)
    (tmp_path / "zero.json").symlink_to("/dev/zero")
    runs = [["demo", "--track", str(fifo), "--laps", "1"],
            ["eval", "--policy", "guide:centre", "--tracks", str(fifo), "--trials", "1", "--laps", "1",
             "--workers", "1"],
            ["tracks", "show", str(tmp_path / "zero.json")],
            ["train", "--method", "bc", "--demos", str(demos), "-o", str(tmp_path / "bc")]]
    for argv in runs:
        rc = main(argv)
        err = capsys.readouterr().err.strip()
        assert rc == 2 and err.startswith("error") and "\n" not in err and "not a regular file" in err, (argv, err)
    assert not (tmp_path / "bc.skops").exists()


# ---------------------------------------------------------------------- full-scale bombs: time and memory
_MEASURE = r"""
import json, sys, time
import stable_baselines3, torch  # noqa: the imports are timed apart (minutes on a loaded machine)
from coil_lab.agents import load_policy
t = time.time()
try:
    load_policy(sys.argv[1])
    out = "loaded"
except ValueError as exc:
    out = str(exc)
hwm = [int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:")][0]
print(json.dumps({"message": out, "s": time.time() - t, "rss_mb": hwm / 1024}))
"""


def measure_load(path) -> dict:
    """Load ``path`` in a fresh process: its one-line message, seconds and peak resident memory (VmHWM:
    ``ru_maxrss`` would carry the parent's peak across fork and exec)."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _MEASURE, str(path)], capture_output=True, text=True, timeout=300,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_large_bombs_are_refused_within_90_s_and_2_gb(tmp_path):
    """A 1 GiB deflated storage in policy.pth (a few KB on disk; the issue's 3.5 GB one took 52 s and 3.5 GB
    before); benchmarks/hostile_models.py runs every kind at the issue's full sizes."""
    make = _hostile()
    state = make._torch_bytes(make.base_state())
    bomb = tmp_path / "bomb.zip"
    make._zip(bomb, make.sb3_members(make._deflated_storage(state, 2**30)))
    bomb.with_suffix(".json").write_text(json.dumps(make.META))
    r = measure_load(bomb)
    assert "is compressed" in r["message"] and r["s"] < 90 and r["rss_mb"] < 2048, r


@pytest.mark.parametrize("name", ["sb3-deflated-storage", "sb3-tensor-float8", "sb3-tensor-meta",
                                  "sb3-sac-net-arch-bomb", "bc-max-depth-0", "bc-schema-bomb"])
def test_eval_and_the_app_give_one_line_for_a_hostile_corpus_file(name, capsys):
    from coil_lab.app.driver_choices import load_driver
    from coil_lab.cli import main

    case = next(c for c in MANIFEST if c["name"] == name)
    path = CORPUS / case["file"]
    rc = main(["eval", "--policy", str(path), "--tracks", "kidney", "--trials", "1", "--laps", "1",
               "--workers", "1"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("error: ") and "\n" not in err and case["expect"] in err, err
    choice = load_driver(str(path))  # watch / compare: a note, and the centre guide drives
    assert choice.driver is not None and case["expect"] in choice.note and "centre guide" in choice.note
