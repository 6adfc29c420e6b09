"""The sweep's manifest: which runs exist, what each depends on, and the state of each.

A run is *done* when its folder holds a valid ``result.json`` (written last,
atomically), so a finished run is never redone, and run folders copied from
other machines count as done. The manifest (``manifest.json``, rewritten
atomically at every change) records states, attempts and errors for humans
and for the progress display.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from coil_lab.experiments.schema import manifest_problem, result_problem
from coil_lab.fileio import atomic_write_text, read_limited

PENDING, RUNNING, DONE, FAILED, BLOCKED = "pending", "running", "done", "failed", "blocked"


@dataclass(frozen=True)
class RunSpec:
    """One unit of work of a sweep."""

    id: str
    kind: str  # "demos" | "bc" | "train" | "eval"
    params: dict = field(default_factory=dict)
    depends: tuple[str, ...] = ()
    steps: int = 0  # environment steps it will take (for the ETA); 0 if negligible

    def to_dict(self) -> dict:
        return {"id": self.id, "kind": self.kind, "params": self.params, "depends": list(self.depends),
                "steps": self.steps}


def write_json(path: Path, data) -> None:
    atomic_write_text(path, json.dumps(data, indent=1, sort_keys=True, default=str) + "\n")


RESULT_LIMIT = 64 << 20  # bytes of a result.json, eval.json or manifest.json (the paper scale's largest: 60 KB)


def read_json_file(path: Path, what: str):
    """The JSON value of a results folder's file: a regular file of at most 64 MiB; a one-line ``ValueError``
    (the reason alone) when it cannot be read or parsed, :class:`FileNotFoundError` when it is not there."""
    try:
        blob = read_limited(path, RESULT_LIMIT)
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise ValueError(exc.strerror or str(exc)) from None
    if len(blob) > RESULT_LIMIT:
        raise ValueError(f"over {RESULT_LIMIT >> 20} MiB; a {what} is a few kB")
    try:
        return json.loads(blob.decode("utf-8"))
    except (ValueError, RecursionError) as exc:  # JSONDecodeError, UnicodeDecodeError, 5000-digit integers
        raise ValueError("not JSON (" + " ".join(str(exc).split())[:120] + ")") from None


def check_result_file(run_dir: Path) -> tuple[dict | None, str | None]:
    """``(result, None)`` for a sound ``result.json``; ``(None, None)`` when there is none (the run has not
    finished); ``(None, reason)`` when there is one that fails its check (:mod:`coil_lab.experiments.schema`):
    the reason in one line, ``"field: reason"``."""
    try:
        data = read_json_file(Path(run_dir) / "result.json", "result.json")
    except FileNotFoundError:
        return None, None
    except ValueError as exc:
        return None, str(exc)
    problem = result_problem(data)
    return (None, problem) if problem else (data, None)


def read_result(run_dir: Path) -> dict | None:
    """The run's result, or None when it has not finished: result.json missing, unreadable, or failing its
    schema (a run with an invalid result is run again)."""
    return check_result_file(run_dir)[0]


class Manifest:
    """``results/NAME/manifest.json``."""

    def __init__(self, root: Path, config: dict, runs: list[RunSpec]) -> None:
        self.root = Path(root)
        self.path = self.root / "manifest.json"
        self.config = config
        self.runs = {r.id: r for r in runs}
        self.state: dict[str, dict] = {}
        self.invalid: dict[str, str] = {}  # run id -> why its result.json fails its check (it runs again)
        previous = self._load()
        if previous is not None:
            old = previous.get("config", {})
            changed = sorted(k for k in set(old) | set(config) if old.get(k) != config.get(k))
            if changed:
                raise ValueError(
                    f"{self.path}: this results folder was started with different settings "
                    f"({', '.join(f'{k}: {old.get(k)!r} -> {config.get(k)!r}' for k in changed)}); "
                    "use the same settings to continue it, or another --out")
            self.state = previous.get("state", {})
        for run_id in self.runs:
            entry = self.state.setdefault(run_id, {"state": PENDING, "attempts": 0})
            result, problem = check_result_file(self.run_dir(run_id))
            if problem:
                self.invalid[run_id] = problem
            if result is not None:
                entry["state"] = DONE
            elif entry["state"] in (RUNNING, FAILED, BLOCKED, DONE):
                entry["state"] = PENDING  # interrupted, failed, its result gone or invalid: run it (again)
        self.save()

    def _load(self) -> dict | None:
        if not self.path.exists():
            return None
        try:
            data = read_json_file(self.path, "manifest")
        except (OSError, ValueError) as exc:
            raise ValueError(f"{self.path}: unreadable manifest ({exc}); move it away to start afresh") from None
        problem = manifest_problem(data, sweep=False)  # the config is compared with this sweep's below
        if problem:
            raise ValueError(f"{self.path}: invalid manifest ({problem}); move it away to start afresh")
        return data

    def run_dir(self, run_id: str) -> Path:
        return self.root / "runs" / run_id

    def save(self) -> None:
        write_json(self.path, {
            "config": self.config,
            "runs": [r.to_dict() for r in self.runs.values()],
            "state": self.state,
            "updated": time.strftime("%Y-%m-%dT%H:%M:%S"),
        })

    def mark(self, run_id: str, state: str, **info) -> None:
        entry = self.state[run_id]
        entry["state"] = state
        if state == RUNNING:
            entry["attempts"] = entry.get("attempts", 0) + 1
            entry.pop("error", None)
        entry.update(info)
        self.save()

    def counts(self) -> dict[str, int]:
        out = {PENDING: 0, RUNNING: 0, DONE: 0, FAILED: 0, BLOCKED: 0}
        for entry in self.state.values():
            out[entry["state"]] = out.get(entry["state"], 0) + 1
        return out

    def ready(self) -> list[RunSpec]:
        """Pending runs whose dependencies are done."""
        return [r for r in self.runs.values()
                if self.state[r.id]["state"] == PENDING
                and all(self.state[d]["state"] == DONE for d in r.depends)]

    def block_dependents(self) -> None:
        """Mark pending runs that depend on a failed or blocked run as blocked."""
        changed = True
        while changed:
            changed = False
            for r in self.runs.values():
                if self.state[r.id]["state"] == PENDING and any(
                        self.state[d]["state"] in (FAILED, BLOCKED) for d in r.depends):
                    self.state[r.id]["state"] = BLOCKED
                    changed = True
        self.save()
