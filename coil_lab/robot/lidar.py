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
"""

from __future__ import annotations

import time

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

    def __init__(self, url: str, baudrate: int = BAUDRATE, timeout: float = 0.05, port=None) -> None:
        self.url = url
        self.timeout = timeout
        if port is None:
            import serial

            try:
                port = serial.serial_for_url(url, baudrate=baudrate, timeout=timeout, do_not_open=False)
            except (serial.SerialException, ValueError, OSError) as exc:
                raise LidarError(f"cannot open lidar {url!r}: {exc}") from None
        self.port = port
        self.decoder = P.ScanDecoder()
        self.scanning = False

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
        return P.decode_samplerate(self._command(P.CMD_GET_SAMPLERATE, P.TYPE_SAMPLERATE, P.SAMPLERATE_LEN,
                                                 "GET_SAMPLERATE"))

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

    def poll(self) -> list[list[tuple[int, float, float]]]:
        """Read what has arrived (blocking at most ``timeout``); return the scans it completed (maybe none).

        Corrupt bytes never raise: the decoder drops, counts and resynchronises.
        A closed connection raises :class:`LidarError`.
        """
        try:
            waiting = self.port.in_waiting
            data = self.port.read(max(1, min(waiting, 65536)))
        except Exception as exc:
            raise LidarError(f"lidar {self.url}: connection lost ({exc})") from None
        if not data:
            return []
        return self.decoder.feed(data)

    def close(self) -> None:
        try:
            if self.scanning:
                self.stop()
            self.motor(False)
        except LidarError:
            pass
        try:
            self.port.close()
        except Exception:
            pass
