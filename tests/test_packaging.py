"""Packaging: declared dependencies admit the pinned ones, data is found through one function, and the core
layers load no pygame when imported (the import contracts themselves run in .ci/run with import-linter)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest
from packaging.requirements import Requirement

tomllib = pytest.importorskip("tomllib", reason="tomllib is in the standard library from Python 3.11")

ROOT = Path(__file__).resolve().parents[1]


def _pins() -> dict:
    pins = {}
    for line in (ROOT / "requirements.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if "==" in line:
            name, version = line.split("==")
            pins[re.sub(r"[-_.]+", "-", name.lower())] = version
    return pins


def test_declared_dependencies_admit_every_pinned_version():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = _pins()
    declared = [Requirement(r) for r in project["dependencies"]]
    declared += [Requirement(r) for extra in project["optional-dependencies"].values() for r in extra]
    for req in declared:
        name = re.sub(r"[-_.]+", "-", req.name.lower())
        if name in pins:
            assert req.specifier.contains(pins[name], prereleases=True), (str(req), pins[name])
    runtime = {re.sub(r"[-_.]+", "-", Requirement(r).name.lower()) for r in project["dependencies"]}
    assert {"numpy", "pymunk", "gymnasium", "stable-baselines3", "torch", "scikit-learn", "skops"} <= runtime
    torch = next(r for r in declared if r.name == "torch")
    assert torch.specifier.contains("2.13.0") and not torch.specifier.contains("2.14.0")
    assert set(project["optional-dependencies"]) >= {"app", "cluster", "lessons"}
    assert project["scripts"]["coil-lab"] == "coil_lab.cli:main"


def test_data_is_found_through_one_function(tmp_path, monkeypatch):
    from coil_lab.tracks.library import data_dir, models_dir, track_names, tracks_dir

    assert tracks_dir() == data_dir("tracks") and (tracks_dir() / "sets.json").exists()
    assert models_dir() == data_dir("models")
    (tmp_path / "sets.json").write_text('{"train": [], "test": []}')
    monkeypatch.setenv("COIL_LAB_TRACKS", str(tmp_path))
    assert tracks_dir() == tmp_path and track_names() == []
    with pytest.raises(ValueError):
        data_dir("nonsense")


@pytest.mark.parametrize("layer", ["coil_lab.sim", "coil_lab.tracks", "coil_lab.perception", "coil_lab.env",
                                   "coil_lab.guides"])
@pytest.mark.slow
def test_core_layers_import_no_pygame_app_or_editor_at_module_level(layer):
    code = (f"import sys, {layer}; bad = [m for m in sys.modules if m.split('.')[0] in ('pygame', 'pygame_gui', "
            "'track_editor') or m.startswith('coil_lab.app')]; print(bad); sys.exit(1 if bad else 0)")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr


@pytest.mark.slow
def test_guides_build_bc_guides_only_through_agents():
    code = ("import sys; from coil_lab.guides import guide_from_spec\n"
            "try:\n    guide_from_spec('bc:models/bc')\nexcept ValueError as e:\n    print(e)\n"
            "assert not any(m.startswith('coil_lab.agents') for m in sys.modules), 'guides imported agents'\n")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "coil_lab.agents" in done.stdout, done.stdout + done.stderr
