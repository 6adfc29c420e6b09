"""A visible start (issue 28): the window and its loading card come before torch is imported, the track is
drawn while the drivers load in the background, and the bar goes through the real stages, one terminal line
each."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

PROBE = r"""
import json, runpy, sys
from coil_lab.app import loading
seen = []
real_show = loading.show
def show(screen, message, step=0, steps=0, backdrop=None, drivers=()):
    seen.append({"torch": "torch" in sys.modules, "message": message, "step": step, "steps": steps,
                 "track": backdrop is not None, "ready": [r for _, r in drivers]})
    real_show(screen, message, step, steps, backdrop, drivers)
loading.show = show
sys.argv = ["main.py"]
try:
    runpy.run_path("main.py", run_name="__main__")
except SystemExit as exc:
    code = exc.code
print("SHOWS " + json.dumps(seen))
"""


@pytest.mark.slow
def test_the_window_comes_before_torch_and_the_bar_follows_the_real_stages(tmp_path):
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy", PYTHONPATH=str(ROOT),
               HOME=str(tmp_path), XDG_CONFIG_HOME=str(tmp_path), COIL_LAB_STARTUP_EXIT="1",
               COIL_LAB_STARTUP_LOG=str(tmp_path / "marks"))
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    shows = json.loads(out.stdout.split("SHOWS ", 1)[1])
    first = shows[0]
    assert not first["torch"], "the first frame waited for torch"
    assert not first["track"] and "starting" in first["message"]
    tracked = [s for s in shows if s["track"]]
    assert tracked and not tracked[0]["torch"], "the track was drawn only once torch had loaded"
    # the bar: from the first stage to the last, never back (a quick stage may pass between two frames)
    steps = [s["step"] for s in tracked]
    total = tracked[0]["steps"]
    assert steps == sorted(steps) and steps[0] == 0 and steps[-1] == total - 1 and len(set(steps)) >= 3
    assert {s["steps"] for s in tracked} == {total}
    stage_of = {}
    for s in tracked:
        stage_of.setdefault(s["step"], s["message"])
    assert "importing torch" in stage_of[0] and "setting up COIL" in stage_of[total - 1]
    assert tracked[0]["ready"] == [False] and tracked[-1]["ready"] == [True]  # the car joins when ready
    # one line on the terminal per stage, in order, the window's first
    lines = [x for x in out.stderr.splitlines() if x.startswith("COIL Lab: ")]
    assert lines[0].startswith("COIL Lab: opening the window")
    want = ["importing torch", "importing Stable-Baselines3", "loading COIL (models", "setting up COIL"]
    at = [next(i for i, line in enumerate(lines) if w in line) for w in want]
    assert at == sorted(at), lines
    assert all(f"({k + 1} of {total})" in lines[i] for k, i in enumerate(at)), lines
    marks = dict(line.split() for line in (tmp_path / "marks").read_text().splitlines())
    assert float(marks["first_frame"]) < float(marks["first_track"]) < float(marks["first_moving_car"])
