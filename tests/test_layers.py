"""The ground floor: the layers contract covers every package, and no two modules import each other."""

from __future__ import annotations

import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    tomllib = pytest.importorskip("tomli")

# Module pairs that import each other, each inside a function, left for their owners (pyproject's ignore_imports
# says why). A new pair fails this test.
KNOWN_PAIRS: set = set()


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("coil_lab", "track_editor")


def _layers_contract() -> dict:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    contracts = config["tool"]["importlinter"]["contracts"]
    return next(c for c in contracts if c["type"] == "layers")


def test_the_layers_contract_names_every_package():
    named = {m.strip() for layer in _layers_contract()["layers"] for m in layer.split("|")}
    packages = {f"coil_lab.{p.stem}" for p in (ROOT / "coil_lab").iterdir()
                if (p.is_dir() and (p / "__init__.py").exists()) or (p.suffix == ".py" and p.stem != "__init__")}
    assert packages | {"track_editor"} <= named, sorted(packages - named)


def test_no_two_modules_import_each_other(graph):
    pairs = set()
    for module in graph.modules:
        for imported in graph.find_modules_directly_imported_by(module):
            if module in graph.find_modules_directly_imported_by(imported):
                pairs.add(tuple(sorted((module, imported))))
    assert pairs <= KNOWN_PAIRS, sorted(pairs - KNOWN_PAIRS)
