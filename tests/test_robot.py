"""The robot link: protocol bytes, scan -> cones, commands and their authentication, the loop over loopback."""

from __future__ import annotations

import math
import os
import socket
import threading
import time

import numpy as np
import pytest

from coil_lab.robot import protocol as P
from coil_lab.robot.command import (
    CommandSender,
    CommandVerifier,
    FrameStream,
    decode_frame,
    encode_frame,
    load_key,
    parse_address,
)
from coil_lab.robot.cones import ConeDetector, ConeDetectorConfig, LidarMount, fit_circle_known_radius
from coil_lab.robot.emulator import LidarEmulator, encode_rotation
from coil_lab.robot.lidar import LidarError, RPLidar
from coil_lab.robot.virtual import LidarSimConfig, VirtualRobot, raycast

KEY = bytes(range(32))


# ---------------------------------------------------------------------- protocol, against the document's layouts
def test_request_bytes():
    assert P.request(P.CMD_STOP) == bytes.fromhex("a525")
    assert P.request(P.CMD_SCAN) == bytes.fromhex("a520")
    assert P.request(P.CMD_GET_HEALTH) == bytes.fromhex("a552")
    # with a payload: A5 CMD SIZE PAYLOAD CHECKSUM, checksum = XOR of all before: A5^F0^02^94^02 = C1
    assert P.request(P.CMD_SET_MOTOR_PWM, bytes.fromhex("9402")) == bytes.fromhex("a5f0029402c1")


def test_descriptors_decode():
    assert P.decode_descriptor(bytes.fromhex("a55a0500004081")) == P.Descriptor(5, 1, 0x81)  # scan
    assert P.decode_descriptor(bytes.fromhex("a55a1400000004")) == P.Descriptor(20, 0, 0x04)  # info
    assert P.decode_descriptor(bytes.fromhex("a55a0300000006")) == P.Descriptor(3, 0, 0x06)  # health
    assert P.SCAN_DESCRIPTOR == bytes.fromhex("a55a0500004081")
    with pytest.raises(P.ProtocolError, match="A5 5A"):
        P.decode_descriptor(bytes.fromhex("a55b0500004081"))  # wrong second sync byte
    with pytest.raises(P.ProtocolError, match="truncated"):
        P.decode_descriptor(bytes.fromhex("a55a050000"))


def test_info_and_health_decode():
    raw = bytes([0x18, 0x1D, 0x01, 0x07]) + bytes(range(16))
    info = P.decode_info(raw)
    assert info.model == 0x18 and info.firmware == (1, 29) and info.hardware == 7
    assert info.serial == bytes(range(16)).hex().upper()
    assert P.encode_info(info) == raw
    h = P.decode_health(bytes.fromhex("020300"))
    assert (h.status, h.error_code, h.name) == (2, 3, "error")
    with pytest.raises(P.ProtocolError, match="truncated"):
        P.decode_info(raw[:19])
    with pytest.raises(P.ProtocolError, match="truncated"):
        P.decode_health(b"\x00\x00")


def test_sample_decode_hand_built():
    # quality 15, start: (15 << 2) | 0b01 = 0x3D; angle 90° = 5760 q6 -> (5760 << 1) | 1 = 0x2D01; 1000 mm = 4000 q2
    raw = bytes.fromhex("3d012da00f")
    s = P.decode_sample(raw)
    assert s == P.Sample(True, 15, 90.0, 1000.0)
    assert P.encode_sample(True, 15, 90.0, 1000.0) == raw
    not_start = P.decode_sample(bytes.fromhex("3e012da00f"))  # 0x3E: S = 0, S̄ = 1
    assert not not_start.start and not_start.quality == 15
    with pytest.raises(P.ProtocolError, match="check bit"):
        P.decode_sample(bytes.fromhex("3d002da00f"))  # C = 0
    with pytest.raises(P.ProtocolError, match="start flag"):
        P.decode_sample(bytes.fromhex("3f012da00f"))  # S = S̄ = 1 (a wrong sync of the sample)
    with pytest.raises(P.ProtocolError, match="truncated"):
        P.decode_sample(bytes.fromhex("3d012da0"))


def _rotation(n=100, dist=1000.0):
    return encode_rotation(360.0 * np.arange(n) / n, np.full(n, dist), 47)


START = _rotation()[:5]  # the next rotation's start sample: it completes the rotation before it


def test_decoder_scans_and_resync():
    dec = P.ScanDecoder()
    stream = _rotation() + _rotation() + _rotation() + START
    scans = dec.feed(stream[:777]) + dec.feed(stream[777:])  # split mid-packet: truncation across reads is fine
    assert len(scans) == 3 and all(len(s) == 100 for s in scans)
    assert scans[0][0] == (47, 0.0, 1000.0) and scans[0][1] == (47, 230 / 64, 1000.0)  # 3.6° in 1/64 degree
    assert dec.last_index == 2 and dec.trailing_samples == 1  # the newest scan, and the start flag after it
    # garbage in the middle (3 bytes: breaks the 5-byte alignment), a flipped check bit, then good data
    bad = bytearray(_rotation())
    bad[11] &= 0xFE  # check bit of sample 2 -> 0
    stream = bytes(bad[:250]) + b"\x00\xff\x13" + bytes(bad[250:]) + _rotation() + _rotation() + START
    dec2 = P.ScanDecoder()
    dec2.feed(_rotation())
    out = dec2.feed(stream)
    assert dec2.stats.bad_samples >= 1 and dec2.stats.resyncs >= 1 and dec2.stats.skipped_bytes >= 1
    assert len(out) >= 2 and all(len(s) >= 95 for s in out)
    # a scan cut short by a dropout of the link is dropped and counted
    dec3 = P.ScanDecoder()
    dec3.feed(_rotation()[:40] + _rotation() + START)
    assert dec3.stats.truncated_scans == 1 and dec3.stats.scans == 1 and dec3.last_index == 1


def test_decoder_fuzz_never_raises():
    rng = np.random.default_rng(1)
    for k in range(1000):
        dec = P.ScanDecoder()
        data = rng.integers(0, 256, int(rng.integers(0, 400)), dtype=np.uint8).tobytes()
        if k % 2:
            data = _rotation()[: int(rng.integers(0, 500))] + data
        for scan in dec.feed(data):
            assert all(0 <= a < 360 for _, a, _ in scan)


# ---------------------------------------------------------------------- the driver against the emulator (real TCP)
def test_driver_talks_to_emulator():
    emu = LidarEmulator("127.0.0.1", 0, samples_per_scan=200, scan_hz=8)
    try:
        lidar = RPLidar(emu.url, timeout=0.02)
        assert lidar.get_info().model == 0x18
        assert lidar.get_health().name == "good"
        t_std, _ = lidar.get_samplerate()
        assert t_std == round(1e6 / (200 * 8))
        lidar.motor(True)
        lidar.start_scan()
        deadline = time.monotonic() + 2
        while not emu.wants_scan() and time.monotonic() < deadline:
            time.sleep(0.005)
        for _ in range(4):  # the 4th rotation's start sample completes the 3rd
            emu.publish(360.0 * np.arange(200) / 200, np.full(200, 500.0))
        scans = []
        while len(scans) < 3 and time.monotonic() < deadline:
            scans += lidar.poll()
        assert len(scans) == 3 and len(scans[0]) == 200 and scans[0][0][2] == 500.0
        lidar.stop()
        time.sleep(0.05)
        assert not emu.scanning and emu.requests["STOP"] == 1 and emu.requests["SET_MOTOR_PWM"] == 1
        assert emu.connection_requests == ["GET_INFO", "GET_HEALTH", "GET_SAMPLERATE", "SET_MOTOR_PWM", "SCAN",
                                           "STOP"]
        # random request bytes do not crash the emulator; it still answers afterwards
        rng = np.random.default_rng(2)
        raw = socket.create_connection(emu.address)
        for _ in range(50):
            raw.sendall(rng.integers(0, 256, 64, dtype=np.uint8).tobytes())
        raw.close()
        lidar2 = RPLidar(emu.url, timeout=0.02)
        assert lidar2.get_health().status == 0
        lidar2.close()
    finally:
        emu.close()


def test_driver_errors_are_one_line():
    with pytest.raises(LidarError, match="cannot open lidar"):
        RPLidar("socket://127.0.0.1:1")
    with pytest.raises(LidarError, match="cannot open lidar"):
        RPLidar("/dev/does-not-exist-lidar")
    import serial

    port = serial.serial_for_url("loop://", timeout=0.01)  # answers with our own request bytes: not a descriptor
    lidar = RPLidar("loop://", port=port)
    with pytest.raises(LidarError, match="GET_HEALTH"):
        lidar.get_health()


# ---------------------------------------------------------------------- scan -> cones
def _synthetic_scan(cones, radius, n=720, noise=0.0, seed=0, extra=None):
    centres = np.asarray(cones, float)
    radii = np.full(len(centres), radius)
    if extra is not None:  # a wall: many circles in a row
        centres = np.vstack([centres, extra[0]])
        radii = np.concatenate([radii, np.full(len(extra[0]), extra[1])])
    d = raycast((0.0, 0.0), 0.0, centres, radii, n, 12.0)
    d = d + np.random.default_rng(seed).normal(0, noise, n) if noise else d
    angles = 360.0 * np.arange(n) / n
    return [(47, a, x * 1000.0 if np.isfinite(x) else 0.0) for a, x in zip(angles, d, strict=False)]


def test_circle_fit_known_radius():
    rng = np.random.default_rng(3)
    c = np.array([1.0, 0.4])
    ang = math.atan2(-c[1], -c[0]) + rng.uniform(-1.0, 1.0, 12)  # the near side only, as a lidar sees it
    pts = c + 0.05 * np.column_stack([np.cos(ang), np.sin(ang)]) + rng.normal(0, 0.001, (12, 2))
    assert np.hypot(*(fit_circle_known_radius(pts, 0.05) - c)) < 0.004


def test_cones_left_right_with_noise():
    r = 0.03
    xs = np.arange(-0.5, 2.6, 0.25)
    left = np.column_stack([xs, 0.2 + 0.05 * np.sin(xs)])
    right = np.column_stack([xs, -0.2 + 0.05 * np.sin(xs)])
    wall = (np.column_stack([np.linspace(-1, 1, 60), np.full(60, 1.2)]), 0.02)
    scan = _synthetic_scan(np.vstack([left, right]), r, n=1440, noise=0.002, extra=wall)
    det = ConeDetector(ConeDetectorConfig(cone_radius_m=r))
    cones = det.detect(scan)
    assert cones.rejected >= 1  # the wall is too big to be a cone
    near = lambda found, truth: np.hypot(*(found[:, None, :] - truth[None]).transpose(2, 0, 1)).min(axis=0)  # noqa
    seen_l = near(cones.left, left) < 0.015
    seen_r = near(cones.right, right) < 0.015
    assert seen_l[np.hypot(*left.T) < 1.5].all() and seen_r[np.hypot(*right.T) < 1.5].all()
    # no cone is on the wrong side
    assert (cones.left[:, 1] > 0).all() and (cones.right[:, 1] < 0).all()


def test_cones_left_right_through_a_bend():
    # a left bend: the far right cones end up at y > 0 and must stay right
    r, radius_path = 0.03, 1.0
    a = np.linspace(-0.3, 1.6, 16)
    left = np.column_stack([(radius_path - 0.2) * np.sin(a), radius_path - (radius_path - 0.2) * np.cos(a)])
    right = np.column_stack([(radius_path + 0.2) * np.sin(a), radius_path - (radius_path + 0.2) * np.cos(a)])
    cones = ConeDetector(ConeDetectorConfig(cone_radius_m=r)).detect(_synthetic_scan(np.vstack([left, right]), r, 1440))
    assert len(cones.right) >= 10 and (cones.right[:, 1] > 0.3).any()
    d_right = np.hypot(*(cones.right[:, None, :] - right[None]).transpose(2, 0, 1)).min(axis=1)
    assert (d_right < 0.02).all()


def test_cones_by_size_and_mount():
    small, big = 0.02, 0.05
    left = np.column_stack([np.arange(0.3, 1.6, 0.3), np.full(5, 0.25)])
    right = np.column_stack([np.arange(0.3, 1.6, 0.3), np.full(5, -0.25)])
    centres = np.vstack([left, right])
    radii = np.array([small] * 5 + [big] * 5)
    # lidar 0.1 m ahead of the car's centre, turned 90° (its 0° points left)
    mount = LidarMount(0.1, 0.0, 90.0)
    d = raycast((0.1, 0.0), math.radians(90.0), centres, radii, 2880, 12.0)
    scan = [(47, 360.0 * k / 2880, x * 1000.0 if np.isfinite(x) else 0.0) for k, x in enumerate(d)]
    cfg = ConeDetectorConfig(cone_radius_m=small, classify="size", left_radius_m=small, right_radius_m=big, mount=mount)
    cones = ConeDetector(cfg).detect(scan)
    assert len(cones.left) == 5 and len(cones.right) == 5
    assert np.allclose(np.sort(cones.left[:, 0]), left[:, 0], atol=0.01)
    assert np.allclose(cones.right[:, 1], -0.25, atol=0.01)


# ---------------------------------------------------------------------- commands
def test_frame_layout_and_verification():
    from coil_lab.robot.command import HELLO, MAX_SEQ_JUMP, WELCOME, decode, encode, key_id

    frame = encode_frame(KEY, 7, 0.15, -0.3, 0, sent_at=1.5, session=b"S" * 8, scan=42)
    assert len(frame) == 64 and frame[:4] == b"COIL" and frame[4] == 2 and frame[5] == 0
    assert frame[8:16] == b"S" * 8 and int.from_bytes(frame[16:24], "big") == 7
    assert int.from_bytes(frame[32:36], "big") == 42 and frame[36:40] == key_id(KEY)
    cmd, why = decode_frame(KEY, frame)
    assert why is None and cmd.seq == 7 and cmd.scan == 42 and abs(cmd.v - 0.15) < 1e-6 and abs(cmd.omega + 0.3) < 1e-6
    v = CommandVerifier(KEY, max_speed=1.0, max_yaw_rate=5.0)
    assert v.check(frame) is None and "unknown session" in next(iter(v.refused))  # no handshake yet
    _, welcome = v.handle(encode(KEY, HELLO, b"n" * 8))
    w, _ = decode(KEY, welcome)
    assert w.kind == WELCOME and w.seq == int.from_bytes(b"n" * 8, "big")
    session = w.session

    def f(seq, vv=0.1, om=0.0, key=KEY, flags=0):
        return encode_frame(key, seq, vv, om, flags, session=session)

    good = f(1, 0.15, -0.3)
    assert v.check(good) is not None
    assert v.check(good) is None  # the same frame again: replayed
    assert v.check(f(1)) is None  # not above the last sequence number
    assert v.check(f(9, key=b"x" * 32)) is None  # forged: another key
    assert v.check(good[:48] + bytes(16)) is None  # unsigned
    assert v.check(f(10, 5.0)) is None  # beyond limits
    assert v.check(f(11, float("nan"))) is None
    assert v.check(f(2 ** 64 - 1)) is None  # a huge jump is refused and locks nothing
    assert v.check(f(12 + MAX_SEQ_JUMP)) is None
    assert v.check(f(12, 0.2, 0.1)) is not None
    assert v.check(frame[:4] + b"\x01" + frame[5:]) is None  # a version-1 frame
    assert v.accepted == 2 and v.refused_total == 10 and "bad signature" in v.refused
    assert any("version 1" in r for r in v.refused)
    # the same HELLO again makes no new session (a replayed HELLO cannot knock the live sender off)
    assert v.handle(encode(KEY, HELLO, b"n" * 8)) == (None, None) and v.session == session


def test_frame_stream_resyncs():
    fs = FrameStream()
    a, b = encode_frame(KEY, 1, 0.1, 0.0), encode_frame(KEY, 2, 0.1, 0.0)
    assert a[4:8].find(b"COIL") < 0
    out = fs.feed(b"junkCO" + a[:20]) + fs.feed(a[20:] + b"\x00\x01" + b)
    assert out == [a, b] and fs.skipped == 8


def test_addresses_and_keys(tmp_path):
    assert parse_address("udp://127.0.0.1:5601") == ("127.0.0.1", 5601)
    with pytest.raises(ValueError, match="allow-remote"):
        parse_address("udp://192.0.2.1:5601")
    assert parse_address("udp://192.0.2.1:5601", allow_remote=True)[1] == 5601
    with pytest.raises(ValueError, match="bad port"):
        parse_address("udp://127.0.0.1:notaport")
    key = load_key(tmp_path / "k.key")
    assert len(key) == 32 and load_key(tmp_path / "k.key") == key
    assert oct(os.stat(tmp_path / "k.key").st_mode & 0o777) == "0o600"
    (tmp_path / "bad.key").write_text("zz")
    with pytest.raises(ValueError, match="not a hex key"):
        load_key(tmp_path / "bad.key")


# ---------------------------------------------------------------------- the virtual robot and the whole loop
@pytest.fixture(scope="module")
def world():
    from coil_lab.env.worlds import world_config
    from coil_lab.tracks import load_track

    return world_config("paper"), load_track("lagoon")


def _robot(world, **kw):
    env, track = world
    kw.setdefault("lidar_port", 0)
    kw.setdefault("cmd_url", "udp://127.0.0.1:0")
    return VirtualRobot(track, env, 0.15, KEY, **kw)


def test_refused_commands_do_not_move_the_car(world):
    vr = _robot(world, lockstep=False)
    try:
        pose0 = vr.world.pose
        addr = vr.cmd_address
        from coil_lab.robot.command import HELLO, decode, encode

        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.settimeout(2.0)
        s.sendto(encode(KEY, HELLO, b"h" * 8), addr)  # the handshake: the robot answers a session
        time.sleep(0.02)
        vr._poll_commands()
        session = decode(KEY, s.recv(100))[0].session
        good = encode_frame(KEY, 10, 0.15, 0.0, session=session)
        rng = np.random.default_rng(4)
        sends = [encode_frame(b"wrong key" * 4, 11, 0.15, 0.0, session=session), good[:48] + bytes(16),
                 encode_frame(KEY, 11, 0.15, 0.0)]  # signed, but of no session
        sends += [rng.integers(0, 256, int(rng.integers(0, 100)), dtype=np.uint8).tobytes() for _ in range(1000)]
        sends += [b"COIL\x01" + rng.integers(0, 256, 59, dtype=np.uint8).tobytes() for _ in range(200)]
        for i, data in enumerate(sends):
            s.sendto(data, addr)
            if i % 50 == 0:
                vr._poll_commands()
        time.sleep(0.05)
        for _ in range(40):  # a poll reads at most MAX_DATAGRAMS_PER_POLL
            vr._poll_commands()
        for _ in range(10):
            vr._step()
        assert vr.world.pose == pose0 and vr.receiver.verifier.accepted == 0
        assert vr.receiver.verifier.refused_total >= 1100
        assert vr.receiver.floods >= 1  # that was a flood: the car stands still until it has passed
        from coil_lab.robot.command import FLOOD_HOLD_S

        time.sleep(FLOOD_HOLD_S + 0.05)
        # a valid frame moves it; its replay is refused
        s.sendto(good, addr)
        time.sleep(0.02)
        vr._poll_commands()
        vr._step()
        moved = vr.world.pose
        assert moved != pose0 and vr.receiver.verifier.accepted == 1
        s.sendto(good, addr)
        time.sleep(0.02)
        vr.v = 0.0
        vr._poll_commands()
        vr._step()
        assert vr.world.pose == moved and vr.receiver.verifier.refused.get("replayed or out-of-order sequence number")
        s.close()
    finally:
        vr.close()


def test_loop_laps_with_the_guide(world, tmp_path):
    """Virtual robot (lockstep) + link over loopback: the guide laps the track at the paper robot's 0.15 m/s."""
    from coil_lab.robot.transfer import drive_attempt

    env, track = world
    r = drive_attempt("guide:centre", track, env, lidar=LidarSimConfig(scan_hz=5.5, noise_m=0.001), laps=1)
    assert r["complete"] and r["crash"] is None and r["laps"] == 1
    assert r["speed"] == 0.15 and abs(r["lap_times"][0] - track.length / env.sim.speed) < 0.15 * track.length
    assert r["decoder"]["bad_samples"] == 0 and r["link"]["errors"] == 0
    assert 0 < r["smoothness"] < 0.2


def test_watchdog_stops_the_car_when_the_lidar_goes_silent(world, tmp_path):
    from coil_lab.agents.loading import load_policy
    from coil_lab.robot.config import RobotConfig
    from coil_lab.robot.link import RobotLink, read_recording

    env, _ = world
    vr = _robot(world, lockstep=False, lidar=LidarSimConfig(scan_hz=10), command_timeout_s=5.0)
    stop = threading.Event()
    sim = threading.Thread(target=vr.run, kwargs={"stop_event": stop}, daemon=True)
    lidar = None
    try:
        sim.start()
        lidar = RPLidar(vr.lidar_url, timeout=0.02)
        lidar.start_scan()
        sender = CommandSender(f"udp://127.0.0.1:{vr.cmd_address[1]}", KEY)
        assert sender.connect()
        link = RobotLink(load_policy("guide:centre"), env, RobotConfig(), sender,
                         log_path=tmp_path / "log.jsonl", record_path=tmp_path / "scans.bin")
        runner = threading.Thread(target=link.run, args=(lidar,), kwargs={"max_time": 10, "stop_event": stop},
                                  daemon=True)
        runner.start()
        deadline = time.monotonic() + 5
        while vr.v == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert vr.v > 0, "the car never started"
        vr.emulator.silent = True
        silent_at = time.monotonic()
        while vr.v > 0 and time.monotonic() < silent_at + 2:
            time.sleep(0.002)
        stopped_after = time.monotonic() - silent_at
        assert vr.v == 0 and stopped_after < 0.3 + 0.15  # the watchdog, and slack for a loaded machine
        # as the robot sees it: from its lidar's last bytes to the stop's arrival
        arrival, last_bytes = vr.stop_delays[-1]
        assert 0 < arrival - last_bytes < 0.3 + 0.1
        x0 = vr.world.pose
        time.sleep(0.3)
        assert vr.world.pose == x0  # stays stopped while silent
        vr.emulator.silent = False
        deadline = time.monotonic() + 3
        while vr.v == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert vr.v > 0  # drives again when scans resume
        stop.set()
        runner.join(timeout=3)
        assert link.stats.watchdog_stops >= 1
        assert (tmp_path / "log.jsonl").read_text().count("watchdog_stop") >= 1
        link.close()
        assert sum(1 for _ in read_recording(tmp_path / "scans.bin")) == link.stats.cycles
    finally:
        stop.set()
        sim.join(timeout=3)
        if lidar is not None:
            lidar.close()
        vr.close()


def test_replay_and_steering_model(world, tmp_path):
    from coil_lab.agents.loading import load_policy
    from coil_lab.robot.config import RobotConfig
    from coil_lab.robot.link import RobotLink, ScanRecorder
    from coil_lab.sim.steering import command

    env, _ = world
    vr = _robot(world)
    try:
        a, d = vr.scan()
    finally:
        vr.close()
    scan = [(47 if x > 0 else 0, aa, x) for aa, x in zip(a, d, strict=False)]
    rec = ScanRecorder(tmp_path / "s.bin")
    rec.write(0.0, scan)
    rec.write(0.2, scan)
    rec.close()
    link = RobotLink(load_policy("guide:centre"), env, RobotConfig(), None)
    out = link.process(scan)
    # the same 20 numbers the simulator's perception gives from the same pose (cones within ~1 cm)
    from coil_lab.env import ConeTrackEnv

    sim_env = ConeTrackEnv(tracks=[world[1]], config=env)
    obs, _ = sim_env.reset(options={"track": world[1].name})
    assert np.abs(np.asarray(out["observation"]) - obs).max() < 0.05
    v_sim, omega = command(0.15 / 0.15, out["action_deg"], env.sim.car)
    assert out["v"] == pytest.approx(0.15) and out["omega"] == pytest.approx(omega)
    assert RobotLink(load_policy("guide:centre"), env, RobotConfig(), None).replay(tmp_path / "s.bin")["cycles"] == 2
    (tmp_path / "cut.bin").write_bytes((tmp_path / "s.bin").read_bytes()[:-7])
    with pytest.raises(ValueError, match="truncated"):
        RobotLink(load_policy("guide:centre"), env, RobotConfig(), None).replay(tmp_path / "cut.bin")


def test_cli_errors_are_one_line(capsys, tmp_path):
    from coil_lab.cli import main

    key = str(tmp_path / "k.key")
    assert main(["robot", "--lidar", "socket://127.0.0.1:1", "--key-file", key, "--log", str(tmp_path / "l")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("error: cannot open lidar")
    assert main(["robot", "--cmd", "udp://192.0.2.7:5601", "--key-file", key, "--log", str(tmp_path / "l")]) == 2
    assert "allow-remote" in capsys.readouterr().err
    assert main(["virtual-robot", "--track", "no-such-track", "--key-file", key]) == 2
    assert main(["robot", "--mount", "1,2", "--key-file", key]) == 2
    assert "X,Y,YAW" in capsys.readouterr().err
    assert main(["robot-bridge", "--key-file", key]) in (0, 2)  # 2 without ROS 2, with a one-line reason
