"""The issue-21 hostile model files at full scale: what each costs COIL Lab to refuse (time, peak memory).

    python benchmarks/hostile_models.py [--dir /tmp/hostile-full]

Linux only (``/proc``). Builds the full-size files with ``tests/corpus/make_hostile.py --full`` (a 3.5 GB deflated storage in
a 3.4 MB ``policy.pth``, a 262 KB pickle flood, a 200 MB schema bomb, a tree 2,000,000 levels deep, an
SAC ``net_arch`` of 16 x 4096, the tensor kinds), then loads each in a fresh process and prints its
one-line message, the seconds ``load_policy`` took and the peak resident memory while it ran (``VmHWM``,
reset before each file through ``/proc/self/clear_refs``; ``+MB`` is the peak above what was resident
before). All files are loaded by one fresh process after the imports (torch, SB3, scikit-learn, skops:
about 270 MB), so the figures are the files' own cost, not the imports'. The issue's bar: every file
refused within 90 s and 2 GB. Timings depend on the machine's load: quote them with ``uptime``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MEASURE = r"""
import json, sys, time
import gymnasium, skops.io, sklearn.ensemble, stable_baselines3, torch  # what loading imports, once
from coil_lab.agents import load_policy

def status(key):
    return [int(line.split()[1]) for line in open("/proc/self/status") if line.startswith(key)][0]

try:  # a warm-up load: the first one imports the rest of SB3 and COIL Lab's environment (a minute under load)
    load_policy(sys.argv[1])
except ValueError:
    pass
for path in sys.argv[1:]:
    with open("/proc/self/clear_refs", "w") as fh:  # reset the peak (VmHWM) to what is resident now
        fh.write("5")
    before = status("VmRSS:")
    t = time.time()
    try:
        load_policy(path)
        out = "loaded"
    except ValueError as exc:
        out = str(exc)
    done = time.time()
    print(json.dumps({"path": path, "message": out, "s": round(done - t, 3), "rss_mb": round(status("VmHWM:") / 1024),
                      "extra_mb": round((status("VmHWM:") - before) / 1024)}), flush=True)
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dir", help="where to build the files (default: a temporary folder)")
    ap.add_argument("--reuse", action="store_true", help="measure the files already in --dir (no rebuild)")
    args = ap.parse_args(argv)
    out = Path(args.dir or tempfile.mkdtemp(prefix="hostile-full-"))
    spec = importlib.util.spec_from_file_location("make_hostile", ROOT / "tests" / "corpus" / "make_hostile.py")
    make = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make)
    if args.reuse and (out / "manifest.json").exists():
        manifest = json.loads((out / "manifest.json").read_text())
    else:
        manifest = make.build(out, full=True)
    print(f"load average {os.getloadavg()[0]:.1f} (1 min) at the start; files in {out}")
    print(f"{'case':34s} {'bytes':>10s} {'load s':>7s} {'MB':>6s} {'+MB':>6s}  refusal")
    worst_s = worst_mb = 0.0
    paths = [str(out / c["file"]) for c in manifest]
    proc = subprocess.run([sys.executable, "-c", MEASURE, *paths], capture_output=True, text=True, timeout=1800,
                          cwd=ROOT)
    results = {r["path"]: r for r in map(json.loads, proc.stdout.strip().splitlines())}
    for case in manifest:
        path = out / case["file"]
        r = results.get(str(path))
        if r is None:
            print(f"{case['name']:34s} {path.stat().st_size:10d} NOT MEASURED: {proc.stderr.strip()[-300:]}")
            continue
        worst_s, worst_mb = max(worst_s, r["s"]), max(worst_mb, r["rss_mb"])
        ok = (r["message"] == "loaded") == (case["expect"] == "load")
        print(f"{case['name']:34s} {path.stat().st_size:10d} {r['s']:7.3f} {r['rss_mb']:6.0f} {r['extra_mb']:6.0f}  "
              f"{'' if ok else 'UNEXPECTED '}{r['message'].split(': ', 1)[-1][:80]}")
    print(f"worst: {worst_s:.1f} s, {worst_mb:.0f} MB peak; load average {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
