"""RPLidar A1 driver on pyserial's ``serial_for_url``: ``/dev/ttyUSB0`` and ``socket://host:port`` alike.

Why our own decoder rather than a package: most Python RPLidar packages
(``rplidar`` 0.9.x and its forks, ``pyrplidar``) date from 2017–2019 and open
the port *by name* with ``serial.Serial``, so a ``socket://`` URL (the virtual
robot, a lidar behind a network bridge) cannot be used; the maintained
``adafruit-circuitpython-rplidar`` (1.2.21) assigns a port object passed to
its constructor to a local variable, never to the instance, so only a name
works there too, and it pulls in Adafruit-Blinka, pyftdi and pyusb. The
protocol is small (see :mod:`coil_lab.robot.protocol`, tested against the
protocol document's byte layouts), and owning the decoder lets us drop and
count corrupt packets and resynchronise instead of raising mid-lap.

Every failure a user can cause (no such port, a lidar that does not answer,
a wrong descriptor) raises :class:`LidarError` with one clear line.

**Reading at full rate.** :meth:`RPLidar.poll` waits (at most ``timeout``)
for the first byte, then takes everything the transport holds in one call:
for ``socket://`` the socket itself (``FIONREAD``), for a tty or pty the
file descriptor (``FIONREAD`` = ``TIOCINQ``), so a backlog of any size comes
in at once and only its newest rotation need be driven on. pyserial's
``in_waiting`` is not a byte count on every transport (for ``socket://`` it
is 0 or 1), so it is used only where there is no descriptor to ask
(``loop://``, ``rfc2217://``, Windows), and only as a hint. Writes have a
timeout (``write_timeout``): a lidar line that stops taking bytes raises
:class:`LidarError` instead of blocking the link.
"""

from __future__ import annotations

import errno
import os
import select
import struct
import time

try:  # POSIX; elsewhere (Windows) every port reads through pyserial
    import fcntl
    import termios
except ImportError:  # pragma: no cover
    fcntl = termios = None

from coil_lab.robot import protocol as P


class LidarError(RuntimeError):
    """The lidar cannot be opened or did not answer as the protocol says (one clear line)."""


class RPLidar:
    """An RPLidar A1 on any pyserial URL.

    ``url``: ``/dev/ttyUSB0``, ``COM3``, ``socket://127.0.0.1:5600``,
    ``rfc2217://...``, ``loop://`` — anything ``serial.serial_for_url`` opens.
    ``timeout``: seconds a single read may block (the link's loop polls
    :meth:`poll` with this, so the watchdog keeps running).
    """

    BAUDRATE = 115200
    WRITE_TIMEOUT = 0.5  # s: a request that cannot be written in this time means the line is gone

    def __init__(self, url: str, baudrate: int = BAUDRATE, timeout: float = 0.05, port=None) -> None:
        self.url = url
        self.timeout = timeout
        if port is None:
            import serial  # noqa: PLC0415 - optional: pyserial

            try:
                port = serial.serial_for_url(url, baudrate=baudrate, timeout=timeout,
                                             write_timeout=self.WRITE_TIMEOUT, do_not_open=False)
            except (serial.SerialException, ValueError, OSError) as exc:
                raise LidarError(f"cannot open lidar {url!r}: {exc}") from None
        self.port = port
        self.decoder = P.ScanDecoder()
        self.scanning = False
        self.sample_period_s = 1.0 / 2000  # the A1's standard scan; :meth:`get_samplerate` refines it
        self.reads = 0  # poll() calls that returned bytes
        self.bytes_read = 0
        self.last_read_time = -float("inf")  # time.monotonic() of the last read that returned bytes
        self.last_scan_end = -float("inf")  # estimated time.monotonic() at which the newest scan's bytes ended
        sock = getattr(port, "_socket", None)  # pyserial's socket:// keeps the socket here
        fd = getattr(port, "fd", None)  # pyserial's POSIX serial (a tty, a pty)
        posix = fcntl is not None
        self._sock = sock if posix and sock is not None and hasattr(sock, "recv") else None
        self._fd = fd if posix and self._sock is None and isinstance(fd, int) and fd >= 0 else None

    # ------------------------------------------------------------------ low level
    def _write(self, data: bytes) -> None:
        try:
            self.port.write(data)
            self.port.flush()
        except Exception as exc:  # pyserial raises several types; all mean the link is gone
            raise LidarError(f"lidar {self.url}: write failed ({exc})") from None

    def _read_exact(self, n: int, what: str, timeout: float = 1.0) -> bytes:
        out = bytearray()
        deadline = time.monotonic() + timeout
        while len(out) < n:
            try:
                chunk = self.port.read(n - len(out))
            except Exception as exc:
                raise LidarError(f"lidar {self.url}: read failed ({exc})") from None
            if chunk:
                out += chunk
            elif time.monotonic() > deadline:
                raise LidarError(f"lidar {self.url} did not answer {what}: got {len(out)} of {n} bytes "
                                 f"in {timeout:.1f} s (is it powered and on this port?)")
        return bytes(out)

    def _command(self, cmd: int, dtype: int, length: int, what: str, timeout: float = 1.0) -> bytes:
        if self.scanning:
            self.stop()
        self._drain()
        self._write(P.request(cmd))
        try:
            desc = P.decode_descriptor(self._read_exact(P.DESCRIPTOR_LEN, what, timeout))
        except P.ProtocolError as exc:
            raise LidarError(f"lidar {self.url}, {what}: {exc}") from None
        if desc.dtype != dtype or desc.length != length:
            raise LidarError(f"lidar {self.url}, {what}: unexpected response type {desc.dtype:#04x} "
                             f"length {desc.length} (expected {dtype:#04x}, {length})")
        return self._read_exact(length, what, timeout)

    def _drain(self) -> None:
        try:
            self.port.reset_input_buffer()
        except Exception:
            pass

    # ------------------------------------------------------------------ commands
    def get_info(self) -> P.DeviceInfo:
        return P.decode_info(self._command(P.CMD_GET_INFO, P.TYPE_INFO, P.INFO_LEN, "GET_INFO"))

    def get_health(self) -> P.Health:
        return P.decode_health(self._command(P.CMD_GET_HEALTH, P.TYPE_HEALTH, P.HEALTH_LEN, "GET_HEALTH"))

    def get_samplerate(self) -> tuple[int, int]:
        """(standard, express) µs per sample; the standard one becomes ``sample_period_s``."""
        t_std, t_exp = P.decode_samplerate(self._command(P.CMD_GET_SAMPLERATE, P.TYPE_SAMPLERATE,
                                                         P.SAMPLERATE_LEN, "GET_SAMPLERATE"))
        if t_std > 0:
            self.sample_period_s = t_std * 1e-6
        return t_std, t_exp

    def stop(self) -> None:
        """STOP: the lidar ends any scan (no response; the protocol asks for ≥ 1 ms before the next request)."""
        self._write(P.request(P.CMD_STOP))
        self.scanning = False
        time.sleep(0.002)
        self._drain()
        self.decoder.reset()

    def reset(self) -> None:
        """RESET: the lidar reboots (no response; it prints a banner, which is drained after 2 ms)."""
        self._write(P.request(P.CMD_RESET))
        self.scanning = False
        time.sleep(0.002)
        self._drain()
        self.decoder.reset()

    def motor(self, on: bool) -> None:
        """Motor on/off. A1: DTR low = on (the adapter's MOTOCTL line); also sends SET_MOTOR_PWM for A2/A3
        and the emulator (the A1 ignores it)."""
        try:
            self.port.dtr = not on
        except Exception:
            pass  # socket:// has no DTR line
        self._write(P.request(P.CMD_SET_MOTOR_PWM, (660 if on else 0).to_bytes(2, "little")))

    def start_scan(self, timeout: float = 1.0) -> None:
        """SCAN: the lidar answers the scan descriptor, then streams 5-byte samples until STOP."""
        if self.scanning:
            self.stop()
        self._drain()
        self._write(P.request(P.CMD_SCAN))
        raw = self._read_exact(P.DESCRIPTOR_LEN, "SCAN", timeout)
        try:
            desc = P.decode_descriptor(raw)
        except P.ProtocolError as exc:
            raise LidarError(f"lidar {self.url}, SCAN: {exc}") from None
        if (desc.dtype, desc.length, desc.mode) != (P.TYPE_SCAN, P.SAMPLE_LEN, P.MODE_MULTI):
            raise LidarError(f"lidar {self.url}, SCAN: unexpected descriptor {raw.hex(' ')} "
                             f"(expected {P.SCAN_DESCRIPTOR.hex(' ')})")
        self.decoder.reset()
        self.scanning = True

    def read_available(self, timeout: float | None = None) -> bytes:
        """Wait at most ``timeout`` for data, then return every byte the transport holds, in one call.

        A closed connection raises :class:`LidarError`.
        """
        timeout = self.timeout if timeout is None else timeout
        handle = self._sock if self._sock is not None else self._fd
        if handle is None:  # no descriptor to ask: pyserial's own read, in_waiting only as a size hint
            try:
                data = self.port.read(max(1, self.port.in_waiting))
                more = self.port.in_waiting if data else 0
                if more:
                    data += self.port.read(more)
                return data
            except Exception as exc:
                raise LidarError(f"lidar {self.url}: connection lost ({exc})") from None
        try:
            ready, _, _ = select.select([handle], [], [], timeout)
            if not ready:
                return b""
            fileno = handle.fileno() if self._sock is not None else handle
            n = struct.unpack("i", fcntl.ioctl(fileno, termios.FIONREAD, b"\0\0\0\0"))[0]
            size = max(n, 1)
            data = self._sock.recv(size) if self._sock is not None else os.read(handle, size)
        except (BlockingIOError, InterruptedError):
            return b""
        except OSError as exc:
            if exc.errno in (errno.EAGAIN, errno.EINTR):
                return b""
            raise LidarError(f"lidar {self.url}: connection lost ({exc})") from None
        except ValueError as exc:  # a closed socket or descriptor
            raise LidarError(f"lidar {self.url}: connection lost ({exc})") from None
        if not data:  # readable and empty: the other end closed
            raise LidarError(f"lidar {self.url}: connection lost (closed by the other end)")
        return data

    def poll(self) -> list[list[tuple[int, float, float]]]:
        """Read what has arrived (blocking at most ``timeout``); return the scans it completed (maybe none).

        Everything waiting is read at once, so a backlog (a paused link, a busy machine) comes in one
        piece and the caller can drive on its newest scan only. ``last_scan_end`` is then when that
        scan's last bytes arrived: the read's time less the samples that came after it, at the lidar's
        sample period. Corrupt bytes never raise: the decoder drops, counts and resynchronises.
        A closed connection raises :class:`LidarError`.
        """
        data = self.read_available()
        if not data:
            return []
        now = time.monotonic()
        self.reads += 1
        self.bytes_read += len(data)
        self.last_read_time = now
        scans = self.decoder.feed(data)
        if scans:
            trailing = self.decoder.trailing_samples or 0
            self.last_scan_end = now - max(0, trailing - 1) * self.sample_period_s
        return scans

    def close(self) -> None:
        """STOP and motor off (best effort: a lost line cannot take them), then close the port."""
        try:
            if self.scanning:
                self.stop()
        except LidarError:
            pass
        try:
            self.motor(False)
        except LidarError:
            pass
        try:
            self.port.close()
        except Exception:
            pass
