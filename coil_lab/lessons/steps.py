"""``python main.py lesson N --headless``: each lesson's steps without a window, printing what a student should see.

``quick=True`` is the test budget (seconds); the default is the class budget
(each lesson's README gives its measured wall-clock). Figures and runs go to
``out`` (default ``runs/lessons/NN``). Training goes through the ordinary
``train`` command, so what a lesson runs is what its README tells students
to type.
"""

from __future__ import annotations

import csv
import math
import re
import shutil
from pathlib import Path

import numpy as np

from coil_lab.agents import load_policy
from coil_lab.agents.bc import collect_demos, save_demos, train_bc
from coil_lab.agents.evaluate import evaluate
from coil_lab.agents.listening import EpisodeListener
from coil_lab.agents.rollout import Rollout
from coil_lab.cli.entry import main
from coil_lab.env import ConeTrackEnv, EnvConfig
from coil_lab.guides import CentreGuide, guide_from_spec
from coil_lab.lessons.catalog import get_lesson, world_of_model
from coil_lab.lessons.checks import _drive, _env, _Fn, scan_points
from coil_lab.lessons.student import CheckError, NotYet, load_exercise
from coil_lab.perception import observation_labels


def _say(text: str = "") -> None:
    print(text, flush=True)


def _cli(*argv: str) -> int:
    _say("$ python main.py " + " ".join(argv))
    code = main(list(argv))
    if code:
        raise RuntimeError(f"`python main.py {' '.join(argv)}` failed with exit code {code}")
    return code


def _row(name, ep, env) -> str:
    info = ep.info
    t = f"{sum(info['paper_lap_times']):7.1f} s" if info["is_success"] else "      -  "
    what = "finished" if info["is_success"] else (f"crash ({info['crash']})" if info["crash"] else "time out")
    return f"{name:<22} {what:<20} {info['distance']:7.1f} m {t}  {ep.reward:8.1f}"


def _student(lesson: int, name: str):
    """The student's exercise function if it loads and runs, else None (headless steps never fail on it)."""
    try:
        return getattr(load_exercise(get_lesson(lesson).exercise_path), name, None)
    except (NotYet, CheckError):
        return None


def _load(spec: str):
    """A driver for the paper world: guides as they are; a model file only if it was trained in this world."""
    if spec.endswith((".zip", ".skops")):
        world = world_of_model(spec.removeprefix("bc:"))
        if world != "paper":
            raise ValueError(f"{spec} was trained in the {world} world, not the paper world")
    return load_policy(spec)


def _plt():
    import matplotlib  # noqa: PLC0415 - heavy: matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - heavy: matplotlib

    return plt


# ---------------------------------------------------------------- 1
def lesson_1(out: Path, quick: bool) -> None:
    class Straight:
        name = "straight ahead"

        def act(self, o, i):
            return 0.0

    _say("One lap of lagoon, three drivers. The reward's three objectives, added up over the episode:")
    _say(f"{'driver':<22} {'outcome':<20} {'distance':>9} {'time':>8}  {'reward':>8}   survival  speed  smoothness")
    for name, driver in (("centre guide", CentreGuide()), ("weaving (noisy:0.3)", guide_from_spec("noisy:0.3:1")),
                         ("straight ahead", Straight())):
        env = _env("lagoon")
        terms = {"omega1": 0.0, "omega2": 0.0, "omega3": 0.0}

        def add(o, a, r, info, terms=terms):
            for k in terms:
                terms[k] += info["reward_terms"][k]

        ep = _drive(env, driver, seed=0, on_step=add)
        _say(_row(name, ep, env) + f"   {terms['omega1']:8.1f} {terms['omega2']:6.1f} {terms['omega3']:10.2f}")
    _say("\nSurvival pays for finishing and for each new cone; a crash costs 100. Speed costs 0.8 a second,")
    _say("paid at the finish. Smoothness costs a little at every step the heading changes: weaving pays more.")


# ---------------------------------------------------------------- 2
def lesson_2(out: Path, quick: bool) -> None:
    env = _env("summit")
    ep = _drive(env, CentreGuide(), seed=0, max_steps=450)
    info = ep.info
    p = info["perception"]
    obs = p.observation
    _say(f"After {ep.steps} steps on summit the car sees {len(p.detected)} cones "
         f"({len(env.tracks[0].left) + len(env.tracks[0].right)} on the track).")
    _say("Its observation, 20 numbers (r_n = 2r/7.03 - 1, θ_n = θ/90°):")
    for label, value, r, th in zip(observation_labels(5)[0::2], obs[0::2], p.r, p.theta, strict=False):
        k = list(observation_labels(5)).index(label)
        _say(f"  {label:>8} = {value:+.3f}  ({r:4.2f} m)   {observation_labels(5)[k + 1]:>8} = "
             f"{obs[k + 1]:+.3f}  ({math.degrees(th):+6.1f}°)")
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.6))
    track = env.tracks[0]
    cones = np.vstack([track.left, track.right])
    car = p.car_frame(cones)
    det = np.zeros(len(cones), bool)
    det[np.asarray(p.detected, int)] = True
    nl = len(track.left)
    for sel, colour, name in ((np.arange(len(cones)) < nl, "#1f77b4", "left cones"),
                              (np.arange(len(cones)) >= nl, "#ff9f1c", "right cones")):
        ax.scatter(car[sel & ~det, 1], car[sel & ~det, 0], s=10, c=colour, alpha=0.2)
        ax.scatter(car[sel & det, 1], car[sel & det, 0], s=30, c=colour, edgecolors="k", label=f"{name} (seen)")
    for side in (p.left, p.right):
        if len(side.curve):
            c = p.car_frame(side.curve)
            ax.plot(c[:, 1], c[:, 0], ":", c="grey")
    s = p.car_frame(p.samples_world)
    ax.scatter(s[:, 1], s[:, 0], marker="x", c="crimson", s=50, label="the 10 samples")
    a = np.radians(np.linspace(-60, 60, 40))
    ax.plot(np.r_[0, 7.03 * np.sin(a), 0], np.r_[0, 7.03 * np.cos(a), 0], c="green", lw=0.8, label="field of view")
    ax.add_patch(plt.Rectangle((-0.205, -0.47), 0.41, 0.94, color="k"))
    ax.set_xlim(8, -8)
    ax.set_ylim(-3, 9)
    ax.set_aspect("equal")
    ax.set_xlabel("metres to the left")
    ax.set_ylabel("metres ahead")
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title("what the car sees (its own frame)")
    bx.bar(range(20), obs, color=["#1f77b4"] * 10 + ["#ff9f1c"] * 10)
    bx.set_xticks(range(20), observation_labels(5), rotation=90, fontsize=7)
    bx.set_ylim(-1.05, 1.05)
    bx.set_title("the observation: 20 numbers in [-1, 1]")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "observation.png", dpi=90)
    plt.close(fig)
    _say(f"\nFigure: {out / 'observation.png'}")


# ---------------------------------------------------------------- 3
def lesson_3(out: Path, quick: bool) -> None:
    tracks = ["lagoon"] if quick else ["lagoon", "summit", "harbour"]
    drivers = [("guide:centre", guide_from_spec("centre")), ("guide:racing", guide_from_spec("racing")),
               ("guide:straights", guide_from_spec("straights"))]
    fn = _student(3, "steer")
    if fn is not None:
        drivers.append(("your rule (exercise.py)", _Fn(fn, "steer")))
    for track in tracks:
        env = _env(track)
        length = env.tracks[0].centre_line_length if hasattr(env.tracks[0], "centre_line_length") else None
        _say(f"\n{track}: one lap" + (f", centre line {length:.1f} m" if length else ""))
        _say(f"{'driver':<22} {'outcome':<20} {'distance':>9} {'time':>8}  {'reward':>8}")
        for name, d in drivers:
            try:
                ep = _drive(_env(track), d, seed=0)
            except Exception as exc:  # noqa: BLE001 - the student's rule
                _say(f"{name:<22} failed: {exc}  (python main.py lesson check 3 says why)")
                continue
            _say(_row(name, ep, env))
    _say("\nThe centre guide drives the middle of the track: safe, but it never cuts a corner.")
    _say("guide:straights follows it on straights only, and goes straight on in corners.")


# ---------------------------------------------------------------- 4
def lesson_4(out: Path, quick: bool) -> None:
    from sklearn.neighbors import NearestNeighbors  # noqa: PLC0415 - heavy: sklearn

    tracks = ["brook", "quarry"] if quick else "train"
    demos = collect_demos("centre", tracks=tracks, laps=1, seed=0)
    out.mkdir(parents=True, exist_ok=True)
    save_demos(out / "demos.npz", demos)
    _say(f"Demonstrations: the centre guide drove 1 lap of {len(demos['meta']['tracks'])} training tracks: "
         f"{len(demos['actions']):,} (observation, action) pairs -> {out / 'demos.npz'}")
    res = train_bc(demos, out=out / "bc", n_estimators=10 if quick else 25)
    _say(f"Random Forest fitted: held-out error {res.mse_test:.6f} (normalised units)" if hasattr(res, "mse_test")
         else f"Random Forest fitted: {res}")
    bc = load_policy(str(out / "bc.skops"))
    nn = NearestNeighbors(n_neighbors=1).fit(demos["observations"])
    noise = [(0.0, 0.0), (0.3, 8.0), (0.5, 15.0)]
    trials = 2 if quick else 5
    test = ["lagoon"] if quick else ["lagoon", "summit", "harbour"]
    _say("\nFrom the start line, and pushed off it (shifted across the track and turned), 1 lap of each test track:")
    _say(f"{'start':<18} {'driver':<8} {'laps done':>9} {'crashes':>8}   distance from the nearest demonstrated state")
    for m, deg in noise:
        for name, driver in (("guide", load_policy("guide:centre")), ("BC", bc)):
            done = crashes = 0
            dists = []
            for k in range(trials if m else 1):
                for track in test:
                    cfg = EnvConfig(start_noise_m=m, start_noise_deg=deg, laps=1)
                    env = ConeTrackEnv(tracks=track, config=cfg)
                    seen: list = []
                    ep = _drive(env, driver, seed=k, on_step=lambda o, a, r, i, seen=seen: seen.append(o))
                    done += int(ep.info["is_success"])
                    crashes += int(ep.info["crash"] is not None)
                    dists.append(nn.kneighbors(np.asarray(seen[:300]))[0].mean())
            n = (trials if m else 1) * len(test)
            label = "on the line" if not m else f"±{m} m, ±{deg:.0f}°"
            _say(f"{label:<18} {name:<8} {done:>4} / {n:<3} {crashes:>8}   {np.mean(dists):.3f} (first 300 steps)")
    small = collect_demos("centre", tracks=["brook"], laps=1, seed=0)
    train_bc(small, out=out / "bc_small", n_estimators=5, min_samples_leaf=20)
    clone = load_policy(str(out / "bc_small.skops"))
    nn_small = NearestNeighbors(n_neighbors=1).fit(small["observations"])
    _say(f"\nA clone of fewer demonstrations: 1 lap of brook only ({len(small['actions']):,} pairs), from the start line:")
    for track in test:
        seen: list = []
        ep = _drive(ConeTrackEnv(tracks=track, config=EnvConfig(laps=1)), clone, seed=0,
                    on_step=lambda o, a, r, i, seen=seen: seen.append(o))
        d = nn_small.kneighbors(np.asarray(seen))[0][:, 0]
        what = "laps it" if ep.info["is_success"] else f"crashes after {ep.info['distance']:.1f} m"
        _say(f"  {track:<8} {what:<22} distance from the nearest demonstrated state: mean {d.mean():.3f}, "
             f"last 30 steps {d[-30:].mean():.3f}")
    _say("\nThe clone is as good as the guide where the guide went. Pushed off the line it sees states no")
    _say("demonstration showed (the distance grows), its small errors add up, and it can drift into a cone:")
    _say("compounding error. RL (lessons 5-6) learns from its own mistakes instead.")


# ---------------------------------------------------------------- 5 and 6: training
def _curve(run_dir: Path, window: int) -> list[tuple[int, float, float, int]]:
    """(step, mean reward, mean distance proxy = length, 3-lap episodes) per window of training steps."""
    path = run_dir / "episodes.csv"
    if not path.exists():
        return []
    rows = list(csv.DictReader(path.open()))
    out = []
    last = max((int(r["step"]) for r in rows), default=0)
    for lo in range(0, last + 1, window):
        w = [r for r in rows if lo <= int(r["step"]) < lo + window]
        if w:
            out.append((lo + window, float(np.mean([float(r["reward"]) for r in w])),
                        float(np.mean([int(r["length"]) for r in w])), sum(r["laps"] == "3" for r in w)))
    return out


def _print_curve(name: str, curve) -> None:
    _say(f"{name}: steps up to, mean episode reward, mean episode length (steps), 3-lap episodes")
    for step, rew, length, full in curve:
        _say(f"  {step:>7,}  {rew:8.1f}  {length:8.0f}  {full:3d}")


def _train(method: str, steps: int, out: Path) -> Path:
    for old in (out / f"{method}.run", out / f"{method}.zip", out / f"{method}.json"):  # the lesson's own last run
        if old.is_dir():
            shutil.rmtree(old)
        elif old.exists():
            old.unlink()
    args = ["train", "--method", method, "--steps", str(steps), "--seed", "0", "--preset", "fast",
            "--eval-tracks", "none", "--no-progress", "-o", str(out / method)]
    _cli(*args)
    return out / f"{method}.run"


def _plot_curves(curves: dict, path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.8))
    for name, curve in curves.items():
        if curve:
            ax.plot([c[0] for c in curve], [c[1] for c in curve], marker="o", label=name)
    ax.set_xlabel("training steps")
    ax.set_ylabel("mean episode reward")
    ax.axhline(-100, c="grey", lw=0.5, ls=":")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    _say(f"Figure: {path}")


def _one_lap(spec: str, track: str = "lagoon") -> str:
    env = _env(track)
    try:
        driver = _load(spec)
    except Exception as exc:  # noqa: BLE001 - a model of another world, a missing file
        return f"{spec:<22} not loaded: {str(exc).splitlines()[0][:110]}"
    ep = _drive(env, driver, seed=0)
    return _row(spec, ep, env)


def lesson_5(out: Path, quick: bool, steps: int | None = None) -> None:
    steps = steps or (2048 if quick else 98304)
    run = _train("ppo", steps, out)
    curve = _curve(run, 2048 if quick else 16384)
    _print_curve("\nPPO from scratch (no guide)", curve)
    _plot_curves({"PPO": curve}, out / "learning_curve.png")
    _say("\nEarly vs late, one lap of lagoon (deterministic):")
    _say(f"{'driver':<26} {'outcome':<20} {'distance':>9} {'time':>8}  {'reward':>8}")
    _say(_one_lap(str(out / "ppo.zip")))
    shipped = "models/ppo.zip"
    if world_of_model(shipped) == "paper":
        _say(_one_lap(shipped) + "   (shipped: trained longer)")
    else:
        _say(f"{shipped:<26} trained in the {world_of_model(shipped)} world, not this one: skipped")


def _listening(spec: str, guides: list[str], track: str) -> dict | None:
    env = _env(track)
    try:
        driver = _load(spec)
    except Exception:  # noqa: BLE001 - a model of another world, a missing file
        return None
    listener = EpisodeListener(env.tracks[0], guides, seed=0)
    r = Rollout(env, driver, on_step=listener.on_step)
    listener.start(*r.reset(seed=0))
    r.run()
    s = listener.summary()
    s["finished"] = bool(r.episode.info["is_success"])
    return s


def _print_listening(name: str, s: dict | None) -> None:
    if s is None:
        _say(f"  {name}: could not be loaded in this world")
        return
    st, co = s["straights"], s["corners"]
    pct = (lambda v: "  -  " if v is None else f"{100 * v:4.0f}%")
    _say(f"  {name:<24} within 2° of its guide: straights {pct(st['within'])} (mean gap "
         f"{st['mean_abs_deg'] or 0:4.1f}°), corners {pct(co['within'])} (mean gap {co['mean_abs_deg'] or 0:4.1f}°)"
         + ("" if s["finished"] else "  [did not finish]"))


def _listening_6(spec: str, track: str) -> dict | None:
    """Lesson 6: one lap of ``track`` by ``spec`` with both listening figures (agreement and influence)."""
    env = _env(track)
    try:
        driver = _load(spec)
    except Exception:  # noqa: BLE001 - a model of another world, a missing file
        return None
    listener = EpisodeListener(env.tracks[0], ["centre"], seed=0, driver=driver)
    r = Rollout(env, driver, on_step=listener.on_step)
    listener.start(*r.reset(seed=0))
    r.run()
    rep = listener.report()
    rep["agreement"]["finished"] = bool(r.episode.info["is_success"])
    return rep


def _print_influence(name: str, rep: dict | None) -> None:
    if rep is None:
        return
    inf = rep["influence"]
    if not inf or not inf.get("applicable"):
        _say(f"  {name:<24} influence: not applicable (no guide input)")
        return
    g = inf["per_guide"]["centre"]
    _say(f"  {name:<24} influence of the guide: {g['mean_abs_deg_per_deg'] or 0:.2f}° of steering per degree of "
         f"suggestion (straights {inf['straights']['centre']['mean_abs_deg_per_deg'] or 0:.2f}, corners "
         f"{inf['corners']['centre']['mean_abs_deg_per_deg'] or 0:.2f}); the suggestion replaced by 0 moves the "
         f"steering {g['neutral_mean_abs_deg'] or 0:.1f}°")


def _flip_6(spec: str, track: str) -> None:
    """Lesson 6: the same lap with only the guide's input changed (eval --guide-input)."""
    try:
        rows = {g: evaluate(spec, tracks=track, trials=1, laps=1, workers=1, guide_input=g)["records"][0]
                for g in ("real", "flip")}
    except Exception:  # noqa: BLE001 - a model of another world, a missing file
        return
    for g, r in rows.items():
        how = "completed the lap" if r["success"] else f"crashed ({(r['crash'] or 'time limit').replace('_', ' ')})"
        _say(f"    guide input {'real' if g == 'real' else 'sign flipped':<12}: {how} after {r['steps']} steps, "
             f"reward {r['reward']:.1f}")


def lesson_6(out: Path, quick: bool, steps: int | None = None) -> None:
    steps = steps or (2048 if quick else 98304)
    curves = {}
    for method in ("ppo", "coil"):
        run = _train(method, steps, out)
        curves["COIL" if method == "coil" else "RL (PPO)"] = _curve(run, 2048 if quick else 16384)
    for name, curve in curves.items():
        _print_curve("\n" + name, curve)
    _plot_curves(curves, out / "rl_vs_coil.png")
    _say("\nWhere does the COIL agent follow its guide (agreement), and how much does it use it (influence)? "
         "One lap of summit:")
    drivers = [("your COIL (this run)", str(out / "coil.zip"))]
    if world_of_model("models/coil.zip") == "paper":
        drivers.append(("shipped models/coil.zip", "models/coil.zip"))
    else:
        _say(f"  shipped models/coil.zip: trained in the {world_of_model('models/coil.zip')} world, skipped")
    for name, spec in drivers:
        rep = _listening_6(spec, "summit")
        _print_listening(name, None if rep is None else rep["agreement"])
        _print_influence(name, rep)
    if len(drivers) > 1:
        _say("\nDoes the shipped COIL use its guide? The same lap of summit, only the guide's input changed:")
        _flip_6("models/coil.zip", "summit")
    # your own run of `reproduce --scale quick` if there is one, else the committed one
    report = next((p for p in (Path("results/paper-quick/report.md"), Path("docs/results/paper-quick/report.md"))
                   if p.exists()), None)
    if report is not None:
        _report_6(report)


def _report_6(report: Path) -> None:
    """The reproduction's verdicts with their p-values, and its test of the head start (first 3-lap episode)."""
    full = report.read_text(encoding="utf-8")
    _say(f"\nThe paper-world reproduction ({report}), its verdicts (claim | verdict at α = 0.05 | evidence):")
    text = full.split("## Verdicts", 1)[-1].split("\n## ", 1)[0]
    for line in text.strip().splitlines()[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        _say("  " + " | ".join(cells[:3]))
    steps = full.split("## Steps to the first 3-lap episode", 1)
    if len(steps) == 2:
        section = steps[1].split("\n## ", 1)[0]
        medians = [f"{c[0]} {c[2]}" for c in ([x.strip() for x in row.strip().strip("|").split("|")]
                                              for row in section.splitlines() if row.startswith("| ")) if
                   len(c) > 2 and c[0] not in ("method", "---")]
        p = re.findall(r"p = ([0-9.e-]+)", section)
        if medians and p:
            verdict = "sooner, significantly" if float(p[-1].rstrip(".")) < 0.05 else "not significantly sooner"
            _say(f"  the first 3-lap episode (median steps over the seeds): {', '.join(medians)}; one-sided Welch "
                 f"p = {p[-1].rstrip('.')}: COIL gets there {verdict} (the head start; Figure 6's verdict above is "
                 "about the mean reward, a different claim)")


# ---------------------------------------------------------------- 7
def lesson_7(out: Path, quick: bool) -> None:
    guides = ["guide:centre", "guide:straights", "guide:noisy:0.2", "guide:noisy:0.5", "guide:random"]
    tracks = "lagoon" if quick else "test"
    _say(f"Each guide alone, 1 lap of {'lagoon' if quick else 'each test track'}, {1 if quick else 3} trial(s):")
    _say(f"{'guide':<18} {'completion':>10} {'crashes':>8} {'reward':>9}   within 2° of the centre guide: "
         "straights / corners")
    for g in guides:
        r = evaluate(g, tracks=tracks, trials=1 if quick else 3, laps=1, workers=1)
        o = r["overall"]
        lis = _listening(g, ["centre"], "lagoon") or {}
        st = (lis.get("straights") or {}).get("within")
        co = (lis.get("corners") or {}).get("within")
        pct = (lambda v: "  - " if v is None else f"{100 * v:3.0f}%")
        _say(f"{g:<18} {100 * o['completion_rate']:9.0f}% {100 * o['crash_rate']:7.0f}% {o['reward']['mean']:9.1f}"
             f"   {pct(st)} / {pct(co)}")
    _say("\nTwo guides at once: a driver watched against centre and racing (1 lap of harbour):")
    for spec in ("guide:centre", "guide:racing") + (("models/coil.zip",) if world_of_model("models/coil.zip")
                                                     == "paper" else ()):
        s = _listening(spec, ["centre", "racing"], "harbour")
        if s:
            closest = ", ".join(f"{k} {100 * v:.0f}%" for k, v in s["closest"].items())
            _say(f"  {spec:<18} closest suggestion: {closest}; within 2° of the nearest: {100 * s['within']:.0f}%")
    _say("\nA guide is worth listening to where it is right: straights is right on straights only, a noisy guide")
    _say("is right on average, a random guide never. COIL learns how much weight its input gets, per state.")


# ---------------------------------------------------------------- 8
def lesson_8(out: Path, quick: bool) -> None:
    fn = _student(8, "find_cones")
    _say("A lidar scan of lagoon (720 rays, one every 0.5°), noise-free and with 1 cm and 3 cm of range noise:")
    for noise in (0.0, 0.01, 0.03):
        pts, truth, hits, radius = scan_points("lagoon", 0.3, noise=noise, seed=1)
        line = f"  noise {noise * 100:3.0f} cm: {len(pts):4d} points, {len(truth):2d} cones hit"
        if fn is not None:
            try:
                got = np.asarray(fn(pts, 0.15, radius), float).reshape(-1, 2)
                line += f"; your find_cones finds {len(got)}"
            except Exception as exc:  # noqa: BLE001
                line += f"; your find_cones fails ({type(exc).__name__})"
        _say(line)
    noise = "0,0.01" if quick else "0,0.01,0.03"
    policies = "guide"
    if not quick and world_of_model("models/coil.zip") == "paper":
        policies = "guide,coil"
    _cli("transfer", "--policies", policies, "--track", "lagoon", "--noise-levels", noise,
         "--attempts", "1", "--laps", "1", "--out", str(out / "transfer"))
    _say("Lap times are the robot's seconds at 0.15 m/s; smoothness is on the steering (rad), as Table 3.")


STEPS = {1: lesson_1, 2: lesson_2, 3: lesson_3, 4: lesson_4, 5: lesson_5, 6: lesson_6, 7: lesson_7, 8: lesson_8}
