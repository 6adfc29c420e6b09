"""The class leaderboard: each student's best whole lap on each track, on this machine, and a student's drives
as CSV (issue 28).

The board is ``leaderboard.json`` in the settings folder (:func:`coil_lab.ui.settings.config_dir`, so
``COIL_LAB_CONFIG_DIR`` moves it too)::

    {"format": "coil-lab class leaderboard", "version": 1,
     "tracks": {"lagoon": [{"name": "ana", "time": 68.43, "date": "2026-12-22T12:40:00Z"}, ...]}}

Only laps a student drove all of count (:data:`YOURS`; a lap COIL drove part of is "shared" and never goes on
the board). One entry per student and track, their best; at most :data:`KEEP` a track, fastest first. The
student is ``COIL_LAB_STUDENT`` when set (a class sharing one login names each student so), else the login name.

The file is data from elsewhere (hand-edited, copied from another machine): every entry is checked as it is
loaded, and a file that is not the board, or an entry that is not an entry, gives one line
(:attr:`Board.problem`) and is left out, never a traceback. The file is written atomically; a broken one is
kept beside it as ``leaderboard.json.bad`` before the first new lap replaces it. ``python main.py leaderboard``
shows it, ``--csv`` exports it and ``--clear`` (the teacher's) empties it, asking first.

This module draws nothing (the app's panel is :func:`coil_lab.app.hud.draw_class_board`).
"""

from __future__ import annotations

import csv
import getpass
import io
import json
import math
import os
import re
import time
from pathlib import Path

from coil_lab.fileio import atomic_write_text, csv_cell, output_problem, read_small_json
from coil_lab.ui.settings import config_dir

FORMAT = "coil-lab class leaderboard"
KEEP = 20  # entries kept a track
YOURS, SHARED = "you", "shared"  # who drove a lap: all of it you, part of it you (else the driver's label)
_NAME = re.compile(r"^[^\x00-\x1f\x7f]{1,40}$")


def board_path() -> Path:
    return config_dir() / "leaderboard.json"


def student_name() -> str:
    """Who is driving: ``COIL_LAB_STUDENT``, else the login name (at most 40 printable characters)."""
    name = os.environ.get("COIL_LAB_STUDENT", "").strip()
    if not name:
        try:
            name = getpass.getuser()
        except Exception:  # noqa: BLE001 - no login name (a container without a passwd entry)
            name = "student"
    name = "".join(ch for ch in name if ch.isprintable())[:40].strip()
    return name or "student"


def _entry_problem(entry) -> str | None:
    if not isinstance(entry, dict):
        return "not an object"
    name, t, date = entry.get("name"), entry.get("time"), entry.get("date", "")
    if not isinstance(name, str) or not _NAME.match(name):
        return "its name is not 1 to 40 printable characters"
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or not 0 < t < 100000:
        return "its time is not a number of seconds"
    if not isinstance(date, str) or len(date) > 40:
        return "its date is not a short text"
    return None


class Board:
    """The leaderboard as loaded (``problem``: one line when the file was broken, else None)."""

    def __init__(self, path=None) -> None:
        self.path = Path(path) if path is not None else board_path()
        self.tracks: dict[str, list[dict]] = {}
        self.problem: str | None = None
        self.broken = False
        self._load()

    def _load(self) -> None:
        if not self.path.exists() and not self.path.is_symlink():
            return
        try:
            data = read_small_json(self.path, "leaderboard")
        except ValueError as exc:
            self._fail(f"cannot read it ({exc})")
            return
        if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("tracks"), dict):
            self._fail(f"not a class leaderboard (no \"format\": \"{FORMAT}\" with \"tracks\")")
            return
        bad = 0
        first = None
        for track, entries in data["tracks"].items():
            if not isinstance(track, str) or not isinstance(entries, list):
                bad += 1
                first = first or f"track {str(track)[:40]!r} is not a list of laps"
                continue
            kept = []
            for i, entry in enumerate(entries):
                problem = _entry_problem(entry)
                if problem:
                    bad += 1
                    first = first or f"{track}[{i}]: {problem}"
                    continue
                kept.append({"name": entry["name"], "time": float(entry["time"]), "date": entry.get("date", "")})
            if kept:
                self.tracks[track] = sorted(kept, key=lambda e: e["time"])[:KEEP]
        if bad:
            self.problem = f"{self.path}: {bad} entr{'y' if bad == 1 else 'ies'} left out ({first})"

    def _fail(self, why: str) -> None:
        self.broken = True
        self.problem = f"{self.path}: {why}; the class leaderboard starts empty (the file is kept as .bad)"

    # ------------------------------------------------------------------ reading
    def best(self, track: str, n: int = 5) -> list[dict]:
        return list(self.tracks.get(track, []))[:n]

    def rank(self, track: str, name: str) -> int | None:
        """``name``'s place on ``track`` (1 = fastest), None when not on it."""
        for i, e in enumerate(self.tracks.get(track, [])):
            if e["name"] == name:
                return i + 1
        return None

    @property
    def laps(self) -> int:
        return sum(len(v) for v in self.tracks.values())

    # ------------------------------------------------------------------ writing
    def add(self, track: str, name: str, seconds: float) -> int | None:
        """A whole lap of ``name``'s: kept when it is their best on ``track`` and among the :data:`KEEP` best;
        returns its place (1 = fastest) or None when it did not make the board. Saved at once, over the file as
        it is now (another window's laps, or the teacher's --clear, since this board was loaded are kept)."""
        if not self.broken:
            self.tracks, self.problem = {}, None
            self._load()
        entries = self.tracks.setdefault(track, [])
        mine = [e for e in entries if e["name"] == name]
        if mine and mine[0]["time"] <= seconds:
            return None
        entries[:] = [e for e in entries if e["name"] != name]
        entries.append({"name": name, "time": round(float(seconds), 3),
                        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
        entries.sort(key=lambda e: e["time"])
        del entries[KEEP:]
        place = self.rank(track, name)
        self.save()
        return place

    def clear(self) -> int:
        """Forget every lap (the teacher's ``leaderboard --clear``); returns how many there were."""
        n = self.laps
        self.tracks = {}
        self.save()
        return n

    def save(self) -> None:
        if self.broken and self.path.exists():  # the file we could not read is kept, not overwritten
            os.replace(self.path, self.path.with_name(self.path.name + ".bad"))
            self.broken = False
        data = {"format": FORMAT, "version": 1, "tracks": {k: v for k, v in sorted(self.tracks.items()) if v}}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.path, json.dumps(data, indent=1) + "\n")

    def csv(self) -> str:
        """The board as CSV: track, place, name, lap time, date."""
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\n")
        w.writerow(["track", "place", "name", "lap_time_s", "date"])
        for track, entries in sorted(self.tracks.items()):
            for i, e in enumerate(entries):
                w.writerow([csv_cell(track), i + 1, csv_cell(e["name"]), f"{e['time']:.3f}", csv_cell(e["date"])])
        return out.getvalue()


# ---------------------------------------------------------------------- a student's drives as CSV
DRIVE_COLUMNS = ["student", "track", "episode", "lap", "driver", "result", "lap_time_s", "omega1", "omega2",
                 "omega3", "reward", "your_steps", "driver_steps"]


def drives_csv(rows: list[dict], student: str) -> str:
    """CSV of a student's laps and crashes (:attr:`coil_lab.app.car_run.CarRun.lap_records` rows that they
    drove all or part of): one row a lap or crash, the lap time and Ω1–Ω3 summed over that lap."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(DRIVE_COLUMNS)
    for r in rows:
        w.writerow([csv_cell(student), csv_cell(r["track"]), r["episode"], r["lap"], csv_cell(r["driver"]),
                    csv_cell(r["result"]), f"{r['time']:.3f}", f"{r['omega1']:.3f}", f"{r['omega2']:.3f}",
                    f"{r['omega3']:.3f}", f"{r['omega1'] + r['omega2'] + r['omega3']:.3f}", r["your_steps"],
                    r["driver_steps"]])
    return out.getvalue()


def write_drives(path, rows: list[dict], student: str) -> Path:
    """Write :func:`drives_csv` to ``path`` atomically; an OSError (one line) when the path cannot be written."""
    path = Path(path)
    problem = output_problem(path)
    if problem:
        raise OSError(f"{path}: {problem}")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, drives_csv(rows, student))
    return path
