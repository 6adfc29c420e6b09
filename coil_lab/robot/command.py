"""The (v, ω) command: an authenticated 64-byte frame, over UDP or a serial line.

Frame layout (network byte order, 64 bytes)::

    offset  size  field
    0       4     magic  b"COIL"
    4       1     version  1
    5       1     flags  bit 0 = STOP (v and ω are 0), bit 1 = E-STOP (latched by the operator)
    6       2     reserved, 0
    8       8     sequence number, uint64, strictly increasing (µs since the Unix epoch at the
                  sender's start, then +1 a frame: a restarted sender still counts upwards)
    16      8     sender time, float64 seconds (time.time(); for latency logs only, never trusted)
    24      4     v, float32, m/s (forward)
    28      4     ω, float32, rad/s (positive = turning left)
    32      32    HMAC-SHA256(key, bytes 0..31)

A receiver accepts a frame only if it is exactly 64 bytes, has the magic and
version, its HMAC matches under the shared key (compared in constant time),
its sequence number is larger than every one accepted before, and v and ω are
finite and within the receiver's limits. Anything else is refused and counted
with the reason; a refused frame never moves the robot.

On a serial line the same frames are sent back to back; the receiver finds
them by the magic and resynchronises after garbage.

The shared key is 32 random bytes, hex-encoded in a key file
(default ``~/.config/coil_lab/robot.key``, created with mode 0600 on first use).
"""

from __future__ import annotations

import hashlib
import hmac
import math
import os
import socket
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path

MAGIC = b"COIL"
VERSION = 1
FRAME_LEN = 64
HEADER = struct.Struct("!4sBBHQdff")  # 32 bytes
FLAG_STOP = 1
FLAG_ESTOP = 2

DEFAULT_KEY_FILE = Path("~/.config/coil_lab/robot.key")
DEFAULT_CMD_PORT = 5601
DEFAULT_LIDAR_PORT = 5600


class CommandError(ValueError):
    """A command address or key that cannot be used (one clear line)."""


# ---------------------------------------------------------------------- keys
def load_key(path: str | os.PathLike | None = None, create: bool = True) -> bytes:
    """The shared key from a key file (hex); created (32 random bytes, mode 0600) when missing and ``create``."""
    p = Path(os.path.expanduser(str(path or DEFAULT_KEY_FILE)))
    if not p.exists():
        if not create:
            raise CommandError(f"key file {p} does not exist")
        p.parent.mkdir(parents=True, exist_ok=True)
        try:
            fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "w") as f:
                f.write(os.urandom(32).hex() + "\n")
        except FileExistsError:  # another process made it first
            pass
    try:
        text = p.read_text().strip()
        key = bytes.fromhex(text)
    except (OSError, ValueError) as exc:
        raise CommandError(f"key file {p}: not a hex key ({exc})") from None
    if len(key) < 16:
        raise CommandError(f"key file {p}: key is {len(key)} bytes; at least 16 are needed")
    return key


# ---------------------------------------------------------------------- frames
@dataclass(frozen=True)
class Command:
    v: float
    omega: float
    seq: int
    sent_at: float
    flags: int = 0

    @property
    def stop(self) -> bool:
        return bool(self.flags & (FLAG_STOP | FLAG_ESTOP))


def encode_frame(key: bytes, seq: int, v: float, omega: float, flags: int = 0, sent_at: float | None = None) -> bytes:
    head = HEADER.pack(MAGIC, VERSION, flags, 0, seq, time.time() if sent_at is None else sent_at, v, omega)
    return head + hmac.new(key, head, hashlib.sha256).digest()


def decode_frame(key: bytes, data: bytes) -> tuple[Command | None, str | None]:
    """(command, None) for a valid frame, else (None, reason). Does not check the sequence number."""
    if len(data) != FRAME_LEN:
        return None, f"length {len(data)} != {FRAME_LEN}"
    if data[:4] != MAGIC:
        return None, "bad magic"
    if data[4] != VERSION:
        return None, f"version {data[4]} != {VERSION}"
    if not hmac.compare_digest(hmac.new(key, data[:32], hashlib.sha256).digest(), data[32:]):
        return None, "bad signature"
    _, _, flags, _, seq, sent_at, v, omega = HEADER.unpack(data[:32])
    if not (math.isfinite(v) and math.isfinite(omega)):
        return None, "non-finite v or omega"
    return Command(float(v), float(omega), int(seq), float(sent_at), int(flags)), None


@dataclass
class CommandVerifier:
    """Accepts authenticated, fresh, in-limit frames; counts every refusal by reason."""

    key: bytes
    max_speed: float = 1.0  # m/s
    max_yaw_rate: float = 10.0  # rad/s
    last_seq: int = -1
    accepted: int = 0
    refused: dict = field(default_factory=dict)

    def check(self, data: bytes) -> Command | None:
        cmd, why = decode_frame(self.key, data)
        if cmd is not None:
            if cmd.seq <= self.last_seq:
                cmd, why = None, "replayed or out-of-order sequence number"
            elif abs(cmd.v) > self.max_speed or abs(cmd.omega) > self.max_yaw_rate:
                self.last_seq = cmd.seq
                cmd, why = None, "v or omega beyond the receiver's limits"
        if cmd is None:
            self.refused[why] = self.refused.get(why, 0) + 1
            return None
        self.last_seq = cmd.seq
        self.accepted += 1
        return cmd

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
    import ipaddress

    addr = infos[0][4][0]
    if not allow_remote and not ipaddress.ip_address(addr).is_loopback:
        raise CommandError(f"{url!r} is not a loopback address; pass --allow-remote to send to or listen on it")
    return addr, port_n


# ---------------------------------------------------------------------- senders
class CommandSender:
    """Signs and sends (v, ω) frames. ``url``: ``udp://HOST:PORT`` or ``serial:URL`` (any pyserial URL)."""

    def __init__(self, url: str, key: bytes, allow_remote: bool = False) -> None:
        self.url = url
        self.key = key
        self.seq = time.time_ns() // 1000
        self.sent = 0
        self._serial = None
        self._sock = None
        if url.startswith("serial:"):
            import serial

            try:
                self._serial = serial.serial_for_url(url[len("serial:"):], baudrate=115200, timeout=0.05)
            except (serial.SerialException, ValueError, OSError) as exc:
                raise CommandError(f"cannot open command line {url!r}: {exc}") from None
        else:
            if not url.startswith("udp://"):
                raise CommandError(f"command address {url!r}: expected udp://HOST:PORT or serial:PORT")
            self.addr = parse_address(url, allow_remote)
            family = socket.AF_INET6 if ":" in self.addr[0] else socket.AF_INET
            self._sock = socket.socket(family, socket.SOCK_DGRAM)

    def send(self, v: float, omega: float, flags: int = 0) -> bytes:
        self.seq = max(self.seq + 1, time.time_ns() // 1000)
        frame = encode_frame(self.key, self.seq, v, omega, flags)
        try:
            if self._serial is not None:
                self._serial.write(frame)
            else:
                self._sock.sendto(frame, self.addr)
        except OSError:
            pass  # nobody listening (ICMP refused) must not stop the loop; the robot's watchdog stops it
        self.sent += 1
        return frame

    def stop(self, estop: bool = False) -> bytes:
        return self.send(0.0, 0.0, FLAG_STOP | (FLAG_ESTOP if estop else 0))

    def close(self) -> None:
        for thing in (self._sock, self._serial):
            if thing is not None:
                try:
                    thing.close()
                except Exception:
                    pass


class CommandReceiver:
    """The robot side: a UDP socket, verifying each datagram (see :class:`CommandVerifier`)."""

    def __init__(self, url: str, key: bytes, allow_remote: bool = False, max_speed: float = 1.0,
                 max_yaw_rate: float = 10.0) -> None:
        host, port = parse_address(url, allow_remote)
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()[:2]
        self.verifier = CommandVerifier(key, max_speed, max_yaw_rate)
        self.last: Command | None = None
        self.last_time = -math.inf

    def poll(self) -> Command | None:
        """Read every waiting datagram; return the newest accepted command (or None if none arrived)."""
        got = None
        while True:
            try:
                data = self.sock.recv(2048)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            cmd = self.verifier.check(data)
            if cmd is not None:
                got = cmd
        if got is not None:
            self.last = got
            self.last_time = time.monotonic()
        return got

    def close(self) -> None:
        self.sock.close()
