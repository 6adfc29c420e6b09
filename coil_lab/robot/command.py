"""The (v, ω) command: an authenticated 64-byte frame over UDP or a serial line, bound to a handshake.

Frame layout (network byte order, 64 bytes, version 2)::

    offset  size  field
    0       4     magic  b"COIL"
    4       1     version  2
    5       1     kind  0 COMMAND, 1 HELLO, 2 WELCOME, 3 RESYNC, 4 ESTOP, 5 ESTOP_ACK
    6       1     flags  bit 0 STOP (v and ω are 0), bit 1 E-STOP (latched), bit 2 (WELCOME, ESTOP_ACK) refused:
                         the frame answered could not be verified (another key)
    7       1     reserved, 0
    8       8     session: COMMAND the receiver's session id; HELLO the sender's nonce; WELCOME the new session;
                  ESTOP the sender's nonce; ESTOP_ACK that nonce, echoed
    16      8     sequence, uint64: COMMAND 1, 2, 3 ... within a session; WELCOME the HELLO's nonce, echoed
    24      4     v, float32, m/s (forward)
    28      4     ω, float32, rad/s (positive = turning left)
    32      4     scan, uint32: the lidar rotation this command was computed from (0xFFFFFFFF = none)
    36      4     key id: the first 4 bytes of SHA-256("coil-lab key id" + key), to name a key in errors
    40      8     sender time, float64 s (time.time(); logs only, never trusted)
    48      16    HMAC-SHA256(key, bytes 0..47), first 16 bytes

**Handshake.** Before it may move the robot, a sender sends HELLO with a
fresh random nonce; the receiver answers WELCOME with a fresh random session
id, echoing the nonce, signed. Moving commands carry that session id and a
sequence number that starts at 1; the receiver accepts one only if it is
signed, names the current session, its sequence number is above the last
one accepted and at most ``MAX_SEQ_JUMP`` above it (so no value can lock the
receiver), and v, ω are finite and within the receiver's limits. A new HELLO
starts a new session; a restarted receiver has a session no old frame
carries, so frames captured before a restart are refused (and a frame of an
unknown session makes the receiver answer RESYNC, upon which a live sender
says HELLO again). Signed STOP and ESTOP frames are obeyed whatever their
session: replaying them can only stop the robot. The receiver answers every
HELLO, even one it cannot verify, with a signed WELCOME that carries its key
id, so a sender with another key learns that at start-up, in one line.

**Acknowledged e-stop.** ``robot-estop`` sends ESTOP with a fresh random
nonce; the receiver latches stop and answers ESTOP_ACK echoing the nonce,
signed (an ESTOP it cannot verify is answered with ESTOP_ACK flagged
refused, carrying its key id, and latches nothing). The sender retries until
an acknowledgement comes, and reports failure (another key, no answer) when
none does: :func:`send_estop`.

**Bounded work.** :meth:`CommandReceiver.poll` reads at most
``MAX_DATAGRAMS_PER_POLL`` datagrams, so a flood of frames (forged or not)
cannot keep it reading; the robot side's timeout runs from the monotonic
time of the last *accepted* command, whatever else arrives. A poll that
refuses ``FLOOD_REFUSED`` frames or more is a flood (the link sends ten
frames a second, and a flood makes the kernel drop its frames anyway): the
receiver reports ``flooded`` until ``FLOOD_HOLD_S`` after the last such poll,
and the robot side stands still meanwhile, whatever valid command got through.

On a serial line the same frames go back to back, both ways; the receiver
finds them by the magic and resynchronises after garbage
(:class:`FrameStream`).

The shared key is 32 random bytes, hex-encoded in a key file
(default ``~/.config/coil_lab/robot.key``, created with mode 0600 on first use).
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import math
import os
import select
import socket
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path

MAGIC = b"COIL"
VERSION = 2
FRAME_LEN = 64
TAG_LEN = 16
HEADER = struct.Struct("!4sBBBx8sQffI4sd")  # 48 bytes
assert HEADER.size + TAG_LEN == FRAME_LEN

COMMAND, HELLO, WELCOME, RESYNC, ESTOP, ESTOP_ACK = 0, 1, 2, 3, 4, 5
KINDS = {COMMAND: "COMMAND", HELLO: "HELLO", WELCOME: "WELCOME", RESYNC: "RESYNC", ESTOP: "ESTOP",
         ESTOP_ACK: "ESTOP_ACK"}
FLAG_STOP = 1
FLAG_ESTOP = 2
FLAG_REFUSED = 4  # WELCOME / ESTOP_ACK: the HELLO / ESTOP could not be verified (another key)
NO_SCAN = 0xFFFFFFFF
MAX_SEQ_JUMP = 1_000_000  # a session's sequence number may skip at most this many values

DEFAULT_KEY_FILE = Path("~/.config/coil_lab/robot.key")
DEFAULT_CMD_PORT = 5601
DEFAULT_LIDAR_PORT = 5600
DEFAULT_MAX_SPEED = 0.5  # m/s: the link clamps to it and the robot side refuses beyond it
DEFAULT_MAX_YAW_RATE = 3.0  # rad/s
DEFAULT_ROBOT_TIMEOUT_S = 0.5  # the robot stops itself this long after the last accepted command
MAX_DATAGRAMS_PER_POLL = 64  # CommandReceiver.poll reads at most this many: a flood cannot hold it
FLOOD_REFUSED = 32  # refused frames in one poll that make it a flood: the robot side stops at once ...
FLOOD_HOLD_S = 0.5  # ... and stays stopped until this long after the last flooded poll


class CommandError(ValueError):
    """A command address or key that cannot be used (one clear line)."""


# ---------------------------------------------------------------------- keys
def default_key_file() -> Path:
    """``~/.config/coil_lab/robot.key``; a :class:`CommandError` (one line) when there is no usable home
    folder: HOME unset, empty, relative or not a directory (``/dev/null``, a file)."""
    home = os.environ.get("HOME")
    if home is None:
        raise CommandError("HOME is not set, so there is no default key file: pass --key-file FILE")
    if not home or not os.path.isabs(home) or not os.path.isdir(home):
        raise CommandError(f"HOME={home!r} is not a directory, so there is no default key file: "
                           "pass --key-file FILE")
    return Path(home) / ".config" / "coil_lab" / "robot.key"


def load_key(path: str | os.PathLike | None = None, create: bool = True) -> bytes:
    """The shared key from a key file (hex); created (32 random bytes, mode 0600) when missing and ``create``.

    Every failure (a missing file when not ``create``, a folder that cannot be made, an unreadable or
    non-hex file, no home folder for the default) is a :class:`CommandError` in one line.
    """
    p = Path(os.path.expanduser(str(path))) if path else default_key_file()
    if not p.exists():
        if not create:
            raise CommandError(f"key file {p} does not exist (copy the robot's key file here, or pass "
                               "--key-file FILE); no key is made for this command")
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "w") as f:
                f.write(os.urandom(32).hex() + "\n")
        except FileExistsError:  # another process made it first
            pass
        except OSError as exc:
            raise CommandError(f"key file {p}: cannot create it ({exc.strerror or exc}); "
                               "pass --key-file FILE") from None
    if not p.is_file():
        raise CommandError(f"key file {p}: not a regular file")
    try:
        with open(p, "rb") as f:
            text = f.read(4096).decode("ascii").strip()
        key = bytes.fromhex(text)
    except OSError as exc:
        raise CommandError(f"key file {p}: cannot read it ({exc.strerror or exc})") from None
    except ValueError:
        raise CommandError(f"key file {p}: not a hex key") from None
    if len(key) < 16:
        raise CommandError(f"key file {p}: key is {len(key)} bytes; at least 16 are needed")
    return key


def key_id(key: bytes) -> bytes:
    """4 bytes naming a key (not secret: a hash of it), shown in errors when two sides' keys differ."""
    return hashlib.sha256(b"coil-lab key id" + key).digest()[:4]


# ---------------------------------------------------------------------- frames
@dataclass(frozen=True)
class Frame:
    kind: int
    flags: int
    session: bytes
    seq: int
    v: float
    omega: float
    scan: int
    key_id: bytes
    sent_at: float


@dataclass(frozen=True)
class Command:
    v: float
    omega: float
    seq: int
    sent_at: float
    flags: int = 0
    scan: int = NO_SCAN
    kind: int = COMMAND

    @property
    def stop(self) -> bool:
        return bool(self.flags & (FLAG_STOP | FLAG_ESTOP)) or self.kind == ESTOP

    @property
    def estop(self) -> bool:
        return bool(self.flags & FLAG_ESTOP) or self.kind == ESTOP


def _tag(key: bytes, head: bytes) -> bytes:
    return hmac.new(key, head, hashlib.sha256).digest()[:TAG_LEN]


def encode(key: bytes, kind: int, session: bytes = bytes(8), seq: int = 0, v: float = 0.0, omega: float = 0.0,
           flags: int = 0, scan: int = NO_SCAN, sent_at: float | None = None) -> bytes:
    """One signed frame of any kind."""
    head = HEADER.pack(MAGIC, VERSION, kind, flags, session, seq, v, omega, scan, key_id(key),
                       time.time() if sent_at is None else sent_at)
    return head + _tag(key, head)


def encode_frame(key: bytes, seq: int, v: float, omega: float, flags: int = 0, sent_at: float | None = None,
                 session: bytes = bytes(8), scan: int = NO_SCAN) -> bytes:
    """A COMMAND frame."""
    return encode(key, COMMAND, session, seq, v, omega, flags, scan, sent_at)


def peek(data: bytes) -> Frame | None:
    """The header of a 64-byte version-2 frame, signature NOT checked (for error messages only)."""
    if len(data) != FRAME_LEN or data[:4] != MAGIC or data[4] != VERSION:
        return None
    _, _, kind, flags, session, seq, v, omega, scan, kid, sent_at = HEADER.unpack(data[:HEADER.size])
    return Frame(kind, flags, session, seq, float(v), float(omega), scan, kid, float(sent_at))


def decode(key: bytes, data: bytes) -> tuple[Frame | None, str | None]:
    """(frame, None) for a well-formed, correctly signed frame, else (None, reason)."""
    if len(data) != FRAME_LEN:
        return None, f"length {len(data)} != {FRAME_LEN}"
    if data[:4] != MAGIC:
        return None, "bad magic"
    if data[4] != VERSION:
        return None, f"version {data[4]} != {VERSION} (update both sides)"
    if not hmac.compare_digest(_tag(key, data[:HEADER.size]), data[HEADER.size:]):
        return None, "bad signature"
    frame = peek(data)
    if frame.kind not in KINDS:
        return None, f"unknown kind {frame.kind}"
    return frame, None


def decode_frame(key: bytes, data: bytes) -> tuple[Command | None, str | None]:
    """(command, None) for a valid COMMAND or ESTOP frame, else (None, reason). Session and sequence unchecked."""
    frame, why = decode(key, data)
    if frame is None:
        return None, why
    if frame.kind not in (COMMAND, ESTOP):
        return None, f"a {KINDS[frame.kind]} frame, not a command"
    if not (math.isfinite(frame.v) and math.isfinite(frame.omega)):
        return None, "non-finite v or omega"
    return Command(frame.v, frame.omega, frame.seq, frame.sent_at, frame.flags, frame.scan, frame.kind), None


@dataclass
class CommandVerifier:
    """The robot side of the protocol: :meth:`handle` each frame; it returns the command to obey (or None)
    and the frame to answer with (or None). Every refusal is counted by reason."""

    key: bytes
    max_speed: float = DEFAULT_MAX_SPEED  # m/s
    max_yaw_rate: float = DEFAULT_MAX_YAW_RATE  # rad/s
    session: bytes | None = None
    last_seq: int = 0
    accepted: int = 0
    sessions: int = 0
    refused: dict = field(default_factory=dict)
    _seen_nonces: set = field(default_factory=set)

    def _refuse(self, why: str) -> None:
        self.refused[why] = self.refused.get(why, 0) + 1

    def handle(self, data: bytes) -> tuple[Command | None, bytes | None]:
        frame, why = decode(self.key, data)
        if frame is None:
            self._refuse(why)
            head = peek(data)
            if head is not None and head.kind == HELLO and why == "bad signature":  # tell it our key differs
                return None, encode(self.key, WELCOME, bytes(8), int.from_bytes(head.session, "big"),
                                    flags=FLAG_REFUSED)
            if head is not None and head.kind == ESTOP and why == "bad signature":  # NOT stopped: say why
                return None, encode(self.key, ESTOP_ACK, head.session, flags=FLAG_REFUSED)
            return None, None
        if frame.kind == HELLO:
            if frame.session in self._seen_nonces:
                self._refuse("replayed HELLO")
                return None, None
            if len(self._seen_nonces) > 100_000:
                self._seen_nonces.clear()
            self._seen_nonces.add(frame.session)
            self.session, self.last_seq = os.urandom(8), 0
            self.sessions += 1
            return None, encode(self.key, WELCOME, self.session, int.from_bytes(frame.session, "big"))
        if frame.kind not in (COMMAND, ESTOP):
            self._refuse(f"a {KINDS[frame.kind]} frame sent to the robot")
            return None, None
        if not (math.isfinite(frame.v) and math.isfinite(frame.omega)):
            self._refuse("non-finite v or omega")
            return None, None
        cmd = Command(frame.v, frame.omega, frame.seq, frame.sent_at, frame.flags, frame.scan, frame.kind)
        if cmd.stop:  # signed stops are obeyed from any session: a replay can only stop the robot
            self.accepted += 1
            ack = encode(self.key, ESTOP_ACK, frame.session, flags=FLAG_STOP | FLAG_ESTOP) \
                if frame.kind == ESTOP else None  # the receiver latches it in the same poll
            return Command(0.0, 0.0, cmd.seq, cmd.sent_at, cmd.flags, cmd.scan, cmd.kind), ack
        if self.session is None or frame.session != self.session:
            self._refuse("unknown session (a replay, or a sender from before a restart)")
            return None, encode(self.key, RESYNC, frame.session)
        if frame.seq <= self.last_seq:
            self._refuse("replayed or out-of-order sequence number")
            return None, None
        if frame.seq > self.last_seq + MAX_SEQ_JUMP:
            self._refuse(f"sequence number jumps more than {MAX_SEQ_JUMP}")
            return None, None
        self.last_seq = frame.seq
        if abs(frame.v) > self.max_speed or abs(frame.omega) > self.max_yaw_rate:
            self._refuse("v or omega beyond the receiver's limits")
            return None, None
        self.accepted += 1
        return cmd, None

    def check(self, data: bytes) -> Command | None:
        """:meth:`handle` without the answer."""
        return self.handle(data)[0]

    @property
    def refused_total(self) -> int:
        return sum(self.refused.values())


class FrameStream:
    """Finds 64-byte frames in a serial byte stream: resynchronises on the magic after garbage."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.skipped = 0

    def feed(self, data: bytes) -> list[bytes]:
        self.buf += data
        out = []
        while True:
            i = self.buf.find(MAGIC)
            if i < 0:
                keep = len(MAGIC) - 1
                self.skipped += max(0, len(self.buf) - keep)
                del self.buf[:max(0, len(self.buf) - keep)]
                return out
            if i:
                self.skipped += i
                del self.buf[:i]
            if len(self.buf) < FRAME_LEN:
                return out
            out.append(bytes(self.buf[:FRAME_LEN]))
            del self.buf[:FRAME_LEN]


# ---------------------------------------------------------------------- addresses
def parse_address(url: str, allow_remote: bool = False, default_port: int = DEFAULT_CMD_PORT) -> tuple[str, int]:
    """``udp://HOST:PORT`` → (host, port). Non-loopback hosts need ``allow_remote`` (an explicit flag)."""
    text = url[len("udp://"):] if url.startswith("udp://") else url
    host, _, port = text.rpartition(":")
    if not host:
        host, port = text, str(default_port)
    host = host.strip("[]")
    try:
        port_n = int(port)
        if not 0 <= port_n < 65536:
            raise ValueError
    except ValueError:
        raise CommandError(f"bad port in {url!r}; expected udp://HOST:PORT") from None
    try:
        infos = socket.getaddrinfo(host, port_n, type=socket.SOCK_DGRAM)
    except socket.gaierror as exc:
        raise CommandError(f"cannot resolve {host!r} in {url!r}: {exc}") from None

    addr = infos[0][4][0]
    if not allow_remote and not ipaddress.ip_address(addr).is_loopback:
        raise CommandError(f"{url!r} is not a loopback address; pass --allow-remote to send to or listen on it")
    return addr, port_n


# ---------------------------------------------------------------------- senders
class CommandSender:
    """Signs and sends (v, ω) frames. ``url``: ``udp://HOST:PORT`` or ``serial:URL`` (any pyserial URL).

    :meth:`connect` does the handshake (and raises :class:`CommandError` in one line when the robot's key
    differs); :meth:`send` re-does it by itself whenever the robot asks (a restarted robot). Until a session
    exists, moving commands are not sent (counted in ``unsent``); stops always go out.
    """

    HELLO_EVERY_S = 0.25
    WRITE_TIMEOUT = 0.1  # s: a serial line that takes no bytes for this long drops the frame

    def __init__(self, url: str, key: bytes, allow_remote: bool = False) -> None:
        self.url = url
        self.key = key
        self.seq = 0
        self.sent = 0
        self.unsent = 0  # moving commands held back: no session yet
        self.write_failures = 0
        self.session: bytes | None = None
        self.sessions = 0
        self.peer_key_id: bytes | None = None  # set when the robot answered with another key
        self._nonce = b""
        self._last_hello = -math.inf
        self._serial = None
        self._sock = None
        self._stream = FrameStream()
        if url.startswith("serial:"):
            import serial  # noqa: PLC0415 - optional: pyserial

            try:
                self._serial = serial.serial_for_url(url[len("serial:"):], baudrate=115200, timeout=0,
                                                     write_timeout=self.WRITE_TIMEOUT)
            except (serial.SerialException, ValueError, OSError) as exc:
                raise CommandError(f"cannot open command line {url!r}: {exc}") from None
        else:
            if not url.startswith("udp://"):
                raise CommandError(f"command address {url!r}: expected udp://HOST:PORT or serial:PORT")
            self.addr = parse_address(url, allow_remote)
            family = socket.AF_INET6 if ":" in self.addr[0] else socket.AF_INET
            self._sock = socket.socket(family, socket.SOCK_DGRAM)
            self._sock.connect(self.addr)  # answers come from the robot's address only
            self._sock.setblocking(False)

    # ------------------------------------------------------------------ bytes
    def _write(self, frame: bytes) -> bool:
        try:
            if self._serial is not None:
                self._serial.write(frame)
            else:
                self._sock.send(frame)
            return True
        except Exception:  # noqa: BLE001 - nobody listening (ICMP refused), a full or stalled line
            self.write_failures += 1
            return False

    def _read(self) -> list[bytes]:
        out = []
        if self._serial is not None:  # timeout=0: read() returns what has arrived (in_waiting is no count here)
            try:
                data = self._serial.read(4096)
            except Exception:  # noqa: BLE001
                data = b""
            return self._stream.feed(data) if data else []
        while True:
            try:
                out.append(self._sock.recv(2048))
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:  # ICMP port unreachable from an earlier send: nobody listens yet
                return out

    # ------------------------------------------------------------------ handshake
    def _hello(self) -> None:
        self._nonce = os.urandom(8)
        self._last_hello = time.monotonic()
        self._write(encode(self.key, HELLO, self._nonce))

    def _answers(self) -> None:
        """Handle what the robot sent back: WELCOME (a session), RESYNC (say HELLO again)."""
        for data in self._read():
            frame, why = decode(self.key, data)
            if frame is None:
                head = peek(data)
                if head is not None and head.kind == WELCOME and why == "bad signature":
                    self.peer_key_id = head.key_id
                continue
            if frame.kind == WELCOME and self._nonce and frame.seq == int.from_bytes(self._nonce, "big"):
                if frame.flags & FLAG_REFUSED:
                    continue
                self.session, self.seq, self._nonce = frame.session, 0, b""
                self.sessions += 1
            elif frame.kind == RESYNC and frame.session == self.session:
                self.session = None

    def connect(self, timeout: float = 2.0) -> bool:
        """The handshake: True once the robot answered; False if it did not within ``timeout`` (sending
        goes on retrying); :class:`CommandError` if it answered with another key."""
        deadline = time.monotonic() + timeout
        self._hello()
        while time.monotonic() < deadline:
            self._answers()
            if self.session is not None:
                return True
            if self.peer_key_id is not None:
                raise CommandError(
                    f"the robot at {self.url} uses another key (its key id {self.peer_key_id.hex()}, ours "
                    f"{key_id(self.key).hex()}): copy one key file to both sides (--key-file)")
            if time.monotonic() - self._last_hello >= self.HELLO_EVERY_S:
                self._hello()
            handle = self._sock if self._sock is not None else None
            if handle is not None:
                select.select([handle], [], [], 0.02)
            else:
                time.sleep(0.01)
        return False

    # ------------------------------------------------------------------ commands
    def send(self, v: float, omega: float, flags: int = 0, scan: int = NO_SCAN) -> bytes | None:
        """Send one command; returns the frame, or None when a moving command waits for a session."""
        self._answers()
        stop = bool(flags & (FLAG_STOP | FLAG_ESTOP))
        if self.session is None:
            if time.monotonic() - self._last_hello >= self.HELLO_EVERY_S:
                self._hello()
            if not stop:
                self.unsent += 1
                return None
        self.seq += 1
        frame = encode(self.key, COMMAND, self.session or bytes(8), self.seq, v, omega, flags, scan)
        if self._write(frame):
            self.sent += 1
        return frame

    def stop(self, estop: bool = False, scan: int = NO_SCAN) -> bytes:
        return self.send(0.0, 0.0, FLAG_STOP | (FLAG_ESTOP if estop else 0), scan)

    def close(self) -> None:
        for thing in (self._sock, self._serial):
            if thing is not None:
                try:
                    thing.close()
                except Exception:
                    pass


@dataclass(frozen=True)
class EstopResult:
    acknowledged: bool
    tries: int
    waited_s: float
    reason: str  # one line: what happened

    def __bool__(self) -> bool:
        return self.acknowledged


def send_estop(url: str, key: bytes, allow_remote: bool = False, timeout: float = 2.0,
               every: float = 0.2) -> EstopResult:
    """A signed ESTOP frame with a fresh nonce, straight to the robot (no session needed), repeated every
    ``every`` seconds until the robot's signed ESTOP_ACK echoing the nonce comes back or ``timeout`` passes.

    Acknowledged means the robot side verified it and latched stop (until it restarts). Not acknowledged
    (the result is falsy) says why in ``reason``: the robot answered that it uses another key, or no answer.
    """
    sender = CommandSender(url, key, allow_remote)
    nonce = os.urandom(8)
    start = time.monotonic()
    tries = 0
    last = -math.inf
    other_key = None
    try:
        while True:
            now = time.monotonic()
            if now - start >= timeout:
                break
            if now - last >= every:
                sender._write(encode(key, ESTOP, nonce, flags=FLAG_STOP | FLAG_ESTOP))
                tries += 1
                last = now
            for data in sender._read():
                frame, why = decode(key, data)
                if frame is None:
                    head = peek(data)
                    if head is not None and head.kind == ESTOP_ACK and head.session == nonce \
                            and why == "bad signature":
                        other_key = head.key_id  # the robot could not verify ours: it did NOT stop
                    continue
                if frame.kind == ESTOP_ACK and frame.session == nonce:
                    if frame.flags & FLAG_REFUSED:
                        other_key = frame.key_id
                        continue
                    return EstopResult(True, tries, time.monotonic() - start,
                                       f"acknowledged by the robot at {url} after {tries} "
                                       f"{'try' if tries == 1 else 'tries'}")
            if other_key is not None:
                return EstopResult(False, tries, time.monotonic() - start,
                                   f"the robot at {url} did not acknowledge it: it uses another key (its key id "
                                   f"{other_key.hex()}, ours {key_id(key).hex()})")
            if sender._sock is not None:
                select.select([sender._sock], [], [], max(0.0, min(every - (time.monotonic() - last), 0.05)))
            else:
                time.sleep(0.01)
    finally:
        sender.close()
    return EstopResult(False, tries, time.monotonic() - start,
                       f"the robot at {url} did not acknowledge it: no answer in {timeout:g} s ({tries} tries)")


class CommandReceiver:
    """The robot side on UDP: verifies each datagram (see :class:`CommandVerifier`) and answers the handshake."""

    def __init__(self, url: str, key: bytes, allow_remote: bool = False, max_speed: float = DEFAULT_MAX_SPEED,
                 max_yaw_rate: float = DEFAULT_MAX_YAW_RATE) -> None:
        host, port = parse_address(url, allow_remote)
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()[:2]
        self.verifier = CommandVerifier(key, max_speed, max_yaw_rate)
        self.last: Command | None = None
        self.last_time = -math.inf
        self.estopped = False  # an ESTOP (or E-STOP flag) latches until the receiver restarts
        self.arrivals: list = []  # (time.monotonic() at arrival, command) of every accepted frame, oldest first
        self.keep_arrivals = False
        self.flood_until = -math.inf  # monotonic: a flood was seen; the robot side stands still until then
        self.floods = 0  # polls that were floods

    def poll(self, limit: int = MAX_DATAGRAMS_PER_POLL) -> Command | None:
        """Read at most ``limit`` waiting datagrams (a flood cannot keep it here); return the newest accepted
        command (or None if none). ``last_time`` is the monotonic time of the last accepted one."""
        got = None
        refused0 = self.verifier.refused_total
        for _ in range(limit):
            try:
                data, peer = self.sock.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            cmd, reply = self.verifier.handle(data)
            if reply is not None:
                try:
                    self.sock.sendto(reply, peer)
                except OSError:
                    pass
            if cmd is not None:
                got = cmd
                if cmd.estop:
                    self.estopped = True
                if self.keep_arrivals:
                    self.arrivals.append((time.monotonic(), cmd))
        if self.verifier.refused_total - refused0 >= FLOOD_REFUSED:
            self.floods += 1
            self.flood_until = time.monotonic() + FLOOD_HOLD_S
        if got is not None:
            self.last = got
            self.last_time = time.monotonic()
        return got

    @property
    def flooded(self) -> bool:
        """A flood of refused frames within the last ``FLOOD_HOLD_S``: stand still."""
        return time.monotonic() < self.flood_until

    def since_last(self) -> float:
        """Seconds (monotonic) since the last accepted command; inf before the first."""
        return time.monotonic() - self.last_time

    def close(self) -> None:
        self.sock.close()
