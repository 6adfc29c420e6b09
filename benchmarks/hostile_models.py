"""The issue-21 hostile model files at full scale: what each costs COIL Lab to refuse (time, peak memory).

    python benchmarks/hostile_models.py [--dir /tmp/hostile-full]

Builds the full-size files with ``tests/corpus/make_hostile.py --full`` (a 3.5 GB deflated storage in
a 3.4 MB ``policy.pth``, a 262 KB pickle flood, a 200 MB schema bomb, a tree 2,000,000 levels deep, an
SAC ``net_arch`` of 16 x 4096, the tensor kinds), then loads each in a fresh process and prints its
one-line message, the seconds ``load_policy`` took (after the imports, timed apart) and the process's
peak resident memory (``VmHWM``: ``ru_maxrss`` would report the parent's size, kept across fork and exec). The issue's bar: every file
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
t0 = time.time()
from coil_lab.agents import load_policy
t = time.time()
try:
    load_policy(sys.argv[1])
    out = "loaded"
except ValueError as exc:
    out = str(exc)
done = time.time()
hwm = [int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:")][0]
print(json.dumps({"message": out, "import_s": round(t - t0, 2), "s": round(done - t, 2),
                  "rss_mb": round(hwm / 1024)}))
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
    print(f"{'case':34s} {'bytes':>10s} {'import':>6s} {'load s':>6s} {'MB':>6s}  refusal")
    worst_s = worst_mb = 0.0
    for case in manifest:
        path = out / case["file"]
        proc = subprocess.run([sys.executable, "-c", MEASURE, str(path)], capture_output=True, text=True,
                              timeout=600, cwd=ROOT)
        if proc.returncode != 0:
            print(f"{case['name']:34s} {path.stat().st_size:10d} FAILED (exit {proc.returncode}): "
                  f"{proc.stderr.strip().splitlines()[-1:]}")
            continue
        r = json.loads(proc.stdout.strip().splitlines()[-1])
        worst_s, worst_mb = max(worst_s, r["s"]), max(worst_mb, r["rss_mb"])
        ok = (r["message"] == "loaded") == (case["expect"] == "load")
        print(f"{case['name']:34s} {path.stat().st_size:10d} {r['import_s']:6.1f} {r['s']:6.1f} {r['rss_mb']:6.0f}  "
              f"{'' if ok else 'UNEXPECTED '}{r['message'].split(': ', 1)[-1][:90]}")
    print(f"worst: {worst_s:.1f} s, {worst_mb:.0f} MB peak; load average {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
