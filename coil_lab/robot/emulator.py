"""An RPLidar A1 on a TCP socket: answers the real protocol's requests and streams real 5-byte scan samples.

Any RPLidar client that can talk to a TCP socket reads it — ours
(``socket://127.0.0.1:5600``), the Slamtec SDK's TCP channel, or a serial-only
client through a pseudo-terminal (``socat pty,link=/tmp/ttyLIDAR,raw
tcp:127.0.0.1:5600`` then open ``/tmp/ttyLIDAR``).

It answers GET_INFO (model 0x18 = A1M8, firmware 1.29, hardware 7),
GET_HEALTH (good), GET_SAMPLERATE, SCAN / FORCE_SCAN (descriptor, then the
stream), STOP, RESET (its boot banner, as the real one prints) and
SET_MOTOR_PWM; other requests are counted and ignored, as the A1 ignores
what it does not know. One client at a time: a new connection replaces the old.

The samples come from whoever calls :meth:`LidarEmulator.stream` (the
virtual robot: a few samples at each physics step, each ray cast when it is
sent, as a spinning lidar measures and sends each sample in turn, so the 0°
sample is as fresh as the others) or :meth:`LidarEmulator.publish` (one whole
rotation, start sample first; the client completes it when the next
rotation's start sample arrives, as with a real lidar).

Sends never block: bytes go to the socket without waiting; what the kernel
does not take waits in a buffer the server thread flushes when the socket is
writable, and a client that stops reading long enough to fill it
(``max_pending`` bytes) is dropped, so a stalled client cannot freeze the
virtual robot. The lock guards the client and the buffer only.
"""

from __future__ import annotations

import select
import socket
import threading

import numpy as np

from coil_lab.robot import protocol as P

INFO = P.DeviceInfo(model=0x18, firmware=(1, 29), hardware=7, serial="C0115E1AB0000000C011AB0000000001")
BANNER = b"RP LIDAR System.\r\nFirmware Ver 1.29 - rtm, HW Ver 7\r\nModel: 18\r\n"


def encode_samples(angles_deg, dist_mm, quality=47, start=None) -> bytes:
    """5-byte standard scan samples; ``start`` (bool per sample) marks the first sample of a rotation."""
    a = np.asarray(angles_deg, dtype=float) % 360.0
    d = np.asarray(dist_mm, dtype=float)
    q = np.broadcast_to(np.asarray(quality, dtype=np.int64), a.shape)
    n = len(a)
    start = np.zeros(n, dtype=bool) if start is None else np.asarray(start, dtype=bool)
    out = np.empty((n, 5), dtype=np.uint8)
    q6 = np.clip(q, 0, 63)
    out[:, 0] = (q6 << 2) | np.where(start, 0b01, 0b10)
    aq = (np.round(a * 64.0).astype(np.int64) % (360 * 64)) << 1 | 1
    out[:, 1] = aq & 0xFF
    out[:, 2] = aq >> 8
    dq = np.clip(np.round(d * 4.0), 0, 0xFFFF).astype(np.int64)
    dq = np.where(q6 == 0, 0, dq)
    out[:, 3] = dq & 0xFF
    out[:, 4] = dq >> 8
    return out.tobytes()


def encode_rotation(angles_deg, dist_mm, quality=47) -> bytes:
    """The bytes of one rotation, in order: sample 0 (the start flag), then samples 1..N−1."""
    start = np.zeros(len(np.asarray(angles_deg)), dtype=bool)
    start[:1] = True
    return encode_samples(angles_deg, dist_mm, quality, start)


class LidarEmulator:
    """A TCP server speaking the RPLidar A1 protocol. ``port=0`` picks a free port (see ``address``)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 5600, samples_per_scan: int = 360,
                 scan_hz: float = 5.5, max_pending: int = 1 << 20) -> None:
        self.samples_per_scan = samples_per_scan
        self.scan_hz = scan_hz
        self.server = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM)
        self.server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.server.bind((host, port))
        except OSError as exc:
            raise OSError(f"lidar emulator cannot listen on {host}:{port}: {exc.strerror or exc}") from None
        self.server.listen(1)
        self.address = self.server.getsockname()[:2]
        self.client: socket.socket | None = None
        self.scanning = False
        self.motor_on = True
        self.silent = False  # True: stream nothing (a lidar gone quiet), for watchdog tests
        self.requests: dict[str, int] = {}
        self.connection_requests: list[str] = []  # the current connection's requests, in order
        self.connections = 0
        self.scan_generation = 0  # +1 at each SCAN: the client's rotation count starts again
        self.unknown_bytes = 0
        self.sent_scans = 0
        self.max_pending = max_pending
        self.slow_client_drops = 0  # clients dropped because they stopped reading
        self._out = bytearray()  # bytes the kernel has not taken yet
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._buf = bytearray()
        self._thread = threading.Thread(target=self._serve, name="lidar-emulator", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        host, port = self.address
        return f"socket://{host}:{port}"

    # ------------------------------------------------------------------ stream
    def wants_scan(self) -> bool:
        return self.client is not None and self.scanning and not self.silent

    def publish(self, angles_deg, dist_mm, quality=47) -> bool:
        """Send one whole rotation (start sample first) to a scanning client; False if nobody is scanning
        (or the lidar is silent)."""
        if not self.wants_scan():
            return False
        ok = self._send(encode_rotation(angles_deg, dist_mm, quality))
        self.sent_scans += ok
        return ok

    def stream(self, data: bytes) -> bool:
        """Send encoded samples (:func:`encode_samples`) to a scanning client; False if nobody is scanning."""
        if not self.wants_scan():
            return False
        return self._send(data)

    def publish_raw(self, data: bytes) -> bool:
        """Send arbitrary bytes on the stream (fuzzing, corruption tests)."""
        return self._send(data)

    def _send(self, data: bytes) -> bool:
        """Queue bytes for the client and hand the kernel what it takes now; never blocks."""
        with self._lock:
            c = self.client
            if c is None:
                return False
            if len(self._out) + len(data) > self.max_pending:
                self.slow_client_drops += 1
                self._drop_client()
                return False
            self._out += data
            return self._flush()

    def _flush(self) -> bool:
        """Under the lock: a non-blocking send of the queued bytes. False if the client is gone."""
        c = self.client
        while self._out and c is not None:
            try:
                n = c.send(self._out)
            except (BlockingIOError, InterruptedError):
                return True
            except OSError:
                self._drop_client()
                return False
            del self._out[:n]
        return c is not None

    # ------------------------------------------------------------------ requests
    def _count(self, name: str) -> None:
        self.requests[name] = self.requests.get(name, 0) + 1
        self.connection_requests.append(name)

    def _reply(self, data: bytes) -> None:
        self._send(data)

    def _handle(self) -> None:
        buf = self._buf
        while buf:
            if buf[0] != P.SYNC:
                self.unknown_bytes += 1
                del buf[0]
                continue
            if len(buf) < 2:
                return
            cmd = buf[1]
            if cmd & 0x80:  # a request with a payload: A5 CMD SIZE PAYLOAD CHECKSUM
                if len(buf) < 3 or len(buf) < 4 + buf[2]:
                    return
                packet = bytes(buf[:4 + buf[2]])
                del buf[:4 + buf[2]]
                if not P.checksum_ok(packet):
                    self._count("bad_checksum")
                    continue
                payload = packet[3:-1]
            else:
                del buf[:2]
                payload = b""
            self._do(cmd, payload)

    def _do(self, cmd: int, payload: bytes) -> None:
        if cmd == P.CMD_GET_INFO:
            self._count("GET_INFO")
            self._reply(P.INFO_DESCRIPTOR + P.encode_info(INFO))
        elif cmd == P.CMD_GET_HEALTH:
            self._count("GET_HEALTH")
            self._reply(P.HEALTH_DESCRIPTOR + P.encode_health(P.Health(0, 0)))
        elif cmd == P.CMD_GET_SAMPLERATE:
            self._count("GET_SAMPLERATE")
            t = int(min(65535, round(1e6 / (self.samples_per_scan * self.scan_hz))))
            self._reply(P.SAMPLERATE_DESCRIPTOR + t.to_bytes(2, "little") + max(1, t // 2).to_bytes(2, "little"))
        elif cmd in (P.CMD_SCAN, P.CMD_FORCE_SCAN):
            self._count("SCAN")
            with self._lock:  # bytes of an earlier scan not sent yet must not follow the new descriptor
                self._out.clear()
            self._reply(P.SCAN_DESCRIPTOR)
            self.scan_generation += 1
            self.scanning = True
        elif cmd == P.CMD_STOP:
            self._count("STOP")
            self.scanning = False
        elif cmd == P.CMD_RESET:
            self._count("RESET")
            self.scanning = False
            self._reply(BANNER)
        elif cmd == P.CMD_SET_MOTOR_PWM:
            self._count("SET_MOTOR_PWM")
            self.motor_on = int.from_bytes(payload[:2].ljust(2, b"\0"), "little") > 0
        else:
            self._count(f"unsupported_{cmd:#04x}")

    # ------------------------------------------------------------------ server thread
    def _drop_client(self) -> None:
        c, self.client = self.client, None
        self.scanning = False
        self._out.clear()
        if c is not None:
            try:
                c.close()
            except OSError:
                pass

    def _serve(self) -> None:
        while not self._stop.is_set():
            client = self.client
            socks = [self.server] + ([client] if client is not None else [])
            wsocks = [client] if client is not None and self._out else []
            try:
                ready, writable, _ = select.select(socks, wsocks, [], 0.05)
            except (OSError, ValueError):
                if self._stop.is_set():
                    return
                with self._lock:
                    self._drop_client()
                continue
            if writable:
                with self._lock:
                    if self.client is client:
                        self._flush()
            for s in ready:
                if s is self.server:
                    try:
                        conn, _ = self.server.accept()
                    except OSError:
                        continue
                    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                    conn.setblocking(False)
                    with self._lock:
                        self._drop_client()
                        self.client = conn
                        self._buf.clear()
                        self.connection_requests = []
                        self.connections += 1
                else:
                    try:
                        data = s.recv(4096)
                    except (BlockingIOError, InterruptedError):
                        continue
                    except OSError:
                        data = b""
                    if not data:
                        with self._lock:
                            if s is self.client:
                                self._drop_client()
                            else:  # an old connection, already replaced
                                s.close()
                        continue
                    if s is not self.client:
                        continue
                    self._buf += data
                    self._handle()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        with self._lock:
            self._drop_client()
        self.server.close()
