"""Shared test set-up: no display is ever needed; the ``slow`` marker.

``python -m pytest -m "not slow"`` skips the tests that train, sweep or start subprocesses (aim: under a
minute). A test file marks its own slow tests with ``@pytest.mark.slow``; the ones listed in ``SLOW`` here
are marked for files whose owners have not done so yet (node-id prefixes).
"""

import os

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("OMP_NUM_THREADS", "1")

SLOW = (
    "tests/test_training.py",  # tiny PPO runs, a SIGTERM subprocess, 12k steps of the fast preset
    "tests/test_resume.py",  # interrupted and resumed runs compared with uninterrupted ones
    "tests/test_parity.py",  # trains a tiny model first
    "tests/test_eval.py::test_eval_cli_for_a_guide_is_reproducible",
    "tests/test_eval.py::test_shipped_models_load_and_lap_a_test_track",
    "tests/test_env.py::test_scripted_centre_line_driver_laps_every_shipped_track",
    "tests/test_bc.py",
    "tests/test_editor_app.py",
    "tests/test_app.py",
    "tests/test_robot.py",
)


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.nodeid.startswith(SLOW):
            item.add_marker(pytest.mark.slow)
