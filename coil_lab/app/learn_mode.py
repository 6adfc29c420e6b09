"""The app's *Learn* mode (``python main.py learn``): learners train in their own processes while you watch.

Layout: on the left the display track (a test track the learners never train
on, lagoon by default) with one car per learner, each driving its learner's
newest weights deterministically and labelled with the update it drives; on
the right the live Figure 6, each learner's figures (steps, steps/s, time left,
σ, for COIL the guide's influence), and the *practising* view: one of a
learner's own training episodes with the sampled steering it took. Controls
are listed along the bottom and in F1 help.

The app never waits for a learner: each frame it takes what the learners sent
(:meth:`~coil_lab.agents.learner.LearnerHandle.poll`) and moves on. Quitting
while a learner trains asks first; a quit, a window close, or SIGTERM to the
app ends every learner (SIGTERM to each: its run keeps its last checkpoint),
so no learner process outlives the window.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import pygame

from coil_lab.agents.learner import LearnerHandle
from coil_lab.app import learn_view as lv
from coil_lab.app.app import auto_scale, fit_to_screen
from coil_lab.app.live_car import LiveCar
from coil_lab.tracks import load_track
from coil_lab.ui import text
from coil_lab.ui.palette import COLOURS, driver_colour

LABELS = {"coil": "COIL", "ppo": "RL (PPO)", "bc-ppo": "BC→PPO", "jsrl": "JSRL", "residual": "Residual"}
WARPS = (0.5, 1.0, 2.0, 4.0, 8.0)
BACKGROUND = (12, 14, 18)


@dataclass
class LearnOptions:
    specs: list = field(default_factory=list)  # coil_lab.cli.learn.learner_specs
    track: str = "lagoon"
    quit_when_done: bool = False
    time_warp: float | None = None
    size: tuple = (1280, 720)
    ui_scale: float | None = None
    fullscreen: bool = False
    fit_screen: bool = False
    headless: bool = False  # draw off-screen (benchmarks, screenshots)
    fps: int = 30  # the display cars move smoothly at 30; the rest of the CPU is the learners'


class LearnApp:
    """The Learn mode window and its loop (``frame(dt)`` is one frame, for tests and benchmarks)."""

    def __init__(self, options: LearnOptions) -> None:
        self.options = o = options
        self.track = load_track(o.track)  # a ValueError (one line) before any learner starts
        pygame.font.init()
        if o.headless:
            self.screen = pygame.Surface(o.size)
        else:
            # SDL's window surface without its renderer: where the renderer is a software OpenGL (a virtual
            # display, a machine without a GPU driver) it costs ~7 ms of CPU per update even of a 10x10
            # rectangle, against 0.05 ms (measured under Xvfb); the learners need that CPU.
            os.environ.setdefault("SDL_FRAMEBUFFER_ACCELERATION", "0")
            pygame.display.init()
            pygame.display.set_caption("COIL Lab: Learn — RL and COIL training, live")

            size = fit_to_screen(o.size) if o.fit_screen else tuple(o.size)
            flags = pygame.FULLSCREEN if o.fullscreen else pygame.RESIZABLE
            self.screen = pygame.display.set_mode((0, 0) if o.fullscreen else size, flags)

        text.set_scale(auto_scale(self.screen.get_size()) * float(o.ui_scale or 1.0))
        self.warp = float(o.time_warp or 2.0)
        self.seed_offset = 0
        self.handles: list[LearnerHandle] = []
        self.cars: list[LiveCar] = []
        self.track_panel = lv.TrackPanel()
        self.practice_panel = lv.TrackPanel()
        self.chart = lv.ChartCache()
        self.practice_of = 0  # whose practising episode is shown
        self._practice_i = 0.0
        self._practice_tracks: dict = {}
        self.running = True
        self.help = False
        self.question: str | None = None  # "quit" while the quit question is open
        self.frames = 0
        self.frame_ms: list[float] = []
        self._owed = 0.0
        self._signalled = None
        self._clock = pygame.time.Clock()
        self._full = True  # the next frame draws the whole window
        self._car_rects: list = []
        self._panel_sig = None
        self._panel_t = self._practice_t = 0.0
        self._practice_rect = None
        self._title_sig = None
        self.frame_gaps_ms: list[float] = []  # wall time between frames (what the eye sees)
        self._last_frame = None
        self._old_term = signal.signal(signal.SIGTERM, self._on_sigterm)
        self.start(o.specs)

    # ------------------------------------------------------------------ learners
    def start(self, specs) -> None:
        taken = []
        for spec in specs:
            h = LearnerHandle(spec)
            h.start()
            colour = driver_colour("coil" if spec["name"] == "coil" else "rl" if spec["name"] == "ppo" else "model",
                                   taken=taken)
            taken.append(colour)
            self.handles.append(h)
            self.cars.append(LiveCar(h, self.track, colour, LABELS.get(spec["name"], spec["name"]),
                                     seed=int(spec["config"].get("seed", 0))))

    def end_learners(self) -> None:
        for h in self.handles:
            h.end()
        for car in self.cars:
            car.close()

    def restart_with_seed(self) -> None:
        """Every learner again with the next seed, into ``OUT/seed<N>/``."""
        self.end_learners()
        self.seed_offset += 1
        specs = []
        for h in self.handles:
            s = dict(h.spec)
            config = dict(s["config"], seed=int(s["config"]["seed"]) + 1)
            out = Path(s["out"])
            root = out.parent.parent if out.parent.name.startswith("seed") else out.parent
            s.update(config=config, out=str(root / f"seed{config['seed']}" / out.name),
                     command=(s.get("command") or "") + f" (seed {config['seed']})")
            specs.append(s)
        self.handles, self.cars = [], []
        self.start(specs)

    @property
    def training(self) -> list[LearnerHandle]:
        return [h for h in self.handles if not h.finished]

    # ------------------------------------------------------------------ events
    def _on_sigterm(self, signum, frame) -> None:
        self._signalled = signum
        self.running = False

    def key(self, event) -> None:
        k = event.key
        if self.question == "quit":
            if k in (pygame.K_y, pygame.K_RETURN):
                self.running = False
            elif k == pygame.K_s:
                for h in self.training:
                    h.command("save")
                self.question = "saving"
            elif k in (pygame.K_n, pygame.K_ESCAPE):
                self.question = None
            return
        if self.help and k in (pygame.K_F1, pygame.K_ESCAPE):
            self.help = False
        elif k == pygame.K_F1:
            self.help = True
        elif k == pygame.K_ESCAPE:
            self.ask_quit()
        elif k == pygame.K_SPACE:
            paused = any(h.state == "paused" for h in self.handles)
            for h in self.training:
                h.command("resume" if paused else "pause")
        elif k == pygame.K_s:
            for h in self.training:
                h.command("save")
        elif k == pygame.K_x:
            for h in self.training:
                h.command("stop")
        elif k == pygame.K_r:
            self.restart_with_seed()
        elif k == pygame.K_LEFTBRACKET:
            self.warp = max(WARPS[0], max([w for w in WARPS if w < self.warp], default=WARPS[0]))
        elif k == pygame.K_RIGHTBRACKET:
            self.warp = min(WARPS[-1], min([w for w in WARPS if w > self.warp], default=WARPS[-1]))
        elif k == pygame.K_TAB and self.handles:
            self.practice_of = (self.practice_of + 1) % len(self.handles)
            self._practice_i = 0.0

    def ask_quit(self) -> None:
        """Quit now when nothing would be lost, else ask (Y quits, S saves the models first, N goes on)."""
        if self.training:
            self.question = "quit"
        else:
            self.running = False

    def events(self) -> None:
        for event in pygame.event.get():
            if event.type in (pygame.KEYDOWN, pygame.VIDEORESIZE, pygame.WINDOWEXPOSED, pygame.QUIT):
                self._full = True
            if event.type == pygame.QUIT:
                self.ask_quit()
            elif event.type == pygame.KEYDOWN:
                self.key(event)
            elif event.type == pygame.VIDEORESIZE and not self.options.headless:
                self.screen = pygame.display.get_surface()

    # ------------------------------------------------------------------ a frame
    def frame(self, dt: float) -> None:
        t0 = time.perf_counter()
        self.frames += 1
        if not self.options.headless:
            self.events()
        for h, car in zip(self.handles, self.cars, strict=True):
            if h.poll():
                car.take_weights()
        if self.question == "saving" and all(h.saved or h.finished for h in self.handles):
            self.running = False  # saved: quit, as asked
        control_dt = self.cars[0].run.config.sim.control_dt if self.cars and self.cars[0].ready else 0.05
        self._owed = min(self._owed + dt * self.warp / control_dt, 20.0)
        n = int(self._owed)
        self._owed -= n
        for car in self.cars:
            car.step(n)
        self._practice_i += dt * self.warp / control_dt
        if self._full or self.help or self.question is not None:
            self.draw()
            if not self.options.headless:
                pygame.display.flip()
        else:
            dirty = self.draw_changes()
            if not self.options.headless:
                pygame.display.update(dirty)
        if self.options.quit_when_done and self.handles and not self.training:
            self.running = False
        end = time.perf_counter()
        self.frame_ms.append((end - t0) * 1000.0)
        if self._last_frame is not None:
            self.frame_gaps_ms.append((end - self._last_frame) * 1000.0)
        self._last_frame = end

    def run_loop(self, max_frames: int | None = None) -> int:
        try:
            while self.running and (max_frames is None or self.frames < max_frames):
                dt = self._clock.tick(self.options.fps) / 1000.0
                self.frame(min(dt, 0.1))
        finally:
            self.close()
        for h, car in zip(self.handles, self.cars, strict=True):
            driven = ",".join(str(u) for u in sorted(set(car.updates_driven))) or "none"
            print(f"learn: {h.name}: {h.state}, {h.steps:,} steps; updates driven: {driven}"
                  + (f"; {h.error}" if h.error else "")
                  + (f"; model {h.result['model']}" if h.result and not h.result.get("interrupted") else ""),
                  flush=True)
        failed = [h for h in self.handles if h.state == "failed"]
        return 143 if self._signalled else (1 if failed and self.options.quit_when_done else 0)

    def close(self) -> None:
        self.end_learners()
        signal.signal(signal.SIGTERM, self._old_term)
        if not self.options.headless:
            pygame.display.quit()

    # ------------------------------------------------------------------ drawing
    PANEL_S = 0.5  # the figures are drawn again at least this often (steps/s, time left)
    PRACTICE_S = 0.1  # the practising car moves at 10 frames a second

    def _layout(self):
        w, h = self.screen.get_size()
        bar = text.line_height(12) + text.px(10)
        split = int(w * 0.58)
        track = pygame.Rect(0, 0, split, h - bar)
        right = pygame.Rect(split + text.px(8), text.px(8), w - split - text.px(16), h - bar - text.px(16))
        return track, right, pygame.Rect(0, h - bar, w, bar)

    def draw(self) -> None:
        """The whole window (the first frame, after a key, with the help or the question open, screenshots)."""
        surf = self.screen
        surf.fill(BACKGROUND)
        track_rect, right, bar = self._layout()
        view = self.track_panel.draw_track(surf, track_rect, self.track)
        self._car_rects = self._draw_cars(view)
        self._draw_title(view)
        self._draw_panel(surf, right)
        self._draw_controls(surf, bar)
        if self.help:
            lv.draw_help(surf)
        if self.question == "quit":
            n = len(self.training)
            lv.draw_question(surf, [f"{n} learner{'s are' if n != 1 else ' is'} still training.",
                                    "Y: quit (each run keeps its last checkpoint: `train ... --resume` continues it)",
                                    "S: save the models now, then quit", "N: keep training"])
        self._full = False

    def draw_changes(self) -> list[pygame.Rect]:
        """Only what moved or changed since the last frame; the screen rectangles it drew.

        The cars and their labels are drawn again over the cached track; the figures when their data changed
        or every ``PANEL_S``; the practising car every ``PRACTICE_S``. A frame then sends a few small
        rectangles to the display instead of the whole window, which leaves the CPU to the learners."""
        surf = self.screen
        track_rect, right, _ = self._layout()
        view = surf.subsurface(track_rect)
        image = self.track_panel._image
        dirty = []
        for r in self._car_rects:
            r = r.clip(view.get_rect())
            view.blit(image, r, r)
            dirty.append(r.move(track_rect.topleft))
        self._car_rects = self._draw_cars(view)
        dirty += [r.move(track_rect.topleft) for r in self._car_rects]
        title = pygame.Rect(0, 0, track_rect.w, text.px(48))
        title_sig = (tuple(c.ready or c.handle.finished for c in self.cars), self.warp)
        if any(r.colliderect(title) for r in dirty) or title_sig != self._title_sig:
            self._title_sig = title_sig
            view.blit(image, title, title)
            self._draw_title(view)
            dirty.append(title)
        now = time.perf_counter()
        signature = self._signature()
        if signature != self._panel_sig or now - self._panel_t >= self.PANEL_S:
            self._panel_sig, self._panel_t = signature, now
            self._draw_panel(surf, right)
            dirty.append(right.inflate(text.px(4), text.px(4)))
        elif now - self._practice_t >= self.PRACTICE_S and self._practice_rect is not None:
            self._practice_t = now
            surf.fill(BACKGROUND, self._practice_rect)
            self._draw_practice(surf, self._practice_rect)
            dirty.append(self._practice_rect)
        return dirty

    def _signature(self):
        return tuple((h.state, h.weights_received, len(h.iterations), h.first_success, len(h.saved), h.error,
                      len(c.influence), c.error) for h, c in zip(self.handles, self.cars, strict=True))

    def _draw_cars(self, view) -> list[pygame.Rect]:
        taken: list = []
        boxes = []
        for car in self.cars:
            if not car.ready:
                continue
            run = car.run
            box = self.track_panel.draw_car(view, run.pose, run.config.sim.car, run.world.steering_deg,
                                            car.colour, crashed=run.state == "crashed")
            if box is None:
                continue
            boxes.append(box.inflate(4, 4))
            label = f"{car.label} · update {car.update} · {car.update_steps:,} steps"
            placed = text.place_label(view, label, [((box.right + 4, box.y), "bottomleft"),
                                                    ((box.x - 4, box.bottom + 2), "topright"),
                                                    ((box.right + 4, box.bottom + 2), "topleft"),
                                                    ((box.x - 4, box.y), "bottomright")], taken, 12, car.colour,
                                      backdrop=BACKGROUND)
            if placed is not None:
                boxes.append(placed.inflate(2, 2))
        return boxes

    def _draw_panel(self, surf, right: pygame.Rect) -> None:
        """The live Figure 6, each learner's figures and the practising view, in the right column."""
        surf.fill(BACKGROUND, right.inflate(text.px(4), text.px(4)))
        chart_h = int(right.h * 0.42)
        series = []
        for hd, car in zip(self.handles, self.cars, strict=True):
            t, r = hd.curve()
            series.append({"name": car.label, "colour": car.colour, "t": t, "r": r, "first": hd.first_success})
        x_max = max([hd.target_steps for hd in self.handles] or [1])
        self.chart.draw(surf, pygame.Rect(right.x, right.y, right.w, chart_h), series, x_max)
        y = right.y + chart_h + text.px(8)
        for hd, car in zip(self.handles, self.cars, strict=True):
            for line, colour in lv.learner_lines(hd, car):
                text.blit(surf, lv.fit(line, right.w - text.px(8), 12), (right.x + text.px(4), y), 12, colour,
                          bold=line.startswith(hd.name.upper()))
                y += text.line_height(12)
            if car._probe is not None and len(car.influence) >= 2:
                lv.draw_influence(surf, pygame.Rect(right.x + text.px(4), y, right.w - text.px(8), text.px(22)), car)
                y += text.px(26)
            y += text.px(4)
        self._practice_rect = pygame.Rect(right.x, y, right.w, max(text.px(60), right.bottom - y))
        self._draw_practice(surf, self._practice_rect)

    def _draw_title(self, view) -> None:
        warp = f"display ×{self.warp:g}"
        text.blit(view, f"Learn: {' vs '.join(c.label for c in self.cars)}, live on {self.track.name} "
                        f"(a track they never train on) · {warp}", (text.px(10), text.px(8)), 14, lv.TEXT, bold=True)
        waiting = [c.label for c in self.cars if not c.ready and not c.handle.finished]
        if waiting:
            text.blit(view, f"waiting for the first policy of {', '.join(waiting)} (the learners load torch, then "
                            "train one update)…", (text.px(10), text.px(30)), 12, lv.DIM)

    def _draw_practice(self, surf, rect: pygame.Rect) -> None:
        if not self.handles or rect.h < text.px(50):
            return
        h = self.handles[self.practice_of % len(self.handles)]
        car = self.cars[self.practice_of % len(self.cars)]
        p = h.practice
        head = f"Practising (Tab): {car.label}'s training episode"
        if p is None:
            text.blit(surf, head + ": none finished yet", (rect.x + text.px(4), rect.y), 12, lv.DIM)
            return
        ending = "3 laps" if not p.get("crash") else {"cone": "hit a cone", "off_track": "left the track"}.get(
            p["crash"], str(p["crash"]))
        text.blit(surf, lv.fit(f"{head} ending at step {p['step']:,} ({ending}), sampled noisy steering",
                               rect.w - text.px(8), 12), (rect.x + text.px(4), rect.y), 12, lv.TEXT)
        track = self._practice_track(p.get("track"))
        if track is None:
            return
        area = pygame.Rect(rect.x, rect.y + text.line_height(12) + text.px(2), rect.w,
                           rect.h - text.line_height(12) - text.px(2))
        if area.h < 20 or area.w < 20:
            return
        view = self.practice_panel.draw_track(surf, area, track)
        path = p["path"]
        i = int(self._practice_i) % (len(path) + 20)
        shown = path[:min(i + 1, len(path))]
        self.practice_panel.draw_path(view, shown, car.colour)
        x, y, heading, steer = shown[-1]
        spec = car.run.config.sim.car if car.ready else None
        if spec is not None:
            self.practice_panel.draw_car(view, (x, y, heading), spec, steer, car.colour,
                                         crashed=i >= len(path) and bool(p.get("crash")))

    def _practice_track(self, name):
        if name is None:
            return None
        if name not in self._practice_tracks:
            try:
                self._practice_tracks[name] = load_track(name)
            except (ValueError, OSError):
                self._practice_tracks[name] = None
        return self._practice_tracks[name]

    def _draw_controls(self, surf, rect: pygame.Rect) -> None:
        pygame.draw.rect(surf, (20, 23, 29), rect)
        x = rect.x + text.px(10)
        paused = any(hd.state == "paused" for hd in self.handles)
        for key, what in lv.CONTROLS:
            if key == "Space" and paused:
                what = "resume training"
            label = f"{key} {what}"
            text.blit(surf, key, (x, rect.y + text.px(5)), 12, lv.TEXT, bold=True)
            text.blit(surf, what, (x + text.width(key, 12, bold=True) + text.px(4), rect.y + text.px(5)), 12, lv.DIM)
            x += text.width(label, 12) + text.px(22)
        if paused:
            text.blit(surf, "TRAINING PAUSED", (rect.right - text.px(150), rect.y + text.px(5)), 12, COLOURS["bad"],
                      bold=True)
