"""Listening as influence: how much a model's steering depends on each guide's suggestion, step by step.

Agreement (|A − G|, :mod:`coil_lab.agents.listening`) says whether the agent
*copies* its guide. It does not say whether the agent *uses* it: a network
can steer 20° away from the suggestion and still change its steering when the
suggestion changes. Influence measures that, on the very input the network
saw at the step (:attr:`ModelDriver.last_input`):

* **sensitivity** ``dA/dG`` in degrees of steering per degree of suggestion:
  the central finite difference of the deterministic (mean) action when guide
  i's suggestion moves by ±``delta_deg`` (1° by default), all else equal. A
  driver whose action *is* its guide input scores 1; one that ignores it, 0.
  Where the action is saturated at the steering limit it is 0: nudging the
  guide changes nothing there.
* **neutral effect** ``|A − A₀|`` in degrees: the action with guide i's
  suggestion replaced by the neutral value 0 ("straight ahead"), against the
  real one — how much the suggestion moves the steering in all.

Both from one batched forward pass a step (1 + 3 per guide inputs). A driver
without guide inputs (PPO, Behavioral Cloning, a guide) has no influence to
measure: :func:`not_applicable` says so in words instead of a number.

Summaries keep sums and counts on straights and in corners, so trials and
tracks merge exactly (:func:`merge`), as the agreement's do.
"""

from __future__ import annotations

import numpy as np

from coil_lab.agents.modelfile import to_degrees

DELTA_DEG = 1.0  # the finite difference's step in the suggestion, degrees
USES_DEG_PER_DEG = 0.1  # a step "depends on" a guide when |dA/dG| is at least this
MOVES_DEG = 2.0  # ... or when replacing its suggestion by 0 moves the steering more than this


def has_guide_input(driver) -> bool:
    """Whether ``driver`` is a model whose network reads guide suggestions (a COIL model)."""
    layout = getattr(driver, "layout", None)
    return bool(getattr(layout, "guides", ())) and hasattr(driver, "model") and hasattr(driver, "model_input")


def not_applicable(driver) -> dict:
    """The influence entry of a driver without guide inputs: no number, a reason."""
    name = str(getattr(driver, "path", "") or getattr(driver, "name", "") or type(driver).__name__)
    return {"applicable": False,
            "reason": f"this driver ({name}) has no guide input: its steering cannot depend on a suggestion it "
                      "never sees (zero by construction), so its influence is not applicable and no number is given"}


class InfluenceProbe:
    """Per step: each guide's sensitivity (deg/deg) and neutral effect (deg) for a model with guide inputs."""

    def __init__(self, driver, delta_deg: float = DELTA_DEG) -> None:
        if not has_guide_input(driver):
            raise ValueError(not_applicable(driver)["reason"])
        if not delta_deg > 0:
            raise ValueError(f"the influence step must be > 0 degrees (got {delta_deg})")

        self.driver = driver
        self._to_degrees = to_degrees
        self.guides = list(driver.layout.guides)
        self.base = int(driver.layout.base_size)
        self.scale = float(driver.max_steer_deg)
        self.delta = float(delta_deg)

    def batch(self, x) -> np.ndarray:
        """The inputs of one step's forward pass: x, then per guide x with its input +δ, −δ and 0."""
        x = np.asarray(x, dtype=np.float32).reshape(-1)
        n = len(self.guides)
        rows = np.repeat(x[None, :], 1 + 3 * n, axis=0)
        d = self.delta / self.scale
        for i in range(n):
            j = self.base + i
            rows[1 + 3 * i, j] += d
            rows[2 + 3 * i, j] -= d
            rows[3 + 3 * i, j] = 0.0
        return rows

    def measure(self, x) -> tuple[float, np.ndarray, np.ndarray]:
        """``(action_deg, sensitivity per guide, neutral effect per guide)`` at the network input ``x``."""
        rows = self.batch(x)
        out = _predict_one_thread(self.driver.model, rows)
        meta = self.driver.action_meta
        deg = np.array([self._to_degrees(meta, o) for o in out], dtype=float)
        a = deg[0]
        plus, minus, zero = deg[1::3], deg[2::3], deg[3::3]
        return float(a), (plus - minus) / (2.0 * self.delta), np.abs(a - zero)

    def measure_many(self, xs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`measure` for k inputs at once (one forward pass): actions (k,), sensitivity and neutral (k, n)."""
        xs = np.asarray(xs, dtype=np.float32).reshape(len(xs), -1)
        n = len(self.guides)
        if not len(xs):
            return np.zeros(0), np.zeros((0, n)), np.zeros((0, n))
        rows = np.concatenate([self.batch(x) for x in xs])
        out = _predict_one_thread(self.driver.model, rows)
        meta = self.driver.action_meta
        deg = np.array([self._to_degrees(meta, o) for o in out], dtype=float).reshape(len(xs), 1 + 3 * n)
        a = deg[:, 0]
        plus, minus, zero = deg[:, 1::3], deg[:, 2::3], deg[:, 3::3]
        return a, (plus - minus) / (2.0 * self.delta), np.abs(a[:, None] - zero)

    def measure_step(self) -> tuple[float, np.ndarray, np.ndarray]:
        """:meth:`measure` at the input the driver's network saw at its last ``act``."""
        x = getattr(self.driver, "last_input", None)
        if x is None:
            raise RuntimeError("the driver has not acted yet: no input to measure the influence at")
        return self.measure(x)


def _predict_one_thread(policy, rows):
    """The policy's deterministic actions for a few rows, on one torch thread.

    A forward pass of a handful of rows through a 64x64 network is far
    cheaper on one thread than split over two (measured: ~2 ms against ~40 ms
    a step on the 2-core machine under load); the caller's thread count is restored.
    """
    import torch  # noqa: PLC0415 - heavy: torch

    n = torch.get_num_threads()
    if n != 1:
        torch.set_num_threads(1)
    try:
        out, _ = policy.predict(rows, deterministic=True)
    finally:
        if n != 1:
            torch.set_num_threads(n)
    return out


def _empty(guides) -> dict:
    return {"steps": 0, "per_guide": {g: {"sum_abs": 0.0, "sum": 0.0, "uses": 0, "sum_neutral": 0.0, "moves": 0}
                                      for g in guides}}


class InfluenceMeter:
    """Sums each step's influence figures, on straights and in corners (the places of :class:`CornerMap`)."""

    def __init__(self, guides, corners=None) -> None:
        self.guides = [str(g) for g in guides]
        self.corners = corners
        self.reset()

    def reset(self) -> None:
        self.counts = {"straights": _empty(self.guides), "corners": _empty(self.guides)}

    def add(self, sensitivity, neutral, position=None, corner: bool | None = None) -> None:
        if corner is None:
            corner = self.corners.is_corner(position) if (self.corners is not None and position is not None) else False
        c = self.counts["corners" if corner else "straights"]
        c["steps"] += 1
        for g, s, e in zip(self.guides, np.asarray(sensitivity, float), np.asarray(neutral, float), strict=True):
            p = c["per_guide"][g]
            p["sum_abs"] += abs(float(s))
            p["sum"] += float(s)
            p["uses"] += int(abs(s) >= USES_DEG_PER_DEG)
            p["sum_neutral"] += float(e)
            p["moves"] += int(e > MOVES_DEG)

    def summary(self) -> dict:
        return summarise_counts(self.counts, self.guides)


def _share(num, den):
    return None if not den else num / den


def _figures(parts, g) -> dict:
    n = sum(p["steps"] for p in parts)
    tot = {k: sum(p["per_guide"][g][k] for p in parts) for k in ("sum_abs", "sum", "uses", "sum_neutral", "moves")}
    return {"steps": n,
            "mean_abs_deg_per_deg": _share(tot["sum_abs"], n),
            "mean_deg_per_deg": _share(tot["sum"], n),
            "uses": _share(tot["uses"], n),
            "neutral_mean_abs_deg": _share(tot["sum_neutral"], n),
            "neutral_moves": _share(tot["moves"], n)}


def summarise_counts(counts: dict, guides) -> dict:
    """``{"applicable": True, "delta_deg", "uses_threshold_deg_per_deg", "moves_threshold_deg", "guides", "steps",
    "per_guide": {guide: figures}, "straights": {guide: figures}, "corners": {guide: figures}, "counts"}``.

    A guide's figures: ``mean_abs_deg_per_deg`` (mean |dA/dG|), ``mean_deg_per_deg`` (signed), ``uses``
    (share of steps with |dA/dG| ≥ 0.1), ``neutral_mean_abs_deg`` (mean |A − A₀|) and ``neutral_moves``
    (share of steps where it exceeds 2°); shares are 0..1, None without steps.
    """
    s, c = counts["straights"], counts["corners"]
    return {
        "applicable": True,
        "delta_deg": DELTA_DEG,
        "uses_threshold_deg_per_deg": USES_DEG_PER_DEG,
        "moves_threshold_deg": MOVES_DEG,
        "guides": list(guides),
        "steps": s["steps"] + c["steps"],
        "per_guide": {g: _figures([s, c], g) for g in guides},
        "straights": {g: _figures([s], g) for g in guides},
        "corners": {g: _figures([c], g) for g in guides},
        "counts": {"straights": _copy(s), "corners": _copy(c)},
    }


def _copy(part):
    return {"steps": part["steps"], "per_guide": {g: dict(v) for g, v in part["per_guide"].items()}}


def merge(summaries) -> dict | None:
    """One influence summary of several with the same guides; a not-applicable one if they all are; None for none."""
    summaries = [x for x in summaries if x]
    if not summaries:
        return None
    live = [x for x in summaries if x.get("applicable")]
    if not live:
        return summaries[0]
    if len(live) != len(summaries):
        raise ValueError("cannot merge influence of drivers with and without guide inputs")
    guides = live[0]["guides"]
    total = {"straights": _empty(guides), "corners": _empty(guides)}
    for x in live:
        if x["guides"] != guides:
            raise ValueError("cannot merge influence summaries of different guides")
        for part in ("straights", "corners"):
            src, dst = x["counts"][part], total[part]
            dst["steps"] += src["steps"]
            for g in guides:
                for k, v in src["per_guide"][g].items():
                    dst["per_guide"][g][k] += v
    return summarise_counts(total, guides)
