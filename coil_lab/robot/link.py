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

Fresh data only: each poll reads everything the lidar sent, and only the
newest complete rotation is driven on; the older ones in the same read are
counted in ``dropped_scans``. A rotation whose bytes ended longer than
``watchdog_s`` ago by the time its command is ready (a slow driver, a busy
machine) is not driven on: stop is sent and it is counted in ``stale_scans``.
Every complete rotation is thus either a cycle or counted.

Blind: a rotation whose perception has fewer than ``MIN_CONES_PER_SIDE`` cone
on both sides cannot see a boundary (a covered, tilted or stalled lidar, every
sample "no return"), and so is one with a side unseen whose returns fell below
``BLIND_RETURNS_FRACTION`` of the usual (a lidar going blind in the middle of a
rotation: the right side's samples come first). One side unseen with the usual
returns is not blind: the perception says "not seen" for it, as in training
(a stopped car would otherwise stay stopped where its own cones hide a side).
It is counted (``blind_scans``); when the time since the last rotation that did see
a boundary, plus one more rotation, would pass
``watchdog_s``, stop is sent instead of its command (``blind_stops``, logged as
``blind_stop`` with the reason, and said in one line on stderr), and again for
every blind rotation after, until one sees a boundary again.

Safety: with no valid scan for ``watchdog_s`` (0.3 s) the link sends stop
and keeps sending it (every 0.1 s) until scans resume. It fires one poll and
30 ms early, so that the stop reaches the robot within ``watchdog_s`` of the
lidar's last bytes. A lost lidar connection stops the robot at once and is
reopened every second; an operator's e-stop latches stop until the link is
restarted; leaving the loop for any reason (Ctrl-C, SIGTERM, an exception)
sends stop first.

Every cycle is logged as one JSON line: scan time, cones, observation,
suggestion (the centre guide's, or a COIL model's own guides'), action,
command, latency from the scan's last bytes arriving to the command sent.
"""

from __future__ import annotations

import json
import math
import struct
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from coil_lab.guides import DEFAULT_GUIDE, guide_from_spec
from coil_lab.perception import BoundaryPerception
from coil_lab.robot.cones import ConeDetector, ConeDetectorConfig
from coil_lab.robot.lidar import LidarError
from coil_lab.robot.protocol import (
    MAX_SCAN_SAMPLES,
    SAMPLE_LEN,
    DecoderStats,
    ProtocolError,
    decode_sample,
    encode_sample,
)
from coil_lab.sim.steering import command

WATCHDOG_MARGIN_S = 0.03  # the stop leaves this much (plus one poll) before watchdog_s: time to reach the robot
MIN_CONES_PER_SIDE = 1  # the perception's least on a side (one cone: five samples at it; none: "not seen")
BLIND_RETURNS_FRACTION = 0.6  # a side unseen and fewer returns than this of the usual: the lidar is failing

RECORD_MAGIC = b"COILSCN1"
_REC = struct.Struct("<dI")


# ---------------------------------------------------------------------- recordings
class ScanRecorder:
    """``--record scans.bin``: header ``COILSCN1``, then per scan ``<d I`` (time s, sample count) and the
    scan's samples as the lidar's own 5-byte standard scan packets (start flag on the first).

    An existing file is never replaced unless ``overwrite`` (the file is created exclusively otherwise)."""

    def __init__(self, path, overwrite: bool = False) -> None:
        self.file = open(path, "wb" if overwrite else "xb")
        self.file.write(RECORD_MAGIC)
        self.count = 0

    def write(self, t: float, scan) -> None:
        body = b"".join(encode_sample(i == 0, q, a, d) for i, (q, a, d) in enumerate(scan))
        self.file.write(_REC.pack(t, len(scan)) + body)
        self.count += 1

    def close(self) -> None:
        self.file.close()


def read_recording(path):
    """Yield (time, scan) from a ``--record`` file; a truncated or foreign file, a scan of more samples than
    the live decoder takes (``MAX_SCAN_SAMPLES``) or a time that is not finite raise ValueError naming it."""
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
            if n > MAX_SCAN_SAMPLES:  # before reading: a header of 2**32-1 samples is not 21 GB to allocate
                raise ValueError(f"{path}: scan {k} claims {n} samples; a scan holds at most {MAX_SCAN_SAMPLES} "
                                 "(as the live decoder)")
            if not math.isfinite(t):
                raise ValueError(f"{path}: scan {k} has time {t!r}, not a finite number of seconds")
            body = f.read(n * SAMPLE_LEN)
            if len(body) < n * SAMPLE_LEN:
                raise ValueError(f"{path}: scan {k} truncated ({len(body)} of {n * SAMPLE_LEN} bytes)")
            a = np.frombuffer(body, dtype=np.uint8).reshape(n, SAMPLE_LEN).astype(np.int64)
            ok = ((a[:, 0] & 1) != ((a[:, 0] >> 1) & 1)) & ((a[:, 1] & 1) == 1)
            if not ok.all():
                i = int(np.flatnonzero(~ok)[0])
                try:
                    decode_sample(body[i * SAMPLE_LEN:(i + 1) * SAMPLE_LEN])
                except ProtocolError as exc:
                    raise ValueError(f"{path}: scan {k}: {exc}") from None
            scan = list(zip((a[:, 0] >> 2).tolist(), (((a[:, 1] | (a[:, 2] << 8)) >> 1) / 64.0).tolist(),
                            ((a[:, 3] | (a[:, 4] << 8)) / 4.0).tolist(), strict=True))
            yield t, scan
            k += 1


# ---------------------------------------------------------------------- the link
@dataclass
class LinkStats:
    cycles: int = 0  # rotations driven on (a command, or stop when e-stopped or the cycle failed)
    dropped_scans: int = 0  # complete rotations skipped because a newer one came in the same read
    stale_scans: int = 0  # newest rotations older than the watchdog when their command was ready: stop sent
    watchdog_stops: int = 0
    stops_sent: int = 0
    reconnects: int = 0
    lidar_lost: int = 0  # lidar connections lost (the robot is stopped at once)
    errors: int = 0  # exceptions inside a cycle (logged; the robot is stopped for that cycle)
    unsent: int = 0  # moving commands held back: no session with the robot (yet)
    interrupted: int = 0  # a rotation decoded but not driven on: the loop was stopped in its cycle
    blind_scans: int = 0  # rotations with fewer than MIN_CONES_PER_SIDE cones on a side in the perception's view
    blind_stops: int = 0  # times the link stopped the car because the lidar saw no boundary for too long
    dropped_returns: int = 0  # returns beyond the cone detector's cap (cones.MAX_RETURNS), summed
    dropped_cones: int = 0  # cone candidates beyond its cap (cones.MAX_CONES), summed
    other_stretch: int = 0  # cones ahead that neither left/right chain reached (another stretch, clutter), summed
    other_stretch_scans: int = 0  # rotations that had such a cone
    latencies_ms: list = field(default_factory=list)  # scan's last bytes in -> command sent
    watchdog_delays_s: list = field(default_factory=list)  # last valid scan -> stop sent

    def summary(self) -> dict:
        lat = np.asarray(self.latencies_ms) if self.latencies_ms else np.zeros(1)
        return {"cycles": self.cycles, "dropped_scans": self.dropped_scans, "stale_scans": self.stale_scans,
                "watchdog_stops": self.watchdog_stops, "stops_sent": self.stops_sent,
                "reconnects": self.reconnects, "lidar_lost": self.lidar_lost, "errors": self.errors,
                "unsent": self.unsent, "interrupted": self.interrupted, "blind_scans": self.blind_scans,
                "blind_stops": self.blind_stops, "dropped_returns": self.dropped_returns,
                "dropped_cones": self.dropped_cones, "other_stretch": self.other_stretch,
                "other_stretch_scans": self.other_stretch_scans,
                "latency_ms_p50": round(float(np.percentile(lat, 50)), 3),
                "latency_ms_p99": round(float(np.percentile(lat, 99)), 3)}


class RobotLink:
    """One driver on one robot. ``robot`` is a :class:`~coil_lab.robot.config.RobotConfig` (resolved or not)."""

    def __init__(self, driver, env_config, robot, sender=None, log_path=None, record_path=None,
                 suggest: bool = True, overwrite: bool = False) -> None:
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
        self.guide = guide_from_spec(DEFAULT_GUIDE) if suggest else None
        self.stats = LinkStats()
        # outputs are created exclusively (an existing file is never cut) unless ``overwrite``
        self.log = open(log_path, "w" if overwrite else "x", buffering=1) if log_path else None
        try:
            self.recorder = ScanRecorder(record_path, overwrite) if record_path else None
        except BaseException:
            if self.log is not None:
                self.log.close()
            raise
        self.estopped = False
        self.quit = False
        self.last: dict | None = None
        self.lidar = None  # the live lidar while :meth:`run` drives (after any reconnect)
        self._decoder_done = DecoderStats()  # the decoder counts of connections already closed
        self._seen_at: float | None = None  # clock of the last rotation that saw a boundary
        self._last_clock: float | None = None
        self._period = 1.0 / 5.5  # s a rotation (the A1's slowest), measured as rotations come
        self._blind = False
        self._usual_returns: float | None = None  # returns a rotation has, lately (EWMA over rotations)
        self.say = lambda line: print(line, file=sys.stderr)  # one-line safety messages
        driver.reset()

    # ------------------------------------------------------------------ one cycle
    def process(self, scan, scan_time: float | None = None) -> dict:
        """Scan → cycle record (cones, observation, suggestion, action, (v, ω)); sends nothing."""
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
        self.stats.dropped_returns += cones.dropped_returns
        self.stats.dropped_cones += cones.dropped_cones
        self.stats.other_stretch += cones.other_stretch
        self.stats.other_stretch_scans += cones.other_stretch > 0
        return {"scan_time": scan_time, "points": cones.points, "clusters": cones.clusters,
                "seen": [len(p.left.cones), len(p.right.cones)],
                "left": np.round(cones.left, 4).tolist(), "right": np.round(cones.right, 4).tolist(),
                "other_stretch": np.round(cones.other, 4).tolist(),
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

    def cycle(self, scan, scan_time: float, scan_end: float | None = None, scan_index: int | None = None) -> dict:
        """Process one scan and send its command (or stop, when e-stopped, the cycle failed, or, live, the scan
        is older than the watchdog by now). ``scan_end``: time.monotonic() when its last bytes came in (live);
        None for a replay, which runs on the recording's clock (a slow machine's processing time is no stale
        scan there, so a replay gives the same commands on any machine)."""
        t0 = time.perf_counter()
        m0 = time.monotonic() if scan_end is None else scan_end
        scan_no = 0xFFFFFFFF if scan_index is None or scan_index < 0 else scan_index & 0xFFFFFFFF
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
        age = time.monotonic() - m0
        # replay: the recording's own clock; live: when the rotation's last bytes came in
        clock = scan_time if scan_end is None and scan_time is not None else m0
        blind = self._blind_check(rec, clock)
        if self.estopped:
            self._stop("estop", estop=True)
            rec["v"], rec["omega"], rec["stopped"] = 0.0, 0.0, "estop"
        elif scan_end is not None and age > self.robot.watchdog_s:  # live only: a replay runs on its own clock
            self.stats.stale_scans += 1
            self._stop("stale")
            rec["v"], rec["omega"], rec["stopped"] = 0.0, 0.0, "stale"
        elif blind:
            self._stop("blind")
            rec["v"], rec["omega"], rec["stopped"] = 0.0, 0.0, "blind"
        elif self.sender is not None:
            if self.sender.send(rec["v"], rec["omega"], scan=scan_no) is None:
                self.stats.unsent += 1
        lat = (time.perf_counter() - t0) * 1000.0 if scan_end is None else (time.monotonic() - m0) * 1000.0
        rec["latency_ms"] = round(lat, 3)
        rec["scan_index"] = scan_index
        self.stats.latencies_ms.append(lat)
        self.stats.cycles += 1
        self.last = rec
        self._emit(rec)
        return rec

    def _blind_check(self, rec: dict, clock: float) -> bool:
        """Count a rotation that sees no boundary; True when the car must stop for it (see the module doc)."""
        if self._last_clock is not None and clock > self._last_clock:
            self._period = min(2.0, max(0.02, 0.8 * self._period + 0.2 * (clock - self._last_clock)))
        self._last_clock = clock
        left, right = rec["seen"]
        if self._seen_at is None:
            self._seen_at = clock - self._period  # the first rotation: blind since it began
        both = left >= MIN_CONES_PER_SIDE and right >= MIN_CONES_PER_SIDE
        u = self._usual_returns
        failing = u is not None and rec["points"] < BLIND_RETURNS_FRACTION * u
        # the usual follows every rotation (a second or so): a sudden fall is a failing lidar, a lasting
        # change (clutter gone, the car stopped where fewer returns come back) is the new usual
        self._usual_returns = rec["points"] if u is None else 0.8 * u + 0.2 * rec["points"]
        if both or ((left >= MIN_CONES_PER_SIDE or right >= MIN_CONES_PER_SIDE) and not failing):
            if self._blind:
                self._emit({"event": "blind_cleared", "blind_s": round(clock - self._seen_at, 3)})
                self.say(f"lidar sees the boundary again ({left} cones left, {right} right): driving")
            self._seen_at, self._blind = clock, False
            return False
        self.stats.blind_scans += 1
        blind_for = clock - self._seen_at
        if blind_for + self._period + WATCHDOG_MARGIN_S < self.robot.watchdog_s:
            return False  # the next rotation may still see it in time
        if not self._blind:
            self._blind = True
            self.stats.blind_stops += 1
            reason = (f"lidar blind: {rec['points']} returns, {left} cones left and {right} right in view "
                      f"(needs {MIN_CONES_PER_SIDE} on a side) for {blind_for:.2f} s; stop sent "
                      f"(watchdog {self.robot.watchdog_s:g} s)")
            self._emit({"event": "blind_stop", "reason": reason, "blind_s": round(blind_for, 3)})
            self.say(reason)
        return True

    # ------------------------------------------------------------------ the loop
    def run(self, lidar, max_time: float = math.inf, stop_event=None, reopen=None, max_cycles=None) -> dict:
        """Drive from ``lidar`` (an :class:`~coil_lab.robot.lidar.RPLidar` already scanning) until ``max_time``
        seconds, ``max_cycles`` cycles, ``stop_event`` or ``quit``; always sends stop on the way out.

        ``reopen``: a callable returning a fresh scanning lidar, tried every second after the connection is lost.
        The live lidar is ``self.lidar`` (the caller closes it: :meth:`close_lidar`).
        """
        self.lidar = lidar
        start = time.monotonic()
        last_scan = start
        stopped = False
        last_stop = -math.inf
        next_reopen = -math.inf
        in_cycle = False
        try:
            while not self.quit and time.monotonic() - start < max_time:
                if stop_event is not None and stop_event.is_set():
                    break
                if max_cycles is not None and self.stats.cycles >= max_cycles:
                    break
                scans = []
                if self.lidar is not None:
                    try:
                        scans = self.lidar.poll()
                    except LidarError as exc:
                        self.stats.lidar_lost += 1
                        self._emit({"event": "lidar_lost", "error": str(exc)})
                        self._stop("lidar lost", estop=self.estopped)  # at once: no scan can come now
                        last_stop = time.monotonic()
                        if not stopped:
                            self.stats.watchdog_stops += 1
                            self.stats.watchdog_delays_s.append(last_stop - last_scan)
                            stopped = True
                        self.close_lidar()
                        next_reopen = time.monotonic() + 0.2
                elif reopen is not None and time.monotonic() >= next_reopen:
                    next_reopen = time.monotonic() + 1.0
                    try:
                        self.lidar = reopen()
                        self.stats.reconnects += 1
                        self._emit({"event": "lidar_reopened"})
                    except LidarError as exc:
                        self._emit({"event": "reopen_failed", "error": str(exc)})
                else:
                    time.sleep(0.01)
                now = time.monotonic()
                if scans:
                    self.stats.dropped_scans += len(scans) - 1
                    end = self.lidar.last_scan_end if math.isfinite(self.lidar.last_scan_end) else now
                    if stopped:
                        self._emit({"event": "scans_resumed", "silent_s": round(now - last_scan, 3)})
                    stopped = False
                    last_scan = end
                    in_cycle = (self.stats.cycles, self.stats.errors)  # counted once the cycle has run
                    self.cycle(scans[-1], now - start, scan_end=end, scan_index=self.lidar.decoder.last_index)
                    in_cycle = False
                # early by one poll and a margin, so the stop reaches the robot by watchdog_s
                elif now - last_scan >= self.robot.watchdog_s - getattr(self.lidar, "timeout", 0.01) \
                        - WATCHDOG_MARGIN_S:
                    if not stopped:
                        self.stats.watchdog_stops += 1
                        self.stats.watchdog_delays_s.append(now - last_scan)
                        self._emit({"event": "watchdog_stop", "silent_s": round(now - last_scan, 3)})
                        stopped = True
                    if now - last_stop >= 0.1:
                        self._stop("watchdog", estop=self.estopped)
                        last_stop = now
        finally:
            if in_cycle and in_cycle == (self.stats.cycles, self.stats.errors):  # stopped before it counted
                self.stats.interrupted += 1
            for _ in range(3):  # UDP may drop one; the robot's own timeout is the last line
                self._stop("exit", estop=self.estopped)
            if self.recorder is not None:
                self.recorder.close()
        return self.stats.summary()

    def close_lidar(self) -> None:
        """STOP and motor off to the live lidar (whichever connection that is now), then close it."""
        lidar, self.lidar = self.lidar, None
        if lidar is not None:
            lidar.close()
            for k, v in lidar.decoder.stats.as_dict().items():
                setattr(self._decoder_done, k, getattr(self._decoder_done, k) + v)

    def decoder_stats(self) -> dict:
        """The lidar decoder's counts over every connection of this link (closed ones and the live one)."""
        out = self._decoder_done.as_dict()
        if self.lidar is not None:
            for k, v in self.lidar.decoder.stats.as_dict().items():
                out[k] += v
        return out

    def replay(self, path) -> dict:
        """Run a ``--record`` file through the pipeline (commands sent only if a sender was given)."""
        for t, scan in read_recording(path):
            self.cycle(scan, t)
        return self.stats.summary()

    def close(self) -> None:
        if self.log is not None:
            self.log.close()
            self.log = None
