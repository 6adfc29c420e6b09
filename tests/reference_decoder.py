"""The RPLidar scan decoder of commit c1aba54, one sample at a time: the reference that
:class:`coil_lab.robot.protocol.ScanDecoder` must decode exactly as (scans, counts, rotation numbers)."""

from __future__ import annotations

from dataclasses import dataclass, field

from coil_lab.robot.protocol import SAMPLE_LEN, DecoderStats


@dataclass
class ReferenceDecoder:
    """The decoder as it was before it became linear (a sample at a time; quadratic on noise), kept as the
    reference the linear one must agree with. Feed raw bytes of a standard scan stream; get complete 360° scans out.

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

    def _valid(self, off: int) -> bool:
        buf = self._buf
        return ((buf[off] & 1) != ((buf[off] >> 1) & 1)) and bool(buf[off + 1] & 1) and \
            ((buf[off + 1] | (buf[off + 2] << 8)) >> 1) < 360 * 64

    def feed(self, data: bytes) -> list[list[tuple[int, float, float]]]:
        """Add bytes; return the scans they completed, each a list of (quality, angle_deg, distance_mm)."""
        self._buf += data
        buf = self._buf
        out = []
        off = 0
        n = len(buf)
        stats = self.stats
        since_end = None  # valid samples since the last scan handed out in this feed ended
        while n - off >= SAMPLE_LEN:
            if not self._aligned:
                if n - off < SAMPLE_LEN * self.confirm:
                    break
                if all(self._valid(off + k * SAMPLE_LEN) for k in range(self.confirm)):
                    self._aligned = True
                    self._bad_run = 0
                else:
                    off += 1
                    stats.skipped_bytes += 1
                    continue
            if not self._valid(off):
                stats.bad_samples += 1
                self._bad_run += 1
                off += SAMPLE_LEN
                if self._bad_run >= self.resync_after:
                    self._aligned = False
                    stats.resyncs += 1
                    # the scan being collected is no longer trustworthy in order
                continue
            self._bad_run = 0
            b0 = buf[off]
            angle = ((buf[off + 1] | (buf[off + 2] << 8)) >> 1) / 64.0
            dist = (buf[off + 3] | (buf[off + 4] << 8)) / 4.0
            off += SAMPLE_LEN
            stats.samples += 1
            if since_end is not None:
                since_end += 1
            if b0 & 1:
                if self._scan is not None:
                    if len(self._scan) >= self.min_samples:
                        out.append(self._scan)
                        stats.scans += 1
                        self.last_index = self._index
                        since_end = 1
                    else:
                        stats.truncated_scans += 1
                self._index += 1
                self._scan = []
            if self._scan is not None:
                self._scan.append((b0 >> 2, angle, dist))
                if len(self._scan) > 20000:  # a stream with no start flag at all: do not grow forever
                    self._scan = None
                    stats.truncated_scans += 1
        del buf[:off]
        self.trailing_samples = since_end
        return out
