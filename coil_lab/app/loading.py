"""Starting visibly: the window first, then the track, while torch, Stable-Baselines3 and the models load in
a background thread, stage by stage, the bar and the terminal saying which.

Order of a start (``python main.py``):

1. :func:`open_early` (from ``main.py``, before the command line is even parsed): the window at the size
   that fits the screen, with the loading card — about half a second after the command, torch not imported.
2. The app reads each model's world from its metadata file (:func:`peek_world`, no torch), loads the track and
   draws it behind the card (:func:`show` with a ``backdrop``).
3. Then, and only then, :class:`DriverLoader` imports torch and SB3 and loads each driver in a thread; each
   stage is a step of the bar and one line on the terminal (stderr). The window stays live (it can be moved
   and closed). Starting torch's import earlier, beside the window's own start, was measured: the two share
   one interpreter, so the track came a second later and the first car no sooner.
4. The cars are set up (one more step each) and the first car moves.

This module imports pygame and the UI layer only, so it can open the window before the rest of the app loads.
"""

from __future__ import annotations

import os
import sys
import threading

import pygame

from coil_lab.app import startup
from coil_lab.ui import draw, text
from coil_lab.ui.palette import COLOURS

BASE_SIZE = (1280, 720)  # the window the UI is laid out for at scale 1
SCREEN_SHARE = 0.85  # a window that fits the screen takes this much of its width and height


def fitting_size(desktop=None, size=None) -> tuple[int, int]:
    """The window for the screen: ``size`` (a ``--size``) shrunk to fit it; without one, 85 % of the screen
    (1632×918 at 1080p, 3264×1836 at 4K) but at least 1280×720 where the screen holds that (983×540 on a
    1024×600 netbook); room is always left for the desktop's panels and the title bar; at least 640×480."""
    if desktop is None:
        sizes = pygame.display.get_desktop_sizes() if pygame.display.get_init() else []
        desktop = sizes[0] if sizes and min(sizes[0]) > 0 else (size or BASE_SIZE)
    dw, dh = int(desktop[0]), int(desktop[1])
    cap_w, cap_h = int(dw * 0.96), int(dh * 0.90)
    if size is not None:
        w, h = min(int(size[0]), cap_w), min(int(size[1]), cap_h)
    else:
        w = max(min(BASE_SIZE[0], cap_w), int(dw * SCREEN_SHARE))
        h = max(min(BASE_SIZE[1], cap_h), int(dh * SCREEN_SHARE))
    return max(640, w), max(480, h)


def auto_scale(size) -> float:
    """The UI scale a window of ``size`` gets before the user's factor: 1 at 1280×720, 1.5 at 1920×1080, 3 at
    3840×2160 (so the text follows the screen: a window that fits the screen is scaled as the screen is)."""
    w, h = size
    return max(0.85, min(3.0, min(w / BASE_SIZE[0], h / BASE_SIZE[1])))


def say(message: str) -> None:
    """One line on the terminal about what is loading (stderr, so a command's output stays clean)."""
    print(f"COIL Lab: {message}", file=sys.stderr, flush=True)


def open_early(argv) -> bool:
    """``python main.py`` with no arguments: open the window and show the loading card now, before the rest of
    the app is imported (the app then reuses this window). False, doing nothing, where no window can open
    here or another command was asked for (it reports that itself)."""
    if list(argv):
        return False
    if not os.environ.get("SDL_VIDEODRIVER") and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    try:
        pygame.display.init()
        pygame.font.init()
        pygame.display.set_caption("COIL Lab: Contextual Online Imitation Learning")
        screen = pygame.display.set_mode(fitting_size(), pygame.RESIZABLE)
    except pygame.error:
        return False
    text.set_scale(auto_scale(screen.get_size()))
    say("opening the window; loading the simulator")
    show(screen, "starting: loading the simulator (the track shows in a moment, then the cars)")
    return True


def _import_torch() -> None:
    import torch  # noqa: F401, PLC0415 - heavy: torch


def show(screen: pygame.Surface, message: str, step: int = 0, steps: int = 0, backdrop=None,
         drivers=()) -> None:
    """Draw the loading card with ``message`` (and ``step`` of ``steps`` when known) and show it now: over
    ``backdrop`` (a picture of the track) when given, and with ``drivers`` ((name, ready), ...) listed."""
    pygame.event.pump()  # the window manager sees a live window
    w, h = screen.get_size()
    if backdrop is not None:
        screen.blit(backdrop, (0, 0))
    else:
        screen.fill(COLOURS["background"])
    lines = text.wrap(message, min(w - text.px(40), text.px(560)) - 2 * text.px(22), 14)[:2]
    card = pygame.Rect(0, 0, min(w - text.px(40), text.px(560)),
                       text.px(104) + text.line_height(14) * len(lines) + (text.line_height(13) if drivers else 0))
    card.center = (w // 2, h // 2) if backdrop is None else (w // 2, h - card.height // 2 - text.px(30))
    draw.panel(screen, card, alpha=240)
    pad = text.px(22)
    text.blit(screen, "COIL Lab", (card.left + pad, card.top + pad), 22, COLOURS["title"], bold=True)
    if steps:
        label = f"{min(step, steps)} of {steps}"
        text.blit(screen, label, (card.right - pad - text.width(label, 13), card.top + pad + text.px(6)), 13,
                  COLOURS["muted"])
    y = card.top + pad + text.line_height(22, True) + text.px(8)
    for line in lines:
        text.blit(screen, line, (card.left + pad, y), 14, (215, 218, 226))
        y += text.line_height(14)
    if drivers:
        x = card.left + pad
        for name, ready in drivers:
            chip = f"{name} {'ready' if ready else '…'}"
            text.blit(screen, chip, (x, y), 13, COLOURS["good"] if ready else COLOURS["muted"])
            x += text.width(chip, 13) + text.px(16)
        y += text.line_height(13)
    if steps:
        bar = pygame.Rect(card.left + pad, card.bottom - pad - text.px(8), card.width - 2 * pad, text.px(8))
        pygame.draw.rect(screen, (50, 56, 68), bar, border_radius=text.px(4))
        done = bar.copy()
        done.width = max(text.px(8), bar.width * min(step, steps) // steps)
        pygame.draw.rect(screen, COLOURS["good"], done, border_radius=text.px(4))
    pygame.display.flip()
    startup.mark("first_frame")
    if backdrop is not None:
        startup.mark("first_track")



# ---------------------------------------------------------------------- what a driver spec needs
def _model_file(spec: str) -> str | None:
    """The model file ``spec`` would load first (None: a guide, the human, or nothing on disk)."""
    from coil_lab.app.driver_choices import HUMAN, SHORT, _model_path, _resolve_path  # noqa: PLC0415 - start-up: after the window opens

    low = str(spec).strip().lower()
    if low in HUMAN or low.startswith("guide"):
        return None
    for cand in SHORT.get(low, (None, [str(spec).strip()]))[1]:
        path = _model_path(_resolve_path(cand))
        if path is not None and os.path.exists(path):
            return path
    return None


def peek_world(specs):
    """The world (an EnvConfig) of the first of ``specs`` whose model file's metadata names one, read from
    the metadata beside it without importing torch; None when none does (the app then falls back as
    :meth:`App._world` does). What the loaded models say is checked again once they are loaded."""
    from coil_lab.agents.modelfile import ModelFileError, read_metadata, trained_config  # noqa: PLC0415 - start-up: after the window opens

    for spec in specs:
        path = _model_file(spec)
        if path is None:
            continue
        try:
            world = trained_config(read_metadata(path))
        except (ModelFileError, OSError, ValueError):
            continue
        if world is not None:
            return world
    return None


class DriverLoader:
    """Loads driver specs in a background thread: torch and SB3 (when a ``.zip`` model is among them),
    scikit-learn (a ``.skops``), then each driver; ``done`` of ``len(stages)`` stages, ``current`` the one
    under way, ``choices`` the loaded drivers by spec. Each stage is printed as it starts (``echo``)."""

    def __init__(self, specs, echo: bool = True) -> None:
        from coil_lab.app.driver_choices import HUMAN, menu_label  # noqa: PLC0415 - start-up: after the window opens

        self.specs = [s for s in dict.fromkeys(specs) if str(s).strip().lower() not in HUMAN]
        files = [_model_file(s) for s in self.specs]
        self.stages: list[tuple[str, object]] = [(f"loading {menu_label(s)}", s)  # guides first: they are quick
                                                  for s, f in zip(self.specs, files, strict=True) if f is None]
        if any(f and f.endswith(".zip") for f in files) and "stable_baselines3.common.policies" not in sys.modules:
            self.stages.append(("importing torch, the networks' library (the longest part of a first start)",
                                _import_torch))
            self.stages.append(("importing Stable-Baselines3",
                                lambda: __import__("stable_baselines3.common.policies")))
        if any(f and f.endswith(".skops") for f in files) and "sklearn.ensemble" not in sys.modules:
            self.stages.append(("importing scikit-learn", lambda: __import__("sklearn.ensemble")))
        for spec, f in zip(self.specs, files, strict=True):
            if f is not None:
                shown = os.path.relpath(f) if not os.path.relpath(f).startswith("..") else f
                self.stages.append((f"loading {menu_label(spec)} ({shown})", spec))
        self.labels = {s: menu_label(s) for s in self.specs}
        self.echo = echo
        self.total = len(self.stages)  # the stages the terminal counts to (the app adds its cars' set-up)
        self.done = 0
        self.current = self.stages[0][0] if self.stages else "ready"
        self.choices: dict = {}
        self.thread = threading.Thread(target=self._run, name="coil-lab-loader", daemon=True)

    def start(self) -> DriverLoader:
        self.thread.start()
        return self

    @property
    def finished(self) -> bool:
        return self.done >= len(self.stages) or not self.thread.is_alive() and self.thread.ident is not None

    def ready(self) -> list[tuple[str, bool]]:
        """(name, loaded) for each driver, in order (the loading card's list)."""
        return [(self.labels[s], s in self.choices) for s in self.specs]

    def _run(self) -> None:
        from coil_lab.app.driver_choices import load_driver  # noqa: PLC0415 - start-up: after the window opens

        n = self.total
        for i, (label, job) in enumerate(self.stages):
            self.current = label
            if self.echo:
                say(f"{label} ({i + 1} of {n})")
            if isinstance(job, str):
                self.choices[job] = load_driver(job)  # never raises: a failure is a fallback with a note
            else:
                try:
                    job()
                except Exception:  # noqa: BLE001 - the driver's own load says what is wrong, on screen
                    pass
            self.done = i + 1
