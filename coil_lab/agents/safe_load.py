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
import json
import math
import os
import pickletools
import re
import warnings
import zipfile

import numpy as np
from gymnasium import spaces

from coil_lab.agents import ziplimits
from coil_lab.agents.modelfile import ModelFileError, layout_of
from coil_lab.fileio import open_regular

MAX_FILE_BYTES = 256 * 2**20  # the whole .zip
MAX_DATA_BYTES = 4 * 2**20  # the `data` JSON (SB3 writes about 20 KB; 4 MiB of hostile JSON: 118 MB)
MAX_POLICY_BYTES = 128 * 2**20  # policy.pth
MAX_OTHER_BYTES = 256 * 2**20  # members we never read are only size-checked
MAX_MEMBERS = 32  # entries in the model zip's directory (SB3 writes 6)
MAX_DIRECTORY_BYTES = 64 * 2**10
MAX_LAYER = 4096  # units in one hidden layer
MAX_LAYERS = 16
MAX_PARAMETERS = 16 * 2**20  # numbers in all the policy's networks together (the shipped ones: 12,000)
# policy.pth is itself a zip (torch's format): its pickle and its members are bounded before torch reads it
MAX_PTH_MEMBERS = 1024
MAX_PICKLE_BYTES = 256 * 2**10  # the shipped policies' data.pkl: 2 KB
MAX_PICKLE_OPCODES = 20_000  # the shipped ones: 568 (13 tensors); 200 tensors need about 9,000
MAX_TENSORS = 256
# tensor kinds a policy.pth may hold: dense, on the CPU, real floating point
DTYPES = ("float16", "bfloat16", "float32", "float64")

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
POLICY_KWARGS = {"net_arch", "activation_fn", "log_std_init", "ortho_init", "squash_output"}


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
    try:
        fh = open_regular(file)  # a FIFO or /dev/zero is refused here, without blocking
    except OSError as exc:
        raise _fail(file, f"cannot read the model file ({exc.strerror or exc})") from None
    with fh:
        size = os.fstat(fh.fileno()).st_size
        if size > MAX_FILE_BYTES:
            raise _fail(file, f"model file is {size / 2**20:.0f} MiB; at most {MAX_FILE_BYTES // 2**20} MiB is "
                              "read")
        try:
            with ziplimits.open_zip(fh, MAX_MEMBERS, MAX_DIRECTORY_BYTES) as zf:
                infos = zf.infolist()
                names = [i.filename for i in infos]
                unexpected = sorted(set(names) - MEMBERS)
                if unexpected:
                    raise _fail(file, f"unexpected member {unexpected[0]!r} in the model zip (an SB3 model holds "
                                      f"only {', '.join(sorted(MEMBERS))})")
                if len(names) != len(set(names)):
                    raise _fail(file, "the model zip names a member twice")
                for name in ("data", "policy.pth"):
                    if name not in names:
                        raise _fail(file, f"the model zip has no {name!r} (not a Stable-Baselines3 model file)")
                limits = {"data": MAX_DATA_BYTES, "policy.pth": MAX_POLICY_BYTES}
                ziplimits.check_members(zf, limits, MAX_OTHER_BYTES, MAX_OTHER_BYTES + MAX_POLICY_BYTES)
                blobs = {name: ziplimits.read_member(zf, name, limits[name]) for name in ("data", "policy.pth")}
        except ModelFileError:
            raise
        except ziplimits.ZipLimitError as exc:
            raise _fail(file, f"refusing the model zip: {exc}") from None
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
    import torch  # noqa: PLC0415 - heavy: torch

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
    if "squash_output" in pk:
        v = pk["squash_output"]
        if not isinstance(v, bool):
            raise _fail(file, f"model metadata: squash_output {v!r} is not true or false")
        out["squash_output"] = v
    return out


class _NoOptimizer:
    """A loaded policy only drives, so it gets no optimizer: building torch's Adam imports ``torch._dynamo``,
    about 3 s of a cold start (issue 28: the app's start-up)."""

    def __init__(self, params, lr=0.0, **_kw) -> None:
        self.param_groups: list = []


def build_policy(meta: dict, file):
    """An untrained SB3 policy of the shape the metadata describes (for driving: it has no optimizer)."""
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
        from stable_baselines3.common.policies import ActorCriticPolicy as cls  # noqa: PLC0415 - heavy: stable_baselines3

        kw["ortho_init"] = False  # the weights are replaced anyway
        if kw.get("squash_output"):
            from coil_lab.agents.squashed import SquashedActorCriticPolicy as cls  # noqa: PLC0415 - heavy: torch, stable_baselines3
        else:
            kw.pop("squash_output", None)
    else:
        if "squash_output" in kw:
            raise _fail(file, f"model metadata: squash_output is for PPO and A2C, not {algorithm}")
        kw.pop("ortho_init", None)
        if algorithm == "SAC":
            from stable_baselines3.sac.policies import SACPolicy as cls  # noqa: PLC0415 - heavy: stable_baselines3
        elif algorithm == "TD3":
            from stable_baselines3.td3.policies import TD3Policy as cls  # noqa: PLC0415 - heavy: stable_baselines3
            kw.pop("log_std_init", None)
        else:
            from stable_baselines3.dqn.policies import DQNPolicy as cls  # noqa: PLC0415 - heavy: stable_baselines3
            kw.pop("log_std_init", None)
    if algorithm in ("PPO", "A2C") and isinstance(kw.get("net_arch"), dict) and "qf" in kw["net_arch"]:
        raise _fail(file, "model metadata: net_arch.qf is for SAC / TD3, not an actor-critic policy")
    try:
        return cls(obs_space, action_space, lambda _: 0.0, optimizer_class=_NoOptimizer, **kw)
    except (TypeError, ValueError, AssertionError, KeyError) as exc:
        raise _fail(file, f"cannot build the policy its metadata describes ({_short(exc)})") from None


# ---------------------------------------------------------------------- sizes from the metadata
DEFAULT_ARCH = {"PPO": [64, 64], "A2C": [64, 64], "SAC": [256, 256], "TD3": [400, 300], "DQN": [64, 64]}
NETWORKS = {"PPO": 2, "A2C": 2, "SAC": 5, "TD3": 6, "DQN": 2}  # actor/critic copies each algorithm builds


def _mlp(inputs: int, layers: list[int], outputs: int) -> int:
    sizes = [inputs, *layers, outputs]
    return sum((a + 1) * b for a, b in zip(sizes, sizes[1:], strict=False))


def parameter_bound(meta: dict, file) -> int:
    """At most how many numbers the networks the metadata describes hold, from ``net_arch`` alone (no
    module is built); over :data:`MAX_PARAMETERS` is refused here, before anything is allocated."""
    algorithm = meta["algorithm"]
    kw = policy_kwargs_from_meta(meta, file)
    arch = kw.get("net_arch", DEFAULT_ARCH[algorithm])
    lists = list(arch.values()) if isinstance(arch, dict) else [arch]
    action = meta["action"]
    k = len(action["values_deg"]) if action.get("kind") == "discrete" else 1
    n = layout_of(meta).size
    bound = NETWORKS[algorithm] * max(_mlp(n + k, layers, k + 1) for layers in lists)
    if bound > MAX_PARAMETERS:
        raise _fail(file, f"model metadata: its net_arch describes networks of up to {bound:,} numbers; COIL Lab "
                          f"loads at most {MAX_PARAMETERS:,}")
    return bound


# ---------------------------------------------------------------------- weights
def _check_archive(blob: bytes, file) -> None:
    """policy.pth, before torch reads it: torch's zip format, uncompressed members within the limits, and a
    pickle whose instructions are counted (torch's own reader has no such limits)."""
    if not blob.startswith(b"PK\x03\x04"):
        raise _fail(file, "policy.pth is not in torch's zip format (the legacy format is not read)")
    try:
        with ziplimits.open_zip(io.BytesIO(blob), MAX_PTH_MEMBERS, MAX_PTH_MEMBERS * 1024) as zf:
            ziplimits.check_members(zf, {}, MAX_POLICY_BYTES, MAX_POLICY_BYTES, stored_only=True)
            pickles = [i.filename for i in zf.infolist() if i.filename.endswith("data.pkl")]
            if len(pickles) != 1:
                raise ziplimits.ZipLimitError(f"{len(pickles)} data.pkl records; torch's format has one")
            text = ziplimits.read_member(zf, pickles[0], MAX_PICKLE_BYTES)
    except ziplimits.ZipLimitError as exc:
        raise _fail(file, f"policy.pth refused: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - a damaged inner archive
        raise _fail(file, f"policy.pth is not a readable torch archive ({_short(exc)})") from None
    ops = storages = 0
    try:
        for op, _arg, _pos in pickletools.genops(text):  # parses only: nothing is built or called
            ops += 1
            if ops > MAX_PICKLE_OPCODES:
                raise _fail(file, f"policy.pth's pickle has more than {MAX_PICKLE_OPCODES:,} instructions; a "
                                  "policy's has a few hundred")
            if op.name == "BINPERSID":
                storages += 1
                if storages > MAX_TENSORS:
                    raise _fail(file, f"policy.pth refers to more than {MAX_TENSORS} storages")
    except ModelFileError:
        raise
    except Exception as exc:  # noqa: BLE001 - pickletools' ValueError on a damaged stream, and the like
        raise _fail(file, f"policy.pth's pickle cannot be read ({_short(exc)})") from None


def read_state(blob: bytes, file) -> dict:
    """policy.pth's tensors by name, each dense, on the CPU and of a real floating-point dtype."""
    import torch  # noqa: PLC0415 - heavy: torch

    _check_archive(blob, file)
    try:
        with warnings.catch_warnings():  # torch warns about pickle protocols before refusing: one line only
            warnings.simplefilter("ignore")
            state = torch.load(io.BytesIO(blob), map_location="cpu", weights_only=True)
    except Exception as exc:  # weights-only unpickler refusals, damaged archives, truncated data
        raise _fail(file, f"policy.pth is not a plain tensor file; refusing it ({_short(exc)})") from None
    if not isinstance(state, dict) or not all(isinstance(k, str) for k in state):
        raise _fail(file, "policy.pth does not hold a dictionary of named tensors")
    if len(state) > MAX_TENSORS:
        raise _fail(file, f"policy.pth holds {len(state)} entries; a policy has at most {MAX_TENSORS}")
    for name, got in state.items():
        if not isinstance(got, torch.Tensor):
            raise _fail(file, f"policy.pth entry {name[:80]!r} is a {type(got).__name__}, not a tensor")
        if got.is_nested or got.layout != torch.strided:
            what = "nested" if got.is_nested else str(got.layout).replace("torch.", "")
            raise _fail(file, f"policy.pth tensor {name[:80]!r} is {what}; only dense (strided) tensors are read")
        if got.device.type != "cpu":
            raise _fail(file, f"policy.pth tensor {name[:80]!r} is on device {got.device.type!r}, not the CPU")
        dtype = str(got.dtype).replace("torch.", "")
        if dtype not in DTYPES:
            raise _fail(file, f"policy.pth tensor {name[:80]!r} is {dtype}; a policy's weights are one of "
                              f"{', '.join(DTYPES)}")
    return state


def load_weights(policy, state: dict, file) -> None:
    """``state`` into ``policy``, after checking every tensor's name and shape and, once cast to the
    float32 the policy runs in, its values (1e300 in float64 is inf in float32, and refused)."""
    import torch  # noqa: PLC0415 - heavy: torch

    expected = policy.state_dict()
    missing = [k for k in expected if k not in state]
    extra = [k for k in state if k not in expected]
    if missing or extra:
        what = f"has no tensor {missing[0]!r}" if missing else f"has an unexpected tensor {extra[0][:80]!r}"
        raise _fail(file, f"policy.pth {what}: its network is not the one the metadata describes")
    cast = {}
    for name, want in expected.items():
        got = state[name]
        if tuple(got.shape) != tuple(want.shape):
            raise _fail(file, f"policy.pth tensor {name!r} has shape {tuple(got.shape)}, but the network its "
                              f"metadata describes needs {tuple(want.shape)}")
        value = got.to(want.dtype)
        if not bool(torch.isfinite(value).all()):
            raise _fail(file, f"policy.pth tensor {name!r} holds NaN or infinite values (as {want.dtype})")
        cast[name] = value
    policy.load_state_dict(cast, strict=True)
    policy.set_training_mode(False)


def load_sb3_policy(file, meta: dict):
    """The policy of the SB3 model ``file`` (validated metadata ``meta``), loaded without unpickling anything.

    Order: the zip's structure; the networks' size from the metadata (no module built yet); policy.pth's
    archive, pickle and tensor kinds; their total size against the metadata's; only then the policy is
    built and the weights checked tensor by tensor.
    """
    algorithm = meta["algorithm"]
    if algorithm not in DATA_KEYS:
        raise _fail(file, f"model metadata: algorithm {algorithm!r} is not an SB3 algorithm COIL Lab loads "
                          f"({', '.join(DATA_KEYS)})")
    _, blob = read_zip(file, algorithm)
    bound = parameter_bound(meta, file)
    state = read_state(blob, file)
    total = sum(int(t.numel()) for t in state.values())
    if total > bound:
        raise _fail(file, f"policy.pth holds {total:,} numbers, more than the at most {bound:,} of the network "
                          "its metadata describes")
    policy = build_policy(meta, file)
    load_weights(policy, state, file)
    return policy
