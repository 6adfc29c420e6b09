"""What a reproduction sweep runs: scales (smoke, quick, paper) and their overrides.

A scale is a named set of defaults; every field can be overridden from the
command line or a JSON config file (``--config sweep.json``), and the report
records the exact settings used.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from coil_lab.agents.hyperparams import check_overrides
from coil_lab.env.worlds import WORLDS
from coil_lab.fileio import read_small_json
from coil_lab.guides import guide_from_spec
from coil_lab.tracks import TrackError, resolve_tracks

PAPER = {
    # Table 1: mean over 6 runs of the max average episode reward during training (2M steps each).
    "table1": {"coil": 477.6, "rl": 414.2, "p": 0.034},
    # Table 2: unseen test tracks, 10 trials x 3 laps.
    "table2": {
        "guide": {"lap_time": 48.81, "smoothness": 0.121, "reward": 609.4},
        "oil": {"lap_time": 48.82, "smoothness": 0.061, "reward": 620.8},
        "rl": {"lap_time": 48.58, "smoothness": 0.557, "reward": 614.5},
        "coil": {"lap_time": 48.48, "smoothness": 0.606, "reward": 632.9},
        "p_reward_coil_vs_rl": 4.79e-8,
    },
    "bc_mse": 0.01489,
    "bc_pairs": 16510,
}


# reproduce --methods: the paper's three, then the other ways to use a guide (coil_lab.agents.methods, dagger)
METHODS = ("rl", "coil", "oil", "bc-ppo", "jsrl", "residual", "dagger")
DEFAULT_METHODS = ("rl", "coil", "oil")


@dataclass(frozen=True)
class SweepConfig:
    """Every choice of a sweep. Defaults are the paper's (scale "paper")."""

    scale: str = "paper"
    world: str = "paper"  # coil_lab.env.worlds: the car, dynamics and sensor every run uses
    seeds: int = 6
    first_seed: int = 0
    steps: int = 2_000_000
    preset: str = "paper"
    guides: tuple[str, ...] = ("centre",)
    train_tracks: str = "train"
    test_tracks: str = "test"
    trials: int = 10
    laps: int = 3
    demo_laps: int = 3
    curve_steps: int = 200_000  # Figure 6 shows the first this many steps (or the whole run if shorter)
    checkpoint_every: int = 50_000
    eval_on_train: bool = True  # also evaluate on the training tracks (generalisation gap)
    ppo_overrides: dict = field(default_factory=dict)  # single PPO hyperparameters over the preset's
    methods: tuple[str, ...] = DEFAULT_METHODS  # the drivers trained or evaluated beside the guide (METHODS)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["guides"] = list(self.guides)
        if tuple(self.methods) == DEFAULT_METHODS:  # folders started before --methods existed continue unchanged
            d.pop("methods")
        else:
            d["methods"] = list(self.methods)
        return d

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.first_seed, self.first_seed + self.seeds))


SCALES: dict[str, dict] = {
    "paper": {},
    "quick": {"scale": "quick", "seeds": 3, "steps": 150_000, "preset": "fast", "trials": 5, "laps": 3,
              "checkpoint_every": 10_000},
    "smoke": {"scale": "smoke", "seeds": 2, "steps": 512, "preset": "fast", "trials": 2, "laps": 1,
              "demo_laps": 1, "checkpoint_every": 256, "curve_steps": 512, "eval_on_train": False,
              "test_tracks": "lagoon", "train_tracks": "lagoon,delta",
              "ppo_overrides": {"n_steps": 128, "batch_size": 64, "n_epochs": 2}},
}


def build_config(scale: str, overrides: dict | None = None, config_file: str | None = None) -> SweepConfig:
    """The scale's defaults, then the config file's values, then ``overrides`` (the command line's)."""
    if scale not in SCALES:
        raise ValueError(f"unknown scale {scale!r}; expected one of {', '.join(SCALES)}")
    values = dict(SCALES[scale])
    values["scale"] = scale
    if config_file:
        try:
            data = read_small_json(config_file, "sweep config")  # a regular file, never a FIFO or /dev/zero
        except ValueError as exc:
            raise ValueError(f"{config_file}: cannot read the sweep config ({exc})") from None
        if not isinstance(data, dict):
            raise ValueError(f"{config_file}: a sweep config is a JSON object of settings")
        values.update(data)
    values.update({k: v for k, v in (overrides or {}).items() if v is not None})
    names = {f.name for f in dataclasses.fields(SweepConfig)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"unknown sweep setting(s): {', '.join(unknown)}; known: {', '.join(sorted(names))}")
    if isinstance(values.get("methods"), str):
        values["methods"] = tuple(m.strip() for m in values["methods"].split(",") if m.strip())
    if "methods" in values:
        m = values["methods"]
        if not isinstance(m, (list, tuple)) or not m or not all(isinstance(x, str) for x in m) \
                or any(x not in METHODS for x in m):
            shown = ",".join(m) if isinstance(m, (list, tuple)) and all(isinstance(x, str) for x in m) else m
            where = ("--methods" if (overrides or {}).get("methods") is not None
                     else f"{config_file or 'the sweep settings'}: methods =")
            raise ValueError(f"{where} {str(shown)[:60]!r}: expected a comma-separated list (or a list) of "
                             f"{', '.join(METHODS)}")
        values["methods"] = tuple(m)
    check_types(values, config_file or "the sweep settings")
    if isinstance(values.get("guides"), str):
        values["guides"] = tuple(g for g in values["guides"].split(",") if g)
    elif "guides" in values:
        values["guides"] = tuple(values["guides"])
    cfg = SweepConfig(**values)

    if cfg.world not in WORLDS:
        raise ValueError(f"unknown world {cfg.world!r}; known worlds: {', '.join(WORLDS)}")
    for name in ("seeds", "steps", "trials", "laps", "demo_laps"):
        if int(getattr(cfg, name)) < 1:
            raise ValueError(f"sweep setting {name} must be at least 1, got {getattr(cfg, name)!r}")
    check_inputs(cfg, config_file or "the sweep settings")
    return cfg


def check_inputs(cfg: SweepConfig, source) -> None:
    """Every track and guide a sweep names exists, before any run starts (and before a results folder is bound
    to the settings): a one-line ``ValueError`` naming ``source``, the setting and the reason otherwise."""
    for key in ("train_tracks", "test_tracks"):
        try:
            if not resolve_tracks(getattr(cfg, key)):
                raise TrackError("names no track")
        except TrackError as exc:
            raise ValueError(f"{source}: sweep setting {key} = {getattr(cfg, key)[:60]!r}: "
                             f"{' '.join(str(exc).split())[:300]}") from None
    for spec in cfg.guides:
        try:
            guide_from_spec(spec)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{source}: sweep setting guides: {' '.join(str(exc).split())[:300]}") from None


# every setting's kind and range: a config file is data, checked before anything runs
INTS = {"seeds": (1, 1000), "first_seed": (0, 2**31 - 1), "steps": (1, 10**10), "trials": (1, 10_000),
        "laps": (1, 1000), "demo_laps": (1, 1000), "curve_steps": (1, 10**10), "checkpoint_every": (0, 10**10)}
STRS = ("scale", "world", "preset", "train_tracks", "test_tracks")
BOOLS = ("eval_on_train",)


def check_types(values: dict, source) -> None:
    """A one-line ``ValueError`` naming ``source``, the setting and its value unless every setting has
    its kind (integers in range, strings, booleans, guides as a string or a list of strings,
    ppo_overrides as an object of hyperparameters train accepts)."""
    def bad(key, want):
        return ValueError(f"{source}: sweep setting {key} = {str(values[key])[:60]!r} is not {want}")

    for key, (lo, hi) in INTS.items():
        v = values.get(key)
        if key in values and (isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi):
            raise bad(key, f"an integer {lo}..{hi}")
    for key in STRS:
        if key in values and not isinstance(values[key], str):
            raise bad(key, "a string")
    for key in BOOLS:
        if key in values and not isinstance(values[key], bool):
            raise bad(key, "true or false")
    if "preset" in values and values["preset"] not in ("paper", "fast"):
        raise bad("preset", "paper or fast")
    g = values.get("guides")
    if "guides" in values and not (isinstance(g, str) or (isinstance(g, (list, tuple)) and g
                                                          and all(isinstance(x, str) and x for x in g))):
        raise bad("guides", "a guide spec or a list of guide specs")
    over = values.get("ppo_overrides")
    if "ppo_overrides" in values:
        if not isinstance(over, dict):
            raise bad("ppo_overrides", "an object of PPO hyperparameters")

        try:
            check_overrides(over, "ppo")
        except ValueError as exc:
            raise ValueError(f"{source}: ppo_overrides: {exc}") from None


def config_from_dict(data: dict) -> SweepConfig:
    data = dict(data)
    data.setdefault("world", "classic")  # a sweep recorded before worlds were named ran in the classic world
    data["guides"] = tuple(data.get("guides", ("centre",)))
    data["methods"] = tuple(data.get("methods", DEFAULT_METHODS))
    return SweepConfig(**data)
