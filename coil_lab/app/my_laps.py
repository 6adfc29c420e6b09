"""Your own driving as the guide, in the app: *Drive 2 laps (K) → Clone me (B) → Learn with my clone (F4)*.

* **K** starts recording the laps you drive as demonstrations
  (:class:`~coil_lab.agents.demo_recorder.DemoRecorder`: what the car saw,
  what you steered); from the start line, or from the next lap line when the
  car is mid-lap. K again stops at the next lap line, and the laps are saved to
  ``my-laps.npz`` (the ``demos`` format). A lap that ends in a crash is not a
  demonstration: that recording is refused in one line.
* **B** clones you: Behavioral Cloning (a Random Forest, as ``train --method
  bc``) on the saved laps, in a process of its own (a few seconds), into
  ``runs/me.skops``. The clone drives as ``watch --policy bc:runs/me.skops``.
* **F4** opens Learn mode (``python main.py learn``): COIL and RL training
  live; once you have a clone, COIL learns with it as its guide
  (``--guides bc:runs/me.skops``).

The HUD badge says what is recording and what comes next; quitting with laps
recorded but not saved asks first (:func:`coil_lab.app.quitting.losses`).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pygame

from coil_lab.agents.demo_recorder import DemoRecorder, DemoRefused
from coil_lab.ui import text
from coil_lab.ui.palette import COLOURS

MAIN = str(Path(__file__).resolve().parents[2] / "main.py")
DEMOS_FILE = "my-laps.npz"
CLONE = "runs/me"


class MyLaps:
    """The app's recorder of your laps and the clone made from them (one per app)."""

    def __init__(self, app) -> None:
        self.app = app
        self.recorder: DemoRecorder | None = None
        self.saved: str | None = None  # the demonstrations file written
        self.saved_laps = 0
        self.clone_job = None  # the BC training process
        self.clone: str | None = None  # runs/me.skops once cloned
        self.learn_job = None

    # ------------------------------------------------------------------ K
    def toggle(self) -> None:
        app = self.app
        run = app.run
        rec = self.recorder
        if rec is not None and (rec.recording or rec.armed):
            if rec.armed:
                rec.request_stop()
                app.toast("recording of your laps cancelled (it had not started)")
                self.recorder = None
                return
            rec.request_stop()
            if not rec.recording:
                self._finish()
            else:
                app.toast("your recording stops at the lap line: drive on to it", COLOURS["good"])
            return
        if not run.human_driving and not run.choice.is_human:
            app.toast("recording your laps needs you at the wheel: steer (or H) to take it, then K",
                      COLOURS["warn"], 5.0)
            return
        rec = self.recorder = DemoRecorder(run.track, run.config, seed=app.options.seed)
        at_line = run.world.time == 0.0
        rec.start(int(run.info.get("laps", 0)), at_line=at_line)
        run.demo = rec
        app.toast("recording your laps as demonstrations" + ("" if at_line else " from the next lap line")
                  + ": drive 2 laps, then K (it stops at the line)", COLOURS["good"], 5.0)

    def step(self) -> None:
        """Each frame: a recording that ended (at the line, after a crash) is saved or refused."""
        rec = self.recorder
        if rec is not None and not rec.recording and not rec.armed and rec.pairs:
            self._finish()
        if self.clone_job is not None and self.clone_job.poll() is not None:
            job, self.clone_job = self.clone_job, None
            if job.returncode == 0:
                self.clone = CLONE + ".skops"
                self.app.toast(f"your clone is {self.clone}: F4 trains COIL with it as the guide (about 2 min "
                               f"for the first 3-lap episode); `watch --policy bc:{self.clone}` shows it drive",
                               COLOURS["good"], 8.0)
            else:
                err = (job.stderr.read() if job.stderr else "") or ""
                self.app.toast(f"cloning failed: {err.strip().splitlines()[-1] if err.strip() else job.returncode}",
                               COLOURS["bad"], 8.0)

    def _finish(self) -> None:
        rec, self.recorder = self.recorder, None
        if self.app.run.demo is rec:
            self.app.run.demo = None
        try:
            path = rec.save(self.app.options.demos_out)
        except DemoRefused as exc:
            self.app.toast(f"not saved: {exc}", COLOURS["bad"], 8.0)
            return
        except OSError as exc:
            self.app.toast(f"cannot write {self.app.options.demos_out}: {exc.strerror or exc}", COLOURS["bad"], 8.0)
            return
        self.saved, self.saved_laps = str(path), rec.laps
        self.app.toast(f"saved {rec.laps} lap{'s' if rec.laps != 1 else ''} ({rec.pairs:,} steps) to {path}: "
                       "B clones you (about 5 s)", COLOURS["good"], 8.0)

    # ------------------------------------------------------------------ B and F4
    def clone_me(self) -> None:
        if self.saved is None:
            self.app.toast("no laps of yours yet: drive with K recording first (at least one whole lap)",
                           COLOURS["warn"], 5.0)
            return
        if self.clone_job is not None:
            self.app.toast("already cloning you: a few seconds", COLOURS["warn"])
            return
        cmd = [sys.executable, MAIN, "train", "--method", "bc", "--demos", self.saved, "-o", CLONE]
        self.clone_job = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self.app.toast(f"cloning you: a Random Forest on your {self.saved_laps} laps (about 5 s) -> {CLONE}.skops",
                       COLOURS["good"], 6.0)

    def learn(self) -> None:
        if self.learn_job is not None and self.learn_job.poll() is None:
            self.app.toast("Learn mode is already open in its own window", COLOURS["warn"])
            return
        cmd = [sys.executable, MAIN, "learn", "--methods", "coil,ppo"]
        if self.clone:
            cmd += ["--guides", f"bc:{self.clone}", "--out", "runs/learn-me"]
        self.learn_job = self.app.launch(cmd)
        self.app.toast("opening Learn: COIL and RL train live (about 10 s to start; the first 3-lap episode in "
                       "about 2 min)" + (" with your clone as COIL's guide" if self.clone else ""),
                       COLOURS["good"], 6.0)

    # ------------------------------------------------------------------ shown and asked
    def badge(self) -> str | None:
        rec = self.recorder
        if rec is None:
            return None
        if rec.armed:
            return "REC LAPS from the next lap line"
        if rec.stop_at_line:
            return f"REC LAPS {rec.laps} done · stops at the line"
        return f"REC LAPS {rec.laps} done · {rec.pairs:,} steps · K stops at the line"

    def loss(self) -> str | None:
        rec = self.recorder
        if rec is not None and rec.pairs:
            return f"your laps being recorded ({rec.laps} finished, not yet saved to {self.app.options.demos_out})"
        return None

    def draw_badge(self, surf: pygame.Surface, x: int, y: int) -> None:
        label = self.badge()
        if label is None:
            return
        pygame.draw.circle(surf, COLOURS["bad"], (x, y + text.px(8)), text.px(6))
        text.blit(surf, label, (x + text.px(12), y), 13, COLOURS["bad"], bold=True)
