"""The :class:`App`: one window, three modes, and the loop that steps the simulation and draws it.

Modes:

* ``watch`` — one driver laps the track; steer (Left / Right, A / D, a gamepad)
  to take the wheel at any moment, ``H`` to hand it back. The log marks who
  drove when; the listening map colours the path by |A − G|.
* ``drive`` — you drive; the guide's suggestion and the reward are shown as you go.
* ``compare`` — several drivers on the same track at once as ghost cars (each
  in its own world, so they never collide), with a leaderboard. Each car
  starts a new episode on its own after a crash or its last lap.

Each frame: events → the clock says how many fixed control steps are owed
(the speed changes only that number; none while the help or a file dialog
is open) → every car steps → the camera eases → the view is drawn
(:mod:`coil_lab.app.view`) → the widgets → the display. ``frame(dt)`` does
one of these, so tests and benchmarks drive the app frame by frame.

Every key is an action of :mod:`coil_lab.app.commands`; the methods below
are their handlers.
"""

from __future__ import annotations

import math
import os
import random
import time
import warnings

import numpy as np
import pygame

from coil_lab.app import events, handoff, loading, startup, wheel
from coil_lab.app.actions import Actions
from coil_lab.app.car_run import CarRun
from coil_lab.app.clock import SimClock, paper_rate, warp_label
from coil_lab.app.commands import build_keymap, value_actions
from coil_lab.app.detail import WIDGETS_EVERY, Detail
from coil_lab.app.driver_choices import human_choice, load_driver, model_world
from coil_lab.app.lesson_menu import LessonMenu
from coil_lab.app.loading import auto_scale, fitting_size  # noqa: F401 - auto_scale: the editor's too
from coil_lab.app.my_laps import MyLaps
from coil_lab.app.options import AppOptions, parse_command
from coil_lab.app.recorder import Recorder
from coil_lab.app.view import ViewPainter
from coil_lab.env import EnvConfig
from coil_lab.env.worlds import WORLD_TRACKS, WORLDS, world_config
from coil_lab.errors import UserError
from coil_lab.tracks import Track, load_track, track_sets
from coil_lab.ui import settings, text
from coil_lab.ui.camera import Camera
from coil_lab.ui.car import draw_car
from coil_lab.ui.palette import COLOURS, driver_colour
from coil_lab.ui.theme import gui_theme
from coil_lab.ui.track import GroundPainter, cone_radius_px, draw_cones

MODES = ("watch", "drive", "compare")
RESTART_AFTER_S = {"crashed": 2.5, "finished": 1.5, "timeout": 1.0}  # simulated seconds of coasting, then reset
MAX_CARS = 6
DRIVE_WARP = 1.0  # Drive mode's (and so lesson 1's) starting speed
UI_STEPS = (0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.4, 1.6, 1.8, 2.0, 2.5)


def default_track(config) -> str:
    """A test track (unseen in training, as in the paper's Table 2) of ``config``'s world."""
    if config.world == "classic":
        return "monza"
    names = track_sets().get(WORLD_TRACKS.get(config.world, ("train", "test"))[1]) or ["monza"]
    return names[0]


def fit_to_screen(size, desktop=None) -> tuple[int, int]:
    """``size`` shrunk to leave room for the desktop's panels and the title bar (at least 640×480)."""
    if desktop is None:
        sizes = pygame.display.get_desktop_sizes() if pygame.display.get_init() else []
        desktop = sizes[0] if sizes else size
    w = min(int(size[0]), int(desktop[0] * 0.96))
    h = min(int(size[1]), int(desktop[1] * 0.90))
    return max(640, w), max(480, h)


def max_scale(size) -> float:
    """The largest UI scale a window of ``size`` holds: the sidebar at most 40 % of the width, and the view's
    panels room for the road (any factor above it is clipped to it)."""
    w, h = size
    return max(0.85, min(0.40 * w / 286.0, h / 400.0))


class App(Actions):
    """The window and its loop; the key and widget handlers are the :class:`~coil_lab.app.actions.Actions`."""

    def __init__(self, options: AppOptions | None = None) -> None:
        self.options = o = options or AppOptions()
        if o.mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {o.mode!r}")
        self.headless = o.headless
        saved = settings.load("app") if o.remember else {}
        self.ui_factor = float(o.ui_scale if o.ui_scale is not None else saved.get("ui_scale", 1.0))
        self.steer_sensitivity = float(saved.get("steer_sensitivity", 1.0))  # , and . (coil_lab.app.wheel)
        self.mouse_steering = False  # M: the pointer's place over the view steers
        self.held_since: dict[int, float] = {}  # key -> app time it went down (a deliberate hold takes the wheel)
        self.stick_since: float | None = None
        self.class_board = None  # the class leaderboard, loaded on first use (coil_lab.app.wheel.board)
        pygame.font.init()
        self._open_window(o)
        text.set_scale(self.ui_scale_for(self.screen.get_size()))
        self.mode = o.mode
        self.driver_specs = list(o.drivers) or ["coil"]
        self.guides = list(o.guides) if o.guides else None
        self._preloaded: dict = {}
        self._backdrop = None  # the track behind the loading card while the drivers load
        self._load_steps = (0, 0)  # (stages done before the cars are set up, all stages)
        self._ready: list = []  # (driver, loaded) on the loading card
        track = self._load_track(o.track) if o.track is not None else None
        if self.headless:  # a recording or a screenshot: nobody watches the start
            self.config = self._world(o, track)
        else:
            self._load_in_background(o, track)
        if track is None and getattr(self, "_shown", None) is not None and \
                self._shown.name == default_track(self.config):
            track = self._shown  # the track drawn while loading (the models' world was as their metadata said)
        self.track = track if track is not None else self._load_track(default_track(self.config))
        self.clock = SimClock(self.config.sim.control_dt, o.time_warp or self.mode_rate(o.mode))

        self.camera = Camera(o.size, o.zoom or 40.0)
        self.camera.follow = o.follow
        self.painter = ViewPainter()
        self.detail = Detail(o.fps, o.fixed_dt is None if o.adaptive is None else o.adaptive)
        self.painter.detail = self.detail
        self._widget_dt = 0.0
        self.overlays = self.painter.overlays
        self.keymap = build_keymap(self)
        self._values = value_actions(self)
        self.runs: list[CarRun] = []
        self.focus = 0
        self.help_visible = False
        self.help_page = 0
        self.quit_question: list | None = None  # what a quit would lose, while the quit question is up
        self.pending_change = None  # (question, action) while the question before a change is up
        self.lessons = LessonMenu()
        if o.lesson is not None:
            self.lessons.current = o.lesson
            self.lessons.open(o.lesson)
        self.obs_normalised = False
        self.running = True
        self.held: set[int] = set()
        self.joysticks: dict = {}
        self.toasts: list[list] = []
        self.recorder: Recorder | None = None

        self.my_laps = MyLaps(self)  # your laps as demonstrations, your clone, Learn mode (K, B, F4)
        self._writers: list = []  # GIFs being written in the background
        self._editors: dict = {}  # resolved track path -> the editor process this app started on it
        self.t = 0.0  # wall time the app has run (sum of frame dts)
        self.frames = 0
        self.dragging = False
        self.dial_shown: dict = {}
        self._frame_times: list[tuple[float, int]] = []
        self._rng = random.Random(o.seed)
        self._pg_clock = pygame.time.Clock()
        self._ui_signature = None
        self.sidebar = None
        self._make_sidebar(o.sidebar)
        self.build_runs()
        self.layout()

    # ------------------------------------------------------------------ set-up
    def _open_window(self, o) -> None:
        self.fullscreen = False
        if self.headless:
            self.screen = pygame.Surface(o.size)
            self.manager = None
            return
        pygame.display.init()
        pygame.display.set_caption("COIL Lab: Contextual Online Imitation Learning")
        self.windowed_size = fitting_size() if o.fit_screen else tuple(o.size)
        self.screen = pygame.display.set_mode(self.windowed_size, pygame.RESIZABLE)
        if o.fullscreen:
            self.set_fullscreen(True, layout=False)
        pygame.key.set_repeat()
        self.manager = None
        try:
            pygame.joystick.init()
        except pygame.error:
            pass

    def set_fullscreen(self, on: bool, layout: bool = True) -> None:
        """Full screen at the desktop's size, or back to the window it was (F11)."""
        if self.headless or on == self.fullscreen:
            return
        if on:
            self.windowed_size = self.screen.get_size()
            self.screen = pygame.display.set_mode((0, 0), pygame.FULLSCREEN)
        else:
            self.screen = pygame.display.set_mode(self.windowed_size, pygame.RESIZABLE)
        self.fullscreen = on
        if layout:
            self.layout()

    def loading(self, message: str, step: int = 0, steps: int = 0) -> None:
        """The loading screen while the app starts (nothing headless, nothing once the first frame is drawn)."""
        if not self.headless and pygame.display.get_surface() is not None and getattr(self, "frames", 0) == 0:
            base, total = self._load_steps
            loading.say(f"{message} ({base + step + 1} of {total or steps})" if total or steps else message)
            loading.show(self.screen, message, base + step, total or steps, self._backdrop, self._ready)

    def _load_in_background(self, o, track) -> None:
        """Start: the track drawn at once behind the loading card while torch, SB3 and the models load in a
        thread (:class:`~coil_lab.app.loading.DriverLoader`), each stage a step of the bar and a line on the
        terminal; then the world the loaded models say (the same as their metadata's, read first)."""
        specs = [] if self.mode == "drive" else self.driver_specs[:1 if self.mode == "watch" else MAX_CARS]
        loader = loading.DriverLoader(specs)
        cars = 1 if self.mode != "compare" else len(specs)
        self._load_steps = (len(loader.stages), len(loader.stages) + cars)
        loader.total = self._load_steps[1]
        if o.config is not None:
            self.config = EnvConfig.coerce(o.config)
        else:
            self.config = loading.peek_world(specs) or self._track_world(track)
        loading.say(f"drawing the track ({o.track if isinstance(o.track, str) else 'a test track of the world'})")
        shown = self._shown = track if track is not None else self._load_track(default_track(self.config))
        picture = self._track_picture(shown)
        self._backdrop = picture[0]
        loading.show(self.screen, loader.current, 0, self._load_steps[1], self._backdrop, loader.ready())
        loader.start()  # after the track is on screen: until then the thread would slow the drawing down
        joined: tuple = ()
        drawn = None
        while not loader.finished:
            for event in pygame.event.get():
                if event.type == pygame.QUIT:  # closed while loading: nothing to lose yet
                    pygame.display.quit()
                    raise SystemExit(0)
                if event.type in (pygame.VIDEORESIZE, pygame.WINDOWSIZECHANGED):
                    self.screen = pygame.display.get_surface()
                    picture, joined, drawn = self._track_picture(shown), (), None
            ready = tuple(s for s in loader.specs if s in loader.choices)
            if ready != joined:  # a car joins the start line as soon as its driver is ready
                joined = ready
                self._backdrop = self._with_cars(picture, shown, [loader.choices[s] for s in ready])
            state = (loader.done, loader.current, ready, self.screen.get_size())
            if state != drawn:  # drawn again only when it changed: the loader gets the interpreter
                drawn = state
                loading.show(self.screen, loader.current, loader.done, self._load_steps[1], self._backdrop,
                             loader.ready())
            pygame.time.wait(50)
        self._preloaded.update(loader.choices)
        self._ready = loader.ready()
        self._backdrop = self._with_cars(picture, shown, [loader.choices[s] for s in loader.specs])
        self.config = self._world(o, track)  # what the models say (no second load: they are preloaded)

    def _track_picture(self, track):
        """The track as the app will show it, whole, above the loading card: (picture, camera)."""
        surf = pygame.Surface(self.screen.get_size())
        surf.fill(COLOURS["background"])
        w, h = surf.get_size()
        cam = Camera((w, h), 20.0)
        ground = GroundPainter()
        cam.fit_in(ground.geometry(track).outline, (0, 0, w, max(h // 2, h - text.px(200))))
        ground.draw(surf, cam, track)
        pts = np.vstack([track.left, track.right])
        left = np.r_[np.ones(len(track.left), bool), np.zeros(len(track.right), bool)]
        draw_cones(surf, cam.to_screen(pts), left, cone_radius_px(cam, self.config.sim.cone_radius))
        return surf, cam

    def _with_cars(self, picture, track, choices):
        """The track picture with a car on the start line for each driver that is ready."""
        surf, cam = picture
        surf = surf.copy()
        pose = (float(track.start_position[0]), float(track.start_position[1]), float(track.start_heading))
        taken = []
        for choice in choices:
            colour = driver_colour(choice.kind, choice.guide, taken)
            taken.append(colour)
            draw_car(surf, cam, pose, self.config.sim.car, 0.0, colour)
        return surf

    def _make_sidebar(self, visible: bool) -> None:
        if self.headless:
            return
        import pygame_gui  # noqa: PLC0415 - heavy: pygame_gui

        from coil_lab.app.sidebar import Sidebar  # noqa: PLC0415 - heavy: pygame_gui

        text.set_scale(self.ui_scale_for(self.screen.get_size()))
        self._theme_scale = text.get_scale()
        self.manager = pygame_gui.UIManager(self.screen.get_size(), gui_theme(self._theme_scale))
        old = self.sidebar
        self.sidebar = Sidebar(self.manager)
        self.sidebar.visible = visible if old is None else old.visible

    def mode_rate(self, mode: str) -> float:
        """A mode's starting time warp: ×1 for Drive (a first-timer laps at ×1; ×2 crashed them: issue 28), the
        paper's rate for the others."""
        return DRIVE_WARP if mode == "drive" else paper_rate(self.config.sim.paper_clock)

    def _load_track(self, spec):
        return spec if isinstance(spec, Track) else load_track(str(spec))

    def _world(self, o, track) -> EnvConfig:
        """The environment config: the options', else the first model driver's own world, else the world the
        track was built for (its metadata), else the paper's."""
        if o.config is not None:
            return EnvConfig.coerce(o.config)
        if self.mode != "drive":
            specs = self.driver_specs[:1] if self.mode == "watch" else self.driver_specs
            for i, spec in enumerate(specs):
                if spec not in self._preloaded:
                    self.loading(f"loading {spec} ({i + 1} of {len(specs)})", i, len(specs))
                choice = self._preloaded[spec] = self._preloaded.get(spec) or load_driver(spec)  # build_runs uses it
                world = model_world(choice)
                if world is not None:
                    return world
        return self._track_world(track)

    @staticmethod
    def _track_world(track) -> EnvConfig:
        """The world the track was built for (its metadata), else the paper's."""

        name = (getattr(track, "metadata", None) or {}).get("world")
        return world_config(name) if name in WORLDS else EnvConfig()

    def ui_scale_for(self, size) -> float:
        return min(auto_scale(size) * self.ui_factor, max_scale(size))

    def build_runs(self) -> None:
        """Cars for the current mode, driver(s) and track."""
        for run in self.runs:
            run.close()
        if self.mode == "drive":
            choices = [human_choice()]
        elif self.mode == "watch":
            choices = [self._choice(self.driver_specs[0])]
        else:
            choices = [self._choice(s) for s in self.driver_specs[:MAX_CARS]]
        self.runs, taken = [], []
        for i, choice in enumerate(choices):
            self.loading(f"setting up {choice.label} on {self.track.name}", i, len(choices))
            run = CarRun(self.track, choice, laps=self.options.laps, guides=self.guides, config=self.config,
                         seed=self.options.seed)
            run.colour = driver_colour(run.choice.kind, run.choice.guide, taken)
            taken.append(run.colour)
            self.runs.append(run)
            if run.choice.note:
                self.toast(run.choice.note, COLOURS["warn"], 10.0)
        self.focus = min(self.focus, len(self.runs) - 1) if self.mode == "compare" else 0
        self.clock.reset()
        self.camera.snap()
        if not self.camera.follow:
            self.fit()

    def _choice(self, spec: str):
        return self._preloaded.pop(spec, None) or load_driver(spec)

    @property
    def run(self) -> CarRun:
        """The focused car (the one the overlays, HUD and takeover are about)."""
        return self.runs[self.focus]

    @property
    def notes(self) -> list[str]:
        return [r.choice.note for r in self.runs if r.choice.note]

    @property
    def view_rect(self) -> pygame.Rect:
        w, h = self.screen.get_size()
        side = self.sidebar is not None and self.sidebar.visible
        return pygame.Rect(0, 0, w - (self.sidebar.width if side else 0), h)

    @property
    def ui_pauses(self) -> bool:
        """The simulation waits while the help, the quit question or a file dialog is open."""
        return (self.help_visible or self.quit_question is not None or self.lessons.visible
                or (self.sidebar is not None and self.sidebar.file_dialog is not None))

    def layout(self) -> None:
        """Lay the window out again (a resize, the sidebar shown or hidden, a new UI scale)."""
        size = self.screen.get_size()
        text.set_scale(self.ui_scale_for(size))
        if self.manager is not None:
            if abs(self._theme_scale - text.get_scale()) > 1e-6:  # widgets at the new scale
                self.sidebar.clear()
                self._make_sidebar(self.sidebar.visible)
            self.manager.set_window_resolution(size)
            self.sidebar.build(size, self.ui_state())
        self.camera.resize(self.view_rect.size)
        self._place_camera()

    def _place_camera(self) -> None:
        plan = self.painter.relayout(self)
        free = plan.free
        self.camera.anchor = (float(free.centerx), float(free.centery))
        if self.options.zoom is None and not getattr(self, "_user_zoomed", False):
            # the car a quarter of the range behind the middle of the free area, the sensor's whole reach
            # ahead inside it, whichever way the car heads (so no panel ever covers the road ahead)
            reach = 1.5 * self.config.sensor.range
            self.camera.follow_scale = 0.92 * min(free.width, free.height) / reach
            if self.camera.follow:
                self.camera.scale = self.camera.follow_scale
        if not self.camera.follow:
            self.fit()

    def ui_state(self) -> dict:
        run = self.run
        return {
            "mode": self.mode,
            "driver": "human" if self.mode == "drive" else self.driver_specs[0],
            "driver_label": run.choice.label,
            "track": self.track.name,
            "time_warp": self.clock.time_warp,
            "paper_rate": paper_rate(self.config.sim.paper_clock),
            "paused": self.clock.paused,
            "human_driving": run.human_driving,
            "human_only": run.choice.is_human,  # nobody to hand the wheel back to
            "follow": self.camera.follow,
            "recording": self.recorder.kind if self.recorder else None,
            "layers": dict(self.overlays.enabled),
            "log": self.log_lines(),
        }

    def log_lines(self) -> list[str]:
        entries = []
        for run in self.runs:
            who = f"{run.choice.label}: " if len(self.runs) > 1 else ""
            for t, msg in run.log:
                entries.append((t, f"{t:7.1f} s  {who}{msg}"))
        entries.sort(key=lambda e: e[0])
        return [e[1] for e in entries]

    def sync_ui(self, rebuild: bool = False) -> None:
        if self.sidebar is None:
            return
        if rebuild:
            self.sidebar.build(self.screen.get_size(), self.ui_state())
        else:
            self.sidebar.sync(self.ui_state())

    def do(self, name: str, value=None) -> None:
        """An action from a widget: a keymap action by name, or one that takes a value."""
        if name in self._values:
            self._values[name](value)
        else:
            self.keymap.run(name)
        self.sync_ui()

    def apply_command(self, argv: list[str]) -> bool:
        """Set the app up as ``python main.py ARGV`` would open it (a watch, drive or compare command; the lesson
        menu's steps); False, with a message, when the command is not one the app can take."""
        try:
            o = parse_command(argv)
        except UserError as exc:  # argparse's own message too (parse_command raises what it would print)
            self.toast(f"python main.py {' '.join(argv)}: {exc}", COLOURS["bad"])
            return False
        except SystemExit:  # --help prints and exits
            self.toast(f"python main.py {' '.join(argv)}: not a command the app can run", COLOURS["bad"])
            return False
        self.mode, self.driver_specs, self.guides = o.mode, list(o.drivers), o.guides
        self.options.laps = o.laps
        self.focus = 0
        self.config = self._world(o, o.track)
        self.track = o.track if o.track is not None else self._load_track(default_track(self.config))
        self.clock.set_time_warp(o.time_warp or self.mode_rate(o.mode))
        self.clock.control_dt = self.config.sim.control_dt
        self.build_runs()
        self.layout()
        self.sync_ui(rebuild=True)
        return True

    def set_ui_factor(self, factor: float) -> None:
        self.ui_factor = min(UI_STEPS, key=lambda s: abs(s - factor)) if factor > 0 else 1.0
        if self.options.remember:
            settings.save("app", {"ui_scale": self.ui_factor})
        self.layout()
        self.toast(f"text size ×{self.ui_factor:g}")

    # ------------------------------------------------------------------ simulation
    def _human_input(self) -> None:
        wheel.human_input(self)  # keys, stick, mouse; a takeover only once deliberate

    def simulate(self, steps: int) -> None:
        """Run ``steps`` control steps of every car, resetting episodes that are over."""
        for _ in range(steps):
            for run in self.runs:
                run.step()
            self._restart_finished()

    def _restart_finished(self) -> None:
        """A car whose episode is over starts a new one once it has coasted a moment (in every mode)."""
        for r in self.runs:
            wait = RESTART_AFTER_S.get(r.state, 2.0) / r.config.sim.control_dt
            if not r.running and r.ended_steps >= wait:
                r.reset()

    # ------------------------------------------------------------------ one frame
    def frame(self, dt: float) -> None:
        """Events, simulation, drawing and display for one frame that lasted ``dt`` seconds."""
        started = time.perf_counter()  # what the frame's work costs (the detail level; never the physics)
        self.t += dt
        self.frames += 1
        if not self.headless:
            for event in pygame.event.get():
                events.handle_event(self, event)
        self._human_input()
        steps = self.clock.advance(0.0 if self.ui_pauses else dt)
        self.simulate(steps)
        wheel.credit_laps(self)
        self._frame_times.append((self.t, steps))
        self._frame_times = [x for x in self._frame_times if x[0] > self.t - 1.0]
        pose = self.run.drawn_pose(self.clock.alpha)
        lead = 0.25 * self.config.sensor.range
        self.camera.update(pose[:2], dt, lead=(math.cos(pose[2]) * lead, math.sin(pose[2]) * lead))
        self._sync_if_changed()
        self.painter.relayout(self)
        view = self.screen.subsurface(self.view_rect)
        self.painter.draw(self, view)
        wheel.draw_mouse_gauge(self, view)
        self.my_laps.step()
        if not self.headless:
            self.my_laps.draw_badge(view, self.painter.plan.free.centerx - text.px(120), text.px(40))
        self._record_frame(dt)
        if not self.headless and self.frames % 15 == 0:
            self._take_handoff()
        self._draw_widgets(dt)
        if not self.headless:
            pygame.display.flip()
            startup.mark("first_frame")
            startup.mark("first_track")
            if any(r.total_steps for r in self.runs):
                startup.mark("first_moving_car")
                if startup.exit_after_first_car():
                    self.running = False
        self.detail.record(time.perf_counter() - started)

    def _take_handoff(self) -> None:
        """A track the editor that opened this app sent it (its ``W`` again: :mod:`coil_lab.app.handoff`)."""
        path = handoff.receive()
        if path is None:
            return

        try:
            with warnings.catch_warnings():  # pygame-ce deprecates the call for windows it draws to itself
                warnings.simplefilter("ignore", DeprecationWarning)
                pygame.Window.from_display_module().focus()  # to the front, where the window manager lets it
        except (AttributeError, pygame.error):
            pass
        self.toast(f"the track editor sent {os.path.basename(path)}", COLOURS["good"])
        self.set_track(path)

    def _sync_if_changed(self) -> None:
        """Widgets follow state the app changed by itself (a new episode hands the wheel back)."""
        sig = (self.run.human_driving, self.clock.paused, self.clock.time_warp, self.mode, self.track.name)
        if sig != self._ui_signature:
            self._ui_signature = sig
            self.sync_ui()

    def _record_frame(self, dt) -> None:
        if self.recorder is None:
            return
        if self.options.fixed_dt is not None or self.recorder.due(dt):
            self.recorder.add(self.screen.subsurface(self.view_rect))
        if self.recorder.full:
            self.toggle_recording()
        elif not self.headless:  # a headless recording has nobody to remind
            self._draw_rec_badge()

    def _draw_widgets(self, dt) -> None:
        if self.manager is None or not self.sidebar.visible:
            return
        self._widget_dt += dt
        if not self.detail.due(WIDGETS_EVERY, 1):  # a slow machine redraws the widgets less often
            return
        dt, self._widget_dt = self._widget_dt, 0.0
        self.screen.fill(COLOURS["panel"], self.sidebar.rect)  # no leftovers of a closed list or tooltip
        if self.frames % 10 == 0:
            self.sidebar.set_log(self.log_lines())
        self.manager.update(dt)
        self.manager.draw_ui(self.screen)
        self.sidebar.draw_scrollbar(self.screen)

    def measured_rates(self) -> tuple[float, float, bool]:
        """(frames per second, control steps per second, measured) over the last second of wall time."""
        times = self._frame_times
        span = times[-1][0] - times[0][0] if len(times) > 1 else 0.0
        if span >= 0.5:
            return (len(times) - 1) / span, sum(n for _, n in times[1:]) / span, True
        return 1.0 / (self.options.fixed_dt or 1.0 / self.options.fps), self.clock.time_warp / self.clock.control_dt, False

    def real_speed(self) -> float | None:
        """Simulated seconds per wall second over the last second (None while paused or not yet measured)."""
        _, steps, measured = self.measured_rates()
        if not measured or self.clock.paused or self.ui_pauses:
            return None
        return steps * self.clock.control_dt

    def clock_behind(self) -> bool:
        """The simulation runs visibly slower than the chosen speed (this computer cannot keep up)."""
        real = self.real_speed()
        return real is not None and real < 0.9 * self.clock.time_warp

    def rates_text(self, short: bool = False) -> str:
        """Frames and control steps per second over the last second, the chosen speed, and the real one when
        the simulation falls behind it (nominal until there is a second)."""
        fps, steps, _ = self.measured_rates()
        paper = paper_rate(self.config.sim.paper_clock)
        rate = warp_label(self.clock.time_warp)
        if self.clock_behind():
            real = f"real ×{self.real_speed():.2g} of {rate}"
            return (f"{fps:.0f} fps · {real}" if short else
                    f"{fps:.0f} fps · {steps:.0f} steps/s · {real} chosen (this computer can't keep up) · F1 help")
        if short:
            return f"{fps:.0f} fps · {rate}"
        rate += " (paper's rate)" if self.clock.time_warp == paper else ""
        lighter = f" · {self.detail.label()}" if self.detail.level else ""
        return f"{fps:.0f} fps · {steps:.0f} steps/s · {rate}{lighter} · F1 help"

    def run_loop(self, max_frames: int | None = None) -> int:
        """The main loop; returns 0 when the window is closed (or after ``max_frames`` frames)."""
        try:
            while self.running and (max_frames is None or self.frames < max_frames):
                if self.options.fixed_dt is not None:
                    dt = self.options.fixed_dt
                else:
                    dt = self._pg_clock.tick(self.options.fps) / 1000.0
                self.frame(dt)
        finally:
            self.close()
        return 0

    def close(self) -> None:
        summary = wheel.drive_summary(self) if not self.headless and self.runs else None
        if summary and not getattr(self, "_summarised", False):  # whose laps they were, on the terminal too
            self._summarised = True
            print(summary, flush=True)
        if self.recorder is not None:
            rec, self.recorder = self.recorder, None
            rec.close()
        for thread in self._writers:  # a GIF still being written is finished, not cut off
            thread.join()
        self._writers = []
        for run in self.runs:
            run.close()
        self.lessons.close()
        if not self.headless:
            pygame.display.quit()

    def _draw_rec_badge(self) -> None:
        rec = self.recorder
        view = self.screen.subsurface(self.view_rect)
        x, y = self.painter.plan.free.centerx, text.px(14)
        if int(self.t * 2) % 2 == 0:
            pygame.draw.circle(view, COLOURS["bad"], (x - text.px(58), y + text.px(9)), text.px(6))
        text.blit(view, f"REC {rec.kind.upper()} {rec.frames / rec.fps:4.1f} s", (x - text.px(46), y), 13,
                  COLOURS["bad"], bold=True)

