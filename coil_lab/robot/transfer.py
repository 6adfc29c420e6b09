"""The transfer experiment (the paper's Table 3): each driver drives the virtual robot through the real bytes.

Every attempt starts a :class:`~coil_lab.robot.virtual.VirtualRobot` in
lockstep (or, with ``real_time``, in real time) on loopback ports and a :class:`~coil_lab.robot.link.RobotLink`
reading its emulated RPLidar and sending it authenticated UDP commands: the
same code path as a real robot, only the physics are simulated. Lap time is
in the robot's seconds; smoothness is the paper's robot measure (§3.2): the
mean |δ − δ̄| of the steering angle δ (radians) against its exponentially
weighted moving average δ̄ (α of the world's reward config), over the
attempt's control steps. Lidar noise levels show how each driver degrades.
"""

from __future__ import annotations

import dataclasses
import math
import os
import threading

import numpy as np

from coil_lab.agents.loading import load_policy
from coil_lab.robot.command import CommandSender
from coil_lab.robot.config import RobotConfig, world_for
from coil_lab.robot.lidar import RPLidar
from coil_lab.robot.link import RobotLink
from coil_lab.robot.virtual import LidarSimConfig, VirtualRobot

PAPER_TABLE3 = {  # method: (mean smoothness, mean lap time s), the paper's Table 3 (real robot)
    "guide": (0.265, 43.67),
    "bc": (0.104, 43.32),
    "ppo": (0.102, 40.14),
    "coil": (0.082, 39.53),
}
SHORT_NAMES = {"guide": "guide:centre", "bc": "models/bc.skops", "ppo": "models/ppo.zip", "coil": "models/coil.zip"}


def steering_smoothness(steering_deg, alpha: float) -> float:
    """Mean |δ − δ̄| (radians), δ̄ ← α·δ + (1 − α)·δ̄ after each step, δ̄ starting at the first δ."""
    d = np.radians(np.asarray(steering_deg, dtype=float))
    if not len(d):
        return float("nan")
    bar = d[0]
    total = 0.0
    for x in d.tolist():
        total += abs(x - bar)
        bar = alpha * x + (1.0 - alpha) * bar
    return total / len(d)


def drive_attempt(policy: str, track, env_config=None, robot=None, lidar=None, laps: int = 1, seed: int = 0,
                  max_time: float | None = None, wall_limit_s: float | None = None, real_time: bool = False) -> dict:
    """One attempt: a fresh virtual robot (lockstep, or ``real_time``; loopback) driven by ``policy`` for
    ``laps`` laps."""
    env_config = env_config or world_for(policy=policy)
    robot = (robot or RobotConfig()).resolved(env_config)
    lidar = dataclasses.replace(lidar or LidarSimConfig(), seed=seed)
    key = os.urandom(32)
    if max_time is None:
        max_time = 3.0 * laps * track.length / env_config.sim.speed
    if wall_limit_s is None:
        wall_limit_s = max_time + 30.0 if real_time else 600.0
    vr = VirtualRobot(track, env_config, robot.scale, key, lidar, lidar_port=0, cmd_url="udp://127.0.0.1:0",
                      lockstep=not real_time, max_speed=robot.max_speed, max_yaw_rate=robot.max_yaw_rate)
    done = threading.Event()
    error: list = []

    def sim():
        try:
            vr.run(max_time=max_time, laps=laps)
        except Exception as exc:  # noqa: BLE001 - reported in the result
            error.append(exc)
        finally:
            done.set()

    thread = threading.Thread(target=sim, name="virtual-robot", daemon=True)
    driver = load_policy(policy)
    link = port = None
    try:
        thread.start()
        port = RPLidar(vr.lidar_url, timeout=0.01)
        port.get_samplerate()
        port.start_scan()
        sender = CommandSender(f"udp://127.0.0.1:{vr.cmd_address[1]}", key)
        if not sender.connect(timeout=5.0):
            raise RuntimeError("the virtual robot did not answer the command handshake")
        link = RobotLink(driver, env_config, robot, sender, suggest=False)
        summary = link.run(port, max_time=wall_limit_s, stop_event=done)
    finally:
        done.set()
        thread.join(timeout=5)
        if link is not None:
            link.close_lidar()
        elif port is not None:
            port.close()
        vr.close()
    if error:
        raise error[0]
    alpha = env_config.reward.ewma_alpha
    return {"policy": policy, "seed": seed, "laps": vr.laps, "lap_times": [round(t, 3) for t in vr.lap_times],
            "crash": vr.crash, "time": round(vr.time, 3), "complete": vr.laps >= laps,
            "smoothness": steering_smoothness(vr.steering_log, alpha), "link": summary,
            "decoder": link.decoder_stats(), "scale": robot.scale, "speed": robot.speed}


def transfer(policies, track, noise_levels=(0.0,), attempts: int = 3, laps: int = 1, robot=None, lidar=None,
             world: str | None = None, progress=None, real_time: bool = False) -> dict:
    """Every policy x noise level x attempt; per (policy, noise) mean lap time and mean smoothness."""
    rows = []
    for name in policies:
        spec = SHORT_NAMES.get(name, name)
        env = world_for(world, spec)
        for noise in noise_levels:
            cfg = dataclasses.replace(lidar or LidarSimConfig(), noise_m=float(noise))
            runs = [drive_attempt(spec, track, env, robot, cfg, laps, seed=k, real_time=real_time)
                    for k in range(attempts)]
            laps_t = [t for r in runs for t in r["lap_times"]]
            row = {"policy": name, "spec": spec, "noise_m": float(noise), "attempts": attempts,
                   "completed": sum(r["complete"] for r in runs), "crashes": sum(r["crash"] is not None for r in runs),
                   "lap_time": float(np.mean(laps_t)) if laps_t else None,
                   "smoothness": float(np.nanmean([r["smoothness"] for r in runs])),
                   "latency_ms_p99": max(r["link"]["latency_ms_p99"] for r in runs),
                   "watchdog_stops": sum(r["link"]["watchdog_stops"] for r in runs),
                   "bad_samples": sum(r["decoder"]["bad_samples"] for r in runs), "runs": runs}
            rows.append(row)
            if progress:
                progress(row)
    return {"track": track.name, "attempts": attempts, "laps": laps, "noise_levels": list(noise_levels),
            "real_time": real_time, "rows": rows, "paper_table3": PAPER_TABLE3}


def format_report(result: dict) -> str:
    lines = [f"# Transfer: drivers on the virtual robot, track {result['track']}",
             "",
             f"{result['attempts']} attempts x {result['laps']} lap(s) per driver and lidar noise level, through "
             "the RPLidar byte protocol and authenticated UDP commands on loopback, "
             + ("in real time. " if result.get("real_time") else "in lockstep. ")
             + "Paper: its Table 3 (real robot).",
             "",
             "| driver | lidar noise (m) | completed | crashes | mean lap time (s) | mean smoothness | "
             "paper lap time (s) | paper smoothness |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in result["rows"]:
        paper = PAPER_TABLE3.get(r["policy"], (None, None))
        lt = "-" if r["lap_time"] is None else f"{r['lap_time']:.2f}"
        sm = "-" if r["smoothness"] is None or math.isnan(r["smoothness"]) else f"{r['smoothness']:.3f}"
        lines.append(f"| {r['policy']} | {r['noise_m']:g} | {r['completed']}/{r['attempts']} | {r['crashes']} | {lt} | "
                     f"{sm} | {paper[1] if paper[1] else '-'} | {paper[0] if paper[0] else '-'} |")
    lines += ["", "Smoothness: mean |δ − EWMA(δ)| of the steering angle in radians (§3.2). Lap times are the "
              "robot's seconds at its speed; the paper's track and scale differ, so compare the ordering, "
              "not the seconds."]
    return "\n".join(lines) + "\n"
