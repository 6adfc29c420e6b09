"""What the app's keys and widgets do: the handlers of :mod:`coil_lab.app.commands`, as a mixin of the App.

Each method is one action, short and named as in the keymap, so "what does
key X do" is: find X in ``commands.py``, read the method of the same name here.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from coil_lab.app.class_board import student_name, write_drives
from coil_lab.app.clock import paper_rate, warp_label
from coil_lab.app.human import SENSITIVITY_STEPS
from coil_lab.app.human import SENSITIVITY_STEPS as steps
from coil_lab.app.listening_map import switch_colouring
from coil_lab.app.quitting import drive_losses, forget_drive, losses
from coil_lab.app.recorder import Recorder, default_kind, mp4_available, save_png, timestamped
from coil_lab.app.wheel import TAKEOVER_HOLD_S
from coil_lab.fileio import safe_filename
from coil_lab.tracks import TrackError, generate_track, tracks_dir
from coil_lab.tracks.io import save_track_json
from coil_lab.ui import editor_claims, settings
from coil_lab.ui.palette import COLOURS

MAX_CARS = 6


def _forget_lap_recording(app) -> None:
    rec, app.my_laps.recorder = app.my_laps.recorder, None
    for run in app.runs:
        if run.demo is rec:
            run.demo = None


class Actions:
    """Handlers; ``self`` is the :class:`~coil_lab.app.app.App`."""

    # ------------------------------------------------------------------ messages
    def toast(self, message: str, colour=(235, 235, 240), seconds: float = 3.5) -> None:
        self.toasts = [t for t in self.toasts if t[0] != message]
        self.toasts.append([message, colour, self.t + seconds])
        del self.toasts[:-4]

    # ------------------------------------------------------------------ mode, drivers, track
    def ask_first(self, what: str, action, reasons=None, forget=forget_drive) -> bool:
        """Before a change that would throw away your drive (a mode, driver, track or lesson change, a car
        added or removed) or a recording of your laps, ask as quitting does: True when the question is now up
        (``action`` runs on yes, after ``forget``), False when nothing would be lost and the caller goes on.
        ``reasons``: what this change would lose (default :func:`~coil_lab.app.quitting.drive_losses`)."""
        if getattr(self, "_confirmed", False):
            return False
        reasons = drive_losses(self) if reasons is None else reasons
        if not reasons:
            return False
        self.quit_question = reasons
        self.pending_change = (what, action, forget)
        self.sync_ui(rebuild=True)  # the menus show the state that stays until the answer
        return True

    def confirm_change(self) -> None:
        """Yes to the question before a change: the drive is let go and the change is made."""
        what, action, forget = self.pending_change
        self.pending_change, self.quit_question = None, None
        forget(self)
        self._confirmed = True
        try:
            action()
        finally:
            self._confirmed = False

    def set_mode(self, mode: str) -> None:
        if mode == self.mode:
            return
        if self.ask_first(f"Switch to {mode.capitalize()}?", lambda: self.set_mode(mode)):
            return
        self.lessons.current = None  # you left the lesson's setting: its badge goes
        if abs(self.clock.time_warp - self.mode_rate(self.mode)) < 1e-9:  # the speed was the mode's own: follow
            self.clock.set_time_warp(self.mode_rate(mode))
            if mode == "drive":
                self.toast(f"Drive mode runs at ×{self.clock.time_warp:g}: ] or + makes it faster")
        self.mode = mode
        if mode == "compare" and len(self.driver_specs) < 2:
            self.driver_specs = list(dict.fromkeys(self.driver_specs + ["coil", "guide:centre", "ppo", "bc"]))[:4]
        self.focus = 0
        self.build_runs()
        self.layout()

    def set_driver(self, spec: str) -> None:
        if self.mode == "compare":
            self.add_car(spec)
            return
        if self.ask_first("Change the driver?", lambda: self.set_driver(spec)):
            return
        self.lessons.current = None
        if spec.lower() in ("human", "you"):
            self.set_mode("drive")
            return
        self.driver_specs = [spec] + [s for s in self.driver_specs if s != spec]
        if self.mode == "drive":
            self.mode = "watch"
        self.build_runs()
        self.layout()

    def add_car(self, spec: str) -> None:
        if len(self.runs) >= MAX_CARS:
            self.toast(f"at most {MAX_CARS} cars", COLOURS["warn"])
            return
        if self.ask_first("Add a car?", lambda: self.add_car(spec)):  # every car starts again
            return
        self.driver_specs = self.driver_specs[:len(self.runs)] + [spec]
        self.build_runs()
        self.focus = len(self.runs) - 1
        self.layout()

    def remove_car(self) -> None:
        if len(self.runs) <= 1:
            return
        if self.ask_first("Remove this car?", self.remove_car):
            return
        del self.driver_specs[self.focus]
        self.build_runs()
        self.layout()

    def next_car(self) -> None:
        self.focus = (self.focus + 1) % len(self.runs)

    def set_track(self, track) -> None:
        """Drive ``track`` (a name, a file or a Track); a bad file says why and the menu keeps the old track."""
        if self.ask_first("Change the track?", lambda: self.set_track(track)):
            return
        self.lessons.current = None
        try:
            self.track = self._load_track(track)
        except (TrackError, OSError, ValueError) as exc:
            self.toast(str(exc), COLOURS["bad"], 8.0)
            self.sync_ui(rebuild=True)
            return
        self.build_runs()
        self.layout()

    def random_track(self) -> None:
        seed = self._rng.randrange(1, 100000)
        self.set_track(generate_track(seed, name=f"generated-{seed}"))
        self.toast(f"generated track, seed {seed}")

    def edit_track(self) -> None:
        """Open the track editor on this track (a generated one is saved to the tracks folder first)."""
        path = self.track_file()
        other = self._editor_on(path)
        if other is not None:
            self.toast(f"{path.name} is already open in the track editor{other}: switch to its window "
                       "(one editor per file, so neither overwrites the other's saves)", COLOURS["warn"], 8.0)
            return
        cmd = [sys.executable, str(Path(__file__).resolve().parents[2] / "main.py"), "editor", str(path)]
        try:
            self.launch(cmd)
        except OSError as exc:
            self.toast(f"could not start the editor: {exc}", COLOURS["bad"], 6.0)
            return
        self.toast(f"opening the track editor on {path.name}", COLOURS["good"])

    def _editor_on(self, path) -> str | None:
        """Who has ``path`` open in an editor: " (process N)", "" for one this app started, None for nobody."""
        pid = editor_claims.holder(path)
        if pid is not None:
            return f" (process {pid})"
        proc = self._editors.get(str(Path(path).resolve()))
        if proc is not None and (not hasattr(proc, "poll") or proc.poll() is None):
            return ""  # started a moment ago, not yet claimed it
        return None

    def launch(self, cmd):
        """Start a program beside the app (tests replace this); an editor is remembered by its file."""
        proc = subprocess.Popen(cmd)
        if "editor" in cmd[2:3]:
            self._editors[str(Path(cmd[3]).resolve())] = proc
        return proc

    def track_file(self) -> Path:
        """The file of the current track (saving a generated track to the tracks folder first)."""
        if self.track.source and Path(self.track.source).exists():
            return Path(self.track.source)

        candidate = tracks_dir() / f"{safe_filename(self.track.name, 'track')}.json"  # a name is not a path
        if candidate.exists() and not self.track.name.startswith("generated-"):
            return candidate
        save_track_json(self.track, candidate)
        self.track.source = str(candidate)
        return candidate

    # ------------------------------------------------------------------ simulation
    def reset(self) -> None:
        """R: every car back to the start. Your drive's laps stay; a recording of your laps (K) would end
        mid-lap, so that asks first."""
        lap_rec = self.my_laps.loss() if hasattr(self, "my_laps") else None
        if lap_rec and self.ask_first("Reset the car?", self.reset, reasons=[lap_rec], forget=_forget_lap_recording):
            return
        for run in self.runs:
            run.reset()
        self.clock.reset()

    def toggle_pause(self) -> None:
        self.clock.paused = not self.clock.paused

    def single_step(self) -> None:
        self.clock.single_step()

    def set_time_warp(self, time_warp: float) -> None:
        self.clock.set_time_warp(time_warp)

    def faster(self) -> None:
        self.toast(f"time warp {warp_label(self.clock.faster())}")

    def slower(self) -> None:
        self.toast(f"time warp {warp_label(self.clock.slower())}")

    def to_paper_rate(self) -> None:
        self.clock.set_time_warp(paper_rate(self.config.sim.paper_clock))
        self.toast(f"time warp {warp_label(self.clock.time_warp)}: the paper's rate")

    # ------------------------------------------------------------------ the wheel
    def steer_key(self, direction: float = 0.0) -> None:
        """A steering key went down: when the wheel is yours it turns a tap's worth that way (left +1,
        right −1). While a driver drives, a tap only says how to take the wheel: holding the key
        (:data:`~coil_lab.app.wheel.TAKEOVER_HOLD_S`) or T takes it (an accidental tap crashed a lap: issue 28)."""
        run = self.run
        if not run.human_driving:
            self.toast(f"hold Left / Right ({TAKEOVER_HOLD_S:g} s) or press T to take the wheel from "
                       f"{run.choice.label}", COLOURS["human"])
            return
        run.waiting = False
        if direction:
            run.human.sensitivity = self.steer_sensitivity
            run.human.nudge(direction)

    def take_wheel(self) -> None:
        """T: you drive from now on (it starts where the driver had it); H hands it back."""
        run = self.run
        run.waiting = False
        if run.take_wheel():
            self.toast(f"you have the wheel: H hands it back to {run.choice.label}", COLOURS["human"])

    def set_steer_sensitivity(self, value: float) -> None:
        """How far a tap, a hold, the stick and the mouse turn the wheel (, softer · . sharper; remembered)."""
        self.steer_sensitivity = min(SENSITIVITY_STEPS, key=lambda v: abs(v - value))
        if self.options.remember:
            settings.save("app", {"steer_sensitivity": self.steer_sensitivity})
        self.toast(f"steering sensitivity ×{self.steer_sensitivity:g}  (, softer · . sharper; remembered)")

    def steer_softer(self) -> None:
        i = steps.index(min(steps, key=lambda v: abs(v - self.steer_sensitivity)))
        self.set_steer_sensitivity(steps[max(0, i - 1)])

    def steer_sharper(self) -> None:
        i = steps.index(min(steps, key=lambda v: abs(v - self.steer_sensitivity)))
        self.set_steer_sensitivity(steps[min(len(steps) - 1, i + 1)])

    def toggle_mouse_steering(self) -> None:
        """M: the pointer's place left or right of the view's middle steers (a touchpad needs no click)."""
        self.mouse_steering = not self.mouse_steering
        self.dragging = False
        if self.mouse_steering:
            self.toast("mouse steering on: the pointer left / right of the middle of the road view is the wheel "
                       "(click to start; M turns it off)", COLOURS["human"], 6.0)
        else:
            self.toast("mouse steering off: drag pans again")

    def export_drives(self, path=None):
        """X: your laps and crashes this session (the laps you drove all or part of) as CSV, written atomically
        to the recordings folder; returns the path (None when there is nothing or it cannot be written)."""
        rows = [r for run in self.runs for r in run.lap_records if r["your_steps"]]
        if not rows:
            self.toast("no drive of yours to export yet: drive a lap (or take the wheel), then X", COLOURS["warn"])
            return None
        student = student_name()
        path = path or Path(self.options.output_dir) / (f"drives-{safe_filename(student, 'student')}-"
                                                        f"{time.strftime('%Y%m%d-%H%M%S')}.csv")
        try:
            write_drives(path, rows, student)
        except OSError as exc:
            self.toast(f"cannot write {path}: {exc.strerror or exc}", COLOURS["bad"], 8.0)
            return None
        laps = sum(1 for r in rows if r["result"] == "lap")
        self.toast(f"saved {path}: {laps} lap{'s' if laps != 1 else ''}, {len(rows) - laps} crash"
                   f"{'es' if len(rows) - laps != 1 else ''}", COLOURS["good"], 6.0)
        return path

    def straighten(self) -> None:
        self.run.human.centre()

    def start_driving(self) -> None:
        self.run.waiting = False

    def take_or_hand_back(self) -> None:  # H
        run = self.run
        if run.human_driving:
            if not run.hand_back():
                self.toast("you are the only driver here (Drive mode)", COLOURS["muted"])
        else:
            run.take_wheel()

    # ------------------------------------------------------------------ overlays, camera, help
    def toggle_layer(self, key: str, value: bool | None = None) -> None:
        if value is None:
            self.overlays.toggle(key)
        else:
            self.overlays.enabled[key] = bool(value)
        self.painter.pins.discard(key if key != "samples" else "observation")
        self._place_camera()

    def switch_listening_colour(self) -> None:
        switch_colouring(self)

    def toggle_obs_units(self) -> None:
        self.obs_normalised = not self.obs_normalised

    def toggle_follow(self) -> None:
        if self.camera.follow:
            self.fit()
        else:
            self.camera.start_follow()

    def fit(self) -> None:
        """The whole track in view, in the part of the view the panels leave free (so no car is ever under one)."""
        g = self.painter.ground.geometry(self.track)
        free = self.painter.plan.free
        self.camera.fit_in(g.outline, (free.x, free.y, free.width, free.height))

    def help_next(self) -> None:
        """F1: open the help, then its next page, then close it."""
        if not self.help_visible:
            self.help_visible, self.help_page = True, 0
        elif self.help_page + 1 < 2:
            self.help_page += 1
        else:
            self.help_visible = False

    def toggle_lessons(self) -> None:
        """F3: the lesson menu (on the lesson the app is set up for), or closed."""
        if self.lessons.visible:
            self.lessons.visible = False
        else:
            self.lessons.open(self.lessons.current)

    def help_flip(self) -> None:
        self.help_page = 1 - self.help_page

    def record_laps(self) -> None:
        self.my_laps.toggle()

    def clone_me(self) -> None:
        self.my_laps.clone_me()

    def open_learn(self) -> None:
        self.my_laps.learn()

    def escape(self) -> None:
        """Esc closes what is open first (the quit question, a list, a file dialog, the help); then asks to quit."""
        self.pending_change = None
        if self.quit_question is not None:
            self.quit_question = None
        elif self.sidebar is not None and self.sidebar.close_open():
            self.sync_ui(rebuild=True)
        elif self.help_visible:
            self.help_visible = False
        else:
            self.quit_question = losses(self)

    def quit(self) -> None:
        """Q or the window's close button: quit at once when nothing would be lost, else ask."""
        reasons = losses(self)
        if reasons and self.quit_question is None:
            self.quit_question = reasons
        else:
            self.running = False

    def toggle_fullscreen(self) -> None:
        self.set_fullscreen(not self.fullscreen)

    def toggle_sidebar(self) -> None:
        if self.sidebar is not None:
            self.sidebar.visible = not self.sidebar.visible
            self.layout()

    def ui_bigger(self) -> None:
        self.set_ui_factor(self.ui_factor * 1.12)

    def ui_smaller(self) -> None:
        self.set_ui_factor(self.ui_factor / 1.12)

    def ui_reset(self) -> None:
        self.set_ui_factor(1.0)

    # ------------------------------------------------------------------ pictures
    def screenshot(self, path=None):
        path = path or timestamped(self.options.output_dir, ".png")
        save_png(self.screen, path)
        self.toast(f"saved {path}", COLOURS["good"])
        return path

    def toggle_recording(self, kind: str | None = None) -> None:
        """Start or stop a recording of the view: ``kind`` "mp4", "gif", or None for the default (an MP4 where
        imageio-ffmpeg is installed, else a GIF: :func:`coil_lab.app.recorder.default_kind`)."""
        if kind is None:
            kind = default_kind()
        if self.recorder is not None:
            rec, self.recorder = self.recorder, None
            self.toast(f"writing {rec.path} …", COLOURS["muted"], 30.0)

            def done(path, frames):
                self.toast(f"saved {path} ({frames} frames)", COLOURS["good"], 5.0)

            thread = rec.close(background=True, done=done)
            if thread is not None:
                self._writers.append(thread)
            return
        if kind == "mp4" and not mp4_available():
            self.toast("MP4 needs imageio-ffmpeg (pip install -r requirements.txt); recording a GIF",
                       COLOURS["warn"], 5.0)
            kind = "gif"
        self.recorder = Recorder(timestamped(self.options.output_dir, f".{kind}"), fps=20.0 if kind == "gif" else 30.0,
                                 max_seconds=60.0 if kind == "gif" else 0)
        self.toast(f"recording {self.recorder.path} (V to stop)", COLOURS["bad"])
