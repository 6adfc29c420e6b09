"""Every key of the app, in one table: :func:`build_keymap` registers each action's keys, handler and help.

The same table dispatches key presses (:meth:`~coil_lab.ui.keymap.KeyMap.dispatch`),
backs the sidebar's buttons (:meth:`~coil_lab.ui.keymap.KeyMap.run` by name),
writes the help screen's first page and the key table in docs/app.md
(``python -m coil_lab.app.commands`` prints it). Actions that take a value
from a widget (a mode, a driver, a track, a speed) are in :func:`value_actions`.
"""

from __future__ import annotations

from coil_lab.app.overlays import LAYERS
from coil_lab.ui.keymap import KeyMap


def build_keymap(app) -> KeyMap:
    """The app's actions, bound to ``app``'s methods (``app`` may be None: help text only)."""
    a = app
    km = KeyMap()

    def h(name, *args):
        return (lambda: getattr(a, name)(*args)) if a is not None else None

    def helping():
        return a is not None and a.help_visible

    def not_helping():
        return a is None or not a.help_visible

    s = "Driving"
    km.add("steer_left", ["Left", "A"], "steer left: a tap nudges, holding turns further (while a driver "
           "drives, holding ½ s takes the wheel)", h("steer_key", 1), section=s, when=not_helping, label="Left / A")
    km.add("steer_right", ["Right", "D"], "steer right (let go: the wheel returns to the centre)",
           h("steer_key", -1), section=s, when=not_helping, label="Right / D")
    km.add("straighten", ["Down", "S"], "straighten the wheel at once", h("straighten"), section=s)
    km.add("start", ["Up", "W", "Return"], "start driving (Drive mode waits for you)", h("start_driving"), section=s)
    km.add("take", "T", "take the wheel (Watch, Compare): you drive from the driver's angle", h("take_wheel"),
           section=s)
    km.add("wheel", "H", "take the wheel / hand it back to the driver", h("take_or_hand_back"), section=s)
    km.add("softer", ",", "steering sensitivity lower: a tap, a hold, the stick and the mouse turn less "
           "(remembered)", h("steer_softer"), section=s)
    km.add("sharper", ".", "steering sensitivity higher (×0.35 to ×2; the HUD shows it)", h("steer_sharper"),
           section=s)
    km.add("mouse_steer", "M", "mouse steering on / off: the pointer left or right of the road view's middle "
           "is the wheel (a touchpad too; a click starts the car)", h("toggle_mouse_steering"), section=s)
    km.note("gamepad", "stick steers (held ½ s takes the wheel), button A takes / hands back the wheel", section=s)

    s = "Your laps as the guide"
    km.add("record_laps", "K", "record the laps you drive as demonstrations (K again stops at the lap line; "
           "saved to my-laps.npz)", h("record_laps"), section=s)
    km.add("clone_me", "B", "clone me: Behavioral Cloning on your saved laps (about 5 s) -> runs/me.skops",
           h("clone_me"), section=s)
    km.add("export", "X", "export your drives to CSV (laps, lap times, Ω1–Ω3, crashes; who drove each lap) "
           "in recordings/", h("export_drives"), section=s)
    km.add("learn", "F4", "Learn: watch COIL and RL train live (with your clone as COIL's guide once you have one)",
           h("open_learn"), section=s)

    s = "Simulation"
    km.add("pause", "Space", "pause / resume", h("toggle_pause"), section=s)
    km.add("step", "N", "one control step (pauses)", h("single_step"), section=s)
    km.add("reset", "R", "reset: car to the start, every cone back", h("reset"), section=s)
    km.add("faster", ["+", "=", "]"], "faster (the physics step never changes)", h("faster"), section=s,
           label="+ / ]")
    km.add("slower", ["-", "["], "slower", h("slower"), section=s, label="− / [")
    km.add("paper_rate", "Backspace", "back to the paper's rate (its clock: simulated time × 2)",
           h("to_paper_rate"), section=s)

    _view_and_window(km, h, helping)
    return km


def _view_and_window(km: KeyMap, h, helping) -> None:
    s = "What the agent sees"
    for layer in LAYERS:
        km.add(f"layer:{layer.key}", layer.hotkey, layer.help, h("toggle_layer", layer.key), section=s)
    km.add("obs_units", "O", "observation panel: raw (m, °) / normalised (what the network gets)",
           h("toggle_obs_units"), section=s)
    km.add("listening_colour", "Shift+L", "listening map: influence (does the advice move the steering?) / "
           "agreement (is the steering the same as the advice?)", h("switch_listening_colour"), section=s)

    s = "Camera"
    km.add("follow", "C", "follow the car / free camera", h("toggle_follow"), section=s)
    km.add("fit", "F", "fit the whole track in view", h("fit"), section=s)
    km.add("next_car", "Tab", "next car (compare mode)", h("next_car"), section=s)
    km.note("drag / wheel", "pan / zoom (the wheel zooms the follow camera too)", section=s)

    s = "Window"
    km.add("help", ["F1", "?"], "help: keys, then What am I looking at, then close", h("help_next"),
           section=s)
    km.add("help_page", ["Left", "Right", "PageDown", "PageUp"], "(in the help) other page", h("help_flip"),
           section=s, when=helping, in_help=False)
    km.add("lessons", "F3", "the lessons: goals, steps to run, your exercise's check", h("toggle_lessons"),
           section=s)
    km.add("close", "Escape", "close what is open (a list, a file dialog, the help); else ask to quit",
           h("escape"), section=s, label="Esc")
    km.add("quit", "Q", "quit (asks first when a recording or your drive would be lost)", h("quit"), section=s)
    km.add("bigger", ["Ctrl+=", "Ctrl++"], "larger text and panels (remembered)", h("ui_bigger"), section=s,
           label="Ctrl++")
    km.add("smaller", "Ctrl+-", "smaller text and panels", h("ui_smaller"), section=s, label="Ctrl+−")
    km.add("ui_reset", "Ctrl+0", "text size for this window", h("ui_reset"), section=s)
    km.add("sidebar", "F2", "hide / show the sidebar", h("toggle_sidebar"), section=s)
    km.add("fullscreen", "F11", "full screen / window", h("toggle_fullscreen"), section=s)
    km.add("edit_track", "E", "edit this track in the track editor", h("edit_track"), section=s)
    km.add("shot", "P", "save a screenshot (PNG)", h("screenshot"), section=s)
    km.add("video", "V", "start / stop recording a video: an MP4 (a GIF where ffmpeg is missing)",
           h("toggle_recording", None), section=s)
    km.add("gif", "Shift+V", "start / stop recording a GIF (under 10 MB a lap)", h("toggle_recording", "gif"),
           section=s)


def value_actions(app) -> dict:
    """Actions with a value from a widget: name -> handler(value)."""
    return {
        "mode": app.set_mode,
        "driver": app.set_driver,
        "add_car": app.add_car,
        "track": app.set_track,
        "track_file": app.set_track,
        "time_warp": app.set_time_warp,
        "layer": lambda value: app.toggle_layer(*value),
        "random_track": lambda value: app.random_track(),
        "remove": lambda value: app.remove_car(),
        "menus": lambda value: app.sync_ui(rebuild=True),  # a dialog closed: menus show the app's state again
    }


def readme_table() -> str:
    """The key table of docs/app.md, from the same registrations."""
    return build_keymap(None).markdown()


if __name__ == "__main__":  # python -m coil_lab.app.commands: print docs/app.md's key table
    print(readme_table())
