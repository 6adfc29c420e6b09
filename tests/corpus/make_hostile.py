"""Hostile model files for issue 21: denial of service by compression, structure, special files and
tensor kinds, each beside what COIL Lab must say about it.

    python tests/corpus/make_hostile.py            # rebuilds tests/corpus/models/ (small files, committed)
    python tests/corpus/make_hostile.py --full DIR # the same kinds at the issue's full scale, into DIR

``manifest.json`` lists ``{"name", "file", "expect"}``: ``expect`` is a piece of the one-line refusal
(or ``"load"`` for the base files, which must load). The small corpus holds every kind at a size that
commits in a few kilobytes (the limits refuse them for their *kind* or *declared* size, not for their
bytes); ``--full`` writes the kinds whose damage grows with size (a 3.5 GB deflated storage, a 262 KB
pickle flood, a 200 MB schema bomb, a tree 2,000,000 levels deep) and the largest legal forest (one tree
of 2,097,151 nodes, which must load) for ``benchmarks/hostile_models.py``.

Nothing here is ever unpickled or run by COIL Lab; the files are built with torch, zipfile and skops
the way an attacker would build them.
"""

from __future__ import annotations

import argparse
import io
import json
import shutil
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

META = {"format": "coil-lab-model", "version": 1, "name": "tiny", "method": "ppo", "algorithm": "PPO",
        "observation": {"base_size": 20, "guides": [], "size": 20},
        "action": {"kind": "box", "low": -1.0, "high": 1.0, "low_deg": -80.0, "high_deg": 80.0},
        "hyperparameters": {"policy_kwargs": {"net_arch": [4], "activation_fn": "tanh"}}}


def _zip(path: Path, members, compress=zipfile.ZIP_STORED) -> None:
    with warnings.catch_warnings(), zipfile.ZipFile(path, "w", compress) as zf:
        warnings.simplefilter("ignore")
        for name, blob in (members.items() if isinstance(members, dict) else members):
            zf.writestr(name, blob)


def _torch_bytes(obj, **kw) -> bytes:
    import torch

    buf = io.BytesIO()
    torch.save(obj, buf, **kw)
    return buf.getvalue()


def base_state() -> dict:
    """The tensors of the tiny PPO policy META describes (net_arch [4]), deterministic values."""
    import torch

    from coil_lab.agents.safe_load import build_policy

    torch.manual_seed(0)
    policy = build_policy(META, "tiny")
    return {k: v.detach().clone() for k, v in policy.state_dict().items()}


def sb3_members(state_bytes: bytes) -> dict:
    data = json.dumps({"num_timesteps": 0, "seed": 0, "gamma": 0.99}).encode()
    return {"data": data, "policy.pth": state_bytes, "_stable_baselines3_version": b"2.7.0"}


def _rewrite_pth(blob: bytes, change) -> bytes:
    """policy.pth's members through ``change(list of (ZipInfo-like name, bytes)) -> list``, re-zipped."""
    with zipfile.ZipFile(io.BytesIO(blob)) as zf:
        items = [(i.filename, zf.read(i.filename)) for i in zf.infolist()]
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as zf:
        for name, data, kind in change(items):
            zf.writestr(zipfile.ZipInfo(name), data, compress_type=kind)
    return out.getvalue()


def _deflated_storage(blob: bytes, n_bytes: int) -> bytes:
    """policy.pth whose first storage is ``n_bytes`` of zeros, deflated (torch's reader inflates it)."""
    def change(items):
        first = next(n for n, _ in items if "/data/" in n and not n.endswith(".pkl"))
        return [(n, (b"\0" * n_bytes if n == first else d), zipfile.ZIP_DEFLATED if n == first
                 else zipfile.ZIP_STORED) for n, d in items]
    if n_bytes <= 64 * 2**20:
        return _rewrite_pth(blob, change)
    # the full-scale one: stream the zeros through a deflater rather than holding them
    with zipfile.ZipFile(io.BytesIO(blob)) as zf:
        items = [(i.filename, zf.read(i.filename)) for i in zf.infolist()]
    first = next(n for n, _ in items if "/data/" in n and not n.endswith(".pkl"))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for name, data in items:
            info = zipfile.ZipInfo(name)
            if name != first:
                info.compress_type = zipfile.ZIP_STORED
                zf.writestr(info, data)
                continue
            info.compress_type = zipfile.ZIP_DEFLATED
            with zf.open(info, "w", force_zip64=True) as dst:
                chunk = b"\0" * (16 * 2**20)
                for _ in range(n_bytes // len(chunk)):
                    dst.write(chunk)
    return out.getvalue()


def _pickle_flood(blob: bytes, ops: int) -> bytes:
    """policy.pth whose data.pkl is ``ops`` NONE/POP pairs (two bytes, two instructions each)."""
    flood = b"\x80\x02" + b"N0" * (ops // 2) + b"}."

    def change(items):
        return [(n, flood if n.endswith("data.pkl") else d, zipfile.ZIP_STORED) for n, d in items]
    return _rewrite_pth(blob, change)


def _many_members(blob: bytes, n: int) -> bytes:
    def change(items):
        return [(n_, d, zipfile.ZIP_STORED) for n_, d in items] + [
            (f"archive/data/x{i}", b"", zipfile.ZIP_STORED) for i in range(n)]
    return _rewrite_pth(blob, change)


def _kind(state: dict, make) -> bytes:
    first = next(k for k in state if k.endswith("weight"))
    s = dict(state)
    s[first] = make(state[first])
    return _torch_bytes(s)


def sb3_cases(full: bool) -> list[tuple[str, bytes, dict | None, str]]:
    """(name, policy.pth bytes or a whole zip, metadata or None for META, expected refusal piece)."""
    import torch

    state = base_state()
    pth = _torch_bytes(state)
    cases = [("sb3-base", pth, None, "load")]
    size = 3_500_000_000 if full else 64 * 2**20
    cases.append(("sb3-deflated-storage", _deflated_storage(pth, size), None, "is compressed"))
    cases.append(("sb3-pickle-bytes-flood", _pickle_flood(pth, 262_000 if full else 300_000), None,
                  "decompresses to more than"))
    cases.append(("sb3-pickle-opcode-flood", _pickle_flood(pth, 100_000), None, "instructions"))
    cases.append(("sb3-pth-many-members", _many_members(pth, 1100), None, "members"))
    cases.append(("sb3-legacy-format", _torch_bytes(state, _use_new_zipfile_serialization=False), None,
                  "legacy format"))
    sac = json.loads(json.dumps(META))
    sac["algorithm"] = "SAC"
    sac["hyperparameters"]["policy_kwargs"]["net_arch"] = [4096] * 16
    cases.append(("sb3-sac-net-arch-bomb", pth, sac, "net_arch describes networks"))
    kinds = {
        "float8": (lambda t: t.to(torch.float8_e4m3fn), "float8_e4m3fn"),
        "meta": (lambda t: torch.empty(t.shape, device="meta"), "device 'meta'"),
        "nested": (lambda t: torch.nested.nested_tensor([t[0], t[0][:2]]), "nested"),
        "sparse-coo": (lambda t: t.to_sparse(), "sparse_coo"),
        "sparse-csr": (lambda t: t.to_sparse_csr(), "sparse_csr"),
        "complex": (lambda t: t.to(torch.complex64), "complex64"),
        "int8-quantized": (lambda t: torch.quantize_per_tensor(t, 0.1, 0, torch.qint8), "qint8"),
        "float64-1e300": (lambda t: torch.full(t.shape, 1e300, dtype=torch.float64), "NaN or infinite"),
        "float64-huge-negative": (lambda t: torch.full(t.shape, -3.5e38, dtype=torch.float64), "NaN or infinite"),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # nested tensors are a prototype: torch says so
        for name, (make, expect) in kinds.items():
            cases.append((f"sb3-tensor-{name}", _kind(state, make), None, expect))
    return cases


# ---------------------------------------------------------------------- BC forests
def _forest():
    from sklearn.ensemble import RandomForestRegressor

    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (40, 20))
    return RandomForestRegressor(n_estimators=2, max_depth=2, random_state=0).fit(X, np.tanh(X[:, 0]))


def _set_tree(est, left, right, max_depth=None) -> None:
    """Replace a fitted tree's nodes: ``left``/``right`` children (-1 for a leaf)."""
    from sklearn.tree._tree import NODE_DTYPE, Tree

    n = len(left)
    nodes = np.zeros(n, dtype=NODE_DTYPE)
    nodes["left_child"], nodes["right_child"] = left, right
    nodes["feature"] = np.where(np.asarray(left) >= 0, 0, -2)
    nodes["threshold"] = np.where(np.asarray(left) >= 0, 0.0, -2.0)
    nodes["n_node_samples"] = 1
    nodes["weighted_n_node_samples"] = 1.0
    depth = max_depth if max_depth is not None else _depth(left, right)
    tree = Tree(20, np.array([1], dtype=np.intp), 1)
    tree.__setstate__({"max_depth": depth, "node_count": n, "nodes": nodes,
                       "values": np.zeros((n, 1, 1), dtype=np.float64)})
    est.tree_ = tree


def _depth(left, right) -> int:
    depth, frontier = 0, [0]
    while True:
        frontier = [c for i in frontier if left[i] >= 0 for c in (left[i], right[i])]
        if not frontier:
            return depth
        depth += 1


def chain(levels: int) -> tuple[np.ndarray, np.ndarray]:
    """A legal tree ``levels`` deep: every internal node has a leaf on the right and goes on on the left."""
    n = 2 * levels + 1
    left = np.full(n, -1, dtype=np.int64)
    right = np.full(n, -1, dtype=np.int64)
    idx = np.arange(levels)
    left[2 * idx] = 2 * idx + 2
    right[2 * idx] = 2 * idx + 1
    return left, right


def bc_cases(outdir: Path, full: bool) -> list[tuple[str, Path, str]]:
    import skops.io as sio

    cases = []

    def save(name, forest, expect):
        path = outdir / f"{name}.skops"
        sio.dump(forest, path, compression=zipfile.ZIP_DEFLATED)
        cases.append((name, path, expect))
        return path

    save("bc-base", _forest(), "load")
    f = _forest()
    left, right = chain(2_000_000 if full else 300)
    _set_tree(f.estimators_[0], left, right)
    save("bc-tree-too-deep", f, "levels deep" if not full else "nodes")
    f = _forest()
    left, right = chain(200_000 if full else 300)
    _set_tree(f.estimators_[0], left, right, max_depth=0)
    save("bc-tree-claims-depth-0", f, "levels deep" if full else "levels deep")
    if full:  # the largest legal forest: one complete tree of 2,097,151 nodes (depth 20); it must load
        f = _forest()
        n = 2**21 - 1
        idx = np.arange(n)
        inner = idx < n // 2
        _set_tree(f.estimators_[0], np.where(inner, 2 * idx + 1, -1), np.where(inner, 2 * idx + 2, -1), 20)
        save("bc-largest-legal", f, "load")
    f = _forest()
    left, right = chain(3)
    _set_tree(f.estimators_[0], left, right, max_depth=0)
    save("bc-max-depth-0", f, "claims max_depth 0")
    f = _forest()
    left, right = chain(3)
    left[2] = 3  # node 3 gets two parents (0's right child and 2's left child)
    _set_tree(f.estimators_[0], left, right, max_depth=3)
    save("bc-node-two-parents", f, "do not form one tree")
    # a schema bomb: schema.json deflated from many megabytes of spaces
    base = outdir / "bc-base.skops"
    with zipfile.ZipFile(base) as zf:
        parts = [(i.filename, zf.read(i.filename)) for i in zf.infolist()]
    pad = (200 if full else 17) * 2**20
    bomb = outdir / "bc-schema-bomb.skops"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as zf:
        for name, blob in parts:
            zf.writestr(name, blob[:-1] + b" " * pad + blob[-1:] if name == "schema.json" else blob)
    cases.append(("bc-schema-bomb", bomb, "schema.json"))
    return cases


def many_members_skops(base: Path, out: Path, n: int = 5000) -> Path:
    """A skops file padded with ``n`` empty members (400 KB: made by the test, not committed)."""
    with zipfile.ZipFile(base) as zf:
        parts = [(i.filename, zf.read(i.filename)) for i in zf.infolist()]
    _zip(out, parts + [(f"x{i}.npy", b"") for i in range(n)])
    return out


def bc_meta() -> dict:
    return {"format": "coil-lab-model", "version": 1, "name": "tiny-bc", "method": "bc",
            "algorithm": "RandomForest", "observation": {"base_size": 20, "guides": [], "size": 20},
            "action": {"kind": "box", "low": -1.0, "high": 1.0, "low_deg": -80.0, "high_deg": 80.0}}


def build(outdir: Path, full: bool = False) -> list[dict]:
    """Write every case (model file + metadata) into ``outdir``; returns the manifest."""
    outdir.mkdir(parents=True, exist_ok=True)
    manifest = []
    for name, pth, meta, expect in sb3_cases(full):
        path = outdir / f"{name}.zip"
        _zip(path, sb3_members(pth), zipfile.ZIP_DEFLATED)  # SB3 stores; deflated keeps the corpus small
        path.with_suffix(".json").write_text(json.dumps(meta or META, indent=1) + "\n")
        manifest.append({"name": name, "file": path.name, "expect": expect})
    for name, path, expect in bc_cases(outdir, full):
        path.with_suffix(".json").write_text(json.dumps(bc_meta(), indent=1) + "\n")
        manifest.append({"name": name, "file": path.name, "expect": expect})
    (outdir / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--full", metavar="DIR", help="write the full-scale files here instead")
    args = ap.parse_args(argv)
    out = Path(args.full) if args.full else HERE / "models"
    if not args.full and out.exists():
        shutil.rmtree(out)
    manifest = build(out, full=bool(args.full))
    total = sum(p.stat().st_size for p in out.iterdir())
    print(f"{len(manifest)} cases, {total / 1024:.0f} KiB in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
