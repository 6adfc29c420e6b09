"""The :class:`App`: one window, three modes, and the loop that steps the simulation and draws it.

Modes:

* ``watch`` — one driver laps the track; steer (← → / A D, a gamepad) to take
  the wheel at any moment, ``H`` to hand it back. The log marks who drove when.
* ``drive`` — you drive; the guide's suggestion and the reward are shown as you go.
* ``compare`` — several drivers on the same track at once as ghost cars (each
  in its own world, so they never collide), with a leaderboard. Each car
  starts a new episode on its own after a crash or its last lap.

Each frame: events → the clock says how many fixed control steps are owed
(speed ×¼ … ×16 changes only that number) → every car steps → the camera eases
→ the view is drawn (cars between their last two steps, so motion is smooth at
any frame rate) → the widgets → the display. ``frame(dt)`` does one of these,
so tests and benchmarks drive the app frame by frame with a fixed ``dt``.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

import numpy as np
import pygame

from coil_lab.app import text
from coil_lab.app.camera import ViewCamera
from coil_lab.app.car_run import CarRun
from coil_lab.app.chart import StripChart
from coil_lab.app.clock import SimClock, speed_label
from coil_lab.app.dial import draw_dial
from coil_lab.app.drivers import DriverChoice, load_driver
from coil_lab.app.helpscreen import draw_help
from coil_lab.app.hud import draw_hud, draw_leaderboard
from coil_lab.app.human import key_input, stick_input
from coil_lab.app.legend import Legend
from coil_lab.app.minimap import Minimap
from coil_lab.app.observation import draw_observation
from coil_lab.app.overlays import LAYER_BY_HOTKEY, LAYERS, OverlayRenderer
from coil_lab.app.recorder import Recorder, mp4_available, save_png, timestamped
from coil_lab.app.scene import SceneRenderer
from coil_lab.app.theme import COLOURS, GHOST_COLOURS
from coil_lab.env.cone_track import EnvConfig

MODES = ("watch", "drive", "compare")
LEFT_KEYS = (pygame.K_LEFT, pygame.K_a)
RIGHT_KEYS = (pygame.K_RIGHT, pygame.K_d)
STEER_KEYS = LEFT_KEYS + RIGHT_KEYS
RESTART_AFTER = {"crashed": 25, "finished": 15, "timeout": 10}  # control steps of coasting before a reset
MAX_CARS = 6


@dataclass
class AppOptions:
    """How the app opens. ``fixed_dt`` makes every frame last exactly that long (tests, benchmarks, recording)."""

    mode: str = "watch"
    drivers: list = field(default_factory=lambda: ["coil"])
    track: object = "monza"  # a shipped name, a file, or a Track
    laps: int = 3
    speed: float = 1.0
    size: tuple = (1280, 720)
    fps: int = 60
    guides: list | None = None  # guides whose suggestions are drawn (default: the driver's, else centre)
    sidebar: bool = True
    follow: bool = True
    zoom: float = 30.0  # pixels per metre when following
    seed: int = 0
    output_dir: str = "recordings"
    fixed_dt: float | None = None
    headless: bool = False  # no window, no widgets: draw the view on an off-screen surface (recording)
    config: object = None  # an EnvConfig (or its dict) for every car


class App:
    def __init__(self, options: AppOptions | None = None) -> None:
        self.options = o = options or AppOptions()
        if o.mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {o.mode!r}")
        self.headless = o.headless
        pygame.font.init()
        if self.headless:
            self.screen = pygame.Surface(o.size)
            self.manager = None
        else:
            pygame.display.init()
            pygame.display.set_caption("COIL Lab — Contextual Online Imitation Learning")
            self.screen = pygame.display.set_mode(o.size, pygame.RESIZABLE)
            pygame.key.set_repeat()
            import pygame_gui

            from coil_lab.app.theme import gui_theme

            self.manager = pygame_gui.UIManager(o.size, gui_theme())
            try:
                pygame.joystick.init()
            except pygame.error:
                pass
        self.config = EnvConfig.from_dict(o.config) if isinstance(o.config, dict) else (o.config or EnvConfig())
        self.clock = SimClock(self.config.sim.control_dt, o.speed)
        self.camera = ViewCamera(o.size, o.zoom)
        self.camera.follow = o.follow
        self.scene = SceneRenderer()
        self.overlays = OverlayRenderer()
        self.chart = StripChart()
        self.legend = Legend()
        self.minimap = Minimap()
        self.mode = o.mode
        self.driver_specs = list(o.drivers) or ["coil"]
        self.guides = list(o.guides) if o.guides else None
        self.track = self._load_track(o.track)
        self.runs: list[CarRun] = []
        self.focus = 0
        self.help_visible = False
        self.running = True
        self.held: set[int] = set()
        self.joysticks: dict = {}
        self.toasts: list[list] = []
        self.recorder: Recorder | None = None
        self._writers: list = []  # GIFs being written in the background
        self.t = 0.0  # wall time the app has run (sum of frame dts)
        self.frames = 0
        self._dragging = False
        self._fps_times: list[float] = []
        self._step_times: list[tuple[float, int]] = []
        self._rng = random.Random(o.seed)
        self._pg_clock = pygame.time.Clock()
        self.sidebar = None
        if self.manager is not None:
            from coil_lab.app.sidebar import Sidebar
            from coil_lab.tracks import track_names

            self.sidebar = Sidebar(self.manager, track_names())
            self.sidebar.visible = o.sidebar
        self._log_signature = None
        self.build_runs()
        self._layout()

    # ------------------------------------------------------------------ set-up
    def _load_track(self, spec):
        from coil_lab.tracks import Track, load_track

        return spec if isinstance(spec, Track) else load_track(str(spec))

    def build_runs(self) -> None:
        """Cars for the current mode, driver(s) and track."""
        for run in self.runs:
            run.close()
        o = self.options
        if self.mode == "drive":
            choices = [DriverChoice("human", "You", None, is_human=True)]
        elif self.mode == "watch":
            choices = [load_driver(self.driver_specs[0])]
        else:
            choices = [load_driver(s) for s in self.driver_specs[:MAX_CARS]]
        self.runs = []
        for i, choice in enumerate(choices):
            colour = COLOURS["human"] if choice.is_human else (
                COLOURS["agent"] if self.mode != "compare" else GHOST_COLOURS[i % len(GHOST_COLOURS)])
            run = CarRun(self.track, choice, colour, laps=o.laps, guides=self.guides, config=self.config,
                         seed=o.seed)
            self.runs.append(run)
            if choice.note:
                self.toast(choice.note, COLOURS["warn"], 10.0)
        self.focus = min(self.focus, len(self.runs) - 1) if self.mode == "compare" else 0
        self.clock.reset()
        self.camera._eased = False
        if not self.camera.follow:
            self._fit()

    @property
    def run(self) -> CarRun:
        """The focused car (the one the overlays, HUD and takeover are about)."""
        return self.runs[self.focus]

    @property
    def notes(self) -> list[str]:
        return [r.choice.note for r in self.runs if r.choice.note]

    def _layout(self) -> None:
        w, h = self.screen.get_size()
        side = self.sidebar is not None and self.sidebar.visible
        from coil_lab.app.sidebar import WIDTH

        self.view_rect = pygame.Rect(0, 0, w - (WIDTH if side else 0), h)
        self.camera.resize(self.view_rect.size)
        if not self.camera.follow:
            self._fit()
        if self.manager is not None:
            self.manager.set_window_resolution((w, h))
            self.sidebar.build((w, h), self.ui_state())

    def ui_state(self) -> dict:
        run = self.run
        return {
            "mode": self.mode,
            "driver": "human" if self.mode == "drive" else self.driver_specs[0],
            "driver_label": run.choice.label,
            "track": self.track.name,
            "speed": self.clock.speed,
            "paused": self.clock.paused,
            "human_driving": run.human_driving,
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

    # ------------------------------------------------------------------ actions
    def toast(self, message: str, colour=(235, 235, 240), seconds: float = 3.5) -> None:
        self.toasts = [t for t in self.toasts if t[0] != message]
        self.toasts.append([message, colour, self.t + seconds])
        del self.toasts[:-4]

    def set_mode(self, mode: str) -> None:
        if mode == self.mode:
            return
        self.mode = mode
        if mode == "compare" and len(self.driver_specs) < 2:
            self.driver_specs = list(dict.fromkeys(self.driver_specs + ["coil", "guide:centre", "ppo", "bc"]))[:4]
        self.focus = 0
        self.build_runs()
        self._sync_ui(rebuild=True)

    def set_driver(self, spec: str) -> None:
        if self.mode == "compare":
            self.add_car(spec)
            return
        if spec.lower() in ("human", "you"):
            self.set_mode("drive")
            return
        self.driver_specs = [spec] + [s for s in self.driver_specs if s != spec]
        if self.mode == "drive":
            self.mode = "watch"
        self.build_runs()
        self._sync_ui(rebuild=True)

    def add_car(self, spec: str) -> None:
        if len(self.runs) >= MAX_CARS:
            self.toast(f"at most {MAX_CARS} cars", COLOURS["warn"])
            return
        self.driver_specs = self.driver_specs[:len(self.runs)] + [spec]
        self.build_runs()
        self.focus = len(self.runs) - 1
        self._sync_ui()

    def remove_car(self) -> None:
        if len(self.runs) <= 1:
            return
        del self.driver_specs[self.focus]
        self.build_runs()
        self._sync_ui()

    def set_track(self, track) -> None:
        from coil_lab.tracks import TrackError

        try:
            self.track = self._load_track(track)
        except TrackError as exc:
            self.toast(str(exc), COLOURS["bad"], 6.0)
            return
        self.build_runs()
        if not self.camera.follow:
            self._fit()
        self._sync_ui(rebuild=True)

    def random_track(self) -> None:
        from coil_lab.tracks import generate_track

        seed = self._rng.randrange(1, 100000)
        self.set_track(generate_track(seed, name=f"generated-{seed}"))
        self.toast(f"generated track, seed {seed}")

    def reset(self) -> None:
        for run in self.runs:
            run.reset()
        self.clock.reset()

    def take_or_hand_back(self) -> None:
        run = self.run
        if run.human_driving:
            if not run.hand_back():
                self.toast("you are the only driver here (Drive mode)", COLOURS["muted"])
        else:
            run.take_wheel()
        self._sync_ui()

    def toggle_layer(self, key: str, value: bool | None = None) -> None:
        if value is None:
            self.overlays.toggle(key)
        else:
            self.overlays.enabled[key] = bool(value)
        self._sync_ui()

    def screenshot(self, path=None):
        path = path or timestamped(self.options.output_dir, ".png")
        save_png(self.screen, path)
        self.toast(f"saved {path}", COLOURS["good"])
        return path

    def toggle_recording(self, kind: str = "gif") -> None:
        if self.recorder is not None:
            rec, self.recorder = self.recorder, None
            self.toast(f"writing {rec.path} …", COLOURS["muted"], 30.0)

            def done(path, frames):
                self.toast(f"saved {path} ({frames} frames)", COLOURS["good"], 5.0)

            thread = rec.close(background=True, done=done)
            if thread is not None:
                self._writers.append(thread)
        else:
            if kind == "mp4" and not mp4_available():
                self.toast("MP4 needs imageio-ffmpeg (pip install -r requirements.txt); recording a GIF",
                           COLOURS["warn"], 5.0)
                kind = "gif"
            self.recorder = Recorder(timestamped(self.options.output_dir, f".{kind}"),
                                     fps=20.0 if kind == "gif" else 30.0,
                                     max_seconds=60.0 if kind == "gif" else 0)
            self.toast(f"recording {self.recorder.path} (V to stop)", COLOURS["bad"])
        self._sync_ui()

    def _fit(self) -> None:
        """The whole track in view, in the part of the view the panels leave free (when that is big enough)."""
        g = self.scene.geometry(self.track)
        w, h = self.view_rect.size if hasattr(self, "view_rect") else self.camera.size
        ov = self.overlays
        left = 324 if ov.on("hud") or ov.on("samples") or self.mode == "compare" else 0
        right = w - (256 if ov.on("legend") or ov.on("minimap") else 0)
        bottom = h - (154 if ov.on("chart") or ov.on("needles") else 0)
        rect = (left, 0, right - left, bottom)
        if rect[2] < 0.45 * w or rect[3] < 0.5 * h:
            rect = (0, 0, w, h)
        self.camera.fit_in(np.vstack([g.outer, g.inner]), rect)

    def _sync_ui(self, rebuild: bool = False) -> None:
        if self.sidebar is None:
            return
        if rebuild:
            self.sidebar.build(self.screen.get_size(), self.ui_state())
        else:
            self.sidebar.sync(self.ui_state())

    def _do(self, action) -> None:
        name, value = action
        if name == "mode":
            self.set_mode(value)
        elif name == "driver":
            self.set_driver(value)
        elif name == "add_car":
            self.add_car(value)
        elif name == "remove":
            self.remove_car()
        elif name == "track":
            self.set_track(value)
        elif name == "track_file":
            self.set_track(value)
        elif name == "random_track":
            self.random_track()
        elif name == "reset":
            self.reset()
        elif name == "pause":
            self.clock.paused = not self.clock.paused
        elif name == "step":
            self.clock.single_step()
        elif name == "speed":
            self.clock.set_speed(value)
        elif name == "wheel":
            self.take_or_hand_back()
        elif name == "follow":
            self._toggle_follow()
        elif name == "layer":
            self.toggle_layer(*value)
        elif name == "shot":
            self.screenshot()
        elif name in ("gif", "mp4"):
            self.toggle_recording(name)
        elif name == "help":
            self.help_visible = not self.help_visible
        self._sync_ui()

    def _toggle_follow(self) -> None:
        if self.camera.follow:
            self._fit()
        else:
            self.camera.start_follow()

    # ------------------------------------------------------------------ events
    def handle_event(self, event) -> None:
        if self.manager is not None:
            consumed = self.manager.process_events(event)
            action = self.sidebar.handle(event)
            if action is not None:
                self._do(action)
            if consumed and event.type in (pygame.MOUSEBUTTONDOWN, pygame.MOUSEWHEEL):
                return
        t = event.type
        if t == pygame.QUIT:
            self.running = False
        elif t == pygame.VIDEORESIZE:
            size = (max(640, event.w), max(480, event.h))
            surf = pygame.display.get_surface()
            if surf is None or surf.get_size() != size:
                surf = pygame.display.set_mode(size, pygame.RESIZABLE)
            self.screen = surf
            self._layout()
        elif t == getattr(pygame, "WINDOWFOCUSLOST", -1):
            self.held.clear()
        elif t == pygame.KEYDOWN:
            self._key_down(event)
        elif t == pygame.KEYUP:
            self.held.discard(event.key)
        elif t == pygame.MOUSEBUTTONDOWN and event.button == 1 and self.view_rect.collidepoint(event.pos):
            self._dragging = True
        elif t == pygame.MOUSEBUTTONUP and event.button == 1:
            self._dragging = False
        elif t == pygame.MOUSEMOTION and self._dragging:
            dx, dy = event.rel
            if dx or dy:
                self.camera.pan_pixels(dx, dy)
                self._sync_ui()
        elif t == pygame.MOUSEWHEEL:
            pos = pygame.mouse.get_pos()
            if self.view_rect.collidepoint(pos):
                self.camera.zoom(1.15 ** event.y, about=pos)
        elif t == getattr(pygame, "JOYDEVICEADDED", -1):
            try:
                js = pygame.joystick.Joystick(event.device_index)
                self.joysticks[js.get_instance_id()] = js
                self.toast(f"gamepad connected: {js.get_name()}")
            except pygame.error:
                pass
        elif t == getattr(pygame, "JOYDEVICEREMOVED", -1):
            self.joysticks.pop(getattr(event, "instance_id", None), None)
        elif t == pygame.JOYBUTTONDOWN and event.button == 0:
            self.take_or_hand_back()

    def _text_entry_focused(self) -> bool:
        if self.manager is None:
            return False
        focus = self.manager.get_focus_set()
        return any(type(el).__name__.startswith("UITextEntry") for el in (focus or ()))

    def _key_down(self, event) -> None:
        if self._text_entry_focused():
            return
        key, mods = event.key, event.mod
        self.held.add(key)
        if key in STEER_KEYS:
            run = self.run
            if not run.human_driving:
                run.take_wheel()
                self._sync_ui()
            run.waiting = False
            return
        if key in (pygame.K_UP, pygame.K_w, pygame.K_RETURN):
            self.run.waiting = False
            return
        ch = event.unicode
        if key == pygame.K_F1 or ch == "?":
            self.help_visible = not self.help_visible
        elif key in (pygame.K_ESCAPE, pygame.K_q):
            if self.help_visible and key == pygame.K_ESCAPE:
                self.help_visible = False
            else:
                self.running = False
        elif key == pygame.K_SPACE:
            self.clock.paused = not self.clock.paused
        elif key == pygame.K_n:
            self.clock.single_step()
        elif key == pygame.K_r:
            self.reset()
        elif key == pygame.K_h:
            self.take_or_hand_back()
        elif key in (pygame.K_PLUS, pygame.K_EQUALS, pygame.K_KP_PLUS, pygame.K_RIGHTBRACKET):
            self.toast(f"speed {speed_label(self.clock.faster())}")
        elif key in (pygame.K_MINUS, pygame.K_KP_MINUS, pygame.K_LEFTBRACKET):
            self.toast(f"speed {speed_label(self.clock.slower())}")
        elif key == pygame.K_c:
            self._toggle_follow()
        elif key == pygame.K_f:
            self._fit()
        elif key == pygame.K_TAB:
            self.focus = (self.focus + 1) % len(self.runs)
        elif key == pygame.K_p:
            self.screenshot()
        elif key == pygame.K_v:
            self.toggle_recording("mp4" if mods & pygame.KMOD_SHIFT else "gif")
        elif key == pygame.K_F2 and self.sidebar is not None:
            self.sidebar.visible = not self.sidebar.visible
            self._layout()
        elif ch in LAYER_BY_HOTKEY:
            self.toggle_layer(LAYER_BY_HOTKEY[ch])
        self._sync_ui()

    def _human_input(self) -> None:
        run = self.run
        value = key_input(_HeldKeys(self.held), LEFT_KEYS, RIGHT_KEYS)
        analog = None
        for js in self.joysticks.values():
            analog = stick_input(js)
            if analog is not None:
                break
        if analog is not None and not run.human_driving and self.mode != "drive":
            run.take_wheel()
        if analog is not None:
            run.waiting = False
        run.human.set_input(value, analog)

    # ------------------------------------------------------------------ simulation
    def simulate(self, steps: int) -> None:
        """Run ``steps`` control steps of every car, resetting episodes that are over."""
        for _ in range(steps):
            for run in self.runs:
                run.step()
            self._restart_finished()

    def _restart_finished(self) -> None:
        """A car whose episode is over starts a new one once it has coasted a moment (in every mode:
        in compare mode a crashed ghost is back on track while the others go on; the leaderboard keeps
        its best lap and counts its crashes)."""
        for r in self.runs:
            if not r.running and r.ended_steps >= RESTART_AFTER.get(r.state, 20):
                r.reset()

    # ------------------------------------------------------------------ one frame
    def frame(self, dt: float) -> None:
        """Events, simulation, drawing and display for one frame that lasted ``dt`` seconds."""
        self.t += dt
        self.frames += 1
        if not self.headless:
            for event in pygame.event.get():
                self.handle_event(event)
        self._human_input()
        steps = self.clock.advance(dt)
        self.simulate(steps)
        self._step_times.append((self.t, steps))
        self._fps_times.append(self.t)
        self._fps_times = [x for x in self._fps_times if x > self.t - 1.0]
        self._step_times = [x for x in self._step_times if x[0] > self.t - 1.0]
        pose = self.run.drawn_pose(self.clock.alpha)
        lead = 0.25 * self.config.sensor.range
        self.camera.update(pose[:2], dt, lead=(math.cos(pose[2]) * lead, math.sin(pose[2]) * lead))
        self.draw()
        if self.recorder is not None:
            if self.options.fixed_dt is not None or self.recorder.due(dt):
                self.recorder.add(self.screen.subsurface(self.view_rect))
            if self.recorder.full:
                self.toggle_recording()
            elif not self.headless:  # a headless recording has nobody to remind
                self._draw_rec_badge()
        if self.manager is not None and self.sidebar.visible:
            sig = (tuple(len(r.log) for r in self.runs), self.frames // 10)
            if sig != self._log_signature:
                self._log_signature = sig
                self.sidebar.set_log(self.log_lines())
            self.manager.update(dt)
            self.manager.draw_ui(self.screen)
        if not self.headless:
            pygame.display.flip()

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
        if self.recorder is not None:
            rec, self.recorder = self.recorder, None
            rec.close()
        for thread in self._writers:  # a GIF still being written is finished, not cut off
            thread.join()
        self._writers = []
        for run in self.runs:
            run.close()
        if not self.headless:
            pygame.display.quit()

    # ------------------------------------------------------------------ drawing
    def draw(self) -> None:
        view = self.screen.subsurface(self.view_rect)
        cam = self.camera
        run = self.run
        alpha = self.clock.alpha
        pose = run.drawn_pose(alpha)
        ov = self.overlays
        self.scene.draw_ground(view, cam, self.track)
        ov.draw_under(view, cam, run, pose)
        perception = run.info["perception"]
        self.scene.draw_cones(view, cam, run.world, perception.detected, dim_undetected=ov.on("cones"))
        ov.draw_over(view, cam, run, pose)
        taken: list = []
        for i, other in enumerate(self.runs):
            if i == self.focus:
                continue
            p = other.drawn_pose(alpha)
            self.scene.draw_car(view, cam, other, p, other.world.steering_deg, other.colour, alpha=140,
                                label=other.choice.label if len(self.runs) > 1 else None,
                                crashed=other.state == "crashed", taken=taken)
        self.scene.draw_car(view, cam, run, pose, run.world.steering_deg, run.colour,
                            label=run.choice.label if len(self.runs) > 1 else None,
                            crashed=run.state == "crashed", taken=taken)
        if run.state == "crashed":
            x, y = cam.point(pose[0], pose[1])
            r = 14 + (run.ended_steps % 10) * 3
            pygame.draw.circle(view, COLOURS["crash"], (x, y), r, 2)
        ov.draw_car_layers(view, cam, run, pose)
        self._draw_panels(view)

    def _draw_panels(self, view) -> None:
        w, h = view.get_size()
        ov = self.overlays
        run = self.run
        y = 12
        if ov.on("hud"):
            rect = draw_hud(view, (12, y), run, self.clock, self.mode)
            y = rect.bottom + 8
        if self.mode == "compare":
            y = draw_leaderboard(view, (12, y), self.runs, self.focus).bottom + 8
        if ov.on("samples") and y + 150 < h - 12 - 130:
            draw_observation(view, (12, y), run)
        right_y = 12
        if ov.on("minimap"):
            rect = self.minimap.draw(view, (w - 12 - self.minimap.size[0], 12), self.scene.geometry(self.track),
                                     self.runs, self.focus, self.camera)
            right_y = rect.bottom + 8
        guide_names = [name for name, _ in run.guides]
        if ov.on("legend") and w >= 860:  # narrower views keep the middle free for the car
            lw, _ = self.legend.size(guide_names)
            self.legend.draw(view, (w - 12 - lw, right_y), ov.enabled, guide_names,
                             {layer.key: layer.hotkey for layer in LAYERS})
        strip_h = 130
        if ov.on("chart") or ov.on("needles"):
            top = h - 12 - strip_h
            dial_w = 0
            if ov.on("needles"):
                dial_rect = pygame.Rect(12, top, 160, strip_h)
                self.dial_shown = draw_dial(view, dial_rect, run)
                dial_w = dial_rect.width + 8
            if ov.on("chart"):
                chart_rect = pygame.Rect(12 + dial_w, top, max(200, w - 24 - dial_w), strip_h)
                self.chart.draw(view, chart_rect, run)
                self._draw_rates(view, chart_rect)
        self._draw_notes(view)
        if self.help_visible:
            draw_help(view, view.get_rect())

    def _draw_rates(self, view, rect) -> None:
        fps = len(self._fps_times)
        steps = sum(n for _, n in self._step_times)
        msg = f"{fps} fps · {steps} steps/s · {speed_label(self.clock.speed)} · F1 keys"
        if self.clock.lagging:
            msg += " (simulation can't keep up)"
        text.blit(view, msg, (rect.right - 10, rect.top + 5), 11, COLOURS["muted"], anchor="topright")

    def _draw_notes(self, view) -> None:
        """Passing messages (saved files, speed, notes), stacked upwards above the steering strip."""
        from coil_lab.app import draw

        w, h = view.get_size()
        self.toasts = [t for t in self.toasts if t[2] > self.t]
        y = h - 12 - 130 - 12
        for message, colour, _ in reversed(self.toasts):
            surf = text.render(message, 13, colour, bold=True)
            rect = surf.get_rect(midbottom=(w // 2, y))
            box = rect.inflate(24, 12)
            draw.panel(view, box, alpha=230, border=colour)
            view.blit(surf, rect)
            y = box.top - 6

    def _draw_rec_badge(self) -> None:
        rec = self.recorder
        view = self.screen.subsurface(self.view_rect)
        x = view.get_width() // 2
        y = 14
        on = int(self.t * 2) % 2 == 0
        if on:
            pygame.draw.circle(view, COLOURS["bad"], (x - 58, y + 9), 6)
        text.blit(view, f"REC {rec.kind.upper()} {rec.frames / rec.fps:4.1f} s", (x - 46, y), 13, COLOURS["bad"],
                  bold=True)


class _HeldKeys:
    """``pressed[k]`` for the keys the app saw go down and not yet up (posted events included)."""

    def __init__(self, held: set) -> None:
        self.held = held

    def __getitem__(self, key) -> bool:
        return key in self.held
