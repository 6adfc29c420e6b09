"""Learn mode's figures (issue 25): the app's frame time with two learners, and the learners' steps/s beside the
same two trainings run headless side by side; quiet, and busy (two more processes hogging the CPU).

    python benchmarks/learn.py                       # quiet and busy, 30,000 steps a learner
    python benchmarks/learn.py --steps 60000 --only quiet --screenshots docs/screenshots

Prints, per condition: the app's p50 / p95 frame time at the window size (default 1280x720), the learners'
combined steps/s in the app, the same two ``train`` runs side by side headless, and their ratio; and the wall
time to each learner's first 3-lap training episode (fast preset). Runs under the display there is (a real
window under Xvfb: ``xvfb-run -s "-screen 0 1920x1080x24" python benchmarks/learn.py``), else SDL's dummy driver.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _hog(stop_at: float) -> None:
    x = 0
    while time.time() < stop_at:
        x = (x * 31 + 7) % 1000003


def hogs(n: int, seconds: float) -> list:
    procs = [multiprocessing.Process(target=_hog, args=(time.time() + seconds,), daemon=True) for _ in range(n)]
    for p in procs:
        p.start()
    return procs


def headless_pair(steps: int, out: Path) -> float:
    """Two ``train`` runs (coil, ppo) side by side, as learn starts them: their combined steps/s."""
    procs = []
    t0 = time.perf_counter()
    for method in ("coil", "ppo"):
        procs.append(subprocess.Popen([sys.executable, "main.py", "train", "--method", method, "--steps", str(steps),
                                       "--seed", "0", "--eval-tracks", "none", "-o", str(out / method),
                                       "--no-progress"], cwd=ROOT, stdout=subprocess.DEVNULL))
    try:
        for p in procs:
            p.wait()
    finally:  # interrupted: the trainings stop too
        for p in procs:
            if p.poll() is None:
                p.terminate()
                p.wait()
    rates = []
    for method in ("coil", "ppo"):
        state = json.loads((out / f"{method}.run" / "state.json").read_text())
        rates.append(state["steps"] / state["wall_s"])
    print(f"  headless side by side: {sum(rates):,.0f} steps/s ({' + '.join(f'{r:,.0f}' for r in rates)}), "
          f"{time.perf_counter() - t0:.0f} s with start-up", flush=True)
    return sum(rates)


def in_app(steps: int, out: Path, size, screenshots: str | None, tag: str) -> dict:
    import pygame

    from coil_lab.app.learn_mode import LearnApp, LearnOptions
    from coil_lab.cli.entry import build_parser
    from coil_lab.cli.learn import learner_specs

    args = build_parser().parse_args(["learn", "--steps", str(steps), "--out", str(out), "--eval-tracks", "none"])
    app = LearnApp(LearnOptions(specs=learner_specs(args), size=size))
    t0 = time.perf_counter()
    first: dict = {}
    shot_at = {20.0, 60.0, 120.0}
    try:
        while app.running and app.training:
            dt = app._clock.tick(app.options.fps) / 1000.0
            app.frame(min(dt, 0.1))
            now = time.perf_counter() - t0
            for h in app.handles:
                if h.first_success is not None and h.name not in first:
                    first[h.name] = now
            for s in sorted(shot_at):
                if screenshots and now >= s:
                    path = Path(screenshots) / f"learn-{size[0]}x{size[1]}-{int(s)}s{tag}.png"
                    pygame.image.save(app.screen, str(path))
                    shot_at.discard(s)
        if screenshots:  # the last frame: every learner done, the first 3-lap episodes marked
            app.draw()
            pygame.image.save(app.screen, str(Path(screenshots) / f"learn-{size[0]}x{size[1]}-end{tag}.png"))
        rates = [h.steps / max(1e-9, h.weights["wall_s"]) for h in app.handles if h.weights]
        frames = sorted(app.frame_ms[60:])  # after start-up
        gaps = sorted(app.frame_gaps_ms[60:])
    finally:
        app.close()
    p50 = frames[len(frames) // 2] if frames else float("nan")
    p95 = frames[int(len(frames) * 0.95)] if frames else float("nan")
    gap95 = gaps[int(len(gaps) * 0.95)] if gaps else float("nan")
    print(f"  in the app: frame time (the work of a frame) p50 {p50:.1f} ms, p95 {p95:.1f} ms; time between "
          f"frames p95 {gap95:.1f} ms at 30 fps ({len(frames)} frames at {size[0]}x{size[1]}); learners "
          f"{sum(rates):,.0f} steps/s ({' + '.join(f'{r:,.0f}' for r in rates)})", flush=True)
    for name, t in first.items():
        print(f"  {name}: first 3-lap training episode {t:.0f} s after the command", flush=True)
    return {"p50": p50, "p95": p95, "gap95": gap95, "steps_per_s": sum(rates), "first": first}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=30_000)
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--only", choices=["quiet", "busy"])
    ap.add_argument("--screenshots", help="a folder: screenshots at 20, 60 and 120 s")
    a = ap.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # stopped: the finally blocks end the trainings
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    size = tuple(int(v) for v in a.size.split("x"))
    print(f"load before: {os.getloadavg()[0]:.1f} (1-min average) on {os.cpu_count()} cores; "
          f"display: {os.environ.get('DISPLAY') or os.environ.get('SDL_VIDEODRIVER')}")
    for cond in ("quiet", "busy"):
        if a.only and cond != a.only:
            continue
        print(f"{cond}:", flush=True)
        with tempfile.TemporaryDirectory() as tmp:
            hog = hogs(2, 3600) if cond == "busy" else []
            try:
                alone = headless_pair(a.steps, Path(tmp) / "headless")
                live = in_app(a.steps, Path(tmp) / "app", size, a.screenshots, "" if cond == "quiet" else "-busy")
            finally:
                for p in hog:
                    p.terminate()
        print(f"  ratio app / headless: {live['steps_per_s'] / alone:.2f}; load average now "
              f"{os.getloadavg()[0]:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
