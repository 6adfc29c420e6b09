import json

import numpy as np
import pytest

from coil_lab.agents import load_policy
from coil_lab.agents.bc import BCDriver, collect_demos, load_demos, save_demos, train_bc
from coil_lab.guides import CentreGuide
from tests.helpers import make_env, run_episode


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    path = tmp_path_factory.mktemp("bc") / "demos.npz"
    d = collect_demos("centre", "kidney,oval", laps=1)
    save_demos(path, d)
    return path


def test_demos_are_the_guides_pairs(demos):
    d = load_demos(demos)
    n = d["meta"]["pairs"]
    assert d["observations"].shape == (n, 20) and d["actions"].shape == (n,)
    assert d["meta"]["tracks"] == ["kidney", "oval"] and all(e["crash"] is None for e in d["meta"]["episodes"])
    assert n == sum(e["steps"] for e in d["meta"]["episodes"])
    env = make_env(tracks="kidney", laps=1)
    obs, info = env.reset(seed=0, options={"track": "kidney"})
    np.testing.assert_array_equal(d["observations"][0], obs)
    assert d["actions_deg"][0] == pytest.approx(CentreGuide().act(obs, info), abs=1e-4)
    np.testing.assert_allclose(d["actions"], np.clip(d["actions_deg"], -80, 80) / 80, atol=1e-6)


def test_bc_fits_saves_with_skops_and_reloads_to_identical_predictions(demos, tmp_path):
    r = train_bc(demos, tmp_path / "bc", n_estimators=8, min_samples_leaf=3)
    assert r.model_path.suffix == ".skops" and (tmp_path / "bc.json").exists()
    assert r.test_pairs > 0 and r.mse_test < r.mse_zero / 5  # it learned much more than "steer straight"
    meta = json.loads((tmp_path / "bc.json").read_text())
    assert meta["method"] == "bc" and meta["metrics"]["mse_test"] == pytest.approx(r.mse_test)
    X = load_demos(demos)["observations"]
    a = BCDriver.load(tmp_path / "bc.skops")
    b = load_policy(f"bc:{tmp_path / 'bc'}")
    c = load_policy(str(tmp_path / "bc.skops"))
    np.testing.assert_array_equal(a.forest.predict(X), b.forest.predict(X))
    walked = np.array([c.predict_normalised(x) for x in X[::7]])
    np.testing.assert_allclose(walked, a.forest.predict(X[::7]), rtol=0, atol=1e-12)
    assert b.act(X[0], {}) == pytest.approx(80 * a.forest.predict(X[:1])[0], abs=1e-9)


def test_bc_drives_and_serves_as_a_guide(demos, tmp_path):
    train_bc(demos, tmp_path / "bc", n_estimators=8, min_samples_leaf=3)
    _, _, info, _ = run_episode(make_env(tracks="kidney", laps=1), load_policy(f"bc:{tmp_path / 'bc'}"))
    assert info["is_success"]
    from coil_lab.env import ConeTrackEnv, GuideObservation

    env = GuideObservation(ConeTrackEnv(tracks="kidney"), [f"bc:{tmp_path / 'bc'}"])
    obs, info = env.reset(seed=0)
    assert obs.shape == (21,) and info["guide_actions"][0] == pytest.approx(obs[20] * 80, abs=1e-4)


@pytest.mark.parametrize("payload, message", [("fraction", "refusing to load types"), ("dict", "not a RandomForest")])
def test_bc_loading_refuses_unexpected_contents(tmp_path, payload, message):
    from fractions import Fraction

    import skops.io as sio

    sio.dump({"x": Fraction(1, 3)} if payload == "fraction" else {"x": 1.0}, tmp_path / "evil.skops")
    (tmp_path / "evil.json").write_text(json.dumps({"format": "coil-lab-model", "version": 1, "method": "bc",
                                                    "algorithm": "RandomForest", "observation": {},
                                                    "action": {}}))
    with pytest.raises(ValueError, match=message):
        BCDriver.load(tmp_path / "evil.skops")


def test_a_forest_coil_lab_could_not_load_again_is_refused_before_anything_is_written(demos, tmp_path, monkeypatch):
    import coil_lab.agents.bc as bc
    from coil_lab.cli import main

    with pytest.raises(ValueError, match=r"1001 trees: COIL Lab reads forests of 1\.\.1000 trees"):
        train_bc(demos, tmp_path / "many", n_estimators=1001)
    monkeypatch.setattr(bc, "MAX_NODES", 50)  # as if the forest outgrew what the loader reads
    with pytest.raises(ValueError, match=r"the fitted forest: .*at most 50.*fewer trees \(--trees\) or a larger --min-samples-leaf"):
        train_bc(demos, tmp_path / "big", n_estimators=4, min_samples_leaf=1)
    assert not list(tmp_path.iterdir())  # no model, no metadata, no temporary file
    assert main(["train", "--method", "bc", "--trees", "1001", "-o", str(tmp_path / "cli")]) == 2
