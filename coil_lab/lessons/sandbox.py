"""A student's exercise, run apart from the grader: a child process with a time and a memory limit.

``lesson check N`` never imports the student's file into its own process. It starts a child
(``python -m coil_lab.lessons.sandbox``) that loads the file and answers requests on a pipe of its
own: "call ``steer`` on these numbers", "call ``features`` on each of these 5,000 observations". The
child sends back plain data (numbers, arrays as their raw bytes with dtype and shape, lists, dicts;
anything else only as its type's name and a short repr), one JSON line per answer; the grader (the
parent, :class:`Student`) decodes that data, checks its types, shapes and values, and makes the
verdict itself. So nothing the student's code does can make a check pass but returning the right
values: its exit code, its prints (they go to a file, shown indented), a ``sys.exit`` or ``os._exit``
(the child ends early: not yet), a patched ``CheckReport`` or ``builtins.abs`` (in the child, which
makes no verdict), an endless loop or a thread that never ends (the parent stops waiting after the
time limit and kills the child's whole process group).

Limits, set in the child before the student's file is read: address space (``--memory-mb``, default
2048 MB: a ``MemoryError`` in the student's code), CPU time (the total time limit + 60 s, a backstop),
file size (64 MB) and no core dumps. The time limit is per call: the file's import or one call of the
student's function may take ``time_limit`` seconds (default 20) of the wall clock, all of them together
``10 × time_limit`` (a request that calls the function on thousands of inputs at once may take what is
left of that).

This is the protection of an autograder (nbgrader, Otter-Grader), not a security boundary: the child
runs as the same user, and a student who wants to read the reference solution can.
"""

from __future__ import annotations

import base64
import faulthandler
import importlib.util
import json
import os
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coil_lab.env import ConeTrackEnv
from coil_lab.guides import CentreGuide

MAX_ANSWER_BYTES = 64 * 2**20  # one answer from the child; more is "your function returned too much data"
STARTUP_S = 60.0  # the most Python and numpy may take to start in the child, on a very busy machine
MAX_ITEMS = 2_000_000  # elements of a list / dict the child encodes (arrays go as bytes)
NUMBER_KINDS = "biuf"  # numpy dtype kinds sent as raw bytes (bool, int, unsigned, float)
POSIX = os.name == "posix"  # resource limits, a process group, a stack dump on SIGUSR1
_TOO_LONG = object()  # an answer line over MAX_ANSWER_BYTES


def _pump(stream, answers: queue.Queue) -> None:
    """The parent's reader of the child's answers: one line each, None when the child's stdout closes."""
    try:
        while True:
            line = stream.readline(MAX_ANSWER_BYTES + 1)
            if not line:
                break
            if len(line) > MAX_ANSWER_BYTES and not line.endswith(b"\n"):
                answers.put(_TOO_LONG)
                return
            answers.put(line)
    except (OSError, ValueError):
        pass
    answers.put(None)


class SandboxError(Exception):
    """The child could not be started or talked to (a fault of the grader or of the machine, not the student's)."""


class StudentFault(Exception):
    """The student's code did something that stops the check (it raised, hung, ended Python, ...); plain words."""

    def __init__(self, message: str, kind: str = "error") -> None:
        super().__init__(message)
        self.kind = kind  # error | timeout | ended | crashed | memory | data | missing


@dataclass(frozen=True)
class Opaque:
    """A value of a type the wire does not carry: only its type's name and a short repr come back."""

    type: str
    repr: str

    def __repr__(self) -> str:
        return self.repr


@dataclass(frozen=True)
class BigInt:
    """A Python int too big for 64 bits (10**400): only its size comes back."""

    bits: int
    negative: bool

    def __repr__(self) -> str:
        digits = int(self.bits * 0.30103) + 1
        return f"{'-' if self.negative else ''}an integer of about {digits} digits"


# ----------------------------------------------------------------------------------------- the wire
def _b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


def _safe_repr(x, limit: int = 120) -> str:
    try:
        text = repr(x)
    except BaseException:  # noqa: BLE001 - a student's __repr__ may raise anything
        text = f"<a {_type_name(x)} object>"
    if not isinstance(text, str):
        text = f"<a {_type_name(x)} object>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _type_name(x) -> str:
    try:
        name = type(x).__name__
        return name if isinstance(name, str) else "object"
    except BaseException:  # noqa: BLE001
        return "object"


def encode(x, _count: list | None = None):
    """A value as plain JSON-able data, tagged with its type (both sides use it; the child for answers)."""
    count = _count if _count is not None else [0]
    count[0] += 1
    if count[0] > MAX_ITEMS:
        raise OverflowError("too many items")
    t = type(x)
    if x is None:
        return {"t": "none"}
    if t is bool:
        return {"t": "bool", "v": x}
    if t is int:
        if -(2**63) < x < 2**63:
            return {"t": "int", "v": x}
        return {"t": "bigint", "bits": x.bit_length(), "neg": x < 0}
    if t is float:
        return {"t": "float", "v": x}
    if t is str:
        return {"t": "str", "v": x[:300], "n": len(x)}
    if t is np.ndarray:
        if x.dtype.kind in NUMBER_KINDS and x.dtype.itemsize <= 16:
            return {"t": "nd", "d": x.dtype.str, "s": list(x.shape), "b": _b64(np.ascontiguousarray(x).tobytes())}
        return {"t": "ndx", "d": str(x.dtype), "s": list(x.shape)}
    if isinstance(x, np.generic) and t.__module__ == "numpy":
        if x.dtype.kind in NUMBER_KINDS and x.dtype.itemsize <= 16:
            return {"t": "np", "d": x.dtype.str, "b": _b64(x.tobytes())}
        return {"t": "other", "type": f"numpy.{t.__name__}", "r": _safe_repr(x)}
    if t is list or t is tuple:
        return {"t": "list" if t is list else "tuple", "v": [encode(i, count) for i in x]}
    if t is dict:
        return {"t": "dict", "v": [[encode(k, count), encode(v, count)] for k, v in x.items()]}
    if t is Ref:
        return {"t": "ref", "v": x.name}
    return {"t": "other", "type": _type_name(x), "r": _safe_repr(x)}


class WireError(Exception):
    """Data from the child that is not what the wire carries."""


def decode(d, refs: dict | None = None):
    """The value ``encode`` described. The parent decodes what the child sent: anything malformed is a WireError."""
    if not isinstance(d, dict) or not isinstance(d.get("t"), str):
        raise WireError("not a tagged value")
    t = d["t"]
    v = d.get("v")
    if t == "none":
        return None
    if t == "bool" and type(v) is bool:
        return v
    if t == "int" and type(v) is int:
        return v
    if t == "bigint" and type(d.get("bits")) is int:
        return BigInt(d["bits"], bool(d.get("neg")))
    if t == "float" and type(v) in (float, int):
        return float(v)
    if t == "str" and type(v) is str:
        return v
    if t in ("nd", "np"):
        try:
            dtype = np.dtype(d["d"])
            if dtype.kind not in NUMBER_KINDS or dtype.hasobject:
                raise WireError("not a number type")
            data = base64.b64decode(d["b"], validate=True)
            shape = () if t == "np" else tuple(int(n) for n in d["s"])
            if any(n < 0 for n in shape) or int(np.prod(shape, dtype=np.int64)) * dtype.itemsize != len(data):
                raise WireError("its size does not match its shape")
            arr = np.frombuffer(data, dtype=dtype).reshape(shape).copy()
        except (KeyError, TypeError, ValueError) as exc:
            raise WireError(f"a malformed array ({exc})") from None
        return arr[()] if t == "np" else arr
    if t == "ndx":
        return Opaque(f"array of {d.get('d')}", f"an array of {d.get('d')} with shape {tuple(d.get('s') or ())}")
    if t in ("list", "tuple") and type(v) is list:
        items = [decode(i, refs) for i in v]
        return items if t == "list" else tuple(items)
    if t == "dict" and type(v) is list:
        out = {}
        for pair in v:
            if not (isinstance(pair, list) and len(pair) == 2):
                raise WireError("a malformed dict")
            key = decode(pair[0], refs)
            try:
                out[key] = decode(pair[1], refs)
            except TypeError:
                raise WireError("a dict key that cannot be a key") from None
        return out
    if t == "ref" and refs is not None and type(v) is str:
        return refs[v]
    if t == "other":
        return Opaque(str(d.get("type"))[:80], str(d.get("r"))[:200])
    raise WireError(f"an unknown value tag {t!r}")


@dataclass(frozen=True)
class Ref:
    """An object that lives in the child (a wrapper the student's class built), named in requests."""

    name: str


# ----------------------------------------------------------------------------------------- the parent
class Student:
    """The student's file, loaded in a child process; the grader's handle on it.

    ``Student(path).function("steer")`` is a callable: calling it sends the arguments to the child and
    returns the decoded answer, or raises :class:`StudentFault` (the student's exception with its line,
    a timeout, the child ending) in plain words. Requests go to the child's stdin and answers come from
    its stdout, one JSON line each; the child sends the student's own prints (its stdout and stderr) to
    a file. On POSIX the child also gets resource limits, its own process group (killed whole) and a
    stack dump on SIGUSR1 (the line an endless loop is at); elsewhere only the time limit applies.
    """

    def __init__(self, path: Path, time_limit: float = 20.0, memory_mb: int = 2048) -> None:
        self.path = Path(path)
        self.time_limit = float(time_limit)
        self.total_limit = 10 * self.time_limit
        self.memory_mb = int(memory_mb)
        self.used = 0.0  # seconds the student's code has taken, as the parent measures it
        self.proc: subprocess.Popen | None = None
        self._many = False  # the request in flight calls the student's code many times (a map)
        self._answers: queue.Queue = queue.Queue()
        self._out = tempfile.TemporaryFile()
        fd, self._dump = tempfile.mkstemp(prefix="coil-lab-check-", suffix=".txt")
        os.close(fd)

    # -------------------------------------------------------------- life
    def start(self) -> None:
        root = str(Path(__file__).resolve().parents[2])
        env = dict(os.environ)
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            env[var] = "1"  # no thread pools: the address-space limit stays meaningful
        env.update(PYTHONDONTWRITEBYTECODE="1", PYTHONIOENCODING="utf-8", PYTHONUNBUFFERED="1")
        cmd = [sys.executable, "-m", "coil_lab.lessons.sandbox", str(self.path), self._dump, str(self.memory_mb),
               str(self.time_limit)]
        try:
            self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._out,
                                         env=env, start_new_session=POSIX)
        except OSError as exc:
            raise SandboxError(f"could not start Python to run your file: {exc}") from None
        threading.Thread(target=_pump, args=(self.proc.stdout, self._answers), name="coil-lab-check-answers",
                         daemon=True).start()
        self._answer("the start of Python", limit=STARTUP_S)  # Python and numpy, before the student's file
        self._answer("the import of your file")

    def close(self) -> None:
        proc = self.proc
        if proc is not None and proc.poll() is None:
            try:
                proc.stdin.write(b'{"op": "bye"}\n')
                proc.stdin.flush()
                proc.wait(timeout=1.0)
            except (OSError, ValueError, subprocess.TimeoutExpired):
                pass
        self._kill()
        if proc is not None:
            for stream in (proc.stdin, proc.stdout):
                try:
                    stream.close()
                except (OSError, ValueError):
                    pass
        try:
            os.unlink(self._dump)
        except OSError:
            pass

    def __enter__(self) -> Student:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _kill(self) -> None:
        proc = self.proc
        if proc is None:
            return
        try:
            if POSIX:
                os.killpg(proc.pid, signal.SIGKILL)  # the child and anything it started
            else:
                proc.kill()
        except (ProcessLookupError, PermissionError, OSError):
            pass
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:  # pragma: no cover - a process SIGKILL does not end
            pass

    def printed(self, lines: int = 8) -> list[str]:
        """The last ``lines`` lines the student's code printed (stdout and stderr together)."""
        self._out.seek(0, os.SEEK_END)
        size = self._out.tell()
        self._out.seek(max(0, size - 8192))
        text = self._out.read().decode("utf-8", "replace")
        return [line[:200] for line in text.splitlines()[-lines:]]

    # -------------------------------------------------------------- requests
    def function(self, name: str, what: str | None = None) -> Remote:
        """The student's ``name`` as a callable (a StudentFault with kind "missing" when there is none)."""
        kind = self.request({"op": "has", "name": name}, f"looking for {name}")
        if kind != "callable":
            raise StudentFault(f"your file has no function (or class) called {name!r}; keep the name the exercise "
                               "gave it" + (f" (it is a {kind})" if kind not in ("missing", None) else ""), "missing")
        return Remote(self, {"name": name}, what or name)

    def make(self, what: str, name: str, **kw) -> Ref:
        """Build one of the library's objects in the child (an environment, a guide) for the student's class."""
        self.request({"op": "make", "what": what, "as": name, "kw": kw}, f"preparing {what}")
        return Ref(name)

    def request(self, msg: dict, what: str, many: bool = False):
        """Send one request and return its decoded answer; ``many``: it calls the student's code many times
        (a map), so it may take what is left of the whole time limit, not one call's."""
        if self.proc is None:
            raise SandboxError("the student's process is not started")
        self._many = many
        self._send((json.dumps(msg) + "\n").encode("utf-8"), what)
        return self._answer(what)

    def _send(self, data: bytes, what: str) -> None:
        """Write a request; the child is reading (it answered the last one), so only a large one may wait."""
        stdin = self.proc.stdin
        if len(data) < 4096:
            try:
                stdin.write(data)
                stdin.flush()
            except (OSError, ValueError):
                self._ended(what)
            return
        failed = []

        def write():
            try:
                stdin.write(data)
                stdin.flush()
            except (OSError, ValueError) as exc:
                failed.append(exc)

        t0 = time.monotonic()
        writer = threading.Thread(target=write, name="coil-lab-check-request", daemon=True)
        writer.start()
        writer.join(self._left())
        if writer.is_alive():
            self._timeout(t0, what)
        if failed:
            self._ended(what)

    def _left(self) -> float:
        whole = self.total_limit - self.used
        return max(0.05, whole if self._many else min(self.time_limit, whole))

    def _answer(self, what: str, limit: float | None = None):
        t0 = time.monotonic()
        startup = limit is not None  # Python's own start is not the student's time
        try:
            line = self._answers.get(timeout=self._left() if limit is None else limit)
        except queue.Empty:
            if startup:
                self._kill()
                raise SandboxError(f"Python did not start within {STARTUP_S:g} s to run your file (is the "
                                   "machine very busy?)") from None
            self._timeout(t0, what)
        if not startup:
            self.used += time.monotonic() - t0
        if line is None:
            self._ended(what)
        if line is _TOO_LONG:
            self._kill()
            raise StudentFault(f"{what}: your code returned more than {MAX_ANSWER_BYTES >> 20} MB of data", "data")
        try:
            answer = json.loads(line)
        except (ValueError, RecursionError):
            raise StudentFault(f"{what}: the check could not read what came back from your code (did it write to "
                               "the check's pipe?)", "data") from None
        if not isinstance(answer, dict):
            raise StudentFault(f"{what}: the check could not read what came back from your code", "data")
        if "error" in answer:
            raise StudentFault(self._error_text(answer["error"], what), _error_kind(answer["error"]))
        try:
            return decode(answer.get("ok", {"t": "none"}))
        except (WireError, RecursionError) as exc:
            raise StudentFault(f"{what}: the check could not read what your code returned ({exc})", "data") from None

    def _timeout(self, t0: float, what: str = "your code") -> None:
        line = self._stuck_line()
        self._kill()
        total = self._many or self.used + (time.monotonic() - t0) >= self.total_limit - 0.1
        limit = self.total_limit if total else self.time_limit
        at = f" It was at line {line[0]} of {self.path.name}: `{line[1]}`." if line else ""
        raise StudentFault(f"your code did not finish in {limit:g} s (an endless loop?): {_lower(what)} was still "
                           f"running.{at}", "timeout")

    def _stuck_line(self) -> tuple[int, str] | None:
        """Where the student's code is: the child dumps its stack (faulthandler) on SIGUSR1 (POSIX only)."""
        if not hasattr(signal, "SIGUSR1"):
            return None
        try:
            before = os.path.getsize(self._dump)
            os.kill(self.proc.pid, signal.SIGUSR1)
            for _ in range(20):
                time.sleep(0.025)
                if os.path.getsize(self._dump) > before:
                    time.sleep(0.05)
                    break
            with open(self._dump, "rb") as f:
                f.seek(before)
                text = f.read().decode("utf-8", "replace")
        except (OSError, ProcessLookupError):
            return None
        here = str(self.path.resolve())
        for row in text.splitlines():  # the innermost frame comes first
            row = row.strip()
            if row.startswith("File ") and f'"{here}"' in row and ", line " in row:
                try:
                    n = int(row.rsplit(", line ", 1)[1].split()[0])
                except ValueError:
                    continue
                return n, _source_line(self.path, n)
        return None

    def _ended(self, what: str) -> None:
        proc = self.proc
        try:
            code = proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._kill()
            code = proc.returncode
        self._kill()
        if code is not None and code < 0:
            sig = -code
            name = signal.Signals(sig).name if sig in signal.Signals._value2member_map_ else f"signal {sig}"
            if sig == getattr(signal, "SIGXCPU", None):
                raise StudentFault(f"your code used more than {self.total_limit + 60:g} s of CPU time "
                                   f"(in {_lower(what)}): an endless loop?", "timeout")
            if sig == getattr(signal, "SIGSEGV", None):
                raise StudentFault(f"your code crashed Python ({name}) in {_lower(what)}: very deep recursion (a "
                                   "function that calls itself without end, with a raised sys.setrecursionlimit)?",
                                   "crashed")
            if sig == getattr(signal, "SIGXFSZ", None):
                raise StudentFault(f"your code wrote a file larger than 64 MB in {_lower(what)}", "crashed")
            raise StudentFault(f"your code's Python was stopped by {name} in {_lower(what)}", "crashed")
        raise StudentFault(f"your code ended Python (exit code {code}) in {_lower(what)}, before the check was done: "
                           "remove sys.exit(), exit(), quit() or os._exit() from your file", "ended")

    def _error_text(self, err: dict, what: str) -> str:
        if not isinstance(err, dict):
            return f"{what} failed"
        kind = str(err.get("type", "an error"))[:80]
        message = str(err.get("message", ""))[:400]
        if err.get("syntax"):
            line = err.get("line")
            at = f" on line {line}" if isinstance(line, int) else ""
            return (f"Python cannot read your file: {message}{at}. Look at that line (and the one before it) for "
                    "a missing bracket, colon or quote.")
        if err.get("exit"):
            text = (f"your code called sys.exit({message}) (or exit(), quit()) in {_lower(what)}: remove it; the check "
                    "needs your functions to return their value")
        elif kind == "NotImplementedError":
            text = f"{what}: it still raises NotImplementedError: replace that line with your code"
        elif kind == "MemoryError":
            text = f"{what}: your code ran out of memory (the check allows {self.memory_mb} MB)"
        elif kind == "RecursionError":
            text = f"{what} failed: RecursionError: a function that calls itself without end"
        elif err.get("at_load"):
            text = f"your file raised an error as it was loaded: {kind}: {message}"
        else:
            text = f"{what} failed: {kind}: {message}"
        line = err.get("line")
        if isinstance(line, int):
            text += f" (line {line} of {self.path.name}: `{str(err.get('code', '')).strip()[:120]}`)"
        return text


def _error_kind(err) -> str:
    if isinstance(err, dict) and err.get("exit"):
        return "ended"
    if isinstance(err, dict) and err.get("type") == "MemoryError":
        return "memory"
    return "error"


def _lower(what: str) -> str:
    return what[:1].lower() + what[1:] if what else what


def _source_line(path: Path, n: int) -> str:
    try:
        lines = path.read_bytes().decode("utf-8", "replace").splitlines()
        return lines[n - 1].strip()[:120] if 0 < n <= len(lines) else ""
    except OSError:
        return ""


class Remote:
    """A callable in the child: the student's function, or a method of an object the child holds."""

    def __init__(self, student: Student, target: dict, what: str) -> None:
        self.student, self.target, self.__name__ = student, target, what

    def __call__(self, *args, **kwargs):
        return self.student.request({"op": "call", "target": self.target, "args": encode(list(args)),
                                     "kwargs": encode(kwargs)}, f"{self.__name__}()")

    def call(self, *args, what: str, pick: int | None = None, keep: str | None = None, **kwargs):
        """Call with a label for messages; ``pick`` returns one element of a tuple answer, ``keep`` stores it."""
        msg = {"op": "call", "target": self.target, "args": encode(list(args)), "kwargs": encode(kwargs)}
        if pick is not None:
            msg["pick"] = pick
        if keep is not None:
            msg["keep"] = keep
        answer = self.student.request(msg, what)
        return Ref(keep) if keep is not None else answer

    def map(self, arg_lists: list[list], what: str) -> list:
        """The function called on each argument list, in one request (thousands of observations)."""
        return self.student.request({"op": "map", "target": self.target, "args": encode(arg_lists)}, what, many=True)


def method(student: Student, obj: Ref, name: str, what: str) -> Remote:
    return Remote(student, {"obj": obj.name, "attr": name}, what)


def attribute(student: Student, obj: Ref, dotted: str, what: str):
    return student.request({"op": "getattr", "obj": obj.name, "attr": dotted}, what)


# ----------------------------------------------------------------------------------------- the child
def _limits(memory_mb: int, time_limit: float) -> None:
    try:
        import resource  # noqa: PLC0415 - optional: may be missing
    except ImportError:  # not POSIX: the parent's time limit is the only one
        return

    def cap(which, value):
        try:
            soft, hard = resource.getrlimit(which)
            value = value if hard == resource.RLIM_INFINITY else min(value, hard)
            resource.setrlimit(which, (value, hard))
        except (ValueError, OSError):
            pass

    cap(resource.RLIMIT_AS, memory_mb * 2**20)
    cap(resource.RLIMIT_CPU, int(time_limit * 10 + 60))
    cap(resource.RLIMIT_FSIZE, 64 * 2**20)
    cap(resource.RLIMIT_CORE, 0)


def _describe(exc: BaseException, path: str, at_load: bool = False) -> dict:
    out = {"type": _type_name(exc), "at_load": at_load}
    try:
        out["message"] = str(exc)[:400]
    except BaseException:  # noqa: BLE001
        out["message"] = ""
    if isinstance(exc, SystemExit):
        out["exit"] = True
        out["message"] = _safe_repr(exc.code, 40) if exc.code is not None else ""
    if isinstance(exc, SyntaxError) and getattr(exc, "filename", None) and Path(exc.filename).resolve() == Path(path):
        out["syntax"] = True
        out["message"] = str(exc.msg)
        out["line"] = exc.lineno
        return out
    try:
        frames = [f for f in traceback.extract_tb(exc.__traceback__) if Path(f.filename).resolve() == Path(path)]
    except BaseException:  # noqa: BLE001
        frames = []
    if frames:
        out["line"] = frames[-1].lineno
        out["code"] = (frames[-1].line or "")[:200]
    return out


class _Fixed:
    """A guide that always suggests ``value`` degrees (lesson 6's clipping case)."""

    name = "fixed"

    def __init__(self, value: float) -> None:
        self.value = value

    def reset(self) -> None:
        pass

    def act(self, observation, info) -> float:
        return self.value


def _make(what: str, kw: dict):
    if what == "env":
        return ConeTrackEnv(tracks=kw["track"], laps=int(kw.get("laps", 1)))
    if what == "centre_guide":
        return CentreGuide()
    if what == "fixed_guide":
        return _Fixed(float(kw["value"]))
    raise ValueError(f"unknown object {what!r}")


def serve(path: str, dump_path: str, memory_mb: int, time_limit: float) -> None:
    """The child: load the student's file, then answer requests until "bye" (or the parent kills it)."""
    dumps, loads, write, exit_now = json.dumps, json.loads, os.write, os._exit  # before the student's code runs
    rfd, wfd = os.dup(0), os.dup(1)  # the requests and answers, on descriptors of their own
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)  # input() gets an end of file
    os.dup2(2, 1)  # the student's prints go where its stderr goes: the parent's file, never the answers
    dump = open(dump_path, "w")  # noqa: SIM115 - open for the child's whole life
    if hasattr(signal, "SIGUSR1"):
        faulthandler.register(signal.SIGUSR1, file=dump, all_threads=True)
    _limits(memory_mb, time_limit)
    path = str(Path(path).resolve())
    reader = os.fdopen(rfd, "rb", buffering=1 << 16)
    objects: dict = {}

    def flush_prints() -> None:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except BaseException:  # noqa: BLE001 - the student may have replaced them
                pass

    def reply(obj) -> None:
        try:
            data = (dumps(obj, allow_nan=True) + "\n").encode("utf-8")
        except (OverflowError, RecursionError, ValueError, MemoryError):
            data = (dumps({"error": {"type": "ValueError", "message": "an answer too large or too deep to send"}})
                    + "\n").encode("utf-8")
        view = memoryview(data)
        while view:
            view = view[write(wfd, view):]

    def answer(value) -> dict:
        try:
            return {"ok": encode(value)}
        except (OverflowError, RecursionError, MemoryError):
            return {"error": {"type": "ValueError", "message": "your function returned too many values (or a "
                              "list nested too deep) to check"}}

    name = "coil_lab_lesson_exercise"
    reply({"ok": {"t": "none"}})  # started: the time limit runs from here
    try:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        sys.path.insert(0, str(Path(path).parent))
        spec.loader.exec_module(module)
        reply({"ok": {"t": "none"}})
    except BaseException as exc:  # noqa: BLE001 - a student's file may raise anything, SystemExit included
        reply({"error": _describe(exc, path, at_load=True)})
        flush_prints()
        exit_now(0)

    for raw in reader:
        try:
            msg = loads(raw)
            op = msg.get("op")
        except BaseException:  # noqa: BLE001
            exit_now(3)
        if op == "bye":
            flush_prints()
            exit_now(0)
        try:
            out = _request(op, msg, module, objects, answer)
        except BaseException as exc:  # noqa: BLE001 - SystemExit, KeyboardInterrupt, a BaseException subclass
            out = {"error": _describe(exc, path)}
        reply(out)
    exit_now(0)


def _target(t: dict, module, objects: dict):
    """A request's callable: a name in the student's module, or an attribute of an object made before."""
    if "name" in t:
        return getattr(module, t["name"])
    obj = objects[t["obj"]]
    for part in t["attr"].split("."):
        obj = getattr(obj, part)
    return obj


def _request(op, msg: dict, module, objects: dict, answer) -> dict:
    """One request's answer (:func:`serve`): ``has``, ``make``, ``getattr``, ``setattr``, ``call`` or ``map``.
    What the student's code raises goes up to :func:`serve`, which describes it."""
    if op == "has":
        fn = getattr(module, msg["name"], None)
        return {"ok": encode("missing" if fn is None else "callable" if callable(fn) else _type_name(fn))}
    if op == "make":
        objects[msg["as"]] = _make(msg["what"], msg["kw"])
        return {"ok": {"t": "none"}}
    if op == "getattr":
        value = objects[msg["obj"]]
        for part in msg["attr"].split("."):
            value = getattr(value, part)
        return answer(value)
    if op == "setattr":
        setattr(objects[msg["obj"]], msg["attr"], decode(msg["value"], objects))
        return {"ok": {"t": "none"}}
    if op == "call":
        value = _target(msg["target"], module, objects)(*decode(msg["args"], objects),
                                                        **decode(msg["kwargs"], objects))
        if "pick" in msg:
            value = value[msg["pick"]]
        if "keep" in msg:
            objects[msg["keep"]] = value
            value = None
        return answer(value)
    if op == "map":
        fn = _target(msg["target"], module, objects)
        return answer([fn(*args) for args in decode(msg["args"], objects)])
    return {"error": {"type": "ValueError", "message": f"unknown request {op!r}"}}


if __name__ == "__main__":
    serve(sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4]))
