"""Malformed inputs, the way an attacker or a clumsy user makes them, and what COIL Lab does with each.

    python benchmarks/fuzz_inputs.py [--tracks 300] [--seed 0] [--timeout 20] [--only tracks,models,cli,third,args]

Generates, in a temporary folder:

* track files of the three formats (COIL Lab JSON, the original simulator's
  CSV, Formula Student ``tag,x,y``): byte damage, non-UTF-8 bytes, deep
  nesting, 400-digit numbers, wrong types, lone surrogates and control
  characters in names, 10^6 cones, all cones at one point, a start outside
  the track, coordinates offset by 1e15, ...;
* model files (``.zip`` + ``.json``, ``.skops`` + ``.json``) crafted from a
  freshly trained tiny model: pickles in the zip's ``data`` that would write
  a marker file if anything unpickled them, pickles in place of
  ``policy.pth``, unexpected members, zip bombs, shape mismatches, lying
  metadata (wrong algorithm, non-dict observation, missing action keys,
  low == high, a forest with 40 inputs, ...), each tried with ``eval`` and
  with ``watch --record``;
* wrong command lines;
* the third hardening pass (``third``): results folders copied from runs/paper-scale with one field changed
  (``report``), settings beyond what can run, outputs that cannot be written, a settings.json the app must
  survive, track names that a working folder could hide or a comma could split (:func:`third_pass_cases`);
* every option of a command given each hostile value in turn (``args``: NaN, inf, -1, 0, 1e308, a 400-digit
  integer, empty, a directory, /dev/zero; :func:`argument_cases`).

Each case runs ``python main.py ...`` in a worker process (``coil_lab.cli.main``
with a timeout) and is classed: *clean error* (exit code 2 and at most one
line on stderr, or argparse's usage error), *fine* (it worked and was meant
to), *broken* (accepted though wrong: a track that crashes the car at once, a
command that should have been refused), *traceback*, *hang* (past the
timeout) or *code executed* (the marker file appeared). Prints the table.
The test corpus (``tests/test_fuzz_*.py``) uses the same generators.
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import io
import json
import math
import multiprocessing as mp
import os
import pickle
import shutil
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


# ============================================================================ payloads
class Payload:
    """Unpickling this runs ``open(marker, 'w').write('pwned')`` — proof that code ran."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').write('pwned')",))


def payload_pickle(marker) -> bytes:
    return pickle.dumps(Payload(str(marker)), protocol=4)


def serialized(marker) -> dict:
    """An SB3 ``data`` entry whose cloudpickle would run the payload."""
    return {":type:": "<class 'object'>", ":serialized:": base64.b64encode(payload_pickle(marker)).decode()}


# ============================================================================ model files
def tiny_model(out: Path, method: str = "coil", steps: int = 64) -> Path:
    """Train a tiny model the ordinary way (``train_ppo``); returns ``out.zip``."""
    from coil_lab.agents.training import train_ppo

    guides = ["centre"] if method == "coil" else []
    result = train_ppo(method, guides, steps=steps, seed=0, n_envs=1, out=out, vec="dummy",
                       overrides={"n_steps": 32, "batch_size": 32, "n_epochs": 1}, checkpoint_every=32,
                       best_window=1, eval_tracks=None, progress=False, tensorboard=False)
    return Path(result.model_path)


def tiny_forest(out: Path, n_inputs: int = 20, rows: int = 60, seed: int = 0) -> Path:
    """A small Random Forest saved as a BC model (``out.skops`` + ``out.json``) over ``n_inputs`` numbers."""
    import numpy as np

    from coil_lab.agents.bc import train_bc

    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (rows, n_inputs)).astype(np.float32)
    demos = {"observations": X, "actions": np.tanh(X[:, 0]).astype(np.float32),
             "meta": {"guide": "centre", "tracks": ["kidney"], "laps": 1, "max_steer_deg": 80.0}}
    return Path(train_bc(demos, out, n_estimators=3, min_samples_leaf=5, seed=seed).model_path)


def _members(zip_path) -> dict[str, bytes]:
    with zipfile.ZipFile(zip_path) as zf:
        return {n: zf.read(n) for n in zf.namelist()}


def _write_zip(path, members: dict[str, bytes] | list) -> None:
    import warnings

    items = members.items() if isinstance(members, dict) else members
    with warnings.catch_warnings(), zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        warnings.simplefilter("ignore")  # "Duplicate name": on purpose
        for name, blob in items:
            zf.writestr(name, blob)


def craft_models(base_zip: Path, base_skops: Path, outdir: Path, marker: Path) -> list[tuple[str, Path, str]]:
    """Crafted model files: ``(name, path, expect)``; ``expect`` is ``"refuse"`` or ``"load"``.

    ``"load"`` cases hold a pickle payload only in ``data`` values that SB3
    itself writes (``lr_schedule``, ``observation_space``, ...): loading must
    succeed and the payload must never run.
    """
    import numpy as np
    import torch

    outdir.mkdir(parents=True, exist_ok=True)
    members = _members(base_zip)
    meta = json.loads(base_zip.with_suffix(".json").read_text())
    data = json.loads(members["data"])
    cases: list[tuple[str, Path, str]] = []

    def add(name, expect, zip_members=None, meta_obj=None, meta_text=None, raw=None):
        path = outdir / f"{name}.zip"
        if raw is not None:
            path.write_bytes(raw)
        else:
            _write_zip(path, members if zip_members is None else zip_members)
        text = meta_text if meta_text is not None else json.dumps(meta if meta_obj is None else meta_obj)
        if isinstance(text, bytes):
            path.with_suffix(".json").write_bytes(text)
        else:
            path.with_suffix(".json").write_text(text, encoding="utf-8", errors="surrogatepass")
        cases.append((name, path, expect))

    def with_data(**changes):
        d = dict(data)
        for k, v in changes.items():
            if v is None:
                d.pop(k, None)
            else:
                d[k] = v
        return {**members, "data": json.dumps(d).encode()}

    def with_meta(path_keys, value):
        m = json.loads(json.dumps(meta))
        node = m
        for k in path_keys[:-1]:
            node = node[k]
        if value is KeyError:
            node.pop(path_keys[-1], None)
        else:
            node[path_keys[-1]] = value
        return m

    def with_state(fn):
        state = torch.load(io.BytesIO(members["policy.pth"]), weights_only=True)
        fn(state)
        buf = io.BytesIO()
        torch.save(state, buf)
        return {**members, "policy.pth": buf.getvalue()}

    add("plain", "load")
    # pickles in data: keys SB3 writes (never decoded) and keys it does not (refused)
    for key in ("lr_schedule", "observation_space", "action_space", "policy_class", "clip_range", "policy_kwargs",
                "_last_obs", "ep_info_buffer"):
        add(f"payload-data-{key}", "load", with_data(**{key: serialized(marker)}))
    for key in ("evil", "__reduce__", "custom_objects"):
        add(f"payload-extra-key-{key}", "refuse", with_data(**{key: serialized(marker)}))
    # pickles where tensors belong
    add("payload-policy-pth", "refuse", {**members, "policy.pth": payload_pickle(marker)})
    buf = io.BytesIO()
    torch.save({"x": Payload(str(marker))}, buf)
    add("payload-policy-pth-torch-save", "refuse", {**members, "policy.pth": buf.getvalue()})
    add("payload-extra-member", "refuse", {**members, "evil.pkl": payload_pickle(marker)})
    add("payload-pytorch-variables", "load", {**members, "pytorch_variables.pth": payload_pickle(marker)})
    add("traversal-member", "refuse", {**members, "../../evil.txt": b"x"})
    add("duplicate-member", "refuse", list(members.items()) + [("data", members["data"])])
    add("no-policy", "refuse", {k: v for k, v in members.items() if k != "policy.pth"})
    add("no-data", "refuse", {k: v for k, v in members.items() if k != "data"})
    add("empty-file", "refuse", raw=b"")
    add("not-a-zip", "refuse", raw=b"this is not a zip file\n" * 10)
    add("random-bytes", "refuse", raw=np.random.default_rng(0).bytes(3000))
    whole = base_zip.read_bytes()
    add("truncated", "refuse", raw=whole[: len(whole) // 2])
    add("zip-bomb", "refuse", {**members, "system_info.txt": b"\0" * (300 * 2**20)})
    add("data-not-json", "refuse", {**members, "data": b"{not json"})
    add("data-not-utf8", "refuse", {**members, "data": b'{"a": "\xff\xfe"}'})
    add("data-list", "refuse", {**members, "data": b"[1, 2]"})
    add("data-deep", "refuse", {**members, "data": b"[" * 100_000 + b"]" * 100_000})
    add("data-huge-int", "refuse", {**members, "data": b'{"seed": ' + b"9" * 5000 + b"}"})
    add("data-use-sde", "refuse", with_data(use_sde=True))
    add("policy-pth-garbage", "refuse", {**members, "policy.pth": b"\x80\x04garbage"})
    add("policy-pth-list", "refuse", {**members, "policy.pth": _torch_bytes([1, 2, 3])})
    # weights that do not fit the network the metadata describes
    first = next(k for k in torch.load(io.BytesIO(members["policy.pth"]), weights_only=True) if k.endswith("weight"))
    add("shape-mismatch", "refuse", with_state(lambda s: s.__setitem__(first, torch.zeros(3, 3))))
    add("missing-tensor", "refuse", with_state(lambda s: s.pop(first)))
    add("extra-tensor", "refuse", with_state(lambda s: s.__setitem__("evil", torch.zeros(1))))
    add("nan-weights", "refuse", with_state(lambda s: s[first].fill_(float("nan"))))
    add("int-weights", "refuse", with_state(lambda s: s.__setitem__(first, s[first].to(torch.int64))))
    # lying metadata
    add("meta-algorithm-sac", "refuse", meta_obj=with_meta(["algorithm"], "SAC"))
    add("meta-algorithm-dqn", "refuse", meta_obj=with_meta(["algorithm"], "DQN"))
    add("meta-algorithm-unknown", "refuse", meta_obj=with_meta(["algorithm"], "os.system"))
    add("meta-algorithm-forest", "refuse", meta_obj=with_meta(["algorithm"], "RandomForest"))
    add("meta-method-bc", "refuse", meta_obj=with_meta(["method"], "bc"))
    add("meta-observation-list", "refuse", meta_obj=with_meta(["observation"], [20, 1]))
    add("meta-observation-str", "refuse", meta_obj=with_meta(["observation"], "20"))
    add("meta-observation-size", "refuse", meta_obj=with_meta(["observation", "size"], 40))
    add("meta-base-size-str", "refuse", meta_obj=with_meta(["observation", "base_size"], "20"))
    add("meta-base-size-40", "refuse", meta_obj=with_meta(["observation"], {"base_size": 40, "guides":
                                                                              meta["observation"]["guides"]}))
    add("meta-guides-dict", "refuse", meta_obj=with_meta(["observation", "guides"], {"a": 1}))
    add("meta-guide-unknown", "refuse", meta_obj=with_meta(["observation", "guides"], ["warp"]))
    add("meta-guide-bc-missing", "refuse", meta_obj=with_meta(["observation", "guides"], ["bc:/nonexistent/x"]))
    add("meta-guide-noisy-abc", "refuse", meta_obj=with_meta(["observation", "guides"], ["noisy:abc"]))
    add("meta-action-missing", "refuse", meta_obj=with_meta(["action"], KeyError))
    add("meta-action-list", "refuse", meta_obj=with_meta(["action"], [-1, 1]))
    add("meta-action-no-low", "refuse", meta_obj=with_meta(["action", "low"], KeyError))
    add("meta-action-no-high-deg", "refuse", meta_obj=with_meta(["action", "high_deg"], KeyError))
    add("meta-action-low-eq-high", "refuse", meta_obj=with_meta(["action", "high"], -1.0))
    add("meta-action-deg-eq", "refuse", meta_obj=with_meta(["action", "high_deg"], -80.0))
    add("meta-action-inf", "refuse", meta_obj=with_meta(["action", "high_deg"], 1e999))
    add("meta-action-str", "refuse", meta_obj=with_meta(["action", "low"], "-1"))
    add("meta-action-kind", "refuse", meta_obj=with_meta(["action", "kind"], "exec"))
    add("meta-action-discrete", "refuse", meta_obj=with_meta(["action"], {"kind": "discrete", "values_deg": []}))
    add("meta-net-arch-lie", "refuse", meta_obj=with_meta(["hyperparameters", "policy_kwargs", "net_arch"], [32]))
    add("meta-net-arch-huge", "refuse", meta_obj=with_meta(["hyperparameters", "policy_kwargs", "net_arch"],
                                                           [10**9]))
    add("meta-activation", "refuse", meta_obj=with_meta(["hyperparameters", "policy_kwargs", "activation_fn"],
                                                        "os.system"))
    add("meta-policy-kwargs-extra", "refuse", meta_obj=with_meta(["hyperparameters", "policy_kwargs",
                                                                  "features_extractor_class"], "x"))
    add("meta-hyperparameters-list", "refuse", meta_obj=with_meta(["hyperparameters"], [1]))
    add("meta-name-list", "refuse", meta_obj=with_meta(["name"], ["x"]))
    add("meta-version-str", "refuse", meta_obj=with_meta(["version"], "1"))
    add("meta-version-huge", "refuse", meta_text=json.dumps(meta).replace('"version": 1', '"version": ' + "9" * 400))
    add("meta-format", "refuse", meta_obj=with_meta(["format"], "other"))
    add("meta-not-json", "refuse", meta_text="{")
    add("meta-not-utf8", "refuse", meta_text=b'{"format": "\xff"}')
    add("meta-deep", "refuse", meta_text="[" * 100_000 + "]" * 100_000)
    add("meta-list", "refuse", meta_text="[]")
    add("meta-huge-int", "refuse", meta_text='{"format": "coil-lab-model", "version": ' + "1" * 5000 + "}")
    missing = outdir / "meta-missing.zip"
    _write_zip(missing, members)
    cases.append(("meta-missing", missing, "refuse"))

    # BC models (.skops)
    cases += craft_forests(base_skops, outdir, marker)
    return cases


def _torch_bytes(obj) -> bytes:
    import torch

    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


def craft_forests(base_skops: Path, outdir: Path, marker: Path) -> list[tuple[str, Path, str]]:
    """Crafted BC ``.skops`` files: ``(name, path, expect)``."""
    from fractions import Fraction

    import skops.io as sio

    meta = json.loads(base_skops.with_suffix(".json").read_text())
    cases = []

    def add(name, expect, build, meta_obj=None):
        path = outdir / f"{name}.skops"
        build(path)
        path.with_suffix(".json").write_text(json.dumps(meta if meta_obj is None else meta_obj))
        cases.append((name, path, expect))

    add("bc-plain", "load", lambda p: shutil.copyfile(base_skops, p))
    add("bc-untrusted-type", "refuse", lambda p: sio.dump({"x": Fraction(1, 3)}, p))
    add("bc-dict", "refuse", lambda p: sio.dump({"x": 1.0}, p))

    def os_system(p):  # a schema that names os.system: refused before anything is built
        sio.dump({"x": Fraction(1, 3)}, p)
        parts = _members(p)
        parts["schema.json"] = parts["schema.json"].replace(b'"fractions"', b'"os"').replace(b'"Fraction"',
                                                                                             b'"system"')
        _write_zip(p, parts)

    add("bc-os-system", "refuse", os_system)
    add("bc-not-zip", "refuse", lambda p: p.write_bytes(b"not a skops file"))
    add("bc-truncated", "refuse", lambda p: p.write_bytes(base_skops.read_bytes()[:500]))
    add("bc-schema-deep", "refuse", lambda p: _write_zip(p, {"schema.json": b"[" * 100_000 + b"]" * 100_000}))

    def forty(p):
        tmp = Path(tempfile.mkdtemp())
        src = tiny_forest(tmp / "f40", n_inputs=40)
        shutil.copyfile(src, p)
        shutil.rmtree(tmp)

    add("bc-forest-40-inputs", "refuse", forty)
    lie = json.loads(json.dumps(meta))
    lie["action"]["high"] = lie["action"]["low"]
    add("bc-action-low-eq-high", "refuse", lambda p: shutil.copyfile(base_skops, p), lie)
    lie = json.loads(json.dumps(meta))
    lie["algorithm"] = "PPO"
    add("bc-algorithm-ppo", "refuse", lambda p: shutil.copyfile(base_skops, p), lie)
    lie = json.loads(json.dumps(meta))
    lie["observation"]["guides"] = ["centre"]
    lie["observation"]["size"] = 21
    add("bc-with-guides", "refuse", lambda p: shutil.copyfile(base_skops, p), lie)
    return cases


# ============================================================================ track files
def _shipped_track():
    from coil_lab.tracks import load_track

    return load_track("kidney")


def _json_doc(track) -> dict:
    from coil_lab.tracks.io import track_to_dict

    return track_to_dict(track)


def _original_csv(track, scale: float = 1.0) -> str:
    """The track as the original simulator's CSV (its units, y down; its car starts at (7, 10) facing +x)."""
    import numpy as np

    # move the track so its start is at (7, -10) facing +x, then flip y
    c, s = math.cos(-track.start_heading), math.sin(-track.start_heading)
    rot = np.array([[c, -s], [s, c]])
    lines = [",Cone_Type,Cone_X,Cone_Y"]
    i = 0
    for kind, cones in (("LEFT", track.left), ("RIGHT", track.right)):
        pts = (cones - track.start_position) @ rot.T / scale + np.array([7.0, -10.0])
        for x, y in pts:
            lines.append(f"{i},{kind},{x:.6f},{-y:.6f}")
            i += 1
    return "\n".join(lines) + "\n"


def _fs_csv(track) -> str:
    import numpy as np

    h = np.array([math.cos(track.start_heading), math.sin(track.start_heading)])
    n = np.array([-h[1], h[0]])
    half = float(np.hypot(*(track.left - track.start_position).T).min()) + 0.5
    lines = ["tag,x,y"]
    lines += [f"blue,{x:.6f},{y:.6f}" for x, y in track.left]
    lines += [f"yellow,{x:.6f},{y:.6f}" for x, y in track.right]
    for p in (track.start_position + n * half, track.start_position - n * half):
        lines.append(f"big_orange,{p[0]:.6f},{p[1]:.6f}")
    return "\n".join(lines) + "\n"


def _mutate_bytes(blob: bytes, rng) -> bytes:
    b = bytearray(blob)
    kind = rng.integers(6)
    if kind == 0 and b:  # flip bytes
        for _ in range(int(rng.integers(1, 8))):
            b[int(rng.integers(len(b)))] = int(rng.integers(256))
    elif kind == 1:  # truncate
        b = b[: int(rng.integers(len(b) + 1))]
    elif kind == 2 and b:  # insert non-UTF-8 bytes
        i = int(rng.integers(len(b)))
        b[i:i] = bytes([0xff, 0xfe, 0xc3])
    elif kind == 3 and b:  # delete a chunk
        i = int(rng.integers(len(b)))
        del b[i:i + int(rng.integers(1, 40))]
    elif kind == 4 and b:  # duplicate a chunk
        i = int(rng.integers(len(b)))
        b[i:i] = b[i:i + int(rng.integers(1, 200))]
    else:  # NUL bytes
        i = int(rng.integers(len(b) + 1))
        b[i:i] = b"\0" * int(rng.integers(1, 5))
    return bytes(b)


def craft_tracks(outdir: Path, n_random: int = 200, seed: int = 0) -> list[tuple[str, Path, str]]:
    """Track files: ``(name, path, expect)``; ``expect`` is ``"refuse"``, ``"load"`` or ``"any"`` (random damage)."""
    import numpy as np

    outdir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    track = _shipped_track()
    doc = _json_doc(track)
    cases = []

    def add(name, expect, content, ext):
        path = outdir / f"{name}.{ext}"
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8", errors="surrogatepass")
        cases.append((name, path, expect))

    def jdoc(**changes):
        d = json.loads(json.dumps(doc))
        for k, v in changes.items():
            if v is KeyError:
                d.pop(k, None)
            else:
                d[k] = v
        return json.dumps(d)

    left, right = np.array(doc["left"]), np.array(doc["right"])
    start = np.array(doc["start"]["position"])
    # ---------------------------------------------------------------- JSON
    add("json-plain", "load", jdoc(), "json")
    add("json-not-utf8", "refuse", jdoc().encode().replace(b'"kidney"', b'"kid\xffney"'), "json")
    add("json-latin1", "refuse", jdoc().replace('"kidney"', '"caf\u00e9"').encode("latin-1"), "json")
    add("json-deep", "refuse", "[" * 100_000 + "]" * 100_000, "json")
    add("json-deep-metadata", "refuse", jdoc()[:-1] + ', "metadata": ' + "[" * 50_000 + "]" * 50_000 + "}", "json")
    add("json-400-digit-int", "refuse", jdoc().replace(f"[{doc['left'][0][0]}", "[" + "9" * 400, 1), "json")
    add("json-5000-digit-int", "refuse", jdoc().replace(f"[{doc['left'][0][0]}", "[" + "9" * 5000, 1), "json")
    add("json-1e400", "refuse", jdoc().replace(f"[{doc['left'][0][0]}", "[1e400", 1), "json")
    add("json-nan", "refuse", jdoc().replace(f"[{doc['left'][0][0]}", "[NaN", 1), "json")
    add("json-metadata-list", "refuse", jdoc(metadata=[1, 2]), "json")
    add("json-metadata-str", "refuse", jdoc(metadata="x"), "json")
    add("json-name-surrogate", "refuse", jdoc().replace('"kidney"', '"kid\\ud800ney"'), "json")
    add("json-name-control", "refuse", jdoc(name="kid\x1b[2Jney\r"), "json")
    add("json-name-list", "refuse", jdoc(name=["kidney"]), "json")
    add("json-description-control", "refuse", jdoc(description="a\x07\x1b[31m"), "json")
    add("json-empty", "refuse", "", "json")
    add("json-list", "refuse", "[]", "json")
    add("json-null", "refuse", "null", "json")
    add("json-no-left", "refuse", jdoc(left=KeyError), "json")
    add("json-left-dict", "refuse", jdoc(left={"a": 1}), "json")
    add("json-left-strings", "refuse", jdoc(left=[["1", "2"]] * 10), "json")
    add("json-left-triples", "refuse", jdoc(left=[[1, 2, 3]] * 10), "json")
    add("json-left-bools", "refuse", jdoc(left=[[True, False]] * 10), "json")
    add("json-start-list", "refuse", jdoc(start=[0, 0]), "json")
    add("json-start-position-str", "refuse", jdoc(start={"position": "0,0", "heading_deg": 0}), "json")
    add("json-heading-str", "refuse", jdoc(start={"position": [0, 0], "heading_deg": "north"}), "json")
    add("json-heading-huge", "refuse", jdoc(start={"position": doc["start"]["position"], "heading_deg": 1e300}),
        "json")
    add("json-version-2", "refuse", jdoc(version=2), "json")
    add("json-version-huge", "refuse", jdoc().replace('"version": 1', '"version": ' + "9" * 400), "json")
    add("json-format", "refuse", jdoc(format="other"), "json")
    add("json-one-point", "refuse", jdoc(left=[[5.0, 5.0]] * 20, right=[[5.0, 5.0]] * 20,
                                         start={"position": [5.0, 5.0], "heading_deg": 0}), "json")
    add("json-collapsed-side", "refuse", jdoc(left=[[5.0, 5.0]] * len(left)), "json")
    add("json-start-outside", "refuse", jdoc(start={"position": (start + [500.0, 500.0]).tolist(),
                                                    "heading_deg": doc["start"]["heading_deg"]}), "json")
    off = 1e15
    add("json-offset-1e15", "refuse", jdoc(left=(left + off).tolist(), right=(right + off).tolist(),
                                           start={"position": (start + off).tolist(),
                                                  "heading_deg": doc["start"]["heading_deg"]}), "json")
    add("json-offset-1e300", "refuse", jdoc(left=(left * 1e300).tolist(), right=(right * 1e300).tolist()), "json")
    add("json-tiny-scale", "refuse", jdoc(left=(left * 1e-9).tolist(), right=(right * 1e-9).tolist(),
                                          start={"position": (start * 1e-9).tolist(),
                                                 "heading_deg": doc["start"]["heading_deg"]}), "json")
    add("json-duplicate-cones", "refuse", jdoc(left=np.repeat(left, 2, axis=0).tolist()), "json")
    many = np.column_stack([np.cos(np.linspace(0, 2 * np.pi, 100_000)), np.sin(np.linspace(0, 2 * np.pi, 100_000))])
    add("json-100k-cones", "refuse", jdoc(left=(many * 200).round(3).tolist(), right=(many * 196).round(3).tolist()),
        "json")
    add("json-swapped-sides", "refuse", jdoc(left=doc["right"], right=doc["left"]), "json")
    add("json-few-cones", "refuse", jdoc(left=doc["left"][:3], right=doc["right"][:3]), "json")
    # ---------------------------------------------------------------- original CSV
    orig = _original_csv(track)
    add("orig-plain", "load", orig, "csv")
    add("orig-not-utf8", "refuse", orig.encode().replace(b"LEFT", b"L\xffEFT", 1), "csv")
    add("orig-not-utf8-header", "refuse", b"\xff\xfe" + orig.encode(), "csv")
    add("orig-400-digits", "refuse", orig.replace(",LEFT,", ",LEFT," + "9" * 400, 1), "csv")
    add("orig-nan", "refuse", orig.replace(",LEFT,", ",LEFT,nan", 1), "csv")
    add("orig-inf", "refuse", orig.replace(",LEFT,", ",LEFT,inf", 1), "csv")
    add("orig-empty", "refuse", "", "csv")
    add("orig-header-only", "refuse", ",Cone_Type,Cone_X,Cone_Y\n", "csv")
    add("orig-bad-type", "refuse", orig.replace("RIGHT", "MIDDLE", 1), "csv")
    add("orig-columns", "refuse", orig.replace("\n1,", "\n1,extra,", 1), "csv")
    add("orig-one-point", "refuse", ",Cone_Type,Cone_X,Cone_Y\n" + "".join(
        f"{i},{'LEFT' if i % 2 else 'RIGHT'},7,10\n" for i in range(40)), "csv")
    add("orig-offset-1e15", "refuse", ",Cone_Type,Cone_X,Cone_Y\n" + "".join(
        f"{r.split(',')[0]},{r.split(',')[1]},{float(r.split(',')[2]) + 1e15},{float(r.split(',')[3]) + 1e15}\n"
        for r in orig.splitlines()[1:]), "csv")
    add("orig-start-outside", "refuse", ",Cone_Type,Cone_X,Cone_Y\n" + "".join(
        f"{r.split(',')[0]},{r.split(',')[1]},{float(r.split(',')[2]) + 300},{r.split(',')[3]}\n"
        for r in orig.splitlines()[1:]), "csv")
    big = ",Cone_Type,Cone_X,Cone_Y\n" + "".join(f"{i},{'LEFT' if i % 2 else 'RIGHT'},{i * 0.001},{i % 7}\n"
                                                 for i in range(1_000_000))
    add("orig-1e6-cones", "refuse", big, "csv")
    add("orig-huge-field", "refuse", ",Cone_Type,Cone_X,Cone_Y\n0,LEFT," + "1" * 200_000 + ",1\n", "csv")
    add("orig-nul", "refuse", orig.replace("LEFT", "LE\0FT", 1), "csv")
    # ---------------------------------------------------------------- Formula Student CSV
    fs = _fs_csv(track)
    add("fs-plain", "load", fs, "csv")
    add("fs-not-utf8", "refuse", fs.encode().replace(b"blue", b"bl\xffue", 1), "csv")
    add("fs-not-utf8-header", "refuse", b"tag,x,y\xff\n" + fs.encode()[8:], "csv")
    add("fs-400-digits", "refuse", fs.replace("blue,", "blue," + "9" * 400, 1), "csv")
    add("fs-nan", "refuse", fs.replace("blue,", "blue,nan", 1), "csv")
    add("fs-unknown-tag", "refuse", fs.replace("yellow", "purple", 1), "csv")
    add("fs-only-blue", "refuse", "tag,x,y\n" + "".join(f"blue,{i},{i}\n" for i in range(10)), "csv")
    add("fs-one-point", "refuse", "tag,x,y\n" + "blue,3,3\n" * 20 + "yellow,3,3\n" * 20, "csv")
    add("fs-offset-1e15", "refuse", "tag,x,y\n" + "".join(
        f"{r.split(',')[0]},{float(r.split(',')[1]) + 1e15},{float(r.split(',')[2]) + 1e15}\n"
        for r in fs.splitlines()[1:]), "csv")
    theta = np.linspace(0, 2 * np.pi, 500_000, endpoint=False)
    fs_big = "tag,x,y\n" + "".join(f"blue,{200 * math.cos(t):.4f},{200 * math.sin(t):.4f}\n" for t in theta) + \
        "".join(f"yellow,{196 * math.cos(t):.4f},{196 * math.sin(t):.4f}\n" for t in theta)
    add("fs-1e6-cones", "refuse", fs_big, "csv")
    add("fs-start-outside", "refuse", fs.replace("big_orange", "blue").rstrip("\n") +
        "\nbig_orange,900,900\nbig_orange,901,900\n", "csv")
    add("fs-empty", "refuse", "", "csv")
    add("fs-header-spaces", "load", fs.replace("tag,x,y", "tag , x , y", 1), "csv")
    # ---------------------------------------------------------------- random damage of each format
    bases = {"json": jdoc().encode(), "orig": orig.encode(), "fs": fs.encode()}
    for i in range(n_random):
        kind = ("json", "orig", "fs")[i % 3]
        add(f"{kind}-random-{i:03d}", "any", _mutate_bytes(bases[kind], rng), "json" if kind == "json" else "csv")
    return cases


def track_command(name: str, path: Path) -> list[str]:
    if name.startswith("orig"):
        return ["tracks", "validate", str(path), "--scale", "1.0"]
    return ["tracks", "validate", str(path)]


# ============================================================================ command lines
def cli_cases(tmp: Path) -> list[tuple[str, list[str], str]]:
    """Wrong command lines: ``(name, argv, expect)``; ``expect`` is ``"refuse"`` or ``"ok"``."""
    tmp.mkdir(parents=True, exist_ok=True)
    ro = tmp / "readonly"
    ro.mkdir(exist_ok=True)
    os.chmod(ro, 0o555)
    if os.geteuid() == 0:  # root writes through a 0o555 folder; /proc takes no new files from anyone
        ro = Path("/proc/coil-lab-readonly")
    afile = tmp / "a-file"
    afile.write_text("x")
    quick_eval = ["eval", "--policy", "guide:centre", "--tracks", "kidney", "--trials", "1", "--laps", "1",
                  "--workers", "1"]
    watch = ["watch", "--policy", "guide:centre", "--track", "kidney"]
    rec = watch + ["--record", str(tmp / "x.gif"), "--frames", "2"]
    cases = [
        ("eval-ok", quick_eval, "ok"),
        ("eval-seed-neg", quick_eval + ["--seed", "-1"], "refuse"),
        ("eval-seed-str", quick_eval + ["--seed", "x"], "refuse"),
        ("eval-trials-0", quick_eval + ["--trials", "0"], "refuse"),
        ("eval-laps-neg", quick_eval + ["--laps", "-2"], "refuse"),
        ("eval-workers-0", quick_eval + ["--workers", "0"], "refuse"),
        ("eval-tracks-commas", quick_eval + ["--tracks", ",,,"], "refuse"),
        ("eval-tracks-missing", quick_eval + ["--tracks", "nowhere"], "refuse"),
        ("eval-policy-missing", ["eval", "--policy", "nothing/here.zip", "--tracks", "kidney"], "refuse"),
        ("eval-policy-noisy-inf", ["eval", "--policy", "guide:noisy:inf", "--tracks", "kidney", "--trials", "1",
                                   "--laps", "1", "--workers", "1"], "refuse"),
        ("eval-policy-noisy-nan", ["eval", "--policy", "guide:noisy:nan", "--tracks", "kidney"], "refuse"),
        ("eval-policy-noisy-neg", ["eval", "--policy", "guide:noisy:-1", "--tracks", "kidney"], "refuse"),
        ("eval-policy-random-str", ["eval", "--policy", "guide:random:x", "--tracks", "kidney"], "refuse"),
        ("eval-json-readonly", quick_eval + ["--json", str(ro / "out.json")], "refuse"),
        ("eval-json-not-dir", quick_eval + ["--json", str(afile / "out.json")], "refuse"),
        ("eval-json-is-dir", quick_eval + ["--json", str(tmp)], "refuse"),
        ("tracks-generate-seed-neg", ["tracks", "generate", "--seed", "-1", "-o", str(tmp / "g.json")], "refuse"),
        ("tracks-generate-seed-huge", ["tracks", "generate", "--seed", "9" * 30, "-o", str(tmp / "g.json")],
         "refuse"),
        ("tracks-generate-readonly", ["tracks", "generate", "--seed", "1", "-o", str(ro / "g.json")], "refuse"),
        ("tracks-generate-not-dir", ["tracks", "generate", "--seed", "1", "-o", str(afile / "g.json")], "refuse"),
        ("tracks-export-readonly", ["tracks", "export", "kidney", "-o", str(ro / "k.csv")], "refuse"),
        ("tracks-export-is-dir", ["tracks", "export", "kidney", "-o", str(tmp)], "refuse"),
        ("tracks-import-readonly", ["tracks", "import", "nowhere.csv", "--format", "fs", "-o", str(ro / "k.json")],
         "refuse"),
        ("tracks-import-scale-neg", ["tracks", "import", "x.csv", "--format", "original", "--scale", "-1", "-o",
                                     str(tmp / "k.json")], "refuse"),
        ("tracks-show-missing", ["tracks", "show", "nowhere"], "refuse"),
        ("tracks-validate-dir", ["tracks", "validate", str(tmp)], "refuse"),
        ("tracks-validate-scale-nan", ["tracks", "validate", "x.csv", "--format", "original", "--scale", "nan"],
         "refuse"),
        ("train-set-lr-abc", ["train", "--method", "coil", "-o", str(tmp / "m"), "--set", "learning_rate=abc"],
         "refuse"),
        ("train-set-nonsense", ["train", "--method", "coil", "-o", str(tmp / "m"), "--set", "nonsense=1"], "refuse"),
        ("train-set-n-steps-0", ["train", "--method", "coil", "-o", str(tmp / "m"), "--set", "n_steps=0"], "refuse"),
        ("train-set-batch-neg", ["train", "--method", "coil", "-o", str(tmp / "m"), "--set", "batch_size=-1"],
         "refuse"),
        ("train-set-gamma-2", ["train", "--method", "coil", "-o", str(tmp / "m"), "--set", "gamma=2"], "refuse"),
        ("train-set-net-arch", ["train", "--method", "coil", "-o", str(tmp / "m"), "--set", "net_arch=[-1]"],
         "refuse"),
        ("train-set-activation", ["train", "--method", "coil", "-o", str(tmp / "m"), "--set",
                                  "activation_fn=os.system"], "refuse"),
        ("train-set-no-equals", ["train", "--method", "coil", "-o", str(tmp / "m"), "--set", "lr"], "refuse"),
        ("train-set-sac-key-for-ppo", ["train", "--method", "coil", "-o", str(tmp / "m"), "--set", "tau=0.1"],
         "refuse"),
        ("train-steps-0", ["train", "--method", "coil", "-o", str(tmp / "m"), "--steps", "0"], "refuse"),
        ("train-n-envs-0", ["train", "--method", "coil", "-o", str(tmp / "m"), "--n-envs", "0"], "refuse"),
        ("train-seed-neg", ["train", "--method", "coil", "-o", str(tmp / "m"), "--seed", "-1"], "refuse"),
        ("train-checkpoint-neg", ["train", "--method", "coil", "-o", str(tmp / "m"), "--checkpoint-every", "-1"],
         "refuse"),
        ("train-tracks-commas", ["train", "--method", "coil", "-o", str(tmp / "m"), "--tracks", ",,,"], "refuse"),
        ("train-guides-noisy-inf", ["train", "--method", "coil", "-o", str(tmp / "m"), "--guides", "noisy:inf"],
         "refuse"),
        ("train-output-readonly", ["train", "--method", "coil", "-o", str(ro / "m"), "--steps", "64"], "refuse"),
        ("train-output-not-dir", ["train", "--method", "coil", "-o", str(afile / "m"), "--steps", "64"], "refuse"),
        ("train-bc-output-readonly", ["train", "--method", "bc", "--demos", "nowhere.npz", "-o", str(ro / "m")],
         "refuse"),
        ("train-bc-demos-missing", ["train", "--method", "bc", "--demos", "nowhere.npz", "-o", str(tmp / "m")],
         "refuse"),
        ("train-bc-trees-0", ["train", "--method", "bc", "--demos", "x.npz", "-o", str(tmp / "m"), "--trees", "0"],
         "refuse"),
        ("train-bc-test-fraction", ["train", "--method", "bc", "--demos", "x.npz", "-o", str(tmp / "m"),
                                    "--test-fraction", "1.5"], "refuse"),
        ("demos-output-readonly", ["demos", "--tracks", "kidney", "--laps", "1", "-o", str(ro / "d.npz")], "refuse"),
        ("demos-output-not-dir", ["demos", "--tracks", "kidney", "--laps", "1", "-o", str(afile / "d.npz")],
         "refuse"),
        ("demos-tracks-commas", ["demos", "--tracks", ",,,", "-o", str(tmp / "d.npz")], "refuse"),
        ("demos-seed-neg", ["demos", "--tracks", "kidney", "--seed", "-1", "-o", str(tmp / "d.npz")], "refuse"),
        ("demos-guide-noisy-inf", ["demos", "--guide", "noisy:inf", "--tracks", "kidney", "-o",
                                   str(tmp / "d.npz")], "refuse"),
        ("reproduce-out-readonly", ["reproduce", "--scale", "smoke", "--out", str(ro / "r"), "--quiet"], "refuse"),
        ("reproduce-out-file", ["reproduce", "--scale", "smoke", "--out", str(afile), "--quiet"], "refuse"),
        ("reproduce-seeds-0", ["reproduce", "--scale", "smoke", "--out", str(tmp / "r"), "--seeds", "0"], "refuse"),
        ("reproduce-workers-neg", ["reproduce", "--scale", "smoke", "--out", str(tmp / "r"), "--workers", "-1"],
         "refuse"),
        ("reproduce-tracks-commas", ["reproduce", "--scale", "smoke", "--out", str(tmp / "r"), "--train-tracks",
                                     ",,,"], "refuse"),
        ("reproduce-config-missing", ["reproduce", "--scale", "smoke", "--out", str(tmp / "r"), "--config",
                                      "nowhere.json"], "refuse"),
        ("watch-fps-neg", rec + ["--fps", "-5"], "refuse"),
        ("watch-fps-inf", rec + ["--fps", "inf"], "refuse"),
        ("watch-frames-0", rec[:-2] + ["--frames", "0"], "refuse"),
        ("watch-seconds-neg", watch + ["--record", str(tmp / "x.gif"), "--seconds", "-1"], "refuse"),
        ("watch-seconds-nan", watch + ["--record", str(tmp / "x.gif"), "--seconds", "nan"], "refuse"),
        ("watch-record-readonly", watch + ["--record", str(ro / "x.gif"), "--frames", "2"], "refuse"),
        ("watch-record-not-dir", watch + ["--record", str(afile / "x.gif"), "--frames", "2"], "refuse"),
        ("watch-record-ext", watch + ["--record", str(tmp / "x.txt"), "--frames", "2"], "refuse"),
        ("watch-screenshot-readonly", rec + ["--screenshot", str(ro / "x.png")], "refuse"),
        ("watch-seed-neg", rec + ["--seed", "-1"], "refuse"),
        ("watch-laps-0", rec + ["--laps", "0"], "refuse"),
        ("watch-size", rec + ["--size", "10x10"], "refuse"),
        ("watch-size-str", rec + ["--size", "big"], "refuse"),
        ("watch-track-missing", ["watch", "--track", "nowhere", "--record", str(tmp / "x.gif"), "--frames", "2"],
         "refuse"),
        ("watch-ok", rec, "ok"),
        ("compare-7", ["compare", *["guide:centre"] * 7, "--record", str(tmp / "x.gif"), "--frames", "2"],
         "refuse"),
        ("demo-laps-0", ["demo", "--track", "kidney", "--laps", "0"], "refuse"),
        ("demo-track-commas", ["demo", "--track", ",,,"], "refuse"),
        ("editor-size", ["editor", "--size", "axb", "--screenshot", str(tmp / "e.png")], "refuse"),
        ("unknown-command", ["frobnicate"], "refuse"),
        ("no-args-help", ["--help"], "ok"),
    ]
    return cases


# ============================================================================ running a case
def _run_main(argv: list[str], marker: str | None) -> dict:
    """``coil_lab.cli.main(argv)`` with stdout / stderr captured: ``{"rc", "out", "err", "exc"}``."""
    import traceback

    out, err = io.StringIO(), io.StringIO()
    rc, exc = None, None
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            from coil_lab.cli import main

            rc = main(argv)
        except SystemExit as e:  # argparse
            rc = e.code if isinstance(e.code, int) else 2
        except BaseException:  # noqa: BLE001 - that is what we are looking for
            exc = traceback.format_exc()
    return {"rc": rc, "out": out.getvalue(), "err": err.getvalue(), "exc": exc,
            "marker": bool(marker and os.path.exists(marker))}


def _worker(conn, argv, marker, env=None, cwd=None):
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    os.environ.update(env or {})
    if cwd:
        os.chdir(cwd)
    try:
        conn.send(_run_main(argv, marker))
    except BaseException as exc:  # noqa: BLE001 - e.g. an unpicklable result
        conn.send({"rc": None, "out": "", "err": "", "exc": repr(exc), "marker": False})


class Runner:
    """Runs each case in a forked worker with a timeout (a hang is killed, not waited for)."""

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self.ctx = mp.get_context("fork")

    def run(self, argv: list[str], marker: str | None = None, env: dict | None = None, cwd=None) -> dict:
        parent, child = self.ctx.Pipe(duplex=False)
        proc = self.ctx.Process(target=_worker, args=(child, argv, marker, env, str(cwd) if cwd else None))
        t0 = time.perf_counter()
        proc.start()
        child.close()
        result = None
        if parent.poll(self.timeout):
            try:
                result = parent.recv()
            except EOFError:
                result = None
        proc.join(1.0 if result is not None else 0)
        if proc.is_alive():
            proc.kill()
            proc.join()
        if result is None:
            result = {"rc": None, "out": "", "err": "", "exc": None, "marker": bool(marker and os.path.exists(marker)),
                      "hang": parent.closed is False and time.perf_counter() - t0 >= self.timeout,
                      "died": proc.exitcode}
        result["wall_s"] = time.perf_counter() - t0
        return result


def _is_warning(line: str) -> bool:
    import re

    return bool(re.search(r"\b\w*Warning: ", line)) and not line.startswith("error:")


def classify(result: dict, expect: str) -> str:
    """``code executed``, ``hang``, ``traceback``, ``clean error``, ``fine`` or ``broken``.

    ``expect``: ``"refuse"``, ``"ok"`` (``"load"``: a model that must load), or ``"any"`` (a clean refusal or a
    run that worked are both correct handling: hostile values given to every option)."""
    if result.get("marker"):
        return "code executed"
    if result.get("hang"):
        return "hang"
    if result.get("exc") or result.get("rc") is None or "Traceback (most recent call last)" in result["err"]:
        return "traceback"
    err_lines = [line for line in result["err"].splitlines() if line.strip() and not line.startswith("note:")]
    noise = [line for line in err_lines if _is_warning(line)]
    if noise:  # a library's warning printed on the way (not a traceback; reported with the failures)
        result["noise"] = noise[0].strip()
        err_lines = [line for i, line in enumerate(err_lines)
                     if not _is_warning(line) and not (i and _is_warning(err_lines[i - 1]) and line.startswith("  "))]
    if result["rc"] == 0:
        return "broken" if expect == "refuse" else "fine"
    if result["rc"] == 2 and (len(err_lines) <= 1 or err_lines[0].startswith("usage:")):
        return "broken" if expect in ("ok", "load") else "clean error"
    if result["rc"] == 1 and not err_lines:  # `tracks validate`: problems listed on stdout, one per line
        return "broken" if expect in ("ok", "load") else "clean error"
    return "traceback" if len(err_lines) > 1 else ("broken" if expect in ("ok", "load") else "clean error")


def track_broken(path: Path, name: str, steps: int = 30) -> bool:
    """A track that validates but crashes the centre guide within ``steps`` steps is *wrongly valid*."""
    from coil_lab.agents.loading import load_policy
    from coil_lab.env import ConeTrackEnv
    from coil_lab.tracks import read_track_file, validate_track

    track = validate_track(read_track_file(path, "original" if name.startswith("orig") else None,
                                           1.0 if name.startswith("orig") else None))
    env = ConeTrackEnv(tracks=[track])
    driver = load_policy("guide:centre")
    obs, info = env.reset(seed=0)
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step([driver.act(obs, info)])
        if terminated or truncated:
            return bool(info.get("crash"))
    return False


# ============================================================================ the third pass
PAPER_SCALE = ROOT / "runs" / "paper-scale"


def _tampered(tmp: Path, name: str, run: str, change) -> Path:
    """A copy of runs/paper-scale (its manifest and every result.json) with ``change`` applied to one file."""
    root = tmp / "results" / name
    (root / "runs").mkdir(parents=True)
    shutil.copy(PAPER_SCALE / "manifest.json", root / "manifest.json")
    for result in (PAPER_SCALE / "runs").glob("*/result.json"):
        (root / "runs" / result.parent.name).mkdir()
        shutil.copy(result, root / "runs" / result.parent.name / "result.json")
    path = root / "manifest.json" if run == "manifest" else root / "runs" / run / "result.json"
    data = change(json.loads(path.read_text(encoding="utf-8")))
    path.write_text(data if isinstance(data, str) else json.dumps(data), encoding="utf-8")
    return root


def _with(path: str, value):
    def change(data):
        obj, keys = data, path.split(".")
        for k in keys[:-1]:
            obj = obj[int(k)] if k.isdigit() else obj[k]
        obj[keys[-1]] = value
        return data
    return change


def third_pass_cases(tmp: Path) -> list[dict]:
    """The third hardening pass's hostile inputs, by kind (at least 3 each): ``{"kind", "name", "argv", "expect",
    "say"(a text the output must hold), "env", "cwd"}``."""
    tmp.mkdir(parents=True, exist_ok=True)
    cases: list[dict] = []

    def add(kind, name, argv, expect, say=None, env=None, cwd=None):
        cases.append({"kind": kind, "name": name, "argv": argv, "expect": expect, "say": say, "env": env,
                      "cwd": cwd})

    # results folders: report leaves the run out by name, with the field; an invalid manifest is refused
    if PAPER_SCALE.is_dir():
        for name, run, change, field in [
            ("result {}", "eval-coil-s4-train", lambda d: {}, "kind: missing"),
            ("reward NaN", "eval-coil-s1-test", _with("trials.0.reward", math.nan), "trials[0].reward: not a finite"),
            ("reward 1e308", "eval-rl-s1-test", _with("trials.0.reward", 1e308), "trials[0].reward: 1e+308 is out"),
            ("negative lap", "eval-coil-s2-test", _with("trials.1.lap_times", [-7045.79]),
             "trials[1].lap_times[0]: -7045.79"),
            ("label a list", "train-rl-s1", _with("label", ["rl"]), "label: not a non-empty string"),
            ("seed a word", "train-rl-s2", _with("seed", "one"), "seed: not an integer"),
            ("folds null", "bc-tracks", _with("folds", None), "folds: not a list"),
        ]:
            root = _tampered(tmp, name.replace(" ", "-"), run, change)
            add("results folder", name, ["report", str(root)], "ok", f"left out {run}: invalid result.json ({field}")
        for name, change, field in [("config a list", _with("config", [1]), "config: not an object"),
                                    ("world an object", _with("config.world", {}), "config.world: not a non-empty")]:
            root = _tampered(tmp, name.replace(" ", "-"), "manifest", change)
            add("results folder", f"manifest {name}", ["report", str(root)], "refuse", field)
    # settings beyond what can run
    train = ["train", "--method", "coil", "-o", str(tmp / "m"), "--no-progress"]
    for name, extra, say in [("n_epochs 1e12", ["--set", "n_epochs=1e12"], "n_epochs must be at most 1,000"),
                             ("n_steps 1e12", ["--set", "n_steps=1e12"], "n_steps must be at most 65,536"),
                             ("n_envs 1000", ["--n-envs", "1000"], "n_envs must be a whole number 1..64"),
                             ("batch_size 1e9", ["--set", "batch_size=1e9"], "batch_size must be at most"),
                             ("steps 10**400", ["--steps", "9" * 400], "--steps")]:
        add("run settings", name, train + extra, "refuse", say)
    for name, cfg, say in [("methods [1]", {"methods": [1]}, "methods = '[1]'"),
                           ("methods null", {"methods": None}, "methods = 'None'"),
                           ("unknown train track", {"train_tracks": "nowhere"}, "no such track")]:
        path = tmp / f"sweep-{len(cases)}.json"
        path.write_text(json.dumps(cfg), encoding="utf-8")
        add("run settings", f"reproduce {name}", ["reproduce", "--scale", "smoke", "--quiet", "--config", str(path),
                                                  "--out", str(tmp / "sweep-out")], "refuse", say)
    # outputs checked before the work
    afile = tmp / "a-file"
    afile.write_text("x")
    add("outputs", "lesson --out a file", ["lesson", "2", "--headless", "--quick", "--out", str(afile)], "refuse",
        "is not a directory")
    add("outputs", "lesson --out /proc", ["lesson", "2", "--headless", "--quick", "--out", "/proc/self/nope"],
        "refuse", "cannot write")
    add("outputs", "eval --json newline", ["eval", "--policy", "guide:centre", "--tracks", "lagoon", "--json",
                                           str(tmp / "a\nb.json")], "refuse", "control character")
    add("outputs", "report into a file", ["report", str(afile)], "refuse", "is not a directory")
    # a settings.json the app must survive (the default used, said in the HUD)
    for i, value in enumerate(['"big"', "[2]", "NaN", "1e308"]):
        folder = tmp / f"config-{i}"
        folder.mkdir()
        (folder / "settings.json").write_text('{"app": {"ui_scale": ' + value + "}}", encoding="utf-8")
        add("app settings", f"ui_scale {value}", ["editor", "lagoon", "--screenshot", str(tmp / f"e{i}.png")], "ok",
            env={"COIL_LAB_CONFIG_DIR": str(folder)})
    # track names: a working folder never hides a shipped track, a comma path can be given
    cwd = tmp / "cwd"
    cwd.mkdir()
    (cwd / "lagoon").mkdir()
    (cwd / "harbour").write_text("not a track")
    shipped = ROOT / "tracks" / "delta.json"
    if shipped.is_file():
        shutil.copy(shipped, cwd / "a,b.json")
    add("track names", "folder lagoon/ in cwd", ["tracks", "show", "lagoon"], "ok", "lagoon", cwd=cwd)
    add("track names", "file harbour in cwd", ["demo", "--track", "harbour", "--laps", "1"], "ok", "harbour", cwd=cwd)
    add("track names", "./harbour is the file", ["tracks", "show", "./harbour"], "refuse", "not valid JSON", cwd=cwd)
    add("track names", "a comma path", ["tracks", "show", "a,b.json"], "ok", "delta", cwd=cwd)
    add("track names", "a quoted comma path in a list", ["demo", "--track", '"a,b.json",lagoon', "--laps", "1"], "ok",
        "delta", cwd=cwd)
    add("track names", "an unterminated quote", ["demo", "--track", '"a,b.json', "--laps", "1"], "refuse",
        "double quotes", cwd=cwd)
    return cases


# every option of a command, given each of these in turn ({dir}: a directory)
HOSTILE = ("nan", "inf", "-1", "0", "1e308", "9" * 400, "", "{dir}", "/dev/zero")


def argument_cases(command: list[str], base: list[str], tmp: Path) -> list[tuple[str, list[str]]]:
    """``(name, argv)`` for every option of ``command`` (``["tracks", "generate"]``) that takes a value, given each
    :data:`HOSTILE` value in turn over ``base`` (a command line that works). Each must be refused in one line or
    handled correctly (expectation ``"any"``): never a traceback or a hang."""
    from coil_lab.cli.entry import build_parser

    sub = build_parser()
    for word in command:
        sub = next(a for a in sub._actions if isinstance(a, argparse._SubParsersAction)).choices[word]
    tmp.mkdir(parents=True, exist_ok=True)
    cases = []
    positionals = [a for a in sub._actions if not a.option_strings and not isinstance(a, argparse._SubParsersAction)]
    if len(positionals) == 1 and positionals[0].nargs is None:  # one positional, the last word of base
        for value in HOSTILE:
            v = value.replace("{dir}", str(tmp))
            shown = {"9" * 400: "10**400", "": "''", str(tmp): "a directory"}.get(v, v)
            cases.append((f"{' '.join(command)} {positionals[0].dest.upper()} {shown}", base[:-1] + [v]))
    for action in sub._actions:
        if not action.option_strings or action.nargs == 0 or "-h" in action.option_strings:
            continue
        flag = max(action.option_strings, key=len)
        kept, skip = [], False
        for arg in base:  # the option's own value in base is replaced
            if skip:
                skip = False
                continue
            if arg in action.option_strings:
                skip = True
                continue
            kept.append(arg)
        for value in HOSTILE:
            v = value.replace("{dir}", str(tmp))
            shown = {"9" * 400: "10**400", "": "''", str(tmp): "a directory"}.get(v, v)
            cases.append((f"{' '.join(command)} {flag} {shown}", kept + [f"{flag}={v}"]))
    return cases


# (command, a cheap command line that works) whose every option the table fuzzes
ARGUMENT_COMMANDS = [
    (["tracks", "generate"], ["tracks", "generate", "--seed", "1", "-o", "{tmp}/g.json"]),
    (["demo"], ["demo", "--track", "lagoon", "--laps", "1"]),
    (["report"], ["report", "{results}"]),
    (["train"], ["train", "--method", "coil", "--steps", "64", "--n-envs", "1", "--vec", "dummy", "--eval-tracks",
                 "none", "--no-progress", "-o", "{tmp}/m"]),
]


def run_third(runner, tmp: Path, record, commands=None, areas=("third", "args")) -> None:
    """Runs :func:`third_pass_cases` (area ``third``) and :func:`argument_cases` of ``commands`` (default
    :data:`ARGUMENT_COMMANDS`; area ``args``), recording each (``record(area, name, outcome, result)``)."""
    for case in third_pass_cases(tmp / "third") if "third" in areas else []:
        result = runner.run(case["argv"], env=case["env"], cwd=case["cwd"])
        outcome = classify(result, case["expect"])
        said = result.get("out", "") + result.get("err", "")
        if outcome in ("fine", "clean error") and case["say"] and case["say"] not in said:
            outcome = "broken"
        record(case["kind"], case["name"], outcome, result)
    for command, base in (ARGUMENT_COMMANDS if commands is None else commands) if "args" in areas else []:
        folder = tmp / "args" / "-".join(command)
        folder.mkdir(parents=True, exist_ok=True)
        if command == ["report"]:
            if not PAPER_SCALE.is_dir():
                continue
            base = [str(_tampered(folder, "copy", "demos", lambda d: d)) if a == "{results}" else a for a in base]
        argv = [a.replace("{tmp}", str(folder)) for a in base]
        work = folder / "cwd"  # an accepted value may name an output in the working folder (-o nan): keep it here
        work.mkdir(exist_ok=True)
        for name, case_argv in argument_cases(command, argv, folder / "a-dir"):
            result = runner.run(case_argv, cwd=work)
            record(f"every option of {' '.join(command)}", name, classify(result, "any"), result)


COLUMNS = ("clean error", "fine", "broken", "traceback", "hang", "code executed")


def table(rows: dict[str, dict[str, int]]) -> str:
    lines = ["| area | tried | " + " | ".join(COLUMNS) + " |", "|---|---|" + "---|" * len(COLUMNS)]
    for area, counts in rows.items():
        lines.append(f"| {area} | {sum(counts.values())} | " + " | ".join(str(counts.get(c, 0)) for c in COLUMNS)
                     + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tracks", type=int, default=860, help="randomly damaged track files (default 860)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds before a case counts as a hang")
    ap.add_argument("--only", default="tracks,models,cli,third,args",
                    help="areas: tracks, models, cli, third (the third pass's kinds), args (every option's values)")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every case that is not clean / fine")
    args = ap.parse_args(argv)
    areas = set(args.only.split(","))
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import stable_baselines3  # noqa: F401
    import torch

    import coil_lab.agents.loading  # noqa: F401 - imported once here, so each forked case starts warm
    import coil_lab.cli  # noqa: F401
    import coil_lab.env  # noqa: F401

    torch.set_num_threads(1)
    runner = Runner(args.timeout)
    tmp = Path(tempfile.mkdtemp(prefix="coil-fuzz-"))
    rows: dict[str, dict[str, int]] = {}
    failures = []

    noisy = []

    def record(area, name, outcome, result):
        rows.setdefault(area, {})
        rows[area][outcome] = rows[area].get(outcome, 0) + 1
        if result.get("noise"):
            noisy.append(f"{area} / {name}: {result['noise']}")
        if outcome in ("traceback", "hang", "code executed", "broken"):
            detail = (result.get("exc") or result.get("err") or result.get("out") or "").strip().splitlines()
            failures.append(f"{area} / {name}: {outcome}: {detail[-1] if detail else ''}")

    try:
        if "tracks" in areas:
            for name, path, expect in craft_tracks(tmp / "tracks", args.tracks, args.seed):
                area = {"json": "track JSON", "orig": "original CSV", "fs": "FS CSV"}[name.split("-")[0]]
                result = runner.run(track_command(name, path))
                outcome = classify(result, expect)
                if outcome == "fine" and track_broken(path, name):
                    outcome = "broken"
                record(area, name, outcome, result)
        if "models" in areas:
            marker = tmp / "PWNED"
            base = tiny_model(tmp / "base" / "coil")
            forest = tiny_forest(tmp / "base" / "bc")
            for name, path, expect in craft_models(base, forest, tmp / "models", marker):
                for how in ("eval", "watch"):
                    marker.unlink(missing_ok=True)
                    if how == "eval":
                        argv = ["eval", "--policy", str(path), "--tracks", "kidney", "--trials", "1", "--laps", "1",
                                "--workers", "1"]
                    else:
                        argv = ["watch", "--policy", str(path), "--track", "kidney", "--record",
                                str(tmp / "w.gif"), "--frames", "3"]
                    result = runner.run(argv, str(marker))
                    outcome = classify(result, expect)
                    if how == "watch" and expect == "refuse" and outcome == "broken" and result["rc"] == 0:
                        # the app never stops on a bad model: it may say so and drive the centre guide instead
                        if "centre guide drives instead" in result["err"]:
                            outcome = "clean error"
                    record("model files (eval + watch)", f"{name} ({how})", outcome, result)
        if "cli" in areas:
            for name, argv, expect in cli_cases(tmp / "cli"):
                result = runner.run(argv)
                record("CLI arguments", name, classify(result, expect), result)
        if "third" in areas or "args" in areas:
            run_third(runner, tmp, record, areas=tuple(areas))
    finally:
        with contextlib.suppress(OSError):
            os.chmod(tmp / "cli" / "readonly", 0o755)
        shutil.rmtree(tmp, ignore_errors=True)
    print(table(rows))
    if failures:
        print()
        for line in failures if args.verbose else failures[:40]:
            print(line)
    if noisy:
        print(f"\n{len(noisy)} cases printed a library warning on stderr besides their one line, e.g.:")
        for line in sorted(set(n.split(": ", 1)[1] for n in noisy))[:5]:
            print(f"  {line}")
    bad = sum(rows[a].get(c, 0) for a in rows for c in ("traceback", "hang", "code executed"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())


def write_corpus(dest: Path, n_random: int = 30, max_bytes: int = 50_000) -> int:
    """The test corpus: the small crafted track files and ``n_random`` damaged ones, named ``EXPECT--NAME.ext``."""
    tmp = Path(tempfile.mkdtemp())
    try:
        count = 0
        for name, path, expect in craft_tracks(tmp, n_random=n_random, seed=1):
            if path.stat().st_size > max_bytes:
                continue
            shutil.copyfile(path, dest / f"{expect}--{name}{path.suffix}")
            count += 1
        return count
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
