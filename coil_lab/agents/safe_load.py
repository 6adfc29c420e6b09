"""Load an SB3 model file without running anything it contains.

SB3's own ``load`` unpickles every ``:serialized:`` entry of the zip's
``data`` JSON with cloudpickle (``lr_schedule``, ``observation_space``,
``policy_class``, any extra key), and a pickle can run arbitrary code. This
module never unpickles: it

1. opens the ``.zip`` with :mod:`zipfile`, within size limits, and refuses any
   member it does not expect (only SB3's own file names) and any ``data`` key
   SB3 does not write for that algorithm — the ``data`` values themselves are
   never decoded;
2. builds the policy network from COIL Lab's JSON metadata beside the model
   (observation size, action kind and range, ``net_arch``, activation);
3. reads ``policy.pth`` with ``torch.load(weights_only=True)`` (plain tensors
   only; torch refuses any other object) and checks that it holds exactly the
   policy's tensors, each of the shape the metadata implies, all finite.

What it returns is the SB3 *policy* (a ``torch.nn.Module`` with SB3's
``predict``), not the algorithm object: everything needed to drive, nothing
needed to keep training. Files are still written by plain SB3 ``save`` and so
still open in SB3 for those who trust them.

Every failure raises :class:`~coil_lab.agents.modelfile.ModelFileError` with
one line naming the file and what is wrong.
"""

from __future__ import annotations

import io
import math
import re
import warnings
import zipfile
from pathlib import Path

from coil_lab.agents.modelfile import ModelFileError

MAX_FILE_BYTES = 256 * 2**20  # the whole .zip
MAX_DATA_BYTES = 16 * 2**20  # the `data` JSON
MAX_POLICY_BYTES = 128 * 2**20  # policy.pth
MAX_OTHER_BYTES = 256 * 2**20  # members we never read are only size-checked
MAX_LAYER = 4096  # units in one hidden layer
MAX_LAYERS = 16

# The members SB3 2.x writes. We read `data` (keys only) and `policy.pth`; the rest is never opened.
MEMBERS = {"data", "policy.pth", "pytorch_variables.pth", "_stable_baselines3_version", "system_info.txt",
           "policy.optimizer.pth", "actor.optimizer.pth", "critic.optimizer.pth", "ent_coef_optimizer.pth"}

# The keys of `data` SB3 2.x writes, per algorithm (its BaseAlgorithm.__dict__ less what it excludes).
_COMMON = {"policy_class", "verbose", "policy_kwargs", "num_timesteps", "_total_timesteps",
           "_num_timesteps_at_start", "seed", "action_noise", "start_time", "learning_rate", "tensorboard_log",
           "_last_obs", "_last_episode_starts", "_last_original_obs", "_episode_num", "use_sde", "sde_sample_freq",
           "_current_progress_remaining", "_stats_window_size", "ep_info_buffer", "ep_success_buffer",
           "_n_updates", "observation_space", "action_space", "n_envs", "lr_schedule", "gamma", "n_steps"}
_ON_POLICY = _COMMON | {"gae_lambda", "ent_coef", "vf_coef", "max_grad_norm", "rollout_buffer_class",
                        "rollout_buffer_kwargs", "normalize_advantage"}
_OFF_POLICY = _COMMON | {"buffer_size", "batch_size", "learning_starts", "tau", "train_freq", "gradient_steps",
                         "optimize_memory_usage", "replay_buffer_class", "replay_buffer_kwargs", "use_sde_at_warmup"}
DATA_KEYS = {
    "PPO": _ON_POLICY | {"batch_size", "n_epochs", "clip_range", "clip_range_vf", "target_kl"},
    "A2C": _ON_POLICY | {"use_rms_prop", "rms_prop_eps"},
    "SAC": _OFF_POLICY | {"ent_coef", "target_entropy", "target_update_interval", "batch_norm_stats",
                          "batch_norm_stats_target"},
    "TD3": _OFF_POLICY | {"policy_delay", "target_policy_noise", "target_noise_clip", "actor_batch_norm_stats",
                          "actor_batch_norm_stats_target", "critic_batch_norm_stats",
                          "critic_batch_norm_stats_target"},
    "DQN": _OFF_POLICY | {"exploration_fraction", "exploration_initial_eps", "exploration_final_eps",
                          "exploration_rate", "exploration_schedule", "target_update_interval", "max_grad_norm",
                          "batch_norm_stats", "batch_norm_stats_target", "_n_calls"},
}

# policy_kwargs the metadata may carry, and what each may hold; anything else is refused.
ACTIVATIONS = ("tanh", "relu")
POLICY_KWARGS = {"net_arch", "activation_fn", "log_std_init", "ortho_init"}


def _fail(file, message: str) -> ModelFileError:
    return ModelFileError(f"{file}: {message}")


def _short(exc: BaseException, limit: int = 160) -> str:
    """An exception as one short line (torch's messages run to many lines)."""
    text = str(exc)
    found = re.search(r"Unsupported global: [^\n]*|WeightsUnpickler error:\s*[^\n]+", text)
    if found:
        text = found.group(0)
    elif "Weights only load failed" in text:
        text = "torch's weights-only loader refused it"
    line = " ".join(text.split())
    line = line[:limit] + ("..." if len(line) > limit else "")
    return f"{type(exc).__name__}: {line}" if line else type(exc).__name__


# ---------------------------------------------------------------------- the zip
def read_zip(file, algorithm: str) -> tuple[set, bytes]:
    """The ``data`` keys and the ``policy.pth`` bytes of an SB3 zip, after every structural check."""
    import json

    path = Path(file)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise _fail(file, f"cannot read the model file ({exc.strerror})") from None
    if size > MAX_FILE_BYTES:
        raise _fail(file, f"model file is {size / 2**20:.0f} MiB; at most {MAX_FILE_BYTES // 2**20} MiB is read")
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            names = [i.filename for i in infos]
            unexpected = sorted(set(names) - MEMBERS)
            if unexpected:
                raise _fail(file, f"unexpected member {unexpected[0]!r} in the model zip (an SB3 model holds only "
                                  f"{', '.join(sorted(MEMBERS))})")
            if len(names) != len(set(names)):
                raise _fail(file, "the model zip names a member twice")
            for name in ("data", "policy.pth"):
                if name not in names:
                    raise _fail(file, f"the model zip has no {name!r} (not a Stable-Baselines3 model file)")
            limits = {"data": MAX_DATA_BYTES, "policy.pth": MAX_POLICY_BYTES}
            for info in infos:
                if info.flag_bits & 0x1:
                    raise _fail(file, f"member {info.filename!r} is encrypted")
                if info.file_size > limits.get(info.filename, MAX_OTHER_BYTES):
                    raise _fail(file, f"member {info.filename!r} is {info.file_size} bytes uncompressed, more "
                                      "than a model file holds")
            blobs = {}
            for name in ("data", "policy.pth"):
                with zf.open(name) as fh:  # bounded read: the header's size may lie
                    blob = fh.read(limits[name] + 1)
                if len(blob) > limits[name]:
                    raise _fail(file, f"member {name!r} is larger than a model file holds")
                blobs[name] = blob
    except ModelFileError:
        raise
    except zipfile.BadZipFile as exc:
        raise _fail(file, f"not a model zip ({_short(exc)})") from None
    except (OSError, EOFError, RuntimeError, NotImplementedError, ValueError, zipfile.LargeZipFile) as exc:
        raise _fail(file, f"cannot read the model zip ({_short(exc)})") from None
    except Exception as exc:  # zlib.error and friends: a damaged archive, whatever the module
        raise _fail(file, f"cannot read the model zip ({_short(exc)})") from None
    try:
        data = json.loads(blobs["data"].decode("utf-8"))
    except (ValueError, RecursionError) as exc:
        raise _fail(file, f"its 'data' entry is not JSON ({_short(exc)})") from None
    if not isinstance(data, dict):
        raise _fail(file, "its 'data' entry is not a JSON object")
    allowed = DATA_KEYS[algorithm]
    extra = sorted(k for k in data if k not in allowed)
    if extra:
        raise _fail(file, f"unexpected key {extra[0]!r} in the model's data (not one {algorithm} saves); "
                          "refusing to load")
    if data.get("use_sde") not in (None, False):
        raise _fail(file, "the model uses state-dependent exploration (use_sde), which COIL Lab does not load")
    return set(data), blobs["policy.pth"]


# ---------------------------------------------------------------------- the policy from metadata
def _layers(value, file, what: str) -> list[int]:
    if not isinstance(value, list) or len(value) > MAX_LAYERS:
        raise _fail(file, f"model metadata: {what} must be a list of at most {MAX_LAYERS} layer sizes")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_LAYER:
            raise _fail(file, f"model metadata: {what} has layer size {v!r}; expected integers 1..{MAX_LAYER}")
    return list(value)


def policy_kwargs_from_meta(meta: dict, file) -> dict:
    """The SB3 policy keyword arguments the metadata describes (checked; activation as a torch class)."""
    import torch

    hp = meta.get("hyperparameters") or {}
    if not isinstance(hp, dict):
        raise _fail(file, "model metadata: 'hyperparameters' must be an object")
    pk = hp.get("policy_kwargs") or {}
    if not isinstance(pk, dict):
        raise _fail(file, "model metadata: 'hyperparameters.policy_kwargs' must be an object")
    extra = sorted(set(pk) - POLICY_KWARGS)
    if extra:
        raise _fail(file, f"model metadata: unsupported policy_kwargs {extra[0]!r} (COIL Lab rebuilds policies "
                          f"from {', '.join(sorted(POLICY_KWARGS))})")
    out: dict = {}
    if "net_arch" in pk:
        arch = pk["net_arch"]
        if isinstance(arch, dict):
            bad = sorted(set(arch) - {"pi", "vf", "qf"})
            if bad or not arch:
                raise _fail(file, f"model metadata: net_arch keys must be pi, vf or qf, got {sorted(arch)}")
            out["net_arch"] = {k: _layers(v, file, f"net_arch.{k}") for k, v in arch.items()}
        else:
            out["net_arch"] = _layers(arch, file, "net_arch")
    act = pk.get("activation_fn", "tanh")
    if act not in ACTIVATIONS:
        raise _fail(file, f"model metadata: activation_fn {act!r} is not one of {', '.join(ACTIVATIONS)}")
    out["activation_fn"] = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[act]
    if "log_std_init" in pk:
        v = pk["log_std_init"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise _fail(file, f"model metadata: log_std_init {v!r} is not a finite number")
        out["log_std_init"] = float(v)
    return out


def build_policy(meta: dict, file):
    """An untrained SB3 policy of the shape the metadata describes."""
    import numpy as np
    from gymnasium import spaces

    from coil_lab.agents.modelfile import layout_of

    algorithm = meta["algorithm"]
    layout = layout_of(meta)
    obs_space = spaces.Box(-np.inf, np.inf, shape=(layout.size,), dtype=np.float32)
    action = meta["action"]
    kw = policy_kwargs_from_meta(meta, file)
    if algorithm == "DQN":
        if action["kind"] != "discrete":
            raise _fail(file, "model metadata: a DQN model needs a discrete action (values_deg)")
        action_space = spaces.Discrete(len(action["values_deg"]))
    else:
        if action["kind"] != "box":
            raise _fail(file, f"model metadata: a {algorithm} model needs a box action (low, high)")
        action_space = spaces.Box(float(action["low"]), float(action["high"]), shape=(1,), dtype=np.float32)
    if algorithm in ("PPO", "A2C"):
        from stable_baselines3.common.policies import ActorCriticPolicy as cls

        kw["ortho_init"] = False  # the weights are replaced anyway
    else:
        kw.pop("ortho_init", None)
        if algorithm == "SAC":
            from stable_baselines3.sac.policies import SACPolicy as cls
        elif algorithm == "TD3":
            from stable_baselines3.td3.policies import TD3Policy as cls
            kw.pop("log_std_init", None)
        else:
            from stable_baselines3.dqn.policies import DQNPolicy as cls
            kw.pop("log_std_init", None)
    if algorithm in ("PPO", "A2C") and isinstance(kw.get("net_arch"), dict) and "qf" in kw["net_arch"]:
        raise _fail(file, "model metadata: net_arch.qf is for SAC / TD3, not an actor-critic policy")
    try:
        return cls(obs_space, action_space, lambda _: 0.0, **kw)
    except (TypeError, ValueError, AssertionError, KeyError) as exc:
        raise _fail(file, f"cannot build the policy its metadata describes ({_short(exc)})") from None


# ---------------------------------------------------------------------- weights
def load_weights(policy, blob: bytes, file) -> None:
    """``policy.pth`` (weights only) into ``policy``, after checking every tensor's name, shape and values."""
    import torch

    try:
        with warnings.catch_warnings():  # torch warns about pickle protocols before refusing: one line only
            warnings.simplefilter("ignore")
            state = torch.load(io.BytesIO(blob), map_location="cpu", weights_only=True)
    except Exception as exc:  # weights-only unpickler refusals, damaged archives, truncated data
        raise _fail(file, f"policy.pth is not a plain tensor file; refusing it ({_short(exc)})") from None
    if not isinstance(state, dict) or not all(isinstance(k, str) for k in state):
        raise _fail(file, "policy.pth does not hold a dictionary of named tensors")
    expected = policy.state_dict()
    missing = [k for k in expected if k not in state]
    extra = [k for k in state if k not in expected]
    if missing or extra:
        what = f"has no tensor {missing[0]!r}" if missing else f"has an unexpected tensor {extra[0]!r}"
        raise _fail(file, f"policy.pth {what}: its network is not the one the metadata describes")
    for name, want in expected.items():
        got = state[name]
        if not isinstance(got, torch.Tensor):
            raise _fail(file, f"policy.pth entry {name!r} is a {type(got).__name__}, not a tensor")
        if tuple(got.shape) != tuple(want.shape):
            raise _fail(file, f"policy.pth tensor {name!r} has shape {tuple(got.shape)}, but the network its "
                              f"metadata describes needs {tuple(want.shape)}")
        if not got.is_floating_point():
            raise _fail(file, f"policy.pth tensor {name!r} is {got.dtype}, not floating point")
        if not bool(torch.isfinite(got).all()):
            raise _fail(file, f"policy.pth tensor {name!r} holds NaN or infinite values")
    policy.load_state_dict(state, strict=True)
    policy.set_training_mode(False)


def load_sb3_policy(file, meta: dict):
    """The policy of the SB3 model ``file`` (validated metadata ``meta``), loaded without unpickling anything."""
    algorithm = meta["algorithm"]
    if algorithm not in DATA_KEYS:
        raise _fail(file, f"model metadata: algorithm {algorithm!r} is not an SB3 algorithm COIL Lab loads "
                          f"({', '.join(DATA_KEYS)})")
    _, blob = read_zip(file, algorithm)
    policy = build_policy(meta, file)
    load_weights(policy, blob, file)
    return policy
