"""The RPLidar A1 serial protocol: byte layouts, encoders and a resynchronising stream decoder.

Written from Slamtec's published protocol document (RPLIDAR Interface
Protocol and Application Notes). Every multi-byte field is little-endian.

Requests (host → lidar)::

    0xA5  CMD                               no payload (STOP, RESET, SCAN, FORCE_SCAN, GET_INFO, ...)
    0xA5  CMD  SIZE  PAYLOAD...  CHECKSUM   with a payload; CHECKSUM = XOR of every byte before it

Response descriptor (lidar → host), 7 bytes, before any response data::

    0xA5  0x5A  LEN(30 bits) | MODE(2 bits) << 30  (4 bytes, little-endian)  TYPE

``MODE`` 0 = one response of ``LEN`` bytes, 1 = a stream of ``LEN``-byte
packets until stopped (the scan).

Standard scan sample (``SCAN`` 0x20, descriptor ``A5 5A 05 00 00 40 81``), 5 bytes::

    byte 0   bit 0 S (1 = first sample of a new 360° scan), bit 1 S̄ (= not S), bits 2-7 quality
    byte 1   bit 0 C (check bit, always 1), bits 1-7 angle_q6 bits 0-6
    byte 2   angle_q6 bits 7-14          angle = angle_q6 / 64 degrees, clockwise seen from above
    byte 3-4 distance_q2 (uint16)        distance = distance_q2 / 4 mm; 0 = no return

GET_INFO (0x50) answers 20 bytes (type 0x04): model, firmware minor, firmware
major, hardware, 16-byte serial number. GET_HEALTH (0x52) answers 3 bytes
(type 0x06): status (0 good, 1 warning, 2 error), error code (uint16).
GET_SAMPLERATE (0x59) answers 4 bytes (type 0x15): the time per sample in µs
for standard and express scans (uint16 each). STOP (0x25) and RESET (0x40)
have no response. On an A1 the motor is switched with the serial line's DTR
(DTR low = motor on, via the adapter board's MOTOCTL line); SET_MOTOR_PWM
(0xF0, 2-byte payload) is the A2/A3 way, accepted by the emulator too.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

import numpy as np

SYNC = 0xA5
SYNC2 = 0x5A

CMD_STOP = 0x25
CMD_RESET = 0x40
CMD_SCAN = 0x20
CMD_FORCE_SCAN = 0x21
CMD_EXPRESS_SCAN = 0x82
CMD_GET_INFO = 0x50
CMD_GET_HEALTH = 0x52
CMD_GET_SAMPLERATE = 0x59
CMD_SET_MOTOR_PWM = 0xF0

TYPE_SCAN = 0x81
TYPE_INFO = 0x04
TYPE_HEALTH = 0x06
TYPE_SAMPLERATE = 0x15

MODE_SINGLE = 0
MODE_MULTI = 1

DESCRIPTOR_LEN = 7
SAMPLE_LEN = 5
INFO_LEN = 20
HEALTH_LEN = 3
SAMPLERATE_LEN = 4
MAX_SCAN_SAMPLES = 20000  # samples in one scan (an A1 gives 360-1,500): beyond it, a stream with no start flag

HEALTH_STATUS = {0: "good", 1: "warning", 2: "error"}

# Commands with no response descriptor; every other command answers one.
NO_RESPONSE = {CMD_STOP, CMD_RESET, CMD_SET_MOTOR_PWM}
COMMANDS_WITH_PAYLOAD = {CMD_EXPRESS_SCAN, CMD_SET_MOTOR_PWM}


class ProtocolError(ValueError):
    """Bytes that are not what the protocol document says they must be."""


# ---------------------------------------------------------------------- requests
def request(cmd: int, payload: bytes = b"") -> bytes:
    """A request packet: ``A5 CMD`` or, with a payload, ``A5 CMD SIZE PAYLOAD CHECKSUM``."""
    if not payload:
        return bytes([SYNC, cmd])
    if len(payload) > 255:
        raise ProtocolError(f"request payload of {len(payload)} bytes; at most 255")
    body = bytes([SYNC, cmd, len(payload)]) + bytes(payload)
    check = 0
    for b in body:
        check ^= b
    return body + bytes([check])


def checksum_ok(packet: bytes) -> bool:
    """Whether a request packet with a payload has the right XOR checksum."""
    check = 0
    for b in packet[:-1]:
        check ^= b
    return len(packet) >= 4 and check == packet[-1]


# ---------------------------------------------------------------------- descriptors
@dataclass(frozen=True)
class Descriptor:
    length: int
    mode: int
    dtype: int


def encode_descriptor(length: int, mode: int, dtype: int) -> bytes:
    return bytes([SYNC, SYNC2]) + struct.pack("<I", (length & 0x3FFFFFFF) | (mode << 30)) + bytes([dtype])


def decode_descriptor(data: bytes) -> Descriptor:
    """Parse a 7-byte response descriptor; a wrong length or sync bytes raise :class:`ProtocolError`."""
    if len(data) != DESCRIPTOR_LEN:
        raise ProtocolError(f"response descriptor truncated: {len(data)} of {DESCRIPTOR_LEN} bytes ({data.hex(' ')})")
    if data[0] != SYNC or data[1] != SYNC2:
        raise ProtocolError(f"response descriptor does not start with A5 5A: {data.hex(' ')}")
    word = struct.unpack("<I", data[2:6])[0]
    return Descriptor(word & 0x3FFFFFFF, word >> 30, data[6])


SCAN_DESCRIPTOR = encode_descriptor(SAMPLE_LEN, MODE_MULTI, TYPE_SCAN)
INFO_DESCRIPTOR = encode_descriptor(INFO_LEN, MODE_SINGLE, TYPE_INFO)
HEALTH_DESCRIPTOR = encode_descriptor(HEALTH_LEN, MODE_SINGLE, TYPE_HEALTH)
SAMPLERATE_DESCRIPTOR = encode_descriptor(SAMPLERATE_LEN, MODE_SINGLE, TYPE_SAMPLERATE)


# ---------------------------------------------------------------------- responses
@dataclass(frozen=True)
class DeviceInfo:
    model: int
    firmware: tuple[int, int]  # (major, minor)
    hardware: int
    serial: str  # 32 hex digits

    def describe(self) -> str:
        return (f"RPLidar model {self.model:#04x}, firmware {self.firmware[0]}.{self.firmware[1]:02d}, "
                f"hardware {self.hardware}, serial {self.serial}")


@dataclass(frozen=True)
class Health:
    status: int
    error_code: int

    @property
    def name(self) -> str:
        return HEALTH_STATUS.get(self.status, f"unknown({self.status})")


def encode_info(info: DeviceInfo) -> bytes:
    serial = bytes.fromhex(info.serial)
    if len(serial) != 16:
        raise ProtocolError("serial number must be 16 bytes (32 hex digits)")
    return bytes([info.model, info.firmware[1], info.firmware[0], info.hardware]) + serial


def decode_info(data: bytes) -> DeviceInfo:
    if len(data) != INFO_LEN:
        raise ProtocolError(f"device info truncated: {len(data)} of {INFO_LEN} bytes")
    return DeviceInfo(data[0], (data[2], data[1]), data[3], data[4:20].hex().upper())


def encode_health(health: Health) -> bytes:
    return bytes([health.status]) + struct.pack("<H", health.error_code)


def decode_health(data: bytes) -> Health:
    if len(data) != HEALTH_LEN:
        raise ProtocolError(f"health response truncated: {len(data)} of {HEALTH_LEN} bytes")
    return Health(data[0], struct.unpack("<H", data[1:3])[0])


def decode_samplerate(data: bytes) -> tuple[int, int]:
    if len(data) != SAMPLERATE_LEN:
        raise ProtocolError(f"sample-rate response truncated: {len(data)} of {SAMPLERATE_LEN} bytes")
    return struct.unpack("<HH", data)


# ---------------------------------------------------------------------- scan samples
def encode_sample(start: bool, quality: int, angle_deg: float, distance_mm: float) -> bytes:
    """One 5-byte standard scan sample. Angle in [0, 360) degrees (clockwise), distance in mm (0 = none)."""
    q = max(0, min(63, int(quality)))
    angle_q6 = int(round((angle_deg % 360.0) * 64.0)) & 0x7FFF
    dist_q2 = max(0, min(0xFFFF, int(round(distance_mm * 4.0))))
    b0 = (q << 2) | (0b01 if start else 0b10)
    return struct.pack("<BHH", b0, (angle_q6 << 1) | 1, dist_q2)


def sample_error(data: bytes) -> str | None:
    """Why 5 bytes are not a valid scan sample, or None when they are."""
    s = data[0] & 1
    s_inv = (data[0] >> 1) & 1
    if s == s_inv:
        return "start flag and inverted start flag agree"
    if not data[1] & 1:
        return "check bit is 0"
    return None


@dataclass(frozen=True)
class Sample:
    start: bool
    quality: int
    angle_deg: float  # clockwise from the lidar's front, [0, 360)
    distance_mm: float  # 0 = no return


def decode_sample(data: bytes) -> Sample:
    """Parse one 5-byte sample; a wrong flag pair or check bit raise :class:`ProtocolError`."""
    if len(data) != SAMPLE_LEN:
        raise ProtocolError(f"scan sample truncated: {len(data)} of {SAMPLE_LEN} bytes")
    why = sample_error(data)
    if why:
        raise ProtocolError(f"bad scan sample {data.hex(' ')}: {why}")
    b0, a, d = struct.unpack("<BHH", data)
    return Sample(bool(b0 & 1), b0 >> 2, (a >> 1) / 64.0, d / 4.0)


@dataclass
class DecoderStats:
    samples: int = 0  # valid samples decoded
    scans: int = 0  # complete 360° scans handed out
    bad_samples: int = 0  # 5-byte packets dropped (flags or check bit wrong, or impossible angle)
    resyncs: int = 0  # times the decoder slid forward byte by byte to find sample alignment again
    skipped_bytes: int = 0  # bytes thrown away while resynchronising
    truncated_scans: int = 0  # scans dropped because they had too few samples (cut short)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class ScanDecoder:
    """Feed raw bytes of a standard scan stream; get complete 360° scans out.

    A scan is the samples from one start flag (S = 1) up to the next. A packet
    whose flags or check bit are wrong is dropped and counted; after
    ``resync_after`` bad packets in a row the decoder assumes it lost byte
    alignment and slides forward one byte at a time until it sees
    ``confirm`` valid samples in a row (bytes discarded are counted). A
    scan with fewer than ``min_samples`` samples (cut by a dropout or a
    resynchronisation) is dropped and counted rather than handed out. Nothing
    here raises on bad input.

    After each :meth:`feed`, ``last_index`` is the rotation number (start flags
    counted from 0 since :meth:`reset`, truncated rotations included) of the
    newest scan handed out, and ``trailing_samples`` how many valid samples
    arrived after that scan ended (its closing start flag included), or None
    when the feed completed no scan: with the lidar's sample period this says
    how old the scan already was when the bytes were read.
    """

    min_samples: int = 16
    resync_after: int = 2
    confirm: int = 3
    stats: DecoderStats = field(default_factory=DecoderStats)

    def __post_init__(self) -> None:
        self._buf = bytearray()
        self._scan: list[tuple[int, float, float]] | None = None
        self._bad_run = 0
        self._aligned = True
        self._last_angle = -1.0
        self._index = -1
        self.last_index = -1
        self.trailing_samples: int | None = None

    def reset(self) -> None:
        """Forget any partial data (after a stop, a reconnect or a new descriptor)."""
        self._buf.clear()
        self._scan = None
        self._bad_run = 0
        self._aligned = True
        self._index = -1
        self.last_index = -1
        self.trailing_samples = None

    def _run(self, arr: np.ndarray, off: int, k: int, out: list, since_end):
        """Take the ``k`` valid samples from byte ``off`` on (``arr``: the buffer's bytes), all at once: extend
        the scan being collected, hand out each scan a start flag completes. Returns the new ``since_end``."""
        a = arr[off:off + k * SAMPLE_LEN].reshape(k, SAMPLE_LEN)
        b0 = a[:, 0]
        aq = (a[:, 1].astype(np.int64) | (a[:, 2].astype(np.int64) << 8)) >> 1
        self._bad_run = 0
        stats = self.stats
        stats.samples += k
        samples = list(zip((b0 >> 2).tolist(), (aq / 64.0).tolist(),
                           ((a[:, 3].astype(np.int64) | (a[:, 4].astype(np.int64) << 8)) / 4.0).tolist(),
                           strict=True))
        starts = np.flatnonzero(b0 & 1).tolist()
        bounds = starts + [k]
        first = bounds[0]
        if self._scan is not None and first:
            if len(self._scan) + first > MAX_SCAN_SAMPLES:  # a stream with no start flag: do not grow forever
                self._scan = None
                stats.truncated_scans += 1
            else:
                self._scan.extend(samples[:first])
        end_at = None
        for i, s0 in enumerate(starts):
            if self._scan is not None:
                if len(self._scan) >= self.min_samples:
                    out.append(self._scan)
                    stats.scans += 1
                    self.last_index = self._index
                    end_at = s0
                else:
                    stats.truncated_scans += 1
            self._index += 1
            seg = samples[s0:bounds[i + 1]]
            if len(seg) > MAX_SCAN_SAMPLES:
                self._scan = None
                stats.truncated_scans += 1
            else:
                self._scan = seg
        if end_at is not None:
            return k - end_at
        return since_end + k if since_end is not None else None

    def feed(self, data: bytes) -> list[list[tuple[int, float, float]]]:
        """Add bytes; return the scans they completed, each a list of (quality, angle_deg, distance_mm).

        Linear in the bytes held: whether a sample could start at each byte offset is computed once per
        feed (numpy), and every later question (where the current run of valid samples ends, where the
        next ``confirm`` valid samples in a row begin after a loss of alignment) is a binary search in
        those offsets, from where the decoder stopped. A feed of 1 MB of random bytes takes tens of ms.
        """
        self._buf += data
        raw = bytes(self._buf)
        n = len(raw)
        out: list = []
        stats = self.stats
        since_end = None  # valid samples since the last scan handed out in this feed ended
        off = 0
        if n >= SAMPLE_LEN:
            arr = np.frombuffer(raw, dtype=np.uint8)
            m = n - SAMPLE_LEN + 1  # offsets where a whole sample fits
            b0, b1, b2 = arr[:m], arr[1:m + 1], arr[2:m + 2]
            ok = ((b0 & 1) != ((b0 >> 1) & 1)) & ((b1 & 1) == 1) & \
                (((b1.astype(np.int32) | (b2.astype(np.int32) << 8)) >> 1) < 360 * 64)
            bad = np.flatnonzero(~ok)
            bad_at = [bad[bad % SAMPLE_LEN == r] for r in range(SAMPLE_LEN)]  # per alignment, ascending
            span = SAMPLE_LEN * self.confirm
            places = max(0, m - span + SAMPLE_LEN)  # offsets p with p + span <= n
            good = ok[:places].copy()
            for c in range(1, self.confirm):
                good &= ok[c * SAMPLE_LEN:c * SAMPLE_LEN + places]
            confirmed = np.flatnonzero(good)  # offsets starting `confirm` valid samples in a row
            while n - off >= SAMPLE_LEN:
                if not self._aligned:
                    if n - off < span:
                        break
                    j = int(np.searchsorted(confirmed, off))
                    if j == len(confirmed):  # no alignment in what is here: keep the last bytes for the next feed
                        stats.skipped_bytes += n - span + 1 - off
                        off = n - span + 1
                        break
                    p = int(confirmed[j])
                    stats.skipped_bytes += p - off
                    off = p
                    self._aligned = True
                    self._bad_run = 0
                row = bad_at[off % SAMPLE_LEN]
                j = int(np.searchsorted(row, off))
                k = (n - off) // SAMPLE_LEN
                if j < len(row):
                    k = min(k, (int(row[j]) - off) // SAMPLE_LEN)
                if k:
                    since_end = self._run(arr, off, k, out, since_end)
                    off += k * SAMPLE_LEN
                    continue
                stats.bad_samples += 1
                self._bad_run += 1
                off += SAMPLE_LEN
                if self._bad_run >= self.resync_after:
                    self._aligned = False  # the byte alignment is lost: look for it again
                    stats.resyncs += 1
        self._buf = bytearray(raw[off:])
        self.trailing_samples = since_end
        return out
