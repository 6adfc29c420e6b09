"""The robot link fails safe (issue 26): a blind lidar stops the car, an e-stop is acknowledged, a flood cannot
hold the last command, every limit is finite and in range, recordings are never destroyed, clutter is bounded
work. Real sockets and real bytes, as the rest of the robot tests."""

from __future__ import annotations

import json
import math
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from coil_lab.robot.command import (
    MAX_DATAGRAMS_PER_POLL,
    CommandReceiver,
    CommandSender,
    encode_frame,
    load_key,
)
from coil_lab.robot.ros2_bridge import run_bridge

ROOT = Path(__file__).resolve().parents[1]
KEY = bytes(range(32))


def _free_port(kind=socket.SOCK_DGRAM) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _key_file(tmp_path, name="robot.key", key=KEY) -> str:
    p = tmp_path / name
    p.write_text(key.hex() + "\n")
    os.chmod(p, 0o600)
    return str(p)


class _Bridge:
    """``run_bridge`` on a real UDP receiver in a thread; ``published`` is (time.monotonic(), v, omega)."""

    def __init__(self, key=KEY, timeout_s=0.5) -> None:
        self.receiver = CommandReceiver("udp://127.0.0.1:0", key)
        self.url = f"udp://127.0.0.1:{self.receiver.address[1]}"
        self.published: list = []
        self.stop = threading.Event()
        self.result: dict = {}
        self.thread = threading.Thread(target=self._run, args=(timeout_s,), daemon=True)
        self.thread.start()

    def _run(self, timeout_s) -> None:
        self.result = run_bridge(self.receiver, lambda v, w: self.published.append((time.monotonic(), v, w)),
                                 timeout_s, stop_event=self.stop)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=3)
        self.receiver.close()


# ---------------------------------------------------------------------- a flood cannot hold the last command
def test_a_poll_reads_a_bounded_number_of_datagrams():
    rx = CommandReceiver("udp://127.0.0.1:0", KEY)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        bad = encode_frame(b"not the key" * 3, 1, 0.1, 0.0)
        for _ in range(3 * MAX_DATAGRAMS_PER_POLL):
            tx.sendto(bad, rx.address)
        time.sleep(0.05)
        assert rx.poll() is None
        assert rx.verifier.refused_total == MAX_DATAGRAMS_PER_POLL  # the rest waits for the next poll
        rx.poll()
        assert rx.verifier.refused_total == 2 * MAX_DATAGRAMS_PER_POLL
        assert rx.since_last() == float("inf")  # nothing accepted: the timeout has been running all along
    finally:
        tx.close()
        rx.close()


FLOOD = """
import socket, sys, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
frame = bytes.fromhex(sys.argv[2])
sys.stdin.readline()  # go
end = time.monotonic() + float(sys.argv[3])
while time.monotonic() < end:
    try:
        s.sendto(frame, ("127.0.0.1", int(sys.argv[1])))
    except OSError:
        pass
"""


def test_a_flood_of_forged_frames_cannot_delay_the_bridges_timeout(tmp_path):
    """A moving command, then at once three processes flood the bridge with 64-byte frames of another key: the
    bridge publishes zero within its 0.5 s timeout of that command, and nothing moves after (it took 0.61-4.02 s
    when poll drained the socket without a bound)."""
    bridge = _Bridge()
    port = bridge.receiver.address[1]
    forged = encode_frame(b"not the key" * 3, 5, 0.2, 0.0).hex()
    floods = [subprocess.Popen([sys.executable, "-c", FLOOD, str(port), forged, "2.5"], stdin=subprocess.PIPE,
                               text=True) for _ in range(3)]
    try:
        sender = CommandSender(bridge.url, KEY)
        assert sender.connect()
        time.sleep(1.0)  # the flooders have started and wait
        sender.send(0.2, 0.0)
        deadline = time.monotonic() + 2
        while not [v for _, v, _ in bridge.published if v > 0] and time.monotonic() < deadline:
            time.sleep(0.001)
        for f in floods:
            f.stdin.write("go\n")
            f.stdin.flush()
        accepted_at = bridge.receiver.last_time  # monotonic, when the bridge accepted it
        time.sleep(1.5)
        refused = bridge.receiver.verifier.refused_total
        sender.close()
    finally:
        for f in floods:
            f.kill()
            f.wait()
        bridge.close()
    moving = [t for t, v, _ in bridge.published if v > 0]
    zeros = [t for t, v, _ in bridge.published if v == 0 and t > accepted_at]
    assert moving, "the valid command was never published"
    assert refused > 1000, f"only {refused} forged frames reached the receiver: no flood"
    assert zeros and not [t for t in moving if t > min(zeros)], "a moving command was published after the stop"
    first_zero = min(zeros) - accepted_at
    assert first_zero <= 0.5 + 0.15, f"the bridge published zero {first_zero:.2f} s after the last valid command"
    assert bridge.result["floods"] >= 1  # seen as a flood: zero at once, not only at the timeout


def test_a_flood_stops_the_virtual_robot_at_once_and_it_drives_again_after(paper):
    from coil_lab.robot.command import FLOOD_HOLD_S, FLOOD_REFUSED, HELLO, decode, encode
    from coil_lab.robot.virtual import VirtualRobot

    vr = VirtualRobot(paper[1], paper[0], 0.15, KEY, lidar_port=0, cmd_url="udp://127.0.0.1:0")
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.sendto(encode(KEY, HELLO, b"n" * 8), vr.cmd_address)
        time.sleep(0.05)
        vr._poll_commands()
        session = decode(KEY, s.recv(100))[0].session
        s.sendto(encode_frame(KEY, 1, 0.15, 0.0, session=session), vr.cmd_address)
        time.sleep(0.05)
        vr._poll_commands()
        assert vr.v == pytest.approx(0.15)
        for _ in range(FLOOD_REFUSED):
            s.sendto(encode_frame(b"forged key, forged key, forged!!", 2, 0.15, 0.0, session=session), vr.cmd_address)
        s.sendto(encode_frame(KEY, 2, 0.15, 0.0, session=session), vr.cmd_address)  # valid, but in a flood
        time.sleep(0.05)
        vr._poll_commands()
        assert vr.v == 0 and vr.flood_stops == 1 and vr.receiver.verifier.accepted == 2
        time.sleep(FLOOD_HOLD_S + 0.05)
        s.sendto(encode_frame(KEY, 3, 0.15, 0.0, session=session), vr.cmd_address)
        time.sleep(0.05)
        vr._poll_commands()
        assert vr.v == pytest.approx(0.15)  # the flood is over
    finally:
        s.close()
        vr.close()


# ---------------------------------------------------------------------- the acknowledged e-stop
def test_estop_with_the_right_key_exits_0_only_after_the_acknowledgement(tmp_path, capsys):
    from coil_lab.cli import main

    bridge = _Bridge()
    try:
        assert main(["robot-estop", "--cmd", bridge.url, "--key-file", _key_file(tmp_path)]) == 0
        assert bridge.receiver.estopped  # the ack came after the receiver latched it
        err = capsys.readouterr().err
        assert "acknowledged by the robot" in err
        # the latched e-stop holds against valid moving commands
        sender = CommandSender(bridge.url, KEY)
        assert sender.connect()
        sender.send(0.2, 0.0)
        time.sleep(0.1)
        sender.close()
        assert all(v == 0 for _, v, _ in bridge.published)
    finally:
        bridge.close()


def test_estop_with_a_wrong_key_exits_non_zero_and_says_the_robot_did_not_acknowledge(tmp_path, capsys):
    from coil_lab.cli import main

    bridge = _Bridge()
    try:
        wrong = _key_file(tmp_path, "typo.key", bytes(range(100, 132)))
        assert main(["robot-estop", "--cmd", bridge.url, "--key-file", wrong]) == 1
        assert not bridge.receiver.estopped
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "did not acknowledge" in err[0] and "another key" in err[0], err
    finally:
        bridge.close()


def test_estop_without_an_answer_exits_non_zero(tmp_path, capsys):
    from coil_lab.cli import main

    t0 = time.monotonic()
    assert main(["robot-estop", "--cmd", f"udp://127.0.0.1:{_free_port()}", "--key-file", _key_file(tmp_path),
                 "--wait", "0.6"]) == 1
    assert time.monotonic() - t0 < 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did not acknowledge" in err[0] and "no answer" in err[0], err


def test_estop_never_creates_a_key(tmp_path, capsys, monkeypatch):
    from coil_lab.cli import main

    missing = tmp_path / "typo.key"
    assert main(["robot-estop", "--key-file", str(missing)]) == 2
    assert not missing.exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not exist" in err[0]
    # no home folder to find the default key in: one line, and --key-file still works
    bridge = _Bridge()
    try:
        for home in (None, "", "/dev/null", str(missing)):
            if home is None:
                monkeypatch.delenv("HOME", raising=False)
            else:
                monkeypatch.setenv("HOME", home)
            assert main(["robot-estop", "--cmd", bridge.url]) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and "--key-file" in err[0] and "Traceback" not in err[0], (home, err)
            assert main(["robot-estop", "--cmd", bridge.url, "--key-file", _key_file(tmp_path)]) == 0
            capsys.readouterr()
    finally:
        bridge.close()
    # a key that cannot be created (HOME unwritable) is one line too, for the commands that do create one
    monkeypatch.setenv("HOME", "/proc")
    with pytest.raises(ValueError, match="cannot create it"):
        load_key()


# ---------------------------------------------------------------------- every limit finite and in range
@pytest.mark.parametrize("argv, says", [
    (["robot", "--watchdog", "inf"], "--watchdog inf: must be a finite number in (0, 2] s"),
    (["robot", "--watchdog", "1e308"], "--watchdog 1e+308"),
    (["robot", "--watchdog", "nan"], "--watchdog nan"),
    (["robot", "--speed", "1e308"], "--speed 1e+308"),
    (["robot", "--max-speed", "inf"], "--max-speed inf"),
    (["robot", "--cone-radius", "-1"], "--cone-radius -1"),
    (["robot", "--classify", "size", "--cone-sizes", "0,0"], "--cone-sizes"),
    (["robot", "--mount", "nan,0,0"], "--mount"),
    (["virtual-robot", "--time-scale", "0"], "--time-scale 0"),
    (["virtual-robot", "--time-scale", "nan"], "--time-scale nan"),
    (["virtual-robot", "--time-scale", "-1"], "--time-scale -1"),
    (["virtual-robot", "--lidar-port", "70000"], "--lidar-port 70000"),
    (["virtual-robot", "--duration", "nan"], "--duration nan"),
    (["virtual-robot", "--speed", "inf"], "--speed inf"),
    (["virtual-robot", "--scale", "inf"], "--scale inf"),
    (["virtual-robot", "--noise", "nan"], "--noise nan"),
    (["virtual-robot", "--timeout", "inf"], "--timeout inf: must be a finite number in (0, 2] s"),
    (["virtual-robot", "--samples", "16", "--scan-hz", "0.5"], "µs a sample"),
    (["robot-bridge", "--timeout", "inf"], "--timeout inf"),
    (["transfer", "--attempts", "0"], "--attempts 0"),
    (["transfer", "--laps", "0"], "--laps 0"),
    (["transfer", "--scan-hz", "0"], "--scan-hz 0"),
    (["transfer", "--policies", ","], "--policies"),
    (["transfer", "--noise-levels", "nan"], "--noise-levels nan"),
])
def test_a_value_cannot_switch_a_limit_off(argv, says, tmp_path, capsys):
    from coil_lab.cli import main

    keys = [] if argv[0] == "transfer" else ["--key-file", _key_file(tmp_path)]
    assert main(argv + keys) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err


def test_transfer_out_that_is_a_file_is_refused_before_any_attempt(tmp_path, capsys):
    from coil_lab.cli import main

    f = tmp_path / "a-file"
    f.write_text("x")
    t0 = time.monotonic()
    assert main(["transfer", "--policies", "guide", "--out", str(f)]) == 2
    assert time.monotonic() - t0 < 5 and f.read_text() == "x"
    assert "--out" in capsys.readouterr().err


@pytest.mark.parametrize("config, says", [
    ({"watchdog_s": float("inf")}, "watchdog_s inf"),
    ({"watchdog_s": 1e308}, "watchdog_s 1e+308"),
    ({"max_speed": float("inf")}, "max_speed inf"),
    ({"max_yaw_rate": float("inf")}, "max_yaw_rate inf"),
    ({"speed": 1e308}, "speed 1e+308"),
    ({"mount": {"x_m": float("nan")}}, "mount x_m nan"),
    ({"cone_radius_m": -1}, "cone_radius_m -1"),
    ({"classify": "size", "left_radius_m": 0, "right_radius_m": 0}, "two different cone radii"),
])
def test_the_config_file_is_checked_as_the_command_line(config, says, tmp_path, capsys):
    from coil_lab.cli import main

    path = tmp_path / "robot.json"
    path.write_text(json.dumps(config))  # Infinity and NaN as Python's json writes them
    assert main(["robot", "--config", str(path), "--key-file", _key_file(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err


def test_a_lidar_reporting_a_sample_rate_out_of_the_a1s_range_is_refused(tmp_path, capsys):
    """GET_SAMPLERATE of 65535 µs made every scan 'stale' and the robot never drove, with no word why."""
    from coil_lab.cli import main
    from coil_lab.robot.emulator import LidarEmulator

    emu = LidarEmulator("127.0.0.1", 0, samples_per_scan=16, scan_hz=0.5)  # 125,000 µs a sample: 65535 said
    try:
        assert main(["robot", "--lidar", emu.url, "--cmd", f"udp://127.0.0.1:{_free_port()}",
                     "--key-file", _key_file(tmp_path), "--log", str(tmp_path / "log.jsonl")]) == 2
    finally:
        emu.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert "GET_SAMPLERATE 65535" in err[-1] and "refusing to drive" in err[-1], err


# ---------------------------------------------------------------------- a blind lidar stops the car
class _Recorder:
    def __init__(self) -> None:
        self.sent = []

    def send(self, v, omega, flags=0, scan=0xFFFFFFFF):
        self.sent.append("move")
        return b"x"

    def stop(self, estop=False, scan=0xFFFFFFFF):
        self.sent.append("stop")
        return b"x"


@pytest.fixture(scope="module")
def paper():
    from coil_lab.env.worlds import world_config
    from coil_lab.tracks import load_track

    return world_config("paper"), load_track("lagoon")


def _a_real_scan(paper):
    from coil_lab.robot.virtual import VirtualRobot

    vr = VirtualRobot(paper[1], paper[0], 0.15, KEY, lidar_port=0, cmd_url="udp://127.0.0.1:0")
    try:
        a, d = vr.scan()
    finally:
        vr.close()
    return [(47 if x > 0 else 0, aa, x) for aa, x in zip(a, d, strict=True)]


@pytest.mark.parametrize("watchdog, first_stop", [(0.3, 0), (1.0, 4)])
def test_a_blind_lidar_stops_the_car_within_the_watchdog_time(paper, tmp_path, watchdog, first_stop):
    """Rotations at 5.5 Hz through the link (a recording, so the clock is the scans' own): 5 that see the track,
    then every sample "no return". The blind rotations are counted; stop goes out from the first blind rotation
    after which waiting one more would pass the watchdog time, and the reason is logged and said in one line."""
    from coil_lab.agents.loading import load_policy
    from coil_lab.robot.config import RobotConfig
    from coil_lab.robot.link import RobotLink, ScanRecorder

    seen = _a_real_scan(paper)
    blind = [(0, a, 0.0) for _, a, _ in seen]
    rec = ScanRecorder(tmp_path / "blind.bin")
    for k in range(15):
        rec.write(k / 5.5, seen if k < 5 else blind)
    rec.close()
    out = _Recorder()
    link = RobotLink(load_policy("guide:centre"), paper[0], RobotConfig(watchdog_s=watchdog), out,
                     log_path=tmp_path / "log.jsonl")
    said = []
    link.say = said.append
    link.replay(tmp_path / "blind.bin")
    link.close()
    assert out.sent[:5] == ["move"] * 5
    stops = [i - 5 for i, s in enumerate(out.sent) if s == "stop"]
    assert stops and stops[0] == first_stop and out.sent[5 + first_stop:] == ["stop"] * (10 - first_stop)
    assert (first_stop + 1) / 5.5 <= watchdog + 1 / 5.5  # the stop leaves by the watchdog time of the blindness
    assert link.stats.blind_scans == 10 and link.stats.blind_stops == 1
    assert len(said) == 1 and "lidar blind: 0 returns" in said[0] and "stop sent" in said[0]
    events = [json.loads(line) for line in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert [e["event"] for e in events if "event" in e] == ["blind_stop"]
    # and it drives again once the lidar sees the track
    rec = ScanRecorder(tmp_path / "again.bin")
    for k in range(3):
        rec.write(20 + k / 5.5, seen)
    rec.close()
    link.replay(tmp_path / "again.bin")
    assert out.sent[-3:] == ["move"] * 3 and "sees the boundary again" in said[-1]


@pytest.mark.slow
def test_a_blind_lidar_stops_the_virtual_robot_in_real_time(paper, tmp_path):
    """``virtual-robot --dropout 0.99999`` live: the car is stopped at the robot within the watchdog time of the
    lidar going blind (it drove on at 0.15 m/s for all 99 cycles before)."""
    import dataclasses

    from coil_lab.agents.loading import load_policy
    from coil_lab.robot.config import RobotConfig
    from coil_lab.robot.lidar import RPLidar
    from coil_lab.robot.link import RobotLink
    from coil_lab.robot.virtual import LidarSimConfig, VirtualRobot

    env, track = paper
    vr = VirtualRobot(track, env, 0.15, KEY, LidarSimConfig(scan_hz=10), lidar_port=0,
                      cmd_url="udp://127.0.0.1:0", command_timeout_s=5.0)
    stop = threading.Event()
    sim = threading.Thread(target=vr.run, kwargs={"stop_event": stop}, daemon=True)
    lidar = None
    try:
        sim.start()
        lidar = RPLidar(vr.lidar_url, timeout=0.02)
        lidar.start_scan()
        sender = CommandSender(f"udp://127.0.0.1:{vr.cmd_address[1]}", KEY)
        assert sender.connect()
        link = RobotLink(load_policy("guide:centre"), env, RobotConfig(), sender, log_path=tmp_path / "log.jsonl")
        link.say = lambda line: None
        runner = threading.Thread(target=link.run, args=(lidar,), kwargs={"max_time": 10, "stop_event": stop},
                                  daemon=True)
        runner.start()
        deadline = time.monotonic() + 5
        while vr.v == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert vr.v > 0, "the car never started"
        vr.lidar = dataclasses.replace(vr.lidar, dropout=0.99999)
        blind_at = time.monotonic()
        while vr.v > 0 and time.monotonic() < blind_at + 3:
            time.sleep(0.002)
        stopped_after = time.monotonic() - blind_at
        x0 = vr.world.pose
        time.sleep(0.4)
        assert vr.world.pose == x0  # stays stopped while blind
        stop.set()
        runner.join(timeout=3)
    finally:
        stop.set()
        sim.join(timeout=3)
        if lidar is not None:
            lidar.close()
        vr.close()
    assert vr.v == 0 and stopped_after < 0.3 + 0.15, f"stopped {stopped_after:.2f} s after the lidar went blind"
    assert link.stats.blind_stops >= 1 and link.stats.blind_scans >= 2


# ---------------------------------------------------------------------- clutter: bounded work
def _quadratic_classify_by_side(centres: np.ndarray, link_max: float, max_turn_deg: float = 50.0) -> np.ndarray:
    """The classification as it was before the k-d tree (every pairwise step at once; quadratic memory and
    time): the reference the k-d tree version must agree with. 0 = left, 1 = right.

    Each chain repeatedly takes the free cone nearest its last one, within
    ``link_max`` and within ``max_turn_deg`` of the chain's direction (at first
    the car's heading): a boundary bends gently from cone to cone, while a jump
    across the track to the other side is a sharp turn. The shortest such step
    of either chain is taken first. Cones no chain reaches go by the sign of y.
    """
    n = len(centres)
    sides = np.full(n, -1)
    if n == 0:
        return sides
    dist = np.hypot(centres[:, 0], centres[:, 1])
    cos_max = math.cos(math.radians(max_turn_deg))
    # every pairwise step once (a scan has a few dozen cones), then the chains grow in plain Python
    diff = centres[None, :, :] - centres[:, None, :]  # diff[i, j] = centre j - centre i
    gaps = np.hypot(diff[..., 0], diff[..., 1])
    near = (gaps <= link_max).tolist()
    gaps = gaps.tolist()
    xs, ys = centres[:, 0].tolist(), centres[:, 1].tolist()
    chains = []  # [side, tip index, direction x, direction y]
    for side, sel in ((0, centres[:, 1] > 0), (1, centres[:, 1] <= 0)):
        cand = np.nonzero(sel & (centres[:, 0] > -0.5 * link_max))[0]
        if len(cand):
            seed = int(cand[np.argmin(dist[cand])])
            sides[seed] = side
            chains.append([side, seed, 1.0, 0.0])
    free = [j for j in range(n) if sides[j] < 0]  # ascending: the first of equal steps wins, chain 0 first
    while free:
        best = None
        for chain in chains:
            i, ux, uy = chain[1], chain[2], chain[3]
            row, reach, xi, yi = gaps[i], near[i], xs[i], ys[i]
            for j in free:
                d = row[j]
                if reach[j] and (xs[j] - xi) * ux + (ys[j] - yi) * uy >= cos_max * d \
                        and (best is None or d < best[0]):
                    best = (d, chain, j)
        if best is None:
            break
        d, chain, j = best
        sides[j] = chain[0]
        free.remove(j)
        m = max(d, 1e-12)
        chain[1], chain[2], chain[3] = j, (xs[j] - xs[chain[1]]) / m, (ys[j] - ys[chain[1]]) / m
    rest = sides < 0
    sides[rest] = np.where(centres[rest, 1] > 0, 0, 1)
    return sides


def test_the_k_d_tree_chains_classify_as_the_quadratic_ones():
    from coil_lab.robot.cones import _classify_by_side

    rng = np.random.default_rng(3)
    for trial in range(200):
        n = int(rng.integers(0, 60))
        centres = rng.uniform(-1.0, 1.5, (n, 2))
        if trial % 3 == 0:  # a track: two rows of cones, and some clutter
            x = np.arange(n // 2) * 0.25
            centres = np.vstack([np.column_stack([x, 0.2 + 0.02 * x * x]), np.column_stack([x, -0.2 + 0.02 * x * x]),
                                 centres[: n - 2 * (n // 2)]])
        link = float(rng.uniform(0.1, 0.6))
        kept = _classify_by_side(centres, link, drop_unreached=False)
        assert kept.tolist() == _quadratic_classify_by_side(centres, link).tolist(), trial
        # the link's own rule: the same chains; a cone ahead that no chain reaches is dropped (-1), no other changes
        dropped = _classify_by_side(centres, link)
        ahead_unreached = (dropped != kept) & (centres[:, 0] > 0) if n else np.zeros(0, bool)
        assert ((dropped == kept) | ahead_unreached).all() and (dropped[ahead_unreached] == -1).all(), trial


@pytest.mark.parametrize("returns", [720, 2000, 8000, 20000, 30000])
def test_clutter_is_one_bounded_cycle(paper, returns):
    """Isolated returns everywhere (chair legs, line noise): each a cone candidate. 720 took 258 ms, 2,000 3 s and
    8,000 a MemoryError; now every size is one cycle of the link within the watchdog time (loose: the machine is
    shared), and beyond the caps the returns and candidates are counted as dropped."""
    from coil_lab.agents.loading import load_policy
    from coil_lab.robot.cones import MAX_CONES, MAX_RETURNS
    from coil_lab.robot.config import RobotConfig
    from coil_lab.robot.link import RobotLink

    rng = np.random.default_rng(returns)
    scan = list(zip([47] * returns, np.sort(rng.uniform(0, 360, returns)).tolist(),
                    rng.uniform(100, 1500, returns).tolist(), strict=True))  # within the link's range
    out = _Recorder()
    link = RobotLink(load_policy("guide:centre"), paper[0], RobotConfig(), out, suggest=False)
    t0 = time.process_time()
    rec = link.cycle(scan, 0.0)
    took = time.process_time() - t0
    assert "error" not in rec and len(out.sent) == 1
    assert rec["points"] == min(returns, MAX_RETURNS)
    assert link.stats.dropped_returns == max(0, returns - MAX_RETURNS)
    assert link.stats.dropped_cones > 0 and len(rec["left"]) + len(rec["right"]) <= MAX_CONES
    assert took < 3 * link.robot.watchdog_s, f"{returns} returns took {took:.2f} s of CPU"


# ---------------------------------------------------------------------- recordings and logs are never destroyed
def _recording(path, scans=3, n=360):
    from coil_lab.robot.link import ScanRecorder

    rec = ScanRecorder(path)
    scan = [(47, 360.0 * i / n, 800.0) for i in range(n)]
    for k in range(scans):
        rec.write(k / 5.5, scan)
    rec.close()
    return path.read_bytes()


def _robot_cli(tmp_path, *argv):
    from coil_lab.cli import main

    return main(["robot", "--key-file", _key_file(tmp_path), *argv])


@pytest.mark.parametrize("flag", ["--record", "--log"])
def test_replay_into_its_own_input_is_refused_and_the_recording_unchanged(tmp_path, capsys, flag):
    x = tmp_path / "rec.bin"
    before = _recording(x)
    for force in ([], ["--force"]):
        assert _robot_cli(tmp_path, "--replay", str(x), flag, str(x), *force) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert "is the --replay input" in err[-1] and x.read_bytes() == before
    link = tmp_path / "link.bin"
    link.symlink_to(x)  # another name for the same file
    assert _robot_cli(tmp_path, "--replay", str(x), flag, str(link), "--force") == 2
    assert x.read_bytes() == before


def test_the_default_log_is_never_overwritten(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    x = tmp_path / "rec.bin"
    _recording(x)
    (tmp_path / "robot_log.jsonl").write_text("the live run\n")
    assert _robot_cli(tmp_path, "--replay", str(x)) == 0
    assert (tmp_path / "robot_log.jsonl").read_text() == "the live run\n"
    assert (tmp_path / "robot_log-2.jsonl").read_text().count('"scan_time"') == 3  # three cycles
    assert "this run logs to robot_log-2.jsonl" in capsys.readouterr().err
    assert _robot_cli(tmp_path, "--replay", str(x)) == 0
    assert (tmp_path / "robot_log-3.jsonl").exists()
    # an existing file named explicitly: refused without --force, replaced with it
    assert _robot_cli(tmp_path, "--replay", str(x), "--log", "robot_log.jsonl") == 2
    assert "exists: refusing to overwrite" in capsys.readouterr().err
    assert (tmp_path / "robot_log.jsonl").read_text() == "the live run\n"
    assert _robot_cli(tmp_path, "--replay", str(x), "--log", "robot_log.jsonl", "--force") == 0
    assert (tmp_path / "robot_log.jsonl").read_text().count('"scan_time"') == 3


@pytest.mark.parametrize("where, says", [
    ("DIR", "is a directory"),
    ("/no/dir/x.jsonl", "does not exist"),
    ("/proc/self/attr/current", "/proc"),
    ("/dev/null", "/dev"),
])
def test_log_and_record_outputs_are_checked_before_the_run(tmp_path, capsys, where, says):
    x = tmp_path / "rec.bin"
    _recording(x)
    where = str(tmp_path) if where == "DIR" else where
    for flag in ("--log", "--record"):
        assert _robot_cli(tmp_path, "--replay", str(x), flag, where, "--force") == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) >= 1 and says in err[-1] and flag in err[-1], err
        assert "Traceback" not in "".join(err)


def test_recording_readers_cap_samples_and_refuse_non_finite_times(tmp_path, capsys):
    import struct

    from coil_lab.robot.link import RECORD_MAGIC

    cases = {
        "huge.bin": RECORD_MAGIC + struct.pack("<dI", 0.0, 2 ** 32 - 1),  # claims 2^32-1 samples
        "big.bin": RECORD_MAGIC + struct.pack("<dI", 0.0, 2_000_000) + bytes(10),  # a 2-million-sample scan
        "nan.bin": RECORD_MAGIC + struct.pack("<dI", float("nan"), 1) + bytes([1, 1, 0, 0, 0]),
        "inf.bin": RECORD_MAGIC + struct.pack("<dI", float("inf"), 1) + bytes([1, 1, 0, 0, 0]),
    }
    says = {"huge.bin": "claims 4294967295 samples", "big.bin": "claims 2000000 samples",
            "nan.bin": "not a finite number", "inf.bin": "not a finite number"}
    for name, blob in cases.items():
        (tmp_path / name).write_bytes(blob)
        t0 = time.monotonic()
        assert _robot_cli(tmp_path, "--replay", str(tmp_path / name), "--log", str(tmp_path / f"{name}.jsonl")) == 2
        assert time.monotonic() - t0 < 20
        err = capsys.readouterr().err.strip().splitlines()
        assert says[name] in err[-1], (name, err)
        assert not (tmp_path / f"{name}.jsonl").read_text().count("NaN")


# ---------------------------------------------------------------------- perception: observations unchanged
def _digest_cases():
    from tests.observation_digests import cases

    return cases()


@pytest.mark.slow
@pytest.mark.parametrize("label, world", _digest_cases())
def test_observations_of_a_guide_lap_are_bit_identical(label, world):
    """Every step of a centre-guide lap, on every shipped track (each in its own world) and every paper-format file
    of tests/data/tracks: the observation's sha256 is the committed one (tests/data/observation_digests.json, from
    tests/observation_digests.py, written before perception kept to the car's own stretch), so the shipped models
    and every committed figure stay valid. The Formula Student files lap as they did (three of them have a
    hairpin whose far leg comes into view: there the observation differs, by design)."""
    from tests.observation_digests import DIGESTS, digest

    want = json.loads(DIGESTS.read_text())[label]
    got = digest(label, world)
    if label.startswith("data/") and not label.startswith("data/orig-"):
        assert (got["laps"], got["crash"]) == (want["laps"], want["crash"])
        assert abs(got["steps"] - want["steps"]) <= 0.01 * want["steps"]
    else:
        assert got == want


def test_the_digests_hold_every_shipped_track_and_10_paper_format_ones():
    """20 shipped tracks and 10 paper-format files (6 of the original simulator's, 4 generated in its format), each
    with its committed digest: a track without one would not be checked."""
    from tests.observation_digests import DIGESTS, cases

    labels = [label for label, _ in cases()]
    want = json.loads(DIGESTS.read_text())
    assert set(labels) == set(want)
    assert len([x for x in labels if not x.startswith("data/")]) == 20
    assert len([x for x in labels if x.startswith("data/orig-")]) == 10


def _s_bend(gap: float = 5.0):
    """A loop whose return leg runs back beside its first straight, ``gap`` units centre to centre (2.5 wide: the
    boundaries 2.5 apart): from the first straight, the return leg's left cones are in the sensor's 7.03 units."""
    from coil_lab.tracks import track_from_centre_line

    pts = [(0, 0), (10, 0), (20, 0), (30, 0), (34, gap / 2), (30, gap), (20, gap), (10, gap), (4, gap + 1),
           (0, gap + 6), (0, 20), (20, 26), (45, 20), (48, 0), (45, -10), (20, -13), (-5, -9), (-8, -4)]
    return track_from_centre_line("s-bend", np.array(pts, dtype=float))


def test_the_centre_guide_laps_an_s_bend_with_another_stretch_in_view(monkeypatch):
    """Each side keeps the detected cones of the car's own stretch; the return leg's cones are dropped and counted.
    Without that (a boundary of any length between two detected cones), the left spline joins both legs across the
    grass and the guide hits a cone."""
    import coil_lab.perception.boundary as boundary
    from coil_lab.agents.rollout import rollout
    from coil_lab.env import ConeTrackEnv
    from coil_lab.guides import make_guide

    track = _s_bend()

    def lap():
        dropped = [0]

        def on_step(obs, action, reward, info):
            p = info["perception"]
            dropped[0] += p.left.dropped + p.right.dropped

        env = ConeTrackEnv(tracks=[track], laps=1, world="paper")
        ep = rollout(env, make_guide("centre"), seed=0, on_step=on_step)
        return ep.info, dropped[0]

    info, dropped = lap()
    assert info["laps"] == 1 and info["crash"] is None
    assert dropped > 0  # the return leg was in view, and left out
    monkeypatch.setattr(boundary, "OTHER_STRETCH_ARC", math.inf)
    info, dropped = lap()
    assert info["crash"] == "cone" and dropped == 0


# ---------------------------------------------------------------------- the lidar keeps to the car's own stretch
def _lidar_rotation(track, pose, scale, radius, n=360):
    """One whole rotation of a 360-sample lidar at the car's centre, at ``pose`` (simulated units), as the link gets it."""
    from coil_lab.robot.virtual import raycast

    cones = np.vstack([track.left, track.right]) * scale
    d = raycast((pose[0] * scale, pose[1] * scale), pose[2], cones, np.full(len(cones), radius), n, 12.0)
    return [(47, 360.0 * i / n, v * 1000.0 if np.isfinite(v) else 0.0) for i, v in enumerate(d)]


def _lidar_setup(world: str = "paper"):
    from coil_lab.env.worlds import world_config
    from coil_lab.robot.cones import ConeDetector, ConeDetectorConfig

    env = world_config(world)
    scale = 0.15  # the paper robot's 0.15 m/s at 1 unit/s: the link's default
    radius = env.sim.cone_radius * scale
    # as the link builds its detector
    det = ConeDetector(ConeDetectorConfig(cone_radius_m=radius, max_range_m=1.5 * env.sensor.range * scale))
    return env, scale, radius, det


def _no_rule(monkeypatch):
    """The link's cone detector as it was: a cone no chain reaches goes to a side by the sign of y."""
    import functools

    import coil_lab.robot.cones as cones

    monkeypatch.setattr(cones, "_classify_by_side", functools.partial(cones._classify_by_side,
                                                                      drop_unreached=False))


@pytest.mark.parametrize("rule", [True, False])
def test_each_rotation_of_a_guide_lap_keeps_the_lidars_sides_to_the_cars_own_stretch(monkeypatch, rule):
    """The S-bend (its return leg within the sensor's 7.03 units of the first straight), every third pose of a
    centre-guide lap, each seen by a whole lidar rotation through the link's cone detector. Each side's cones in
    the perception's view, matched to the track's cones, are one run of that side's boundary (no index gap over 3:
    a missed cone or two) and on their own side. Without the rule (an unreached cone by the sign of y) the return
    leg's cones join a side at hundreds of poses."""
    from scipy.spatial import cKDTree

    from coil_lab.agents.rollout import rollout
    from coil_lab.env import ConeTrackEnv
    from coil_lab.guides import make_guide

    if not rule:
        _no_rule(monkeypatch)
    env, scale, radius, det = _lidar_setup()
    track = _s_bend()
    poses = []
    rollout(ConeTrackEnv(tracks=[track], laps=1, world="paper"), make_guide("centre"), seed=0,
            on_step=lambda obs, action, reward, info: poses.append(info["perception"].pose))
    truth = np.vstack([track.left, track.right])
    side_of = np.r_[np.zeros(len(track.left), int), np.ones(len(track.right), int)]
    index_of = np.r_[np.arange(len(track.left)), np.arange(len(track.right))]
    tree = cKDTree(truth)
    mixed = wrong = dropped = 0
    for x, y, h in poses[::3]:
        cones = det.detect(_lidar_rotation(track, (x, y, h), scale, radius))
        dropped += cones.other_stretch
        for side, found in ((0, cones.left), (1, cones.right)):
            p = found / scale
            p = p[(np.hypot(*p.T) <= env.sensor.range) & (np.abs(np.arctan2(p[:, 1], p[:, 0])) <= math.radians(env.sensor.fov_deg))]
            if not len(p):
                continue
            c, s = math.cos(h), math.sin(h)
            dist, j = tree.query(np.column_stack([x + p[:, 0] * c - p[:, 1] * s, y + p[:, 0] * s + p[:, 1] * c]))
            assert dist.max() < 0.2  # every cone found is a cone of the track
            wrong += int((side_of[j] != side).sum())
            k = np.unique(index_of[j[side_of[j] == side]])
            if len(k) > 1:
                gaps = np.diff(np.r_[k, k[0] + (len(track.left), len(track.right))[side]])
                mixed += int((gaps > 3).sum() > 1)  # more than the one gap round the rest of the loop
    if rule:
        assert mixed == 0 and wrong == 0 and dropped > 0
    else:
        assert mixed > 100 and dropped == 0


@pytest.mark.parametrize("rule", [True, False])
def test_the_centre_guide_drives_the_s_bend_from_lidar_rotations(monkeypatch, rule):
    """The car of the simulator, steered by the centre guide on what a whole lidar rotation shows through the link's
    cone detector and perception (a new rotation every 6 steps: 5.5 Hz), laps the S-bend with the rule; without it
    the return leg's cones pull the left boundary over and it leaves the road before the end of the leg."""
    from coil_lab.env import ConeTrackEnv
    from coil_lab.guides import make_guide
    from coil_lab.perception import BoundaryPerception

    if not rule:
        _no_rule(monkeypatch)
    env_config, scale, radius, det = _lidar_setup()
    track = _s_bend()
    env = ConeTrackEnv(tracks=[track], laps=1, world="paper")
    env.reset(seed=0)
    perception, guide = BoundaryPerception(env_config.sensor), make_guide("centre")
    guide.reset()
    action, dropped = 0.0, 0
    for step in range(20000):
        if step % 6 == 0:
            cones = det.detect(_lidar_rotation(track, env.world.pose, scale, radius))
            dropped += cones.other_stretch
            p = perception.perceive_points((0.0, 0.0, 0.0), cones.left / scale, cones.right / scale)
            action = float(guide.act(p.observation, {"perception": p}))
        _, _, term, trunc, info = env.step(np.array([action], np.float32))
        if term or trunc:
            break
    if rule:
        assert info["laps"] == 1 and info["crash"] is None and dropped > 0
    else:
        assert info["crash"] is not None and info["laps"] == 0


def test_the_link_counts_the_cones_of_another_stretch(tmp_path):
    """Through the robot link's own path (virtual robot in lockstep, its RPLidar bytes, UDP commands) on an S-bend
    whose return leg, 6 units beside the first straight, is in view: 30 s of driving, no crash, the dropped cones
    summed in the link's ``other_stretch`` and the rotations with any in ``other_stretch_scans``. (The 5-unit
    S-bend's hairpin is too tight for the lidar's left/right chains, with or without the rule: its apex puts the
    outer boundary ahead of the car on both sides of its heading.)"""
    from coil_lab.env.worlds import world_config
    from coil_lab.robot.transfer import drive_attempt
    from coil_lab.robot.virtual import LidarSimConfig

    r = drive_attempt("guide:centre", _s_bend(6.0), world_config("paper"), lidar=LidarSimConfig(scan_hz=5.5),
                      laps=1, max_time=30.0)
    link = r["link"]
    assert r["crash"] is None and link["errors"] == 0 and link["blind_stops"] == 0
    assert link["other_stretch"] > 0 and 0 < link["other_stretch_scans"] <= link["cycles"]


# ---------------------------------------------------------------------- validation says where
def _cli(*argv):
    """``python main.py ARGV`` in this process: (exit code, stdout, stderr)."""
    import contextlib
    import io

    from coil_lab.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(list(argv))
        except SystemExit as exc:
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


_OTHER = re.compile(r"another stretch of the track in view (?:from (\d+\.\d) to )?(\d+\.\d) m along the lap, near "
                    r"\(-?\d+\.\d, -?\d+\.\d\): (left|right) cone \d+ \(-?\d+\.\d, -?\d+\.\d\) is (\d+\.\d) m away, "
                    r"within the sensor's 7\.03 m \(±60°\), but \d+\.\d m along the \3 boundary")


def test_validation_warns_where_another_stretch_is_in_view_naming_the_place():
    """The S-bend: a warning for each stretch where perception leaves another stretch's cones out, naming the
    car's own cone, the distance along the lap, x, y, the other stretch's cone and how far it is (within the
    sensor's 7.03 m). Every step of a guide lap where the perception did leave cones out lies in a warned stretch."""
    from coil_lab.agents.rollout import rollout
    from coil_lab.env import ConeTrackEnv
    from coil_lab.guides import make_guide
    from coil_lab.tracks import inspect_track

    track = _s_bend()
    errors, warnings = inspect_track(track)
    others = [w for w in warnings if w.code == "other_stretch"]
    assert errors == [] and others and all(w.severity == "warning" for w in others)
    stretches = []
    for w in others:
        m = _OTHER.search(w.message)
        assert m and re.fullmatch(r"(left|right) cone \d+", w.location), w.message
        assert w.location.split()[0] == m.group(3) and float(m.group(4)) <= 7.04
        first, last = float(m.group(1) or m.group(2)), float(m.group(2))
        stretches.append((first, last) if first <= last else (first, last + track.length))  # one over the start
    dropped_at = []

    def on_step(obs, action, reward, info):
        p = info["perception"]
        if p.left.dropped or p.right.dropped:
            dropped_at.append(info["distance"] % track.length)

    rollout(ConeTrackEnv(tracks=[track], laps=1, world="paper"), make_guide("centre"), seed=0, on_step=on_step)
    assert dropped_at
    for d in dropped_at:  # the car is near the centre line: within a couple of metres of a warned stretch
        assert any(a - 2.0 <= d + shift <= b + 2.0 for a, b in stretches for shift in (0, track.length)), d


def test_validate_and_import_warn_of_a_hairpins_far_leg_and_shipped_tracks_of_nothing(tmp_path):
    """A Formula Student file whose hairpin's far leg is in view: `tracks validate` and `tracks import` say it on
    stderr, one line naming the place, and the track is valid. No shipped track and no paper-format file has one."""
    from coil_lab.env.track_rules import world_track_rules
    from coil_lab.tracks import inspect_track, load_track, read_track_file
    from coil_lab.tracks.library import track_sets

    path = ROOT / "tests" / "data" / "tracks" / "eufs-Hairpin_02_03_2023.csv"
    for argv in (("tracks", "validate", str(path)), ("tracks", "import", str(path), "-o", str(tmp_path / "h.json"))):
        rc, stdout, stderr = _cli(*argv)
        lines = [line for line in stderr.splitlines() if "another stretch" in line]
        assert rc == 0 and len(lines) == 1, (argv, stdout, stderr)
        assert lines[0].startswith(f"warning: {path}: right cone ") and _OTHER.search(lines[0])
    sets = track_sets()
    for names, world in ((sets["train"] + sets["test"], "paper"), (sets["classic-train"] + sets["classic-test"],
                                                                    "classic")):
        for name in names:
            assert "other_stretch" not in {w.code for w in inspect_track(load_track(name), world_track_rules(world))[1]}
    for f in sorted((ROOT / "tests" / "data" / "tracks").glob("orig-*.csv")):
        assert "other_stretch" not in {w.code for w in inspect_track(read_track_file(f))[1]}, f.name


def test_validation_and_perception_use_the_same_stretch_rule():
    from coil_lab.perception.boundary import OTHER_STRETCH_ARC
    from coil_lab.tracks.validate import TrackRules

    assert TrackRules().other_stretch_arc == OTHER_STRETCH_ARC
