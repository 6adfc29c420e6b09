"""Studies: experiments beyond the paper's results section, one command each (``python main.py study NAME``).

``STUDIES`` maps a study's name to its module. Every study module has

* ``DESCRIPTION``: one line saying what it measures;
* ``run(scale, out, workers) -> Path``: runs (or continues) the study at
  ``scale`` (``smoke``: seconds, for CI; ``quick``: minutes to tens of minutes on
  2 cores; ``full``: hours) in the folder ``out`` on ``workers`` processes and
  writes ``out/report.md`` and ``out/results.json``; it returns the report's path.

A study is a set of runs (:mod:`coil_lab.experiments.studies.common`): each run
writes ``out/runs/<id>/result.json`` last, so re-running the same command skips
what is done, and every run is seeded.
"""

from __future__ import annotations

import importlib
from types import ModuleType

STUDIES: dict[str, str] = {
    "ablation": "coil_lab.experiments.studies.ablation",
    "listening": "coil_lab.experiments.studies.listening",
    "guide-quality": "coil_lab.experiments.studies.guide_quality",
    "methods": "coil_lab.experiments.studies.methods",
    "algorithms": "coil_lab.experiments.studies.algorithms",
    "trainable-guide": "coil_lab.experiments.studies.trainable_guide",
    "lunar": "coil_lab.experiments.studies.lunar",
    "stability": "coil_lab.experiments.studies.stability",
}

SCALE_NAMES = ("smoke", "quick", "full")


def load_study(name: str) -> ModuleType:
    """The study module called ``name``; a one-line ``ValueError`` for an unknown or missing one."""
    if name not in STUDIES:
        raise ValueError(f"unknown study {name!r}; known studies: {', '.join(STUDIES)}")
    try:
        return importlib.import_module(STUDIES[name])
    except ModuleNotFoundError as exc:
        if exc.name == STUDIES[name]:
            raise ValueError(f"study {name!r} is not available in this COIL Lab yet") from None
        raise


def available() -> dict[str, str]:
    """Each study's name and description (``"(not available yet)"`` for one whose module is missing)."""
    out = {}
    for name in STUDIES:
        try:
            out[name] = str(load_study(name).DESCRIPTION)
        except ValueError:
            out[name] = "(not available yet)"
    return out
