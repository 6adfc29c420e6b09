"""One run folder, one writer: ``RUN.run/lock`` is held by the training that writes the folder.

The lock is an ``flock`` on ``RUN.run/lock`` (the kernel drops it when its holder exits, however it
exits) and the file names the holder: ``pid host started-at``; a training that finishes removes it. A second ``train`` into the same folder
finds the lock held and refuses in one line naming the holder; nothing of the folder has been touched
by then. A lock file left by a training that died (its pid no longer runs on this host) is taken over
with a message. A file that names another host is refused while that host may still be running (flock
does not reach across a network file system): remove it by hand once that training is gone.
"""

from __future__ import annotations

import os
import socket
import sys
import time
from pathlib import Path

from coil_lab.processes import pid_alive

LOCK_NAME = "lock"


class RunLocked(FileExistsError):
    """Another training writes this run folder; the message names it."""


def _holder(text: str) -> tuple[int | None, str]:
    parts = text.split()
    try:
        return int(parts[0]), parts[1] if len(parts) > 1 else ""
    except (IndexError, ValueError):
        return None, ""


def _lock(fd: int) -> None:
    """An exclusive, non-blocking lock on ``fd`` (flock; a byte-range lock on Windows); BlockingIOError
    when another process holds it. The system releases it when the holder exits."""
    try:
        import fcntl  # noqa: PLC0415 - optional: may be missing
    except ImportError:  # pragma: no cover - Windows
        import msvcrt  # noqa: PLC0415 - optional: may be missing

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            raise BlockingIOError("locked") from None
        return
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)


class RunLock:
    """``with RunLock(run_dir):`` holds the folder's lock for the block (see the module docstring)."""

    def __init__(self, run_dir, what: str = "training") -> None:
        self.dir = Path(run_dir)
        self.what = what  # who writes such a folder, for the messages: "training", "sweep"
        self.path = self.dir / LOCK_NAME
        self.fd: int | None = None
        self.created = False

    def _open_locked(self) -> int:
        """A descriptor of the lock file, flock-ed, that is still the file at :attr:`path` (a holder that
        finished removes the file; one opened just before that is stale and opened again)."""
        for _ in range(10):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0)
                         | getattr(os, "O_CLOEXEC", 0), 0o644)
            try:
                _lock(fd)
            except BaseException:
                os.close(fd)
                raise
            mine = os.fstat(fd)
            try:
                there = os.stat(self.path, follow_symlinks=False)
            except FileNotFoundError:
                there = None
            if there is not None and (there.st_dev, there.st_ino) == (mine.st_dev, mine.st_ino):
                return fd
            os.close(fd)
        raise RunLocked(f"{self.path}: the lock file keeps changing; is another {self.what} starting there?")

    def acquire(self) -> RunLock:
        self.created = not self.dir.exists()  # made for the lock: removed again if the run writes nothing
        self.dir.mkdir(parents=True, exist_ok=True)
        try:
            fd = self._open_locked()
        except BlockingIOError:
            try:
                text = self.path.read_text(encoding="utf-8", errors="replace")[:200]
            except OSError:
                text = ""
            pid, host = _holder(text)
            who = f"pid {pid} on {host}" if pid else "another process"
            raise RunLocked(f"{self.dir} is being written by another {self.what} ({who}); wait for it to finish "
                            "or choose another output") from None
        os.lseek(fd, 0, os.SEEK_SET)
        text = os.read(fd, 200).decode("utf-8", "replace")
        pid, host = _holder(text)
        here = socket.gethostname()
        if pid is not None and host and host != here:
            os.close(fd)
            raise RunLocked(f"{self.path} names a {self.what} on host {host} (pid {pid}); if it is no longer "
                            "running, remove that file and start again")
        if pid is not None and pid != os.getpid():
            state = "no longer running" if not pid_alive(pid) else "running, but not holding the lock"
            print(f"note: {self.dir}: taking over the lock left by pid {pid} ({state})", file=sys.stderr)
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, f"{os.getpid()} {here} {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}\n".encode())
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.path)  # still holding it: a process that opened it now sees it gone and retries
        except OSError:
            pass
        finally:
            os.close(self.fd)  # closing drops the flock
            self.fd = None
        if self.created:
            try:
                self.dir.rmdir()  # only if empty: a run refused before it wrote anything leaves no folder
            except OSError:
                pass

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
