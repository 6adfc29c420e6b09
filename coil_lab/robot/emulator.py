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

The scans themselves come from whoever calls :meth:`LidarEmulator.publish`
(the virtual robot): one rotation as (angle_deg clockwise, distance_mm)
pairs. Each rotation is sent as samples 1..N−1 followed by sample 0 of the
next rotation (the start flag), so a client has the whole rotation as soon as
it has the bytes — as a real lidar's stream does once the next turn begins.
"""

from __future__ import annotations

import select
import socket
import threading

import numpy as np

from coil_lab.robot import protocol as P

INFO = P.DeviceInfo(model=0x18, firmware=(1, 29), hardware=7, serial="C0115E1AB0000000C011AB0000000001")
BANNER = b"RP LIDAR System.\r\nFirmware Ver 1.29 - rtm, HW Ver 7\r\nModel: 18\r\n"


def encode_rotation(angles_deg: np.ndarray, dist_mm: np.ndarray, quality: np.ndarray | int = 47,
                    first: bool = False) -> bytes:
    """The bytes of one rotation: samples 1..N−1, then sample 0 flagged as the next scan's start.

    With ``first`` the rotation's own start sample is put in front too (the stream's very first scan).
    """
    a = np.asarray(angles_deg, dtype=float) % 360.0
    d = np.asarray(dist_mm, dtype=float)
    q = np.broadcast_to(np.asarray(quality, dtype=np.int64), a.shape)
    n = len(a)
    out = np.empty((n, 5), dtype=np.uint8)
    q6 = np.clip(q, 0, 63)
    start = np.zeros(n, dtype=bool)
    start[0] = True
    out[:, 0] = (q6 << 2) | np.where(start, 0b01, 0b10)
    aq = (np.round(a * 64.0).astype(np.int64) % (360 * 64)) << 1 | 1
    out[:, 1] = aq & 0xFF
    out[:, 2] = aq >> 8
    dq = np.clip(np.round(d * 4.0), 0, 0xFFFF).astype(np.int64)
    dq = np.where(q6 == 0, 0, dq)
    out[:, 3] = dq & 0xFF
    out[:, 4] = dq >> 8
    body = out[1:].tobytes() + out[0].tobytes()
    return (out[0].tobytes() + body) if first else body


class LidarEmulator:
    """A TCP server speaking the RPLidar A1 protocol. ``port=0`` picks a free port (see ``address``)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 5600, samples_per_scan: int = 360,
                 scan_hz: float = 5.5) -> None:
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
        self.unknown_bytes = 0
        self.sent_scans = 0
        self._first = True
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
        """Send one rotation to a scanning client; False if nobody is scanning (or the lidar is silent)."""
        if not self.wants_scan():
            return False
        with self._lock:
            data = encode_rotation(angles_deg, dist_mm, quality, first=self._first)
            self._first = False
            return self._send(data)

    def publish_raw(self, data: bytes) -> bool:
        """Send arbitrary bytes on the stream (fuzzing, corruption tests)."""
        with self._lock:
            return self._send(data)

    def _send(self, data: bytes) -> bool:
        c = self.client
        if c is None:
            return False
        try:
            c.sendall(data)
            self.sent_scans += 1
            return True
        except OSError:
            self._drop_client()
            return False

    # ------------------------------------------------------------------ requests
    def _count(self, name: str) -> None:
        self.requests[name] = self.requests.get(name, 0) + 1

    def _reply(self, data: bytes) -> None:
        with self._lock:
            if self.client is not None:
                try:
                    self.client.sendall(data)
                except OSError:
                    self._drop_client()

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
            with self._lock:
                self._first = True
            self._reply(P.SCAN_DESCRIPTOR)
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
        if c is not None:
            try:
                c.close()
            except OSError:
                pass

    def _serve(self) -> None:
        while not self._stop.is_set():
            socks = [self.server] + ([self.client] if self.client is not None else [])
            try:
                ready, _, _ = select.select(socks, [], [], 0.05)
            except (OSError, ValueError):
                if self._stop.is_set():
                    return
                self._drop_client()
                continue
            for s in ready:
                if s is self.server:
                    try:
                        conn, _ = self.server.accept()
                    except OSError:
                        continue
                    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                    with self._lock:
                        self._drop_client()
                        self.client = conn
                        self._buf.clear()
                else:
                    try:
                        data = s.recv(4096)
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
