"""The robot link in the field: full-rate reads on every transport, fresh data only, commands that cannot be
replayed across restarts, the live lidar stopped on exit after reconnects, e-stops without a terminal, limits."""

from __future__ import annotations

import json
import os
import select
import socket
import threading
import time

import numpy as np
import pytest

from coil_lab.robot.command import (
    DEFAULT_MAX_SPEED,
    DEFAULT_MAX_YAW_RATE,
    FLAG_STOP,
    CommandError,
    CommandReceiver,
    CommandSender,
    encode_frame,
    load_key,
)
from coil_lab.robot.emulator import LidarEmulator, encode_rotation, encode_samples
from coil_lab.robot.lidar import RPLidar

KEY = bytes(range(32))
A1_MAX_SAMPLES_S = 8000  # the A1M8's datasheet sample rate


class FakeSender:
    """Records what the link would send."""

    def __init__(self) -> None:
        self.sent = []

    def send(self, v, omega, flags=0, scan=0xFFFFFFFF):
        self.sent.append(("move", v, omega, scan))
        return b"x"

    def stop(self, estop=False, scan=0xFFFFFFFF):
        self.sent.append(("stop", 0.0, 0.0, scan))
        return b"x"


def _rot(n, dist=800.0):
    return encode_rotation(360.0 * np.arange(n) / n, np.full(n, dist), 47)


def _pace(write, n, hz, rotations):
    """Write ``rotations`` rotations of ``n`` samples at ``hz`` (then the start sample that completes the last)."""
    data = _rot(n)
    t0 = time.monotonic()
    for k in range(rotations):
        lag = t0 + k / hz - time.monotonic()
        if lag > 0:
            time.sleep(lag)
        write(data)
    write(data[:5])


# ---------------------------------------------------------------------- full-rate reads
@pytest.mark.slow
@pytest.mark.parametrize("transport", ["socket", "pty"])
@pytest.mark.parametrize("factor", [1, 4])
def test_reads_keep_up_at_the_a1_rate_and_four_times_it(transport, factor):
    """The A1's highest sample rate (8000/s, 40 KB/s) and 4x that (160 KB/s): every rotation is decoded by the
    time the last one is sent, and each read takes many bytes at once (never one byte per read)."""
    hz = 10
    n = A1_MAX_SAMPLES_S * factor // hz
    rotations = 6
    if transport == "socket":
        emu = LidarEmulator("127.0.0.1", 0, samples_per_scan=n, scan_hz=hz)
        lidar = RPLidar(emu.url, timeout=0.02)
        lidar.start_scan()
        deadline = time.monotonic() + 2
        while not emu.wants_scan() and time.monotonic() < deadline:
            time.sleep(0.005)
        writer = threading.Thread(target=_pace, args=(emu.publish_raw, n, hz, rotations))
        cleanup = emu.close
    else:
        import tty

        master, slave = os.openpty()
        tty.setraw(slave)
        lidar = RPLidar(os.ttyname(slave), timeout=0.02)

        def write(data):
            view = memoryview(data)
            while view:
                view = view[os.write(master, view):]

        writer = threading.Thread(target=_pace, args=(write, n, hz, rotations))

        def cleanup():
            os.close(master)
            os.close(slave)
    try:
        scans = []
        writer.start()
        t_end = time.monotonic() + rotations / hz + 1.0
        while time.monotonic() < t_end and len(scans) < rotations:
            scans += lidar.poll()
        writer.join()
        assert len(scans) == rotations and all(len(s) == n for s in scans)
        assert lidar.decoder.stats.bad_samples == 0
        assert lidar.bytes_read / lidar.reads > 100  # whole chunks, not bytes
    finally:
        lidar.port.close()
        cleanup()


# ---------------------------------------------------------------------- fresh data only
@pytest.fixture(scope="module")
def paper():
    from coil_lab.env.worlds import world_config
    from coil_lab.tracks import load_track

    return world_config("paper"), load_track("lagoon")


def _link(paper, sender, **robot):
    from coil_lab.agents.loading import load_policy
    from coil_lab.robot.config import RobotConfig
    from coil_lab.robot.link import RobotLink

    return RobotLink(load_policy("guide:centre"), paper[0], RobotConfig(**robot), sender, suggest=False)


@pytest.mark.slow  # the paper world and lagoon load in about 2 s on a busy machine
def test_a_backlog_is_read_at_once_and_only_its_newest_rotation_driven_on(paper):
    emu = LidarEmulator("127.0.0.1", 0, samples_per_scan=360, scan_hz=10)
    try:
        lidar = RPLidar(emu.url, timeout=0.02)
        lidar.start_scan()
        deadline = time.monotonic() + 2
        while not emu.wants_scan() and time.monotonic() < deadline:
            time.sleep(0.005)
        for _ in range(12):  # 11 rotations complete while the link is not reading (a pause, a busy machine)
            emu.publish(360.0 * np.arange(360) / 360, np.full(360, 900.0))
        time.sleep(0.1)
        sender = FakeSender()
        link = _link(paper, sender, watchdog_s=2.0)  # (the most allowed) a slow first cycle on a busy machine is not the point
        link.run(lidar, max_time=0.15)
        assert link.stats.cycles == 1 and link.stats.dropped_scans == 10
        assert link.stats.cycles + link.stats.dropped_scans == lidar.decoder.stats.scans == 11
        assert [s[0] for s in sender.sent[:1]] == ["move"] and sender.sent[0][3] == 10  # rotation 10, the newest
        lidar.close()
    finally:
        emu.close()


@pytest.mark.slow  # the paper world and lagoon load in about 2 s on a busy machine
def test_a_rotation_older_than_the_watchdog_is_not_driven_on(paper):
    """The newest complete rotation came with 0.5 s of the next one behind it: it is 0.5 s old, so stop."""
    n, hz = 3000, 1.0  # 333 µs a sample
    emu = LidarEmulator("127.0.0.1", 0, samples_per_scan=n, scan_hz=hz)
    try:
        lidar = RPLidar(emu.url, timeout=0.02)
        assert lidar.get_samplerate()[0] == 333
        lidar.start_scan()
        deadline = time.monotonic() + 2
        while not emu.wants_scan() and time.monotonic() < deadline:
            time.sleep(0.005)
        rot = _rot(n)
        emu.publish_raw(rot + rot[:5 * (n // 2)])  # rotation 0, then half of rotation 1
        time.sleep(0.1)
        sender = FakeSender()
        link = _link(paper, sender)
        link.run(lidar, max_time=0.1)
        assert link.stats.cycles == 1 and link.stats.stale_scans == 1
        assert all(s[0] == "stop" for s in sender.sent)
        lidar.close()
    finally:
        emu.close()


@pytest.mark.slow  # the paper world and lagoon load in about 2 s on a busy machine
def test_every_sample_leaves_the_virtual_lidar_when_it_is_measured(paper):
    """The virtual lidar spins: each sample, the 0° one included, is raycast within one control step of its
    time and sent at once; a rotation completes with the next one's start sample."""
    from coil_lab.robot.virtual import LidarSimConfig, VirtualRobot

    env, track = paper
    vr = VirtualRobot(track, env, 0.15, KEY, LidarSimConfig(samples_per_scan=90, scan_hz=10), lidar_port=0,
                      cmd_url="udp://127.0.0.1:0")
    measured = []
    inner = vr._measure

    def spy(k):
        measured.append((vr.time, vr._next_sample - len(k), len(k)))
        return inner(k)

    vr._measure = spy
    try:
        lidar = RPLidar(vr.lidar_url, timeout=0.02)
        lidar.start_scan()
        deadline = time.monotonic() + 2
        while not vr.emulator.wants_scan() and time.monotonic() < deadline:
            time.sleep(0.005)
        vr.v = 0.15
        scans, completed = [], 0
        for _ in range(40):
            completed += vr.stream_lidar()
            vr._step()
            scans += lidar.poll()
        time.sleep(0.05)
        scans += lidar.poll()
        period = 1.0 / (10 * 90)
        dt = env.sim.control_dt
        for t, first, count in measured:
            due = (first + np.arange(count)) * period  # each sample's time on the lidar's clock
            assert np.all(due <= t + 1e-6) and np.all(due > t - dt - 1e-6)
        assert completed == len(scans) >= 3 and all(len(s) == 90 for s in scans)
        assert all(s[0][1] == 0.0 for s in scans)  # each starts with its own 0° sample
        lidar.close()
    finally:
        vr.close()


@pytest.mark.slow
def test_the_linear_decoder_decodes_as_the_per_sample_reference():
    """The decoder (linear: numpy over the whole buffer, binary searches from where it stopped) gives, on
    damaged, cut, re-chunked and pure-noise streams, what the per-sample loop of ``tests/reference_decoder.py``
    gives: the same scans, counts, rotation number and samples after the newest scan."""
    from coil_lab.robot import protocol as P
    from tests.reference_decoder import ReferenceDecoder

    rng = np.random.default_rng(0)

    def rot(n):
        return encode_rotation(np.arange(n) * 360.0 / n, rng.uniform(0, 5000, n), rng.integers(0, 64, n))

    for trial in range(120):
        parts = []
        for _ in range(int(rng.integers(1, 6))):
            kind = rng.random()
            if kind < 0.15:  # line noise
                parts.append(rng.integers(0, 256, int(rng.integers(1, 3000)), dtype=np.uint8).tobytes())
                continue
            r = bytearray(rot(int(rng.integers(5, 200))))
            if rng.random() < 0.3:
                for _ in range(int(rng.integers(1, 4))):
                    r[int(rng.integers(0, len(r)))] = int(rng.integers(0, 256))
            if rng.random() < 0.2:
                r = r[:int(rng.integers(0, len(r)))]
            if rng.random() < 0.2:
                r += rng.integers(0, 256, int(rng.integers(1, 9)), dtype=np.uint8).tobytes()
            parts.append(bytes(r))
        data = b"".join(parts)
        cuts = sorted(rng.integers(0, len(data) + 1, int(rng.integers(0, 8))).tolist())
        fast, slow = P.ScanDecoder(), ReferenceDecoder()
        for a, b in zip([0] + cuts, cuts + [len(data)], strict=True):
            assert fast.feed(data[a:b]) == slow.feed(data[a:b]), trial
            assert (fast.last_index, fast.trailing_samples) == (slow.last_index, slow.trailing_samples), trial
            assert bytes(fast._buf) == bytes(slow._buf), trial
        assert fast.stats == slow.stats, trial
    # a scan with no start flag for longer than the cap is dropped and counted, by both
    endless = encode_samples(np.zeros(P.MAX_SCAN_SAMPLES + 50), np.full(P.MAX_SCAN_SAMPLES + 50, 500.0), 47,
                             np.r_[True, np.zeros(P.MAX_SCAN_SAMPLES + 49, bool)]) + _rot(100)
    fast, slow = P.ScanDecoder(), ReferenceDecoder()
    assert fast.feed(endless) == slow.feed(endless) and fast.stats == slow.stats
    assert fast.stats.truncated_scans == 1


def test_random_bytes_decode_in_linear_time():
    """1 MB of line noise: every byte looked at once (the old decoder re-scanned the buffer after each resync:
    79 s for 1 MB). It decodes as the reference on a prefix the reference can do, and the whole MB, fed at
    once or in 4 KB reads, takes well under a second's worth of work per 100 KB (a loose bound: the point is
    linear, not fast)."""
    from coil_lab.robot import protocol as P
    from tests.reference_decoder import ReferenceDecoder

    noise = np.random.default_rng(1).integers(0, 256, 1 << 20, dtype=np.uint8).tobytes()
    fast, slow = P.ScanDecoder(), ReferenceDecoder()
    assert fast.feed(noise[:20000]) == slow.feed(noise[:20000]) and fast.stats == slow.stats
    for chunks in (1 << 20, 4096):
        dec = P.ScanDecoder()
        t0 = time.process_time()
        for i in range(0, len(noise), chunks):
            dec.feed(noise[i:i + chunks])
        took = time.process_time() - t0
        st = dec.stats
        assert st.skipped_bytes + st.samples * 5 + st.bad_samples * 5 + len(dec._buf) == len(noise)
        assert took < 10.0, f"1 MB of noise took {took:.1f} s of CPU in {chunks}-byte reads"


def test_encode_samples_marks_start_flags():
    data = encode_samples([0.0, 90.0, 0.0], [100.0, 200.0, 300.0], 47, [True, False, True])
    assert [data[i] & 3 for i in (0, 5, 10)] == [1, 2, 1]


# ---------------------------------------------------------------------- commands across restarts
def test_a_captured_frame_replayed_to_a_restarted_receiver_is_refused():
    rx = CommandReceiver("udp://127.0.0.1:0", KEY)
    port = rx.address[1]
    tx = CommandSender(f"udp://127.0.0.1:{port}", KEY)
    stop = threading.Event()

    def serve(r):
        while not stop.is_set():
            r.poll()
            time.sleep(0.002)

    th = threading.Thread(target=serve, args=(rx,), daemon=True)
    th.start()
    try:
        assert tx.connect(timeout=2.0)
        captured = [tx.send(0.1, 0.2, scan=k) for k in range(20)]
        time.sleep(0.05)
        assert rx.verifier.accepted == 20
        stop.set()
        th.join()
        rx.close()
        rx2 = CommandReceiver(f"udp://127.0.0.1:{port}", KEY)  # the robot restarts
        attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for frame in captured:
            attacker.sendto(frame, rx2.address)
        time.sleep(0.05)
        assert rx2.poll() is None and rx2.verifier.accepted == 0
        assert sum(rx2.verifier.refused.values()) == 20
        assert all("unknown session" in why for why in rx2.verifier.refused)
        # the live sender is told (RESYNC), says HELLO again, and drives on in the new session
        stop.clear()
        th2 = threading.Thread(target=serve, args=(rx2,), daemon=True)
        th2.start()
        deadline = time.monotonic() + 3
        while rx2.verifier.accepted == 0 and time.monotonic() < deadline:
            tx.send(0.1, 0.0)
            time.sleep(0.02)
        assert rx2.verifier.accepted >= 1 and tx.sessions == 2
        stop.set()
        th2.join()
        # a signed stop of an old session is still obeyed: a replay can only stop the robot
        attacker.sendto(encode_frame(KEY, 3, 0.0, 0.0, FLAG_STOP, session=b"old sess"), rx2.address)
        time.sleep(0.02)
        got = rx2.poll()
        assert got is not None and got.stop and (got.v, got.omega) == (0.0, 0.0)
        rx2.close()
        attacker.close()
    finally:
        stop.set()
        tx.close()


def test_different_keys_fail_at_start_up_in_one_line():
    rx = CommandReceiver("udp://127.0.0.1:0", KEY)
    stop = threading.Event()

    def serve():
        while not stop.is_set():
            rx.poll()
            time.sleep(0.002)

    th = threading.Thread(target=serve, daemon=True)
    th.start()
    try:
        tx = CommandSender(f"udp://127.0.0.1:{rx.address[1]}", b"another key, 32 bytes long......")
        with pytest.raises(CommandError, match="uses another key") as exc:
            tx.connect(timeout=2.0)
        assert "\n" not in str(exc.value) and "--key-file" in str(exc.value)
        tx.close()
        nobody = CommandSender("udp://127.0.0.1:9", KEY)  # the discard port: no answer, no error
        assert nobody.connect(timeout=0.2) is False
        assert nobody.send(0.1, 0.0) is None and nobody.unsent == 1  # no session: a moving command waits
        assert nobody.stop() is not None  # a stop goes out regardless
        nobody.close()
    finally:
        stop.set()
        th.join()
        rx.close()


def test_limits_agree_on_both_sides():
    import inspect

    from coil_lab.robot.config import RobotConfig
    from coil_lab.robot.virtual import VirtualRobot

    cfg = RobotConfig()
    assert (cfg.max_speed, cfg.max_yaw_rate) == (DEFAULT_MAX_SPEED, DEFAULT_MAX_YAW_RATE)
    for fn in (CommandReceiver.__init__, VirtualRobot.__init__):
        p = inspect.signature(fn).parameters
        assert (p["max_speed"].default, p["max_yaw_rate"].default) == (DEFAULT_MAX_SPEED, DEFAULT_MAX_YAW_RATE)


def test_transfer_has_no_flags_that_do_nothing(capsys):
    from coil_lab.cli import main

    with pytest.raises(SystemExit):
        main(["transfer", "--key-file", "x"])
    assert "unrecognized arguments" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["transfer", "--allow-remote"])


# ---------------------------------------------------------------------- the stalled client
def test_a_client_that_stops_reading_cannot_freeze_the_emulator():
    emu = LidarEmulator("127.0.0.1", 0, max_pending=1 << 18)
    raw = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    raw.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    try:
        raw.connect(emu.address)
        raw.sendall(bytes([0xA5, 0x20]))  # SCAN, then never read
        deadline = time.monotonic() + 2
        while not emu.wants_scan() and time.monotonic() < deadline:
            time.sleep(0.005)
        chunk = bytes(65536)
        slowest = 0.0
        for _ in range(400):
            t = time.monotonic()
            ok = emu.publish_raw(chunk)
            slowest = max(slowest, time.monotonic() - t)
            if not ok:
                break
        assert emu.slow_client_drops == 1 and emu.client is None
        assert slowest < 0.5
    finally:
        raw.close()
        emu.close()


# ---------------------------------------------------------------------- the CLI, end to end
@pytest.mark.slow
def test_exit_after_a_reconnect_stops_the_live_lidar(tmp_path, capfd, paper):
    """``robot`` against the virtual robot: the lidar connection is cut and reopened; SIGUSR1 e-stops; on exit
    the live (second) connection gets STOP and motor-off, and the decoder counts cover both connections."""
    import signal

    from coil_lab.cli import main
    from coil_lab.robot.virtual import LidarSimConfig, VirtualRobot

    env, track = paper
    key_file = tmp_path / "robot.key"
    vr = VirtualRobot(track, env, 0.15, load_key(key_file), LidarSimConfig(scan_hz=10), lidar_port=0,
                      cmd_url="udp://127.0.0.1:0")
    stop = threading.Event()
    sim = threading.Thread(target=vr.run, kwargs={"stop_event": stop}, daemon=True)
    sim.start()
    state = {}

    def operator():
        time.sleep(1.2)
        with vr.emulator._lock:
            state["scans_before"] = vr.scans
            vr.emulator._drop_client()  # the connection is lost
        deadline = time.monotonic() + 3
        while vr.emulator.connections < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.8)
        state["moving_before_estop"] = vr.v > 0
        os.kill(os.getpid(), signal.SIGUSR1)

    op = threading.Thread(target=operator, daemon=True)
    op.start()
    try:
        rc = main(["robot", "--lidar", vr.lidar_url, "--cmd", f"udp://127.0.0.1:{vr.cmd_address[1]}",
                   "--key-file", str(key_file), "--duration", "3.5", "--log", str(tmp_path / "log.jsonl")])
        op.join()
        time.sleep(0.1)
        assert rc == 0
        out, err = capfd.readouterr()
        summary = json.loads(out.strip().splitlines()[-1])
        assert summary["reconnects"] == 1 and summary["lidar_lost"] == 1
        assert vr.emulator.connections == 2
        requests = vr.emulator.connection_requests  # the live connection's requests
        assert requests[-2:] == ["STOP", "SET_MOTOR_PWM"] and not vr.emulator.motor_on
        assert not vr.emulator.scanning
        dec = summary["decoder"]
        assert dec["scans"] > state["scans_before"] >= 1  # both connections counted
        assert summary["cycles"] + summary["dropped_scans"] + summary["errors"] + summary["interrupted"] \
            == dec["scans"]
        assert "no terminal" in err and "E-STOP (SIGUSR1)" in err
        assert state["moving_before_estop"] and vr.receiver.estopped and vr.v == 0.0
        assert vr.latencies_ms and min(vr.latencies_ms) > 0
    finally:
        stop.set()
        sim.join(timeout=3)
        vr.close()


# ---------------------------------------------------------------------- a serial command line
def test_serial_command_line_handshake_and_write_timeout():
    """``--cmd serial:PORT``: the handshake runs both ways on the line (here a pty, the robot's end played by a
    verifier); once nobody reads the line, a send gives up after its write timeout instead of blocking."""
    import tty

    from coil_lab.robot.command import CommandVerifier, FrameStream

    master, slave = os.openpty()
    tty.setraw(slave)
    tty.setraw(master)
    verifier = CommandVerifier(KEY)
    serving = threading.Event()
    serving.set()

    def robot_end():
        stream = FrameStream()
        while serving.is_set():
            if not select.select([master], [], [], 0.02)[0]:
                continue
            for frame in stream.feed(os.read(master, 4096)):
                _, reply = verifier.handle(frame)
                if reply is not None:
                    os.write(master, reply)

    th = threading.Thread(target=robot_end, daemon=True)
    th.start()
    tx = CommandSender(f"serial:{os.ttyname(slave)}", KEY)
    try:
        assert tx.connect(timeout=2.0)
        for _ in range(5):
            tx.send(0.1, 0.1)
        deadline = time.monotonic() + 2
        while verifier.accepted < 5 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert verifier.accepted == 5
        serving.clear()
        th.join()
        slowest = 0.0
        for _ in range(4000):  # fills the pty's buffer: then each write times out
            t = time.monotonic()
            tx.send(0.1, 0.1)
            slowest = max(slowest, time.monotonic() - t)
            if tx.write_failures >= 2:
                break
        assert tx.write_failures >= 2 and slowest < 0.5
    finally:
        tx.close()
        os.close(master)
        os.close(slave)


# ---------------------------------------------------------------------- the README's two processes, partly
@pytest.mark.slow
def test_the_two_process_setup_drives_in_real_time(tmp_path):
    """``virtual-robot`` and ``robot`` as two processes, real time, a few seconds of lagoon: the car moves,
    every rotation the link decoded was driven on or counted, and the robot measured each command's latency."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    key = str(tmp_path / "robot.key")
    lidar_port, cmd_port = _free_port(socket.SOCK_STREAM), _free_port(socket.SOCK_DGRAM)
    vr = subprocess.Popen([sys.executable, "main.py", "virtual-robot", "--key-file", key, "--lidar-port",
                           str(lidar_port), "--cmd", f"udp://127.0.0.1:{cmd_port}", "--duration", "60"],
                          cwd=root, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True)
    link = None
    try:
        time.sleep(1.0)
        link = subprocess.run([sys.executable, "main.py", "robot", "--lidar", f"socket://127.0.0.1:{lidar_port}",
                               "--cmd", f"udp://127.0.0.1:{cmd_port}", "--key-file", key, "--duration", "8",
                               "--log", str(tmp_path / "log.jsonl")],
                              cwd=root, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=120)
        assert link.returncode == 0, link.stderr
        summary = json.loads(link.stdout.strip().splitlines()[-1])
        vr.terminate()
        out, err = vr.communicate(timeout=30)
        status = json.loads(out.strip().splitlines()[-1])
        dec = summary["decoder"]
        assert summary["cycles"] >= 10 and summary["errors"] == 0 and dec["bad_samples"] == 0
        assert summary["cycles"] + summary["dropped_scans"] + summary["errors"] + summary["interrupted"] \
            == dec["scans"] <= status["scans"]
        assert status["crash"] is None and status["commands_accepted"] >= summary["cycles"] - summary["stale_scans"]
        assert status["latency_ms"]["n"] >= 10 and status["latency_ms"]["p50"] > 0
        assert status["distance_m"] > 0.3 and not status["commands_refused"]  # 0.15 m/s for most of 8 s
    finally:
        if vr.poll() is None:
            vr.kill()
            vr.communicate()


def _free_port(kind) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port
