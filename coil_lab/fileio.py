"""Files read and written the careful way, for every reader and writer in COIL Lab.

* **Only regular files are read.** :func:`open_regular` refuses a named pipe,
  a device (``/dev/zero``, ``/dev/urandom``), a socket or a directory, also
  behind a symbolic link, in one line and without blocking: it looks before
  opening and opens with ``O_NONBLOCK`` (a FIFO with no writer would otherwise
  hang the open for ever), then checks again on the open descriptor.
  :func:`read_limited` reads at most ``limit + 1`` bytes, so the caller can
  tell "too large" from "just fits" without ever holding more.
* **Outputs are replaced atomically, and only where a regular file is.**
  :func:`atomic_write_bytes` / :func:`atomic_write_text` (and :func:`atomic_output`, for a writer that
  takes a file name) write a temporary file
  beside the target and rename it over the target. A target that exists and
  is not a regular file (a FIFO, a device such as ``/dev/stdout``, a socket, a
  directory) is refused, never replaced; a symbolic link to a regular file is
  written *through* (the link stays, its target gets the new contents).
* **Names are data.** :func:`safe_filename` turns a track or run name into one
  path component (no separators, no ``..``, no leading dot), and
  :func:`csv_cell` keeps a name that starts like a spreadsheet formula from
  being one.

Refusals are :class:`NotARegularFile`, an :class:`OSError` whose ``strerror``
is the one-line reason, so every ``except OSError`` that prints
``exc.strerror`` already says the right thing.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import stat
import tempfile
from pathlib import Path


class NotARegularFile(OSError):
    """A path that is a pipe, a device, a socket or a directory where a regular file is needed."""

    def __init__(self, path, what: str, action: str = "refusing to read it") -> None:
        super().__init__(errno.EINVAL, f"{path} is a {what}, not a regular file; {action}", str(path))

    def __str__(self) -> str:  # the reason alone (OSError's default adds "[Errno 22]" and the path again)
        return self.strerror


def kind_of(mode: int) -> str:
    """What a ``st_mode`` is, in words."""
    if stat.S_ISFIFO(mode):
        return "named pipe"
    if stat.S_ISCHR(mode):
        return "character device"
    if stat.S_ISBLK(mode):
        return "block device"
    if stat.S_ISSOCK(mode):
        return "socket"
    if stat.S_ISDIR(mode):
        return "directory"
    if stat.S_ISLNK(mode):
        return "symbolic link"
    return "regular file" if stat.S_ISREG(mode) else "special file"


def open_regular(path):
    """``path`` opened for binary reading, or :class:`NotARegularFile` / another :class:`OSError`.

    Never blocks (``O_NONBLOCK`` while opening, cleared once the descriptor is
    known to be a regular file).
    """
    mode = os.stat(path).st_mode  # follows links: a link to /dev/zero is a character device
    if not stat.S_ISREG(mode):
        raise NotARegularFile(path, kind_of(mode))
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    flags |= getattr(os, "O_BINARY", 0)
    fd = os.open(path, flags)
    try:
        mode = os.fstat(fd).st_mode  # the entry may have been swapped between the stat and the open
        if not stat.S_ISREG(mode):
            raise NotARegularFile(path, kind_of(mode))
        try:
            import fcntl  # noqa: PLC0415 - optional: may be missing; POSIX only: elsewhere the descriptor is left as it is

            fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
        except ImportError:  # pragma: no cover - not POSIX
            pass
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_limited(path, limit: int) -> bytes:
    """At most ``limit + 1`` bytes of the regular file ``path`` (more than ``limit`` means "too large")."""
    with open_regular(path) as fh:
        return fh.read(int(limit) + 1)


def read_small_json(path, what: str, limit: int = 1 << 20):
    """The JSON value of a small settings file ``path`` (a regular file of at most ``limit`` bytes; ``what`` names
    it in the size message). Any failure is a ``ValueError`` whose text is the reason alone, in one line, for the
    caller to put after the file's name."""
    try:
        blob = read_limited(path, limit)
        if len(blob) > limit:
            raise ValueError(f"over {limit >> 20} MiB; a {what} is a few lines")
        return json.loads(blob.decode("utf-8"))
    except OSError as exc:
        raise ValueError(exc.strerror or str(exc)) from None
    except (ValueError, RecursionError) as exc:  # JSONDecodeError, UnicodeDecodeError, the size
        raise ValueError(" ".join(str(exc).split())[:160]) from None


def is_regular(path) -> bool:
    """True when ``path`` (links followed) is a regular file; never raises."""
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except (OSError, ValueError):
        return False


# ---------------------------------------------------------------------- writing
SYSTEM_TREES = ("/dev/", "/proc/", "/sys/")


def output_target(path) -> Path:
    """Where writing ``path`` puts the bytes: ``path`` itself, or a symbolic link's final target.

    Raises :class:`NotARegularFile` when what is there is not a regular file
    (nothing is ever replaced but a regular file), and for any path in or
    through ``/dev``, ``/proc`` or ``/sys`` (``/dev/stdout`` is refused even
    when the shell has pointed it at a regular file: that file is the
    caller's stream, not a file to replace).
    """
    p = Path(path)
    if not str(path):
        raise OSError(errno.ENOENT, "an empty path names no file", "")
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        mode = None  # nothing there (or a dangling link: its target is created, as open() would)
    if mode is not None and not stat.S_ISREG(mode):
        raise NotARegularFile(p, kind_of(mode), "refusing to replace it")
    real = os.path.realpath(p)
    for where in [os.path.abspath(p), real, *_hops(p)]:
        if where.startswith(SYSTEM_TREES) and not where.startswith("/dev/shm/"):  # /dev/shm: a plain tmpfs
            # (/dev/stdout redirected to a file resolves to that file, which is the caller's stream: not ours)
            raise NotARegularFile(p, f"path through /{where.split('/')[1]}",
                                  "refusing to replace it (write to a file and redirect it instead)")
    return Path(real) if p.is_symlink() else p


def _hops(path, limit: int = 40) -> list[str]:
    """Every place the symbolic links on the way to ``path`` point (absolute), in order."""
    out: list[str] = []
    pending = [c for c in os.path.abspath(path).split("/") if c]
    here = "/"
    while pending and len(out) < limit:
        part = pending.pop(0)
        if part == "..":
            here = os.path.dirname(here)
            continue
        candidate = os.path.join(here, part)
        if os.path.islink(candidate):
            target = os.path.normpath(os.path.join(here, os.readlink(candidate)))
            out.append(target)
            pending = [c for c in target.split("/") if c] + pending
            here = "/"
        else:
            here = candidate
    return out


def output_problem(path) -> str | None:
    """Why :func:`atomic_write_bytes` would refuse ``path`` (one line), or None."""
    try:
        output_target(path)
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def publish(tmp, path) -> None:
    """Move the finished temporary file ``tmp`` onto ``path`` (see :func:`output_target`), with the
    permissions ``open()`` would have given it. ``tmp`` should be in the target's folder; when ``path`` is
    a link to another file system it is copied beside the target first, and the last step stays a rename."""
    target = output_target(path)
    os.chmod(tmp, 0o666 & ~_umask())
    try:
        os.replace(tmp, target)
    except OSError as exc:
        if exc.errno != errno.EXDEV:
            raise
        # a link to another file system: copy beside the target first, so the final step is still a rename
        fd, near = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
        os.close(fd)
        try:
            shutil.copyfile(tmp, near)
            os.chmod(near, 0o666 & ~_umask())
            os.replace(near, target)
        except BaseException:
            if os.path.exists(near):
                os.unlink(near)
            raise
        os.unlink(tmp)


def temp_beside(path, suffix: str = ".tmp") -> tuple[int, str]:
    """A new temporary file (descriptor, name) in the folder ``path`` will be written to."""
    target = output_target(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    return tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=suffix)


@contextlib.contextmanager
def atomic_output(path, suffix: str = ".tmp"):
    """The temporary-file-then-rename pattern for a writer that takes a file name (``model.save``,
    ``torch.save``, ``fig.savefig``, ``skops.dump``): yields a new temporary file's name beside ``path``, ending
    in ``suffix`` (a writer that picks its format from the extension needs it: ``".tmp.png"``); when the block
    ends it is published onto ``path`` (:func:`publish`), and when the block raises it is removed."""
    fd, tmp = temp_beside(path, suffix)
    os.close(fd)
    try:
        yield tmp
        publish(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename: a crash or a full disk never
    leaves half a file, and what is at ``path`` is replaced only if it is a regular file."""
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)


def atomic_write_text(path, text: str) -> None:
    """:func:`atomic_write_bytes` of ``text`` as UTF-8 (newlines as given)."""
    atomic_write_bytes(path, text.encode("utf-8"))


# ---------------------------------------------------------------------- names
_UNSAFE = re.compile(r"[^\w.-]+|\.{2,}")  # \w: letters and digits of any script, and _
MAX_NAME = 100


def safe_filename(name, default: str = "unnamed") -> str:
    """``name`` as one harmless path component: only letters, digits, ``.``, ``_`` and ``-``; runs of
    anything else (separators, spaces, control characters, ``..``) become one ``_``; no leading ``.``,
    ``_`` or ``-``; at most 100 characters; ``default`` when nothing is left (``..``, ``/``, "")."""
    text = re.sub("_+", "_", _UNSAFE.sub("_", str(name))).lstrip("._-")[:MAX_NAME].rstrip("_")
    return text if text.strip(".") else default


_FORMULA = ("=", "+", "-", "@", "\t", "\r", "\n")


def csv_cell(value):
    """A value for a CSV cell: a string starting like a spreadsheet formula (``=``, ``+``, ``-``, ``@``,
    a tab or a line break) gets a leading ``'`` so a spreadsheet shows it as text. Numbers pass unchanged."""
    if isinstance(value, str) and value.startswith(_FORMULA):
        try:
            float(value)  # "-1.5" written as a string is a number, not a formula
            return value
        except ValueError:
            return "'" + value
    return value
