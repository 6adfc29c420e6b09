"""The robot link's loop: lidar scan → cones → the simulator's perception → driver → steering → (v, ω) → robot.

Per cycle (one complete 360° scan):

1. :class:`~coil_lab.robot.cones.ConeDetector` finds cone centres, left and
   right, in the car's frame (metres).
2. They are divided by the sim-to-real ``scale`` (metres per simulated unit)
   and handed to :meth:`coil_lab.perception.BoundaryPerception.perceive_points`
   with the car at the origin — the same code, sensor range and field of view
   the driver was trained with — giving the same 20 numbers and the same
   ``info["perception"]`` a guide reads.
3. The driver (anything :func:`coil_lab.agents.loading.load_policy` loads)
   returns a steering angle; :func:`coil_lab.sim.steering.command` turns it
   into (v, ω) with the world's own steering model, the car's wheelbase taken
   as the world's times ``scale``, v the robot's speed; both are clamped to
   the robot's limits and sent (:class:`~coil_lab.robot.command.CommandSender`).

Safety: with no valid scan for ``watchdog_s`` (0.3 s) the link sends stop
and keeps sending it (every 0.1 s) until scans resume; an operator's e-stop
latches stop until the link is restarted; a lost lidar connection is
reopened every second, the robot stopped meanwhile; leaving the loop for any
reason (Ctrl-C, SIGTERM, an exception) sends stop first.

Every cycle is logged as one JSON line: scan time, cones, observation,
suggestion (the centre guide's, or a COIL model's own guides'), action,
command, latency from "scan complete" to "command sent".
"""

from __future__ import annotations

import json
import math
import struct
import time
from dataclasses import dataclass, field

import numpy as np

from coil_lab.perception import BoundaryPerception
from coil_lab.robot.cones import ConeDetector, ConeDetectorConfig
from coil_lab.robot.lidar import LidarError

RECORD_MAGIC = b"COILSCN1"
_REC = struct.Struct("<dI")


# ---------------------------------------------------------------------- recordings
class ScanRecorder:
    """``--record scans.bin``: header ``COILSCN1``, then per scan ``<d I`` (time s, sample count) and the
    scan's samples as the lidar's own 5-byte standard scan packets (start flag on the first)."""

    def __init__(self, path) -> None:
        self.file = open(path, "wb")
        self.file.write(RECORD_MAGIC)
        self.count = 0

    def write(self, t: float, scan) -> None:
        from coil_lab.robot.protocol import encode_sample

        body = b"".join(encode_sample(i == 0, q, a, d) for i, (q, a, d) in enumerate(scan))
        self.file.write(_REC.pack(t, len(scan)) + body)
        self.count += 1

    def close(self) -> None:
        self.file.close()


def read_recording(path):
    """Yield (time, scan) from a ``--record`` file; a truncated or foreign file raises ValueError naming it."""
    from coil_lab.robot.protocol import SAMPLE_LEN, ProtocolError, decode_sample

    with open(path, "rb") as f:
        if f.read(len(RECORD_MAGIC)) != RECORD_MAGIC:
            raise ValueError(f"{path}: not a scan recording (no {RECORD_MAGIC.decode()} header)")
        k = 0
        while True:
            head = f.read(_REC.size)
            if not head:
                return
            if len(head) < _REC.size:
                raise ValueError(f"{path}: truncated after scan {k}")
            t, n = _REC.unpack(head)
            body = f.read(n * SAMPLE_LEN)
            if len(body) < n * SAMPLE_LEN:
                raise ValueError(f"{path}: scan {k} truncated ({len(body)} of {n * SAMPLE_LEN} bytes)")
            scan = []
            for i in range(n):
                try:
                    s = decode_sample(body[i * SAMPLE_LEN:(i + 1) * SAMPLE_LEN])
                except ProtocolError as exc:
                    raise ValueError(f"{path}: scan {k}: {exc}") from None
                scan.append((s.quality, s.angle_deg, s.distance_mm))
            yield t, scan
            k += 1


# ---------------------------------------------------------------------- the link
@dataclass
class LinkStats:
    cycles: int = 0
    stale_scans: int = 0  # complete scans skipped because a newer one had arrived
    watchdog_stops: int = 0
    stops_sent: int = 0
    reconnects: int = 0
    errors: int = 0  # exceptions inside a cycle (logged; the robot is stopped for that cycle)
    latencies_ms: list = field(default_factory=list)
    watchdog_delays_s: list = field(default_factory=list)  # last valid scan -> stop sent

    def summary(self) -> dict:
        lat = np.asarray(self.latencies_ms) if self.latencies_ms else np.zeros(1)
        return {"cycles": self.cycles, "stale_scans": self.stale_scans, "watchdog_stops": self.watchdog_stops,
                "stops_sent": self.stops_sent, "reconnects": self.reconnects, "errors": self.errors,
                "latency_ms_p50": round(float(np.percentile(lat, 50)), 3),
                "latency_ms_p99": round(float(np.percentile(lat, 99)), 3)}


class RobotLink:
    """One driver on one robot. ``robot`` is a :class:`~coil_lab.robot.config.RobotConfig` (resolved or not)."""

    def __init__(self, driver, env_config, robot, sender=None, log_path=None, record_path=None,
                 suggest: bool = True) -> None:
        from coil_lab.guides import guide_from_spec

        self.env_config = env_config
        self.robot = robot = robot.resolved(env_config)
        self.scale = robot.scale
        self.driver = driver
        self.sender = sender
        self.car = env_config.sim.car
        self.perception = BoundaryPerception(env_config.sensor)
        self.detector = ConeDetector(ConeDetectorConfig(
            cone_radius_m=robot.cone_radius_m, classify=robot.classify, left_radius_m=robot.left_radius_m,
            right_radius_m=robot.right_radius_m, mount=robot.mount,
            # returns beyond the perception's range (plus room for the cone chains) cannot change the observation
            max_range_m=min(12.0, 1.5 * env_config.sensor.range * self.scale
                            + math.hypot(robot.mount.x_m, robot.mount.y_m))))
        self.guide = guide_from_spec("centre") if suggest else None
        self.stats = LinkStats()
        self.log = open(log_path, "w", buffering=1) if log_path else None
        self.recorder = ScanRecorder(record_path) if record_path else None
        self.estopped = False
        self.quit = False
        self.last: dict | None = None
        driver.reset()

    # ------------------------------------------------------------------ one cycle
    def process(self, scan, scan_time: float | None = None) -> dict:
        """Scan → cycle record (cones, observation, suggestion, action, (v, ω)); sends nothing."""
        from coil_lab.sim.steering import command

        cones = self.detector.detect(scan)
        left, right = cones.left / self.scale, cones.right / self.scale
        p = self.perception.perceive_points((0.0, 0.0, 0.0), left, right)
        obs = p.observation
        info = {"perception": p}
        action = float(self.driver.act(obs, info))
        if not math.isfinite(action):
            raise ValueError(f"driver {getattr(self.driver, 'name', '?')} returned a non-finite steering angle")
        suggestion = getattr(self.driver, "last_suggestions_deg", None) or None
        if suggestion is None and self.guide is not None:
            suggestion = [float(self.guide.act(obs, info))]
        v_sim, omega = command(self.robot.speed / self.scale, action, self.car)
        v = min(v_sim * self.scale, self.robot.max_speed)
        omega = max(-self.robot.max_yaw_rate, min(self.robot.max_yaw_rate, omega))
        return {"scan_time": scan_time, "points": cones.points, "clusters": cones.clusters,
                "left": np.round(cones.left, 4).tolist(), "right": np.round(cones.right, 4).tolist(),
                "observation": np.round(obs.astype(float), 5).tolist(), "suggestion_deg": suggestion,
                "action_deg": action, "v": v, "omega": omega, "perception": p}

    def _emit(self, record: dict) -> None:
        if self.log is not None:
            out = {k: v for k, v in record.items() if k != "perception"}
            self.log.write(json.dumps(out) + "\n")

    def _stop(self, reason: str, estop: bool = False) -> None:
        if self.sender is not None:
            self.sender.stop(estop=estop)
        self.stats.stops_sent += 1

    def cycle(self, scan, scan_time: float) -> dict:
        """Process one scan and send its command (or stop, when e-stopped or the cycle failed)."""
        t0 = time.perf_counter()
        if self.recorder is not None:
            self.recorder.write(scan_time, scan)
        try:
            rec = self.process(scan, scan_time)
        except Exception as exc:  # noqa: BLE001 - one bad cycle stops the robot, never the loop
            self.stats.errors += 1
            self._stop("error")
            rec = {"scan_time": scan_time, "error": f"{type(exc).__name__}: {exc}"}
            self._emit(rec)
            return rec
        if self.estopped:
            self._stop("estop", estop=True)
            rec["v"], rec["omega"], rec["stopped"] = 0.0, 0.0, "estop"
        elif self.sender is not None:
            self.sender.send(rec["v"], rec["omega"])
        lat = (time.perf_counter() - t0) * 1000.0
        rec["latency_ms"] = round(lat, 3)
        self.stats.latencies_ms.append(lat)
        self.stats.cycles += 1
        self.last = rec
        self._emit(rec)
        return rec

    # ------------------------------------------------------------------ the loop
    def run(self, lidar, max_time: float = math.inf, stop_event=None, reopen=None, max_cycles=None) -> dict:
        """Drive from ``lidar`` (an :class:`~coil_lab.robot.lidar.RPLidar` already scanning) until ``max_time``
        seconds, ``max_cycles`` cycles, ``stop_event`` or ``quit``; always sends stop on the way out.

        ``reopen``: a callable returning a fresh scanning lidar, tried every second after the connection is lost.
        """
        start = time.monotonic()
        last_scan = start
        stopped = False
        last_stop = -math.inf
        lost_at = None
        try:
            while not self.quit and time.monotonic() - start < max_time:
                if stop_event is not None and stop_event.is_set():
                    break
                if max_cycles is not None and self.stats.cycles >= max_cycles:
                    break
                scans = []
                if lidar is not None:
                    try:
                        scans = lidar.poll()
                    except LidarError as exc:
                        self._emit({"event": "lidar_lost", "error": str(exc)})
                        lidar.close()
                        lidar, lost_at = None, time.monotonic()
                else:
                    time.sleep(0.01)
                    if reopen is not None and time.monotonic() - (lost_at or 0) >= 1.0:
                        lost_at = time.monotonic()
                        try:
                            lidar = reopen()
                            self.stats.reconnects += 1
                        except LidarError as exc:
                            self._emit({"event": "reopen_failed", "error": str(exc)})
                now = time.monotonic()
                if scans:
                    self.stats.stale_scans += len(scans) - 1
                    if stopped:
                        self._emit({"event": "scans_resumed", "silent_s": round(now - last_scan, 3)})
                    stopped = False
                    last_scan = now
                    self.cycle(scans[-1], now - start)
                # one poll's blocking time early, so the stop goes out by watchdog_s, not just after it
                elif now - last_scan >= self.robot.watchdog_s - getattr(lidar, "timeout", 0.02):
                    if not stopped:
                        self.stats.watchdog_stops += 1
                        self.stats.watchdog_delays_s.append(now - last_scan)
                        self._emit({"event": "watchdog_stop", "silent_s": round(now - last_scan, 3)})
                        stopped = True
                    if now - last_stop >= 0.1:
                        self._stop("watchdog", estop=self.estopped)
                        last_stop = now
        finally:
            for _ in range(3):  # UDP may drop one; the robot's own timeout is the last line
                self._stop("exit", estop=self.estopped)
            if self.recorder is not None:
                self.recorder.close()
        return self.stats.summary()

    def replay(self, path) -> dict:
        """Run a ``--record`` file through the pipeline (commands sent only if a sender was given)."""
        for t, scan in read_recording(path):
            self.cycle(scan, t)
        return self.stats.summary()

    def close(self) -> None:
        if self.log is not None:
            self.log.close()
            self.log = None
