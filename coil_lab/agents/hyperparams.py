"""The presets (``PRESETS``), and the one table of hyperparameters ``train --set KEY=VALUE`` may change, per SB3
algorithm.

Both the command line (:func:`coil_lab.cli.args.check_train_args`, before anything runs) and training
(:func:`hyperparameters`, for the Python API and ``reproduce``) check overrides
with :func:`check_override` against :data:`TABLE`, so a key the CLI accepts is one training accepts.

Each entry: the key, the algorithms it applies to, and a check that returns what the value must be
(``None`` when it is fine). :func:`check_override` raises a one-line :class:`HyperparameterError`
naming the key and the algorithm, and returns the value in the type SB3 takes (ints as ``int``,
numbers as ``float``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass

ON_POLICY = ("ppo", "a2c")
OFF_POLICY = ("sac", "td3", "dqn")
ALGOS = ON_POLICY + OFF_POLICY
POLICY_KEYS = ("log_std_init", "net_arch", "activation_fn", "squash_output")  # these go into SB3's policy_kwargs


class HyperparameterError(ValueError):
    """An override ``train`` cannot use: an unknown key, one of another algorithm, or a value out of range."""


# ---------------------------------------------------------------------------- what this lab can run
# Ranges sized to what can run here (a laptop or a 2-core lab machine with a few GB of memory), each with the
# reason a refusal gives. n_steps × n_envs is bounded by bounding each: 64 environments × 65,536 steps.
MAX_ENVS = 64
ENVS_WHY = ("each environment is a worker process of about 60 MB (64 is 4 GB), and more workers than cores "
            "only wait for each other")
MAX_ROLLOUT_STEPS = 65_536
ROLLOUT_WHY = (f"a rollout holds n_steps × n_envs transitions in memory, so with up to {MAX_ENVS} environments "
               f"{MAX_ROLLOUT_STEPS:,} steps each is {MAX_ENVS * MAX_ROLLOUT_STEPS:,} transitions, about 1 GB "
               "(the paper's n_steps is 2048)")
MAX_BATCH = 65_536
BATCH_WHY = "a minibatch goes through the networks at once; 65,536 transitions is already the whole of most rollouts"
MAX_EPOCHS = 1000
EPOCHS_WHY = "each epoch is a pass over the whole rollout: 1000 already take minutes per update (the paper's PPO makes 10)"
MAX_GRADIENT_STEPS = 1000
GRADIENT_WHY = "gradient steps after each rollout; 1000 per step of the environment is already hours per 1000 steps"
MAX_TRAIN_STEPS = 10**10
TRAIN_STEPS_WHY = "the most a sweep trains; at this lab's 1,700 steps a second that is two months"
MAX_BUFFER = 10_000_000
BUFFER_WHY = "the replay buffer holds two observations a transition: 10,000,000 is about 2 GB"


def check_n_envs(n_envs) -> int:
    """``n_envs`` if it is a whole number 1..:data:`MAX_ENVS`; a one-line :class:`HyperparameterError` with the
    reason otherwise (the CLI's ``--n-envs`` and the API's ``n_envs``, before any worker starts)."""
    if isinstance(n_envs, bool) or not isinstance(n_envs, int) or not 1 <= n_envs <= MAX_ENVS:
        raise HyperparameterError(f"n_envs={str(n_envs)[:40]}: n_envs must be a whole number 1..{MAX_ENVS}: "
                                  f"{ENVS_WHY}")
    return n_envs


class _Number:
    """A number check: ``lo``/``hi`` bounds, ``integer`` values only, ``None`` allowed."""

    def __init__(self, lo=None, hi=None, *, lo_open=False, integer=False, allow_none=False, also=(), why=""):
        self.lo, self.hi, self.lo_open, self.integer, self.allow_none = lo, hi, lo_open, integer, allow_none
        self.also = also  # other literal values accepted as they are (gradient_steps=-1)
        self.why = why  # the reason for the range, given with a refusal

    def problem(self, value):
        if (value is None and self.allow_none) or (value in self.also and not isinstance(value, bool)):
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (
                self.integer and not (isinstance(value, int) or (isinstance(value, float) and value.is_integer()))):
            return "an integer" if self.integer else "a number"
        if not math.isfinite(value):
            return "a finite number"
        if abs(value) > 1e12:
            return "a number of magnitude at most 1e12"
        if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
            return f"{'above' if self.lo_open else 'at least'} {self.lo}"
        if self.hi is not None and value > self.hi:
            return f"at most {self.hi:,}" + (f": {self.why}" if self.why else "")
        return None

    def convert(self, value):
        if value is None or value in self.also:
            return value
        return int(value) if self.integer else float(value)


def _layers(v) -> bool:
    return isinstance(v, list) and 0 < len(v) <= 16 and all(
        isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= 4096 for n in v)


class _NetArch:
    def __init__(self, heads):
        self.heads = heads  # the dict keys SB3 takes: pi + vf (on-policy) or pi + qf (off-policy)

    def problem(self, value):
        if _layers(value) or (isinstance(value, dict) and value and set(value) <= set(self.heads)
                              and all(_layers(v) for v in value.values())):
            return None
        return ("a list of layer sizes 1..4096 such as [64,64], or "
                + "{" + ", ".join(f'"{h}": [...]' for h in self.heads) + "}")

    def convert(self, value):
        return value


class _Choice:
    def __init__(self, *options):
        self.options = options

    def problem(self, value):
        return None if isinstance(value, str) and value in self.options else "one of " + ", ".join(self.options)

    def convert(self, value):
        return value


class _Bool:
    def problem(self, value):
        return None if isinstance(value, bool) else "true or false"

    def convert(self, value):
        return value


class _EntCoef(_Number):
    def problem(self, value):
        if isinstance(value, str) and (value == "auto" or value.startswith("auto_")):
            if value == "auto" or _Number(0, lo_open=True).problem(_float_or_none(value[5:])) is None:
                return None
            return '"auto", "auto_<initial value above 0>" or a number at least 0'
        return super().problem(value)

    def convert(self, value):
        return value if isinstance(value, str) else float(value)


def _float_or_none(text):
    try:
        return float(text)
    except ValueError:
        return None


# key -> (check, the algorithms it applies to). SB3's own defaults (and training's presets) fill the rest.
_NET_ON, _NET_OFF = _NetArch(("pi", "vf")), _NetArch(("pi", "qf"))
TABLE: dict[str, tuple[object, tuple[str, ...]]] = {
    "learning_rate": (_Number(0, lo_open=True), ALGOS),
    "n_steps": (_Number(1, MAX_ROLLOUT_STEPS, integer=True, why=ROLLOUT_WHY), ON_POLICY),
    "batch_size": (_Number(2, MAX_BATCH, integer=True, why=BATCH_WHY), ("ppo",) + OFF_POLICY),
    "n_epochs": (_Number(1, MAX_EPOCHS, integer=True, why=EPOCHS_WHY), ("ppo",)),
    "gamma": (_Number(0, 1), ALGOS),
    "gae_lambda": (_Number(0, 1), ON_POLICY),
    "clip_range": (_Number(0, lo_open=True), ("ppo",)),
    "clip_range_vf": (_Number(0, lo_open=True, allow_none=True), ("ppo",)),
    "normalize_advantage": (_Bool(), ON_POLICY),
    "ent_coef": (_EntCoef(0), ON_POLICY + ("sac",)),
    "vf_coef": (_Number(0), ON_POLICY),
    "max_grad_norm": (_Number(0, lo_open=True), ON_POLICY + ("dqn",)),
    "target_kl": (_Number(0, lo_open=True, allow_none=True), ("ppo",)),
    "buffer_size": (_Number(1, MAX_BUFFER, integer=True, why=BUFFER_WHY), OFF_POLICY),
    "learning_starts": (_Number(0, integer=True), OFF_POLICY),
    "tau": (_Number(0, 1, lo_open=True), OFF_POLICY),
    "train_freq": (_Number(1, integer=True), OFF_POLICY),
    "gradient_steps": (_Number(1, MAX_GRADIENT_STEPS, integer=True, also=(-1,), why=GRADIENT_WHY), OFF_POLICY),
    "target_update_interval": (_Number(1, integer=True), ("sac", "dqn")),
    "policy_delay": (_Number(1, integer=True), ("td3",)),
    "target_policy_noise": (_Number(0), ("td3",)),
    "target_noise_clip": (_Number(0), ("td3",)),
    "exploration_fraction": (_Number(0, 1), ("dqn",)),
    "exploration_initial_eps": (_Number(0, 1), ("dqn",)),
    "exploration_final_eps": (_Number(0, 1), ("dqn",)),
    "log_std_init": (_Number(-20, 2), ("ppo", "a2c", "sac")),
    "net_arch": (None, ALGOS),  # its check depends on the algorithm: _NET_ON or _NET_OFF
    "activation_fn": (_Choice("tanh", "relu"), ALGOS),
    # a tanh-squashed Gaussian (coil_lab.agents.squashed), and a learning rate decaying linearly to 0
    "squash_output": (_Bool(), ON_POLICY),
    "lr_schedule": (_Choice("constant", "linear"), ON_POLICY),
}


def keys_for(algo: str) -> list[str]:
    """The keys ``--set`` takes for ``algo``, sorted."""
    return sorted(k for k, (_, algos) in TABLE.items() if algo.lower() in algos)


def check_override(key: str, value, algo: str):
    """``value`` as SB3 takes it, if ``key`` is a hyperparameter of ``algo`` and ``value`` is in range.

    Raises :class:`HyperparameterError` in one line naming the key and the algorithm otherwise.
    """
    algo = str(algo).lower()
    if algo not in ALGOS:
        raise HyperparameterError(f"unknown algorithm {algo!r}; known: {', '.join(ALGOS)}")
    if key not in TABLE:
        raise HyperparameterError(f"{key}: not a hyperparameter of {algo}; known: {', '.join(keys_for(algo))}")
    check, algos = TABLE[key]
    if algo not in algos:
        raise HyperparameterError(f"{key}: not a hyperparameter of {algo} (it is for {', '.join(algos)})")
    if key == "net_arch":
        check = _NET_ON if algo in ON_POLICY else _NET_OFF
    problem = check.problem(value)
    if problem:
        shown = repr(value) if isinstance(value, str) else f"{value:g}" if isinstance(value, float) else str(value)
        raise HyperparameterError(f"{key}={shown[:60]}: for {algo}, {key} must be {problem}")
    return check.convert(value)


def check_overrides(overrides: dict, algo: str) -> dict:
    """Every override checked (:func:`check_override`): a new dict of the converted values."""
    if not isinstance(overrides, dict):
        raise HyperparameterError(f"overrides must be an object of KEY: VALUE, not {type(overrides).__name__}")
    return {key: check_override(key, value, algo) for key, value in overrides.items()}


# ---------------------------------------------------------------------------- the presets
@dataclass(frozen=True)
class Preset:
    """PPO's hyperparameters (the network: actor and critic MLPs of ``net_arch``, ``activation_fn``)."""

    learning_rate: float = 3e-4
    n_steps: int = 2048
    batch_size: int = 64
    n_epochs: int = 10
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    net_arch: tuple[int, ...] = (64, 64)
    activation_fn: str = "tanh"
    log_std_init: float = 0.0

    def hyperparameters(self) -> dict:
        """SB3's keyword arguments, JSON-friendly (the activation as a name)."""
        d = dataclasses.asdict(self)
        arch = [int(n) for n in d.pop("net_arch")]
        policy = {"net_arch": {"pi": arch, "vf": list(arch)}, "activation_fn": d.pop("activation_fn"),
                  "log_std_init": d.pop("log_std_init")}
        return {**d, "policy_kwargs": policy}


PRESETS: dict[str, Preset] = {
    "paper": Preset(learning_rate=1e-5),  # paper §3.1; SB3's PPO defaults for the rest
    "fast": Preset(learning_rate=3e-4, n_steps=1024, batch_size=256, log_std_init=-1.6),
}

# Other SB3 algorithms: the same network, SB3's defaults otherwise (learning rate from the preset).
OTHER_ALGOS = {
    "a2c": {"policy_kwargs": {"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "activation_fn": "tanh",
                              "log_std_init": -1.6}},
    "sac": {"policy_kwargs": {"net_arch": [64, 64], "activation_fn": "tanh"}, "learning_starts": 1000},
    "td3": {"policy_kwargs": {"net_arch": [64, 64], "activation_fn": "tanh"}, "learning_starts": 1000},
    "dqn": {"policy_kwargs": {"net_arch": [64, 64], "activation_fn": "tanh"}, "learning_starts": 1000},
}


def hyperparameters(algo: str, preset: str, overrides: dict | None = None) -> dict:
    """The keyword arguments for the SB3 algorithm (JSON-friendly: activation as a name)."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; known presets: {', '.join(PRESETS)}")
    algo = algo.lower()
    if algo == "ppo":
        hp = PRESETS[preset].hyperparameters()
    elif algo in OTHER_ALGOS:
        hp = copy.deepcopy(OTHER_ALGOS[algo])
        hp["learning_rate"] = PRESETS[preset].learning_rate
    else:
        raise ValueError(f"unknown algorithm {algo!r}; known: {', '.join(ALGOS)}")
    for k, v in check_overrides(overrides or {}, algo).items():  # the table the CLI checks --set with
        if k in POLICY_KEYS:
            if k == "net_arch" and isinstance(v, list) and isinstance(hp.get("policy_kwargs", {}).get("net_arch"),
                                                                       dict):
                v = {"pi": list(v), "vf": list(v)}
            hp.setdefault("policy_kwargs", {})[k] = v
        else:
            hp[k] = v
    return hp


def sb3_kwargs(hp: dict) -> dict:
    """SB3's keyword arguments from :func:`hyperparameters`' JSON-friendly ones (the activation as a class,
    a linear schedule as a callable)."""
    import torch  # noqa: PLC0415 - heavy: torch; heavy: only when a model is built

    kw = copy.deepcopy(hp)
    pk = kw.get("policy_kwargs", {})
    if isinstance(pk.get("activation_fn"), str):
        pk["activation_fn"] = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[pk["activation_fn"]]
    if kw.pop("lr_schedule", "constant") == "linear":  # SB3 calls it with the progress remaining, 1 -> 0
        kw["learning_rate"] = LinearSchedule(float(kw["learning_rate"]))
    return kw


@dataclass(frozen=True)
class LinearSchedule:
    """A learning rate decaying linearly from ``start`` to 0 over the run (``--set lr_schedule=linear``): SB3
    evaluates it at the progress remaining, which a resumed run continues (it is 1 - steps / total steps)."""

    start: float

    def __call__(self, progress_remaining: float) -> float:
        return self.start * float(progress_remaining)
