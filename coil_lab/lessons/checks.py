"""``python main.py lesson check N``: does the student's exercise work? Plain words either way.

Each ``check_N(student, report)`` gets the student's file loaded in a child
process (:class:`~coil_lab.lessons.sandbox.Student`): ``student.function(name)``
is a callable whose answers come back as plain values, which the check, here
in the grader's process, tests for type, shape and value. It tries the
student's code on a few worked cases first (where a wrong answer is easy to
explain, and with several values of each parameter, so a hard-coded constant
fails), then on the real thing: the environment's own numbers, a lap of every
track the lesson asks for, a real lidar scan. The first problem raises
:class:`~coil_lab.lessons.student.NotYet` with what was expected, what came
back and a hint; every part that passed is added to ``report.lines``.
"""

from __future__ import annotations

import math

import numpy as np

from coil_lab.agents.bc import ForestWalker, collect_demos
from coil_lab.agents.listening import ListeningMeter
from coil_lab.agents.rollout import Rollout
from coil_lab.env import ConeTrackEnv, EnvConfig, GuideObservation
from coil_lab.env.config import world_config
from coil_lab.guides import CentreGuide, NoisyGuide, guide_from_spec
from coil_lab.lessons.sandbox import attribute, method
from coil_lab.lessons.student import NotYet, as_float, as_points, as_vector, call
from coil_lab.robot.virtual import raycast
from coil_lab.tracks import load_track

MAX_STEER_DEG = world_config("paper").sim.car.max_steer_deg  # the lessons' world's steering limit (80)
TRAIN_TRACKS = ("brook", "delta", "fjord", "heron", "quarry", "willow", "maple")  # tracks/sets.json "train"
TEST_TRACKS = ("lagoon", "summit", "harbour")  # tracks/sets.json "test"


def _env(track: str, laps: int = 1):
    return ConeTrackEnv(tracks=track, laps=laps)


def _drive(env, driver, seed: int = 0, max_steps: int | None = None, on_step=None):
    """Drive one episode (or ``max_steps`` steps) with the library's rollout loop; the Episode."""
    r = Rollout(env, driver, on_step=on_step)
    r.reset(seed=seed)
    n = 0
    while not r.done and (max_steps is None or n < max_steps):
        r.step()
        n += 1
    return r.episode


class _Fn:
    """A student's steering function as a driver."""

    name = "your rule"

    def __init__(self, fn, what: str) -> None:
        self.fn, self.what = fn, what

    def act(self, observation, info):
        value = as_float(call(self.fn, observation, what=self.what), self.what)
        return float(np.clip(value, -MAX_STEER_DEG, MAX_STEER_DEG))


# ---------------------------------------------------------------- lesson 1: survival and speed
def check_1(student, report) -> None:
    survival = student.function("survival")
    speed = student.function("speed")
    cases = [
        ((True, False, 0), 70.0, "a finished episode with no new cones earns the finish bonus, 70"),
        ((False, True, 0), -100.0, "a crash costs 100: the value is negative"),
        ((False, False, 4), 10.0, "each new cone earns 2.5, so 4 new cones earn 10"),
        ((True, False, 40), 170.0, "finished with 40 new cones: 70 + 40 × 2.5"),
        ((False, True, 12), -70.0, "a crash after 12 new cones: −100 + 12 × 2.5"),
    ]
    for args, want, hint in cases:
        got = as_float(call(survival, *args, what=f"survival{args}"), f"survival{args}")
        if abs(got - want) > 1e-6:
            raise NotYet(f"survival(finished={args[0]}, crashed={args[1]}, new_cones={args[2]}) returned "
                         f"{got:g}, expected {want:g}: {hint}.")
    report.lines.append("survival() gives the right value in 5 worked cases")
    for args, want, hint in [((True, 40.0), -32.0, "a finished episode pays 0.8 per second: −0.8 × 40"),
                             ((False, 40.0), 0.0, "the time is only paid when the episode is finished"),
                             ((True, 0.0), 0.0, "no time, no cost")]:
        got = as_float(call(speed, *args, what=f"speed{args}"), f"speed{args}")
        if abs(got - want) > 1e-6:
            raise NotYet(f"speed(finished={args[0]}, T={args[1]:g}) returned {got:g}, expected {want:g}: {hint}.")
    report.lines.append("speed() gives the right value in 3 worked cases")

    class Straight:
        name = "straight ahead"

        def act(self, observation, info):
            return 0.0

    for driver, label in ((CentreGuide(), "the centre guide's lap of lagoon"), (Straight(), "a crash on lagoon")):
        env = _env("lagoon")
        totals = {"omega1": 0.0, "omega2": 0.0, "new_cones": 0.0}

        def add(obs, action, reward, info, totals=totals):
            for k in totals:
                totals[k] += info["reward_terms"][k]

        ep = _drive(env, driver, on_step=add)
        info = ep.info
        finished, crashed = bool(info["is_success"]), info["crash"] is not None
        cones = int(round(totals["new_cones"] / 2.5))
        T = info["time"] * env.config.sim.paper_clock
        s = as_float(call(survival, finished, crashed, cones, what="survival"), "survival")
        v = as_float(call(speed, finished, T, what="speed"), "speed")
        if abs(s - totals["omega1"]) > 1e-3 or abs(v - totals["omega2"]) > 1e-3:
            raise NotYet(f"on {label} (finished={finished}, crashed={crashed}, {cones} new cones, T={T:.1f} s) "
                         f"the environment paid survival {totals['omega1']:.1f} and speed {totals['omega2']:.1f}; "
                         f"your functions give {s:.1f} and {v:.1f}.")
        report.lines.append(f"matches the environment on {label}: survival {s:.1f}, speed {v:.1f}")


# ---------------------------------------------------------------- lesson 2: the observation
_VIEW = 7.03125  # the paper world's sensor range, m


def _encode_want(points, theta=np.arctan2, clip=True):
    """Lesson 2's observation of ``points`` (car frame), as the lab computes it."""
    r = 2 * np.hypot(points[:, 0], points[:, 1]) / _VIEW - 1
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.degrees(theta(points[:, 1], points[:, 0]) if theta is np.arctan2 else theta(points[:, 1] / points[:, 0]))
    out = np.column_stack([r, t / 90]).ravel()
    return np.clip(out, -1, 1) if clip else out


def _encode_mistake(got, points, what) -> str | None:
    """None when ``got`` is right for ``points``, else the mistake in plain words."""
    want = _encode_want(points)
    if np.allclose(got, want, atol=1e-3):
        return None
    if np.allclose(got, np.concatenate([want[0::2], want[1::2]]), atol=1e-3):
        return ("your numbers are right but in the wrong order: the observation interleaves them, "
                "[r1, θ1, r2, θ2, ...], not all the r's and then all the θ's")
    flipped = want.copy()
    flipped[1::2] *= -1
    if np.allclose(got, flipped, atol=1e-3) and np.abs(want[1::2]).max() > 1e-3:
        return (f"for {what} your θ has the wrong sign: θ is positive to the LEFT (y points left), "
                f"so θ = degrees(arctan2(y, x)), not arctan2(−y, x)")
    radians = _encode_want(points).copy()
    radians[1::2] = np.clip(np.arctan2(points[:, 1], points[:, 0]) / 90, -1, 1)
    if np.allclose(got, radians, atol=1e-3):
        return f"for {what} your θ looks like radians: convert it to degrees before dividing by 90"
    arctan = _encode_want(points, theta=np.arctan)
    if np.allclose(got[0::2], want[0::2], atol=1e-3) and np.allclose(np.nan_to_num(got[1::2]),
                                                                      np.nan_to_num(arctan[1::2]), atol=1e-3):
        return (f"for {what} your θ is wrong behind the car: np.arctan(y / x) cannot tell a point behind "
                "from one ahead (and divides by zero beside the car); use np.arctan2(y, x)")
    unclipped = _encode_want(points, clip=False)
    if np.allclose(got, unclipped, atol=1e-3):
        return f"for {what} some numbers are outside [-1, 1]: clip every number to [-1, 1] (np.clip)"
    inside = np.abs(unclipped) <= 1
    if np.allclose(got[inside], want[inside], atol=1e-3):
        wrong = ~np.isclose(got, want, atol=1e-3)
        names = [n for n, w in (("r", wrong[0::2].any()), ("θ", wrong[1::2].any())) if w]
        return (f"for {what} your {' and '.join(names)} numbers outside [-1, 1] are not clipped right: clip every "
                "number, r and θ, to [-1, 1] (np.clip on the whole observation)")
    return (f"for {what} you returned {np.round(got[:4], 3).tolist()}..., expected {np.round(want[:4], 3).tolist()}"
            "...: check r_n = 2r/VIEW_RANGE − 1 and θ_n = θ/90°")


def check_2(student, report) -> None:
    encode = student.function("encode")
    hint = " (the observation is flat: [r1, θ1, r2, θ2, ...], 10 samples × (r, θ))"

    def run(points, what):
        return as_vector(call(encode, np.asarray(points, dtype=float), what=what), what, 20, hint)

    cases = [(np.tile([[_VIEW / 2, 0.0]], (10, 1)), "10 points 3.5 m straight ahead"),
             (np.tile([[0.0, 2.0]], (10, 1)), "10 points 2 m to the left (θ = +90°)"),
             (np.tile([[0.5, -1.5]], (10, 1)), "10 points ahead and to the right"),
             (np.tile([[-20.0, 0.0]], (10, 1)), "10 points 20 m behind"),
             (np.array([[-1.0, 1.0]] * 5 + [[-0.5, -2.0]] * 5), "points behind the car, left and right"),
             (np.array([[1.0 * k, 0.5 * k] for k in range(1, 11)]), "10 different points")]
    def run_one(answer):
        return as_vector(answer, "encode", 20, hint)

    for points, what in cases:
        mistake = _encode_mistake(run(points, f"encode({what})"), points, what)
        if mistake:
            raise NotYet(mistake)
    report.lines.append(f"encode() is right on {len(cases)} worked cases (ahead, left, right, far behind, "
                        "behind the car, mixed)")

    env = _env("summit")
    seen, want = [], []

    def collect(obs, action, reward, info):
        p = info["perception"]
        seen.append([np.asarray(p.car_frame(p.samples_world), dtype=float)])
        want.append(np.asarray(p.observation, dtype=float))

    _drive(env, CentreGuide(), max_steps=400, on_step=collect)
    answers = encode.map(seen, "encode(the points of a drive round summit)")
    worst = max(float(np.abs(run_one(a) - w).max()) for a, w in zip(answers, want, strict=True)) if want else 0.0
    if worst > 2e-3:
        raise NotYet(f"on 400 steps of a drive round summit your 20 numbers differ from the car's observation "
                     f"by up to {worst:.3f}")
    report.lines.append(f"gives the car's own observation on {len(want)} steps of summit (largest difference "
                        f"{worst:.1e})")


# ---------------------------------------------------------------- lesson 3: a steering rule
def _probe_observation(offset: float) -> np.ndarray:
    """The 20 numbers of a straight road whose middle is ``offset`` metres to the car's left (5 samples a side)."""
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    points = np.vstack([np.column_stack([x, np.full(5, offset + 1.25)]), np.column_stack([x, np.full(5, offset - 1.25)])])
    r = 2 * np.hypot(points[:, 0], points[:, 1]) / 7.03125 - 1
    t = np.degrees(np.arctan2(points[:, 1], points[:, 0])) / 90
    return np.clip(np.column_stack([r, t]).ravel(), -1, 1).astype(np.float32)


def _steers_the_wrong_way(steer) -> bool:
    """True when the rule steers right for a road whose middle is to the left, and left for its mirror image."""
    left = as_float(call(steer, _probe_observation(0.6), what="steer(the middle of the road 0.6 m to the left)"),
                    "steer(the middle of the road 0.6 m to the left)")
    right = as_float(call(steer, _probe_observation(-0.6), what="steer(the middle of the road 0.6 m to the right)"),
                     "steer(the middle of the road 0.6 m to the right)")
    return left < -0.5 and right > 0.5


def _describe_crash(ep, env, steers, guide_steers=(), wrong_way: bool = False) -> str:
    info = ep.info
    length = env.tracks[0].length if hasattr(env.tracks[0], "length") else None
    where = f"after {info['distance']:.1f} m" + (f" of the {length:.0f} m lap" if length else "")
    kind = "touched a cone" if info["crash"] == "cone" else "left the track" if info["crash"] else "ran out of time"
    s = np.asarray(steers, dtype=float) if len(steers) else np.zeros(1)
    g = np.asarray(guide_steers, dtype=float)[: len(s)]
    bends = np.abs(g) > 3.0 if len(g) == len(s) else np.zeros(len(s), bool)
    if np.abs(s).max() < 1e-9:
        habit = "It steered 0° at every step, so it never turned: it still returns the untouched value."
    elif wrong_way:
        habit = ("It steers the wrong way: on a straight road whose middle is 0.6 m to its left it steers right, and "
                 "left when the middle is to its right. A positive angle turns LEFT, and θ > 0 (y > 0) is to the "
                 "left: check the sign of your rule.")
    elif np.abs(s).max() >= 79.9 and np.mean(np.abs(s) >= 79.9) > 0.5:
        habit = f"It was at full lock (±{MAX_STEER_DEG:g}°) most of the time: the gain is too big, so it zig-zags."
    elif bends.sum() >= 3 and np.mean(np.abs(s[bends])) < 0.5 * np.mean(np.abs(g[bends])):
        habit = (f"In the bends it steered {np.mean(np.abs(s[bends])):.0f}° on average where the centre guide "
                 f"steered {np.mean(np.abs(g[bends])):.0f}°: it turns too little (a bigger gain?).")
    else:
        habit = f"Its steering ranged from {s.min():.0f}° to {s.max():.0f}°."
    return f"it {kind} {where} ({ep.steps} steps). {habit}"


class _Logged(_Fn):
    """A student's function as a driver that keeps its steering angles, and the centre guide's beside them."""

    def __init__(self, fn, what: str, log: list, guide_log: list | None = None) -> None:
        super().__init__(fn, what)
        self.log, self.guide_log = log, guide_log
        if guide_log is not None:
            self.guide = CentreGuide()

    def act(self, observation, info):
        v = super().act(observation, info)
        self.log.append(v)
        if self.guide_log is not None:
            self.guide_log.append(float(self.guide.act(observation, info)))
        return v


MAX_JUMP_DEG = 3.0  # lesson 3: the mean change of steering per step a smooth rule stays under


def check_3(student, report) -> None:
    steer = student.function("steer")
    obs = np.zeros(20, dtype=np.float32)
    as_float(call(steer, obs, what="steer(an observation)"), "steer(an observation)")
    wrong_way = _steers_the_wrong_way(steer)
    done, jumps = [], []
    for track in ("lagoon", *TRAIN_TRACKS):  # the test track the README drives, then every training track
        steers, guide = [], []
        env = _env(track)
        ep = _drive(env, _Logged(steer, "steer", steers, guide))
        if not ep.info["is_success"]:
            lapped = f" (it lapped {', '.join(d for d, _t in done)})" if done else ""
            raise NotYet(f"your rule did not finish a lap of {track}{lapped}: {_describe_crash(ep, env, steers, guide, wrong_way)}"
                         f" (Plot your steering along the lap of {track} beside the centre guide's to see where "
                         "they part.)")
        s = np.asarray(steers, dtype=float)
        jump = float(np.abs(np.diff(s)).mean()) if len(s) > 1 else 0.0
        if jump > MAX_JUMP_DEG:
            locked = float(np.mean(np.abs(s) >= MAX_STEER_DEG - 0.1))
            raise NotYet(f"your rule laps {track}, but its steering jumps {jump:.1f}° from one step to the next on "
                         f"average" + (f" (at full lock {locked:.0%} of the time)" if locked > 0.05 else "")
                         + f": a zig-zag, which the reward's smoothness term Ω3 punishes and a real car would not "
                         f"take. The centre guide changes by under 1° a step; keep yours under {MAX_JUMP_DEG:g}° "
                         "(a smaller gain, no bang-bang).")
        done.append((track, ep.info["paper_lap_times"][0]))
        jumps.append(jump)
    report.lines.append(f"laps the test track lagoon without a crash in {done[0][1]:.1f} s (paper clock)")
    report.lines.append(f"laps all {len(TRAIN_TRACKS)} training tracks without a crash ("
                        + ", ".join(f"{t} {s:.1f} s" for t, s in done[1:]) + f"), steering changing at most "
                        f"{max(jumps):.1f}° a step on average")


# ---------------------------------------------------------------- lesson 4: a BC feature
def _feature_rows(answers: list, what: str) -> np.ndarray:
    rows = []
    for i, a in enumerate(answers):
        f = as_vector(a, what)
        if i and f.shape != rows[0].shape:
            raise NotYet(f"features() returned {rows[0].size} numbers for one observation and {f.size} for another: "
                         "it must return the same number every time")
        rows.append(f)
    if rows and rows[0].size == 0:
        raise NotYet("features() returned no numbers at all: the forest needs at least one")
    return np.array(rows)


DEMO_TRACKS_4 = ("brook", "quarry")  # the training tracks lesson 4's demonstrations come from


def check_4(student, report) -> None:
    from sklearn.ensemble import RandomForestRegressor  # noqa: PLC0415 - heavy: sklearn

    features = student.function("features")
    demos = collect_demos("centre", tracks=list(DEMO_TRACKS_4), laps=1, seed=0)
    obs = np.asarray(demos["observations"], dtype=np.float32)
    X = _feature_rows(features.map([[o] for o in obs], "features(each demonstration)"), "features(an observation)")
    y = demos["actions"]
    report.lines.append(f"features() gives {X.shape[1]} number(s) for each of {len(X):,} demonstrations")
    forest = RandomForestRegressor(n_estimators=10, min_samples_leaf=5, random_state=0).fit(X, y)
    fit = float(np.mean((forest.predict(X) - y) ** 2))
    walker = ForestWalker(forest)
    width = X.shape[1]

    class Clone:
        name = "your clone"

        def act(self, observation, info):
            f = as_vector(call(features, np.asarray(observation, dtype=np.float32), what="features(an observation)"),
                          "features(an observation)")
            if f.shape != (width,):
                raise NotYet(f"features() returned {width} numbers for the demonstrations and {f.size} while the "
                             "clone drove: it must return the same number every time")
            return MAX_STEER_DEG * walker.predict_one(f)

    lapped = []
    # the three unseen tracks (lagoon turns mostly one way, summit and harbour both ways), then the two it was shown
    for track in (*TEST_TRACKS, *DEMO_TRACKS_4):
        env = _env(track)
        ep = _drive(env, Clone())
        if not ep.info["is_success"]:
            kind = "touched a cone" if ep.info["crash"] == "cone" else "left the track"
            where = (f"the clone trained on your features {kind} after {ep.info['distance']:.1f} m of the "
                     f"{env.track.length:.0f} m of {track}" + (", a track it was shown" if track in DEMO_TRACKS_4 else "")
                     + (f" (it lapped {', '.join(lapped)})" if lapped else "")
                     + f"; training error {fit * 6400:.1f} deg² per step. ")
            raise NotYet(where + _clone_hint(features, obs, ep.info["distance"] / env.track.length))
        lapped.append(track)
        seen = "the training track" if track in DEMO_TRACKS_4 else "the unseen track"
        report.lines.append(f"the clone laps {seen} {track} in {ep.info['paper_lap_times'][0]:.1f} s "
                            f"(paper's clock; training error {fit * 6400:.2f} deg²)")


def _mirror(o: np.ndarray) -> np.ndarray:
    """The observation of the mirror-image scene: left and right swapped, every angle negated."""
    o = np.asarray(o, dtype=float).copy()
    left, right = o[:10].copy(), o[10:].copy()
    left[1::2] *= -1
    right[1::2] *= -1
    return np.concatenate([right, left])


def _clone_hint(features, obs, share: float) -> str:
    """What the student's features miss, from how they respond to the observations (not from the crash alone)."""
    sample = np.asarray(obs[:: max(1, len(obs) // 60)], dtype=float)
    variants = {"same": sample, "mirror": np.array([_mirror(o) for o in sample])}
    for side, start in (("left", 0), ("right", 10)):
        moved = sample.copy()
        moved[:, start:start + 10] = np.clip(moved[:, start:start + 10] + 0.3, -1, 1)
        variants[f"{side} side"] = moved
        turned = sample.copy()
        turned[:, start + 1:start + 10:2] = np.clip(turned[:, start + 1:start + 10:2] + 0.2, -1, 1)
        variants[f"{side} angles"] = turned
    names = list(variants)
    flat = [[v.astype(np.float32)] for name in names for v in variants[name]]
    answers = features.map(flat, "features(observations the check made)")
    rows = _feature_rows(answers, "features(an observation)").reshape(len(names), len(sample), -1)
    got = dict(zip(names, rows, strict=True))
    base = got["same"]

    def same(name: str) -> bool:
        return bool(np.allclose(base, got[name], atol=1e-6))

    if np.ptp(base, axis=0).max() < 1e-9:
        return ("Your numbers are the same for every observation (a constant), so the forest learns a single "
                "steering angle for the whole track: compute them from the observation, for example its angles θ "
                "(obs[1::2]).")
    if np.mean([np.allclose(a, b, atol=1e-6) for a, b in zip(base, got["mirror"], strict=True)]) > 0.9:
        return ("Your numbers are the same for a bend and its mirror image, so the forest cannot tell a left bend "
                "from a right one: give it the angles (θ) of the boundary samples, or a number you compute from them.")
    if same("left angles") and same("right angles"):
        return ("Your numbers use no angle θ of the boundary samples, and the angles are what say where the track "
                "goes: give the forest both sides' angles (obs[1::2]), or a number you compute from them.")
    for side in ("right", "left"):
        if same(f"{side} side"):
            return (f"Your numbers ignore the {side} side's samples: a bend shows on both sides, and the clone "
                    "meets it on the side you dropped. Use both sides' angles (θ).")
    both_angles = not same("left angles") and not same("right angles")
    if share >= 0.75:
        return (f"It drove {share:.0%} of the lap before it drifted off: close. A clone drifts off the states it "
                "was shown (compounding error); numbers that say where the middle of the track is (both sides' "
                "angles θ, or their average) keep it nearer those states.")
    if both_angles:
        return ("Your numbers use both sides' angles, but not enough of the road ahead for the forest to follow "
                "it: give it all 10 angles θ (obs[1::2]), or the middle of the track at each of the 5 samples.")
    return ("Your numbers do not tell it enough about where the track goes: the angles (θ) of both sides' "
            "boundary samples do.")


# ---------------------------------------------------------------- lesson 5: the smoothness term
def _pair(out, what: str) -> tuple[float, float]:
    if not (isinstance(out, (tuple, list)) and len(out) == 2):
        raise NotYet(f"{what} returned {out!r}; it should return two numbers: (penalty, new average)")
    return as_float(out[0], f"{what} (its penalty)"), as_float(out[1], f"{what} (its new average)")


def check_5(student, report) -> None:
    smoothness = student.function("smoothness")

    def run(theta, bar, what, *alpha):
        return _pair(call(smoothness, theta, bar, *alpha, what=what), what)

    pen, bar = run(0.3, 0.3, "smoothness(0.3, 0.3)")
    if abs(pen) > 1e-9 or abs(bar - 0.3) > 1e-9:
        raise NotYet(f"heading equal to its average: the penalty should be 0 and the average stay 0.3; you gave "
                     f"({pen:g}, {bar:g})")
    pen, bar = run(0.5, 0.0, "smoothness(0.5, 0.0)")
    if pen > 0:
        raise NotYet(f"smoothness(0.5, 0.0) gave a penalty of {pen:g}: it must be negative (−|θ − θ̄| = −0.5)")
    if abs(pen + 0.5) > 1e-9:
        raise NotYet(f"smoothness(0.5, 0.0) gave a penalty of {pen:g}, expected −0.5 = −|0.5 − 0.0|"
                     + (": compare θ with the average from BEFORE the update" if abs(pen + 0.4) < 1e-9 else ""))
    if abs(bar - 0.1) > 1e-9:
        hint = " (α and 1 − α swapped?)" if abs(bar - 0.4) < 1e-9 else ""
        raise NotYet(f"smoothness(0.5, 0.0) gave the new average {bar:g}, expected 0.2 × 0.5 + 0.8 × 0.0 = 0.1{hint}")
    pen, bar = run(-0.5, 0.0, "smoothness(-0.5, 0.0)")
    if abs(pen + 0.5) > 1e-9:
        raise NotYet(f"turning the other way, smoothness(-0.5, 0.0) gave {pen:g}: the penalty is −|θ − θ̄|, "
                     "the same for left and right (use abs)")
    for theta, theta_bar, alpha in ((0.5, 0.0, 0.5), (1.0, 0.2, 0.1), (-0.4, 0.6, 0.9)):
        what = f"smoothness({theta:g}, {theta_bar:g}, alpha={alpha:g})"
        pen, bar = run(theta, theta_bar, what, alpha)
        want = alpha * theta + (1 - alpha) * theta_bar
        if abs(pen + abs(theta - theta_bar)) > 1e-9:
            raise NotYet(f"{what} gave a penalty of {pen:g}, expected −|{theta:g} − {theta_bar:g}| = "
                         f"{-abs(theta - theta_bar):g}")
        if abs(bar - want) > 1e-9:
            ignored = abs(bar - (0.2 * theta + 0.8 * theta_bar)) < 1e-9
            raise NotYet(f"{what} gave the new average {bar:g}, expected {alpha:g} × {theta:g} + {1 - alpha:g} × "
                         f"{theta_bar:g} = {want:g}" + (": your function ignores its alpha argument (it uses 0.2, "
                                                        "ALPHA); use alpha" if ignored else ""))
    report.lines.append("smoothness() is right on 6 worked cases, with α = 0.2 and three other values of α")

    env = _env("summit")
    state = {"bar": None, "worst": 0.0, "steps": 0, "total": 0.0}

    def compare(obs, action, reward, info):
        theta = float(info["perception"].pose[2])
        pen, state["bar"] = run(theta, state["bar"], "smoothness")
        state["worst"] = max(state["worst"], abs(pen - info["reward_terms"]["omega3"]))
        state["steps"] += 1
        state["total"] += pen

    r = Rollout(env, NoisyGuide(sigma=0.2, seed=1), on_step=compare)
    _, info = r.reset(seed=0)
    state["bar"] = float(info["perception"].pose[2])
    while not r.done and state["steps"] < 400:
        r.step()
    if state["worst"] > 1e-6:
        raise NotYet(f"on 400 steps of a weaving drive round summit your penalties differ from the environment's by "
                     f"up to {state['worst']:.4f}")
    report.lines.append(f"matches the environment's r_Ω3 on {state['steps']} steps of a weaving drive "
                        f"(total {state['total']:.2f})")


# ---------------------------------------------------------------- lesson 6: a COIL wrapper
def check_6(student, report) -> None:
    Wrapper = student.function("CoilObservation")
    env, guide = student.make("env", "env", track="summit"), student.make("centre_guide", "guide")
    mine = call(Wrapper, env, guide, what="CoilObservation(env, guide)", keep="wrapper")
    shape = attribute(student, mine, "observation_space.shape", "the wrapper's observation_space.shape")
    if not (isinstance(shape, tuple) and all(type(n) is int for n in shape)) or shape != (21,):
        raise NotYet(f"the wrapper's observation_space has shape {shape!r}, expected (21,)")
    ref = GuideObservation(_env("summit"), [CentreGuide()])
    hint = " (COIL's observation: the 20 boundary numbers and the guide's suggestion last, np.append)"
    obs = as_vector(call(method(student, mine, "reset", "reset"), seed=0, what="reset(seed=0)", pick=0),
                    "reset(seed=0)", 21, hint)
    want, _ = ref.reset(seed=0)
    report.lines.append("the observation has 21 numbers")
    step = method(student, mine, "step", "step")
    worst, steps = 0.0, 0
    for _ in range(400):
        action = [10.0 * math.sin(steps / 15)]  # a weaving drive, so the guide's suggestions vary
        obs = as_vector(call(step, action, what="step(action)", pick=0), "step(action)", 21, hint)
        want, _r, term, trunc, _i = ref.step(action)
        err = float(np.abs(obs - want).max())
        if err > 1e-5:
            if np.abs(obs[:20] - want[:20]).max() > 1e-5:
                raise NotYet("the first 20 numbers must be the environment's observation, unchanged")
            g = want[20] * MAX_STEER_DEG
            hint = ""
            if abs(obs[20] - g) < 1e-3:
                hint = f": divide the suggestion by MAX_STEER_DEG ({MAX_STEER_DEG:g})"
            elif abs(obs[20] + want[20]) < 1e-5:
                hint = ": the sign is flipped"
            raise NotYet(f"at step {steps + 1} the guide suggested {g:.2f}°, so the last number should be "
                         f"{want[20]:.4f}; yours is {obs[20]:.4f}{hint}")
        worst, steps = max(worst, err), steps + 1
        if term or trunc:
            break
    report.lines.append(f"the same 21 numbers as COIL Lab's GuideObservation on {steps} steps of summit")
    augment = method(student, mine, "augment", "augment")
    for value, want_last in ((200.0, 1.0), (-200.0, -1.0)):
        fixed = student.make("fixed_guide", f"fixed{value:g}", value=value)
        student.request({"op": "setattr", "obj": mine.name, "attr": "guide", "value": {"t": "ref", "v": fixed.name}},
                        "giving the wrapper another guide")
        big = as_vector(call(augment, np.zeros(20, np.float32), {}, what=f"augment with a suggestion of {value:g}°"),
                        f"augment with a suggestion of {value:g}°", 21)
        if abs(big[-1] - want_last) > 1e-6:
            raise NotYet(f"a suggestion of {value:g}° must give {want_last:g} after clipping to [-1, 1]; yours gives "
                         f"{big[-1]:.3f}")
    report.lines.append(f"a suggestion beyond ±{MAX_STEER_DEG:g}° is clipped to [-1, 1], on both sides")


# ---------------------------------------------------------------- lesson 7: listening shares
def _shares(agent, table, tol):
    gaps = np.abs(table - agent)
    closest = np.argmin(gaps, axis=0)
    near = gaps[closest, np.arange(len(agent))] <= tol + 1e-9
    return [float(np.sum((closest == k) & near)) / max(len(agent), 1) for k in range(len(table))]


def check_7(student, report) -> None:
    share = student.function("listening_share")

    def run(agent, sugg, tol, what):
        out = call(share, agent, sugg, tol, what=what)
        if not isinstance(out, dict) or set(out) != set(sugg):
            raise NotYet(f"{what} returned {out!r}; it should return a dict with one share per guide: "
                         f"{sorted(sugg)}")
        return {k: as_float(v, f"{what} (the share of {k})") for k, v in out.items()}

    example = ([0, 10, 30], {"centre": [1, 0, 0], "racing": [5, 9, 0]})
    got = run(*example, 2.0, "the example of the exercise")
    if abs(got["centre"] - 1 / 3) > 1e-9 or abs(got["racing"] - 1 / 3) > 1e-9:
        raise NotYet(f"the exercise's own example should give centre 1/3 and racing 1/3; you gave "
                     f"centre {got['centre']:.3f}, racing {got['racing']:.3f}")
    got = run([5, 5], {"a": [5, 0], "b": [5, 5]}, 2.0, "a tie")
    if abs(got["a"] - 0.5) > 1e-9 or abs(got["b"] - 0.5) > 1e-9:
        raise NotYet(f"agent [5, 5], a [5, 0], b [5, 5]: step 1 is a tie (count a, the first), step 2 is b; "
                     f"expected a 0.5, b 0.5, you gave a {got['a']:.2f}, b {got['b']:.2f}")
    got = run([2.0, 0.0], {"a": [0.0, 5.0]}, 2.0, "a gap of exactly the tolerance")
    if abs(got["a"] - 0.5) > 1e-9:
        raise NotYet(f"agent [2, 0], a [0, 5], tolerance 2: at step 1 a is exactly 2° away, which is within the "
                     f"tolerance (use <=, not <), so a gets 0.5; you gave {got['a']:.2f}")
    for tol, want in ((0.5, {"centre": 0.0, "racing": 0.0}), (40.0, {"centre": 2 / 3, "racing": 1 / 3})):
        got = run(*example, tol, f"the exercise's example with tolerance {tol:g}")
        if any(abs(got[k] - want[k]) > 1e-9 for k in want):
            fixed = all(abs(got[k] - 1 / 3) < 1e-9 for k in want)
            raise NotYet(f"the exercise's example with tolerance {tol:g} should give centre {want['centre']:.3f} and "
                         f"racing {want['racing']:.3f}; you gave centre {got['centre']:.3f}, racing "
                         f"{got['racing']:.3f}" + (": your function ignores its tolerance argument (it uses 2); use "
                                                   "tolerance" if fixed else ""))
    report.lines.append("right on the exercise's example, on a tie, at the tolerance's edge and with tolerances "
                        "0.5 and 40")

    guides = {"centre": guide_from_spec("centre"), "racing": guide_from_spec("racing"),
              "noisy:0.1": guide_from_spec("noisy:0.1:3")}
    driver = guide_from_spec("noisy:0.3:7")  # none of the three: it agrees with each of them only some of the time
    env = _env("harbour")
    agent, table = [], {k: [] for k in guides}
    meter = ListeningMeter(list(guides))

    def log(obs, info):
        a = float(driver.act(obs, info))
        s = [float(g.act(obs, info)) for g in guides.values()]
        agent.append(a)
        for k, v in zip(guides, s, strict=False):
            table[k].append(v)
        meter.add(a, s)
        return a

    class Logged:
        name = "noisy 0.3"

        def act(self, observation, info):
            return log(observation, info)

    _drive(env, Logged(), max_steps=600)
    shown = {}
    for tol in (2.0, 5.0):
        got = run(agent, table, tol, f"a real drive (tolerance {tol:g})")
        want = dict(zip(guides, _shares(np.asarray(agent), np.array([table[k] for k in guides]), tol), strict=False))
        for k in guides:
            if abs(got[k] - want[k]) > 1e-6:
                raise NotYet(f"on {len(agent)} steps of a noisy guide driving harbour, with guides {list(guides)} and "
                             f"tolerance {tol:g}: {k} should get {want[k]:.3f}, you gave {got[k]:.3f}")
        shown.setdefault("got", got)
    got = shown["got"]
    within = meter.summary()["within"]
    report.lines.append(f"right on {len(agent)} steps of a real drive by a guide none of them is, at tolerances 2 and "
                        f"5 (racing {got['racing']:.2f}, centre {got['centre']:.2f}, noisy 0.1 "
                        f"{got['noisy:0.1']:.2f} at 2°; COIL Lab's meter: {within:.2f} within 2° of the nearest)")


# ---------------------------------------------------------------- lesson 8: scan to cones
def scan_points(track_name: str = "lagoon", at: float = 0.3, samples: int = 720, noise: float = 0.0, seed: int = 0,
                radius: float | None = None):
    """A lidar scan of a paper-world track from a point ``at`` (fraction) of its centre line: points, true cones.

    ``radius``: the cones' radius (default the simulator's); ``samples``: rays per turn.
    """
    track = load_track(track_name)
    line = np.asarray(track.centre_line, dtype=float)
    i = int(at * len(line)) % len(line)
    p, q = line[i], line[(i + 1) % len(line)]
    heading = math.atan2(q[1] - p[1], q[0] - p[0])
    radius = EnvConfig().sim.cone_radius if radius is None else radius
    cones = np.vstack([np.asarray(track.left, float), np.asarray(track.right, float)])
    view = 7.03125
    d = raycast(p, heading + math.pi, cones, np.full(len(cones), radius), samples, view)
    ang = math.pi - 2 * math.pi * np.arange(samples) / samples  # car frame, starting straight behind
    if noise:
        d = d + np.random.default_rng(seed).normal(0, noise, len(d))
    hit = np.isfinite(d)
    pts = np.column_stack([d[hit] * np.cos(ang[hit]), d[hit] * np.sin(ang[hit])])
    c, s = math.cos(heading), math.sin(heading)
    rel = cones - p
    car = np.column_stack([rel[:, 0] * c + rel[:, 1] * s, -rel[:, 0] * s + rel[:, 1] * c])
    hits = np.array([int(np.sum(np.hypot(*(pts - car[k]).T) <= radius + 0.01)) if len(pts) else 0
                     for k in range(len(car))])
    seen = hits > 0
    return pts, car[seen], hits[seen], radius


# the scans lesson 8 checks: the simulator's scan at 4 places of lagoon, then a coarser lidar (1° a ray) seeing
# bigger cones (radius 0.25 m), where gap and cone_radius are not the defaults: a hard-coded 0.15 or 0.095 fails
SCANS_8 = [dict(at=at) for at in (0.1, 0.3, 0.55, 0.8)] + [dict(at=at, samples=360, radius=0.25, gap=0.4)
                                                           for at in (0.1, 0.65)]


def check_8(student, report) -> None:
    find = student.function("find_cones")
    total = 0
    for scan in SCANS_8:
        gap = scan.get("gap", 0.15)
        pts, truth, hits, radius = scan_points("lagoon", scan["at"], samples=scan.get("samples", 720),
                                               radius=scan.get("radius"))
        label = (f"a scan of lagoon ({len(pts)} points, gap {gap:g}, cone_radius {radius:g})")
        got = as_points(call(find, pts, gap, radius, what=f"find_cones({label})"), f"find_cones({label})")
        if len(got) != len(truth):
            raise NotYet(f"the lidar hit {len(truth)} cones in {label}; you found {len(got)}. "
                         + ("Split the points where two neighbours are more than `gap` apart."
                            if len(got) < len(truth) else
                            "Too many: is your gap test the right way round (split where the distance is MORE "
                            "than gap)?") + (" Use the gap argument, not a number of your own."
                                             if gap != 0.15 else ""))
        well = truth[hits >= 3]  # a cone hit by 1-2 rays (at the edge, half hidden) cannot be placed exactly
        if len(well) == 0:
            continue
        nearest = [np.argmin(np.hypot(*(got - t).T)) for t in well]
        errs = np.array([np.hypot(*(got[k] - t)) for k, t in zip(nearest, well, strict=True)])
        if errs.max() > 0.5 * radius:
            # how far each centre is from the true one along the ray from the car (+: beyond it) and across it
            along = np.array([np.hypot(*got[k]) - np.hypot(*t) for k, t in zip(nearest, well, strict=True)])
            across = np.sqrt(np.maximum(errs**2 - along**2, 0))
            mean = float(np.mean(along))
            if mean < -1.5 * radius:
                hint = (f" On average your centres are {-mean * 100:.1f} cm NEARER the car than the cones, about "
                        "twice cone_radius: you moved them towards the car. The lidar sees a cone's near side, so "
                        "its centre is beyond that: add cone_radius (nearest distance + cone_radius).")
            elif mean < -0.3 * radius:
                hint = (f" On average your centres are {-mean * 100:.1f} cm nearer the car than the cones: the lidar "
                        "sees only their near side, so push each centre out, away from the car, by cone_radius.")
            elif mean > 0.3 * radius:
                hint = (f" On average your centres are {mean * 100:.1f} cm BEYOND the cones: push out from the point "
                        "nearest the lidar (its distance + cone_radius), not from the mean, and only once.")
            elif float(np.mean(across)) > 0.3 * radius:
                hint = (" Your centres are off to the side of the cones: keep the direction of the cluster's mean "
                        "(mean / its length) when you push out, and push along it.")
            else:
                hint = ""
            raise NotYet(f"your cone centres are up to {errs.max() * 100:.1f} cm from the true ones in {label}, for "
                         f"cones the lidar hit with 3 rays or more (a cone is {radius * 200:.0f} cm across; allowed: "
                         f"{radius * 50:.1f} cm).{hint}")
        total += len(truth)
    report.lines.append(f"finds all {total} cones of {len(SCANS_8)} scans of lagoon (two of them with a coarser lidar, "
                        "bigger cones and another gap), each seen by 3 rays or more placed within half a cone radius")


CHECKS = {1: check_1, 2: check_2, 3: check_3, 4: check_4, 5: check_5, 6: check_6, 7: check_7, 8: check_8}
