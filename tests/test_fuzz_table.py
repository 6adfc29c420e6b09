"""The fuzz table of the third hardening pass, in CI: each kind (results folders, run settings, outputs, app
settings, track names) with at least 3 hostile cases, and every option of a command given each hostile value
(NaN, inf, -1, 0, 1e308, a 400-digit integer, empty, a directory, /dev/zero). Each case runs in a forked worker
with a timeout (benchmarks/fuzz_inputs.py's Runner); none may end in a traceback, a hang or wrong handling.

``python benchmarks/fuzz_inputs.py --only third,args`` prints the whole table (train's 18 options too).
"""

from __future__ import annotations

import collections
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("fuzz_inputs", ROOT / "benchmarks" / "fuzz_inputs.py")
fuzz = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fuzz)

MISHANDLED = ("broken", "traceback", "hang", "code executed")


def test_every_kind_has_at_least_three_cases(tmp_path):
    kinds = collections.Counter(c["kind"] for c in fuzz.third_pass_cases(tmp_path))
    assert set(kinds) == {"results folder", "run settings", "outputs", "app settings", "track names"}
    assert min(kinds.values()) >= 3, kinds
    cases = fuzz.argument_cases(["tracks", "generate"], ["tracks", "generate", "--seed", "1", "-o", "g.json"],
                                tmp_path / "d")
    assert len(cases) == 4 * len(fuzz.HOSTILE)  # --seed, --world, --name, --output, each with every value
    assert {argv[-1] for _, argv in cases if _.startswith("tracks generate --seed")} == {
        f"--seed={v.replace('{dir}', str(tmp_path / 'd'))}" for v in fuzz.HOSTILE}


@pytest.mark.slow  # about 80 forked command lines
def test_the_fuzz_table_has_no_mishandled_case(tmp_path):
    import coil_lab.cli  # noqa: F401 - imported before the forks, so each case starts warm

    runner = fuzz.Runner(timeout=120.0)
    rows: dict = {}
    wrong = []

    def record(area, name, outcome, result):
        rows.setdefault(area, collections.Counter())[outcome] += 1
        if outcome in MISHANDLED:
            detail = (result.get("exc") or result.get("err") or result.get("out") or "").strip().splitlines()
            wrong.append(f"{area} / {name}: {outcome}: {detail[-1][:200] if detail else ''}")

    commands = [c for c in fuzz.ARGUMENT_COMMANDS if c[0] in (["tracks", "generate"], ["report"])]
    fuzz.run_third(runner, tmp_path, record, commands=commands)
    assert not wrong, "\n".join(wrong)
    assert sum(sum(c.values()) for c in rows.values()) >= 70
    assert all(sum(rows[k].values()) >= 3 for k in rows)
