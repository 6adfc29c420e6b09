"""Agreement: how closely a driver's steering matches its guide's suggestion (``listening.agreement``).

Agreement says whether a driver *copies* its guide, not whether it *uses* it:
for that, see :mod:`coil_lab.agents.influence` (``listening.influence``), which
:class:`EpisodeListener` measures beside it when given the driver.

The paper's own open question (§5: *which* guide the agent listens to, and
*where*) as numbers. Each control step compares the steering the driver
returned, A, with each guide's suggestion for the same observation, G:

* ``|A − G|`` in degrees (the listening map colours the path by it);
* *within*: ``|A − G| ≤ tolerance`` (2° by default) for the nearest guide;
* *closest*: which guide's suggestion was nearest (several guides);
* each step is on a *straight* or in a *corner*, by the track's own shape at
  the car's position: a corner where the centre line bends tighter than a
  radius of six track widths (:class:`CornerMap`).

A driver that copies its guide scores 100 % within 2°; a driver that ignores
it scores what chance gives. Summaries keep counts, so trials and tracks
merge exactly (:func:`merge`). No display, no pygame: the app, the
evaluation and the lessons share this module.
"""

from __future__ import annotations

import math

import numpy as np

from coil_lab.agents.influence import InfluenceMeter, InfluenceProbe, has_guide_input, not_applicable
from coil_lab.guides import DEFAULT_GUIDE, guide_from_spec
from coil_lab.seeding import derive_seed
from coil_lab.tracks import geometry as geo

TOLERANCE_DEG = 2.0
CORNER_WIDTHS = 6.0  # a corner bends tighter than a radius of this many track widths


class CornerMap:
    """Which points of a track's centre line are in corners.

    A corner is where the centre line, its curvature smoothed over
    ``window_m`` either side (default: half the track's median width, at least
    1 m), bends tighter than ``corner_radius`` (default: six median track
    widths, about 15 m on a 2.5 m track) — where a guide that keeps to the
    middle and a driver that cuts the corner part ways. Everything else is a
    straight.
    """

    def __init__(self, track, corner_radius: float | None = None, window_m: float | None = None) -> None:
        width = float(np.median(track.widths)) if len(track.left) else 2.5
        pts = geo.resample_closed(np.asarray(track.centre_line, dtype=float), 0.25)
        kappa = geo.curvature_closed(pts)
        window_m = max(1.0, 0.5 * width) if window_m is None else window_m
        half = max(1, int(round(window_m / 0.25)))
        kernel = np.ones(2 * half + 1) / (2 * half + 1)
        smooth = np.convolve(np.concatenate([kappa[-half:], kappa, kappa[:half]]), kernel, mode="valid")
        self.corner_radius = CORNER_WIDTHS * width if corner_radius is None else float(corner_radius)
        self.points = pts
        self.curvature = smooth
        self.corner = np.abs(smooth) >= 1.0 / self.corner_radius

    def index(self, position) -> int:
        d = self.points - np.asarray(position, dtype=float)[:2]
        return int(np.argmin(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]))

    def is_corner(self, position) -> bool:
        """Whether the centre-line point nearest ``position`` (x, y) is in a corner."""
        return bool(self.corner[self.index(position)])

    @property
    def corner_share(self) -> float:
        return float(self.corner.mean()) if len(self.corner) else 0.0


def _empty(names) -> dict:
    return {"steps": 0, "within": 0, "sum_abs": 0.0, "closest": {n: 0 for n in names},
            "by_guide": {n: 0 for n in names}}


class ListeningMeter:
    """Counts, step by step, how closely a driver follows ``guides`` (names), on straights and in corners."""

    def __init__(self, guides, tolerance_deg: float = TOLERANCE_DEG, corners: CornerMap | None = None) -> None:
        self.guides = [str(g) for g in guides]
        self.tolerance = float(tolerance_deg)
        self.corners = corners
        self.reset()

    def reset(self) -> None:
        self.counts = {"straights": _empty(self.guides), "corners": _empty(self.guides)}

    def add(self, agent_deg: float, suggestions, position=None, corner: bool | None = None) -> tuple[float, int]:
        """One step: the driver's steering and each guide's suggestion (degrees, in ``guides`` order).

        ``corner`` says where the step was; without it, ``position`` and the
        :class:`CornerMap` do. Returns ``(|A − G| to the nearest guide, its index)``.
        """
        g = np.asarray(list(suggestions), dtype=float).reshape(-1)
        if not len(g):
            raise ValueError("a listening step needs at least one guide suggestion")
        diffs = np.abs(float(agent_deg) - g)
        k = int(np.argmin(diffs))
        if corner is None:
            corner = self.corners.is_corner(position) if (self.corners is not None and position is not None) else False
        c = self.counts["corners" if corner else "straights"]
        c["steps"] += 1
        c["sum_abs"] += float(diffs[k])
        if diffs[k] <= self.tolerance + 1e-9:
            c["within"] += 1
        c["closest"][self.guides[k]] += 1
        for name, d in zip(self.guides, diffs, strict=False):
            if d <= self.tolerance + 1e-9:
                c["by_guide"][name] += 1
        return float(diffs[k]), k

    def summary(self) -> dict:
        """See :func:`summarise_counts`."""
        return summarise_counts(self.counts, self.guides, self.tolerance)


def _share(num, den):
    return None if not den else num / den


def summarise_counts(counts: dict, guides, tolerance: float) -> dict:
    """The summary of counts: shares (0..1, None without steps) overall, on straights and in corners.

    ``{"tolerance_deg", "guides", "steps", "within", "mean_abs_deg", "closest": {guide: share},
    "by_guide": {guide: share within}, "straights": {"steps", "within", "mean_abs_deg"},
    "corners": {...}, "counts": {...}}`` — ``counts`` keeps the raw numbers for :func:`merge`.
    """
    s, c = counts["straights"], counts["corners"]
    n = s["steps"] + c["steps"]

    def part(p):
        return {"steps": p["steps"], "within": _share(p["within"], p["steps"]),
                "mean_abs_deg": _share(p["sum_abs"], p["steps"])}

    return {
        "tolerance_deg": tolerance,
        "guides": list(guides),
        "steps": n,
        "within": _share(s["within"] + c["within"], n),
        "mean_abs_deg": _share(s["sum_abs"] + c["sum_abs"], n),
        "closest": {g: _share(s["closest"][g] + c["closest"][g], n) for g in guides},
        "by_guide": {g: _share(s["by_guide"][g] + c["by_guide"][g], n) for g in guides},
        "straights": part(s),
        "corners": part(c),
        "counts": {"straights": {k: (dict(v) if isinstance(v, dict) else v) for k, v in s.items()},
                   "corners": {k: (dict(v) if isinstance(v, dict) else v) for k, v in c.items()}},
    }


def merge(summaries) -> dict | None:
    """One summary of several (trials, tracks) with the same guides and tolerance; None for none."""
    summaries = [x for x in summaries if x]
    if not summaries:
        return None
    guides = summaries[0]["guides"]
    tol = summaries[0]["tolerance_deg"]
    total = {"straights": _empty(guides), "corners": _empty(guides)}
    for x in summaries:
        if x["guides"] != guides or not math.isclose(x["tolerance_deg"], tol):
            raise ValueError("cannot merge listening summaries of different guides or tolerances")
        for part in ("straights", "corners"):
            src, dst = x["counts"][part], total[part]
            for key in ("steps", "within", "sum_abs"):
                dst[key] += src[key]
            for key in ("closest", "by_guide"):
                for g in guides:
                    dst[key][g] += src[key][g]
    return summarise_counts(total, guides, tol)


def guide_specs_of(driver) -> list[str]:
    """The guides a driver listens to: a COIL model's own (its observation layout), else the centre guide."""
    layout = getattr(driver, "layout", None)
    return list(getattr(layout, "guides", ()) or ()) or [DEFAULT_GUIDE]


class EpisodeListener:
    """A :class:`ListeningMeter` fed by a rollout's ``on_step(obs, action, reward, info)`` callback.

    The guides are fresh instances of ``guide_specs`` (seeded with ``seed``
    when they can be); each step they judge the observation the action was
    chosen on, so :meth:`start` must be given the episode's first info.
    Given the ``driver``, it also measures the driver's influence
    (:mod:`coil_lab.agents.influence`) at the input its network saw; :meth:`report`
    gives both figures, ``{"agreement": ..., "influence": ...}``.
    """

    def __init__(self, track, guide_specs, seed: int | None = None, tolerance_deg: float = TOLERANCE_DEG,
                 driver=None) -> None:
        self.specs = list(guide_specs)
        self.guides = [guide_from_spec(s) for s in self.specs]
        for i, g in enumerate(self.guides):
            if seed is not None and hasattr(g, "seed"):
                g.seed(derive_seed(seed, "listening", i))
            if hasattr(g, "reset"):
                g.reset()
        self.meter = ListeningMeter(self.specs, tolerance_deg, CornerMap(track))
        self._info = None
        self.probe = self.influence = self.not_applicable = None
        if driver is not None:
            if has_guide_input(driver):
                self.probe = InfluenceProbe(driver)
                self.influence = InfluenceMeter(self.probe.guides, self.meter.corners)
            else:
                self.not_applicable = not_applicable(driver)

    def start(self, observation, info) -> None:
        """The episode's first observation and info (after ``env.reset``)."""
        self._info = info

    def on_step(self, observation, action, reward, info) -> None:
        """A rollout's ``on_step``: ``observation`` is what the action was chosen on, ``info`` the step's result."""
        if self._info is not None:
            suggestions = [float(g.act(observation, self._info)) for g in self.guides]
            agent = float(np.asarray(action, dtype=float).reshape(-1)[0])
            self.meter.add(agent, suggestions, position=_position(self._info))
            if self.influence is not None:
                _, sensitivity, neutral = self.probe.measure_step()
                self.influence.add(sensitivity, neutral, position=_position(self._info))
        self._info = info

    def summary(self) -> dict:
        """The agreement figures (:func:`summarise_counts`)."""
        return self.meter.summary()

    def report(self) -> dict:
        """``{"agreement": summary, "influence": summary, or a not-applicable entry, or None without a driver}``."""
        influence = self.influence.summary() if self.influence is not None else self.not_applicable
        return {"agreement": self.summary(), "influence": influence}


def _position(info):
    p = info.get("perception")
    return None if p is None else tuple(p.pose[:2])
