"""The editor's file commands: new, open, save, import, export, generate, quit, and "Watch in app".

:class:`FileCommands` is a mixin of :class:`~track_editor.app.EditorApp`. Every
command that would throw away unsaved changes asks first; every failure is one
line in the status bar naming the file. "Watch in app" saves the track (a new
or changed shipped track to your tracks, under a free name) and starts
``python main.py watch --track PATH`` as a separate process, so the editor
keeps running; ``W`` again while that app is open sends it the track instead of starting a second one
(:mod:`coil_lab.app.handoff`).
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from coil_lab.app import handoff
from coil_lab.tracks import TrackError, tracks_dir
from coil_lab.tracks.library import PROJECT_ROOT
from coil_lab.ui import editor_claims
from track_editor import files
from track_editor.document import Document
from track_editor.drive import DEFAULT_DRIVER


class FileCommands:
    """File, generate, quit and watch-in-app commands (mixed into the editor)."""

    _after_save: Callable[[], None] | None = None
    app_process: subprocess.Popen | None = None
    app_channel: Path | None = None  # where a later W sends its track to that app (coil_lab.app.handoff)
    _app_shown: tuple = (None, None)  # (path, modification time) the app was last given
    watch_extra_args: list[str] = []  # appended to the app's command line (tests: ["--frames", "3"])

    def replace_document(self, doc: Document, message: str) -> None:
        self.stop_drive()
        self.doc = doc
        self.clear_selection()
        self.fit_view()
        self.panel.widgets["name"].set_text(doc.state.name)
        self.set_status(message)

    def guard_unsaved(self, then: Callable[[], None]) -> None:
        """Run ``then`` now, or after asking what to do with unsaved changes."""
        if not self.doc.dirty:
            then()
            return

        def save_then() -> None:
            self._after_save = then
            self.save()

        def discard() -> None:
            self.doc.mark_saved()  # forget the changes
            then()

        self.dialogs.ask_unsaved(self.doc.state.name, save_then, discard)

    def new(self) -> None:
        self.guard_unsaved(lambda: self.replace_document(
            Document(), "new track: click on the canvas to draw its centre line (C), or add cones (L, R)"))

    def open_path(self, path: str) -> bool:
        other = editor_claims.holder(path)
        if other is not None:
            self.set_status(f"{Path(path).name} is already open in another editor window (process {other}): "
                            "switch to that window, or close it first", error=True)
            return False
        try:
            doc = files.open_json(path)
        except (TrackError, OSError) as exc:
            self.set_status(files.describe_error(exc), error=True)
            return False
        self.replace_document(doc, f"opened {path} ({files.provenance(path)})")
        return True

    def open_dialog(self) -> None:
        self.guard_unsaved(lambda: self.dialogs.file("Open a track (JSON)", self.open_path, "track",
                                                     str(tracks_dir()), existing=True))

    # ------------------------------------------------------------------ saving
    def save(self) -> None:
        if self.doc.path is None:
            self.save_as_dialog()
            return
        self.save_to(self.doc.path)

    def save_to(self, path: str, confirmed: bool = False) -> bool:
        """Save as JSON to ``path``; a shipped track is only overwritten after a confirmation."""
        path = str(path)
        if not path.lower().endswith(".json"):
            path += ".json"
        if files.is_shipped(path) and not confirmed:
            self.dialogs.confirm(f"'{Path(path).stem}' is one of the shipped tracks (the paper's training and test "
                                 "sets). Overwrite it?", "Overwrite", lambda _: self.save_to(path, confirmed=True))
            return False
        other = editor_claims.holder(path)
        if other is not None:
            self.set_status(f"not saved: {Path(path).name} is open in another editor window (process {other}); "
                            "saving here would overwrite its work", error=True)
            return False
        if self.doc.state.name in ("", "untitled"):
            self.doc.set_name(Path(path).stem)
        try:
            target = files.save_json(self.doc, path)
        except (OSError, TrackError) as exc:
            self.set_status(f"could not save: {files.describe_error(exc)}", error=True)
            return False
        problems = self.doc.problems()
        self.set_status(f"saved {target} ({files.provenance(target)})"
                        + (f" — note: {len(problems)} problem(s), see the panel" if problems else ""))
        if self._after_save is not None:
            then, self._after_save = self._after_save, None
            then()
        return True

    def save_as_dialog(self) -> None:
        initial = self.doc.path or str(files.default_save_path(self.doc.state.name))
        self.dialogs.file("Save track as (JSON)", self.save_to, "track", initial)

    # ------------------------------------------------------------------ import / export
    def import_original_dialog(self) -> None:
        self.guard_unsaved(lambda: self.dialogs.file(
            "Import the paper's original CSV", self.ask_scale, "original", str(tracks_dir()), existing=True))

    def ask_scale(self, path: str) -> None:
        def ok(text: str) -> None:
            try:
                scale = float(text)
            except ValueError:
                self.set_status(f"scale {text!r} is not a number", error=True)
                return
            self.import_scale = scale
            self.import_original_path(path, scale)

        self.dialogs.ask_scale(path, self.import_scale, ok)

    def import_original_path(self, path: str, scale: float) -> bool:
        try:
            doc = files.import_original(path, scale)
        except (TrackError, OSError) as exc:
            self.set_status(files.describe_error(exc), error=True)
            return False
        self.replace_document(doc, f"imported {path} at {scale:g} m/unit (unsaved: Ctrl-S saves it as JSON)")
        return True

    def import_fs_dialog(self) -> None:
        self.guard_unsaved(lambda: self.dialogs.file(
            "Import a Formula Student CSV (tag,x,y)", self.import_fs_path, "fs", str(tracks_dir()), existing=True))

    def import_fs_path(self, path: str) -> bool:
        try:
            doc = files.import_fs(path)
        except (TrackError, OSError) as exc:
            self.set_status(files.describe_error(exc), error=True)
            return False
        self.replace_document(doc, f"imported {path} (unsaved: Ctrl-S saves it as JSON)")
        return True

    def export_fs_dialog(self) -> None:
        base = Path(self.doc.path).with_suffix(".csv") if self.doc.path else Path.cwd() / f"{self.doc.state.name}.csv"
        self.dialogs.file("Export a Formula Student CSV", self.export_fs_path, "fs", str(base))

    def export_fs_path(self, path: str) -> bool:
        if not self.doc.state.cone_count:
            self.set_status("nothing to export: the track has no cones", error=True)
            return False
        try:
            target = files.export_fs(self.doc, path)
        except (OSError, TrackError, ValueError) as exc:
            self.set_status(f"could not export: {files.describe_error(exc)}", error=True)
            return False
        self.set_status(f"exported {target}")
        return True

    # ------------------------------------------------------------------ other
    def generate(self, seed: int | None = None) -> None:
        text = self.panel.widgets["seed"].get_text().strip()
        seed = int(seed if seed is not None else (text if text.isdigit() else self.seed))
        self.seed = seed

        def go() -> None:
            try:
                state = files.generated_state(seed)
            except RuntimeError as exc:
                self.set_status(str(exc), error=True)
                return
            self.replace_document(Document(state), f"generated a track from seed {seed} "
                                  f"({state.to_track().summary()['length_m']} m): edit it, then save")
            self.panel.widgets["seed"].set_text(str(seed + 1))
            self.seed = seed + 1

        self.guard_unsaved(go)

    def choose_model_dialog(self) -> None:
        def chosen(path: str) -> None:
            self.driver_spec = path
            self.panel.widgets["driver"].set_text(path)
            self.set_status(f"test-drives will use {path}")

        self.dialogs.file("Choose a model to test-drive", chosen, "model", str(Path.cwd()), existing=True)

    def request_quit(self) -> None:
        def quit_now() -> None:
            self.running = False

        self.guard_unsaved(quit_now)

    # ------------------------------------------------------------------ watch in app
    def app_command(self, path: str) -> list[str]:
        """The command line that opens the desktop app on ``path`` (the editor's driver when it was changed)."""
        cmd = [sys.executable, str(PROJECT_ROOT / "main.py"), "watch", "--track", str(path)]
        if self.driver_spec != DEFAULT_DRIVER:
            cmd += ["--policy", self.driver_spec]
        return cmd + list(self.watch_extra_args)

    def watch_in_app(self) -> subprocess.Popen | None:
        """Open the desktop app on this track in its own process; saves the track first when needed."""
        problems = self.doc.problems()
        if problems or not self.doc.state.cone_count:
            why = problems[0].message if problems else "the track has no cones"
            self.set_status(f"fix the track first, the app only drives a valid track: {why}", error=True)
            return None
        path = self.doc.path
        if path is None or (self.doc.dirty and files.is_shipped(path)):
            path = str(files.free_user_path(self.doc.state.name))  # never overwrite a shipped track or a file
        if self.doc.dirty or path != self.doc.path:
            if not self.save_to(path):
                return None
        proc = self.app_process
        if proc is not None and proc.poll() is None:  # one app per editor: the open one takes the track
            return self._reuse_app(proc, path)
        cmd = self.app_command(path)

        if self.app_channel is not None:
            self.app_channel.unlink(missing_ok=True)  # a request the last app never took
        channel = handoff.new_channel()
        try:
            self.app_process = subprocess.Popen(cmd, cwd=str(PROJECT_ROOT),
                                                env=dict(os.environ, **{handoff.ENV: str(channel)}))
        except OSError as exc:
            self.set_status(f"could not start the app ({' '.join(cmd[:3])} …): {exc}", error=True)
            return None
        self.app_channel, self._app_shown = channel, (path, _mtime(path))
        self.set_status(f"opened the app on {path} (it runs in its own window; the editor stays open)")
        return self.app_process

    def _reuse_app(self, proc, path: str):
        """``W`` while the app this editor opened still runs: send it the track if it changed (another file,
        or saved since), else just say where it is; never a second app process."""
        name = Path(path).name
        if (path, _mtime(path)) == self._app_shown:
            self.set_status(f"the app is already open on {name} (process {proc.pid}): switch to its window")
            return proc
        handoff.send(self.app_channel, path)
        self._app_shown = (path, _mtime(path))
        self.set_status(f"sent {name} to the app already open (process {proc.pid}); it opens it and comes "
                        "to the front")
        return proc


def _mtime(path) -> float | None:
    try:
        return os.stat(path).st_mtime_ns
    except OSError:
        return None


__all__ = ["FileCommands"]
