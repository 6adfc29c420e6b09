"""A results folder is data from elsewhere: 24 copies of runs/paper-scale with one field changed each.

Each tampered folder gives either a report whose "Runs left out" section names the run, the field and the reason
(and whose tables say where their n differs from the plan), or a one-line refusal naming the manifest and the
field; never a traceback, never a table that changed without a word. ``reproduce`` treats an invalid result.json
as not finished and runs that run again.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

from coil_lab.cli import main
from coil_lab.experiments import schema

PAPER_SCALE = Path(__file__).resolve().parents[1] / "runs" / "paper-scale"


def _copy(dest: Path) -> Path:
    shutil.copy(PAPER_SCALE / "manifest.json", dest / "manifest.json")
    for result in (PAPER_SCALE / "runs").glob("*/result.json"):
        (dest / "runs" / result.parent.name).mkdir(parents=True)
        shutil.copy(result, dest / "runs" / result.parent.name / "result.json")
    return dest


def _edit(root: Path, run: str, change) -> None:
    path = root / "runs" / run / "result.json" if run != "manifest" else root / "manifest.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    data = change(data)
    path.write_text(data if isinstance(data, str) else json.dumps(data), encoding="utf-8")


def _set(path: str, value):
    """A change that sets ``path`` ("a.b[2].c") to ``value`` (``...`` deletes it)."""
    def change(data):
        keys = [int(k) if k.isdigit() else k for k in path.replace("[", ".").replace("]", "").split(".")]
        obj = data
        for k in keys[:-1]:
            obj = obj[k]
        if value is ...:
            del obj[keys[-1]]
        else:
            obj[keys[-1]] = value
        return data
    return change


def _other_run(data):
    return json.loads((PAPER_SCALE / "runs" / "train-coil-s5" / "result.json").read_text(encoding="utf-8"))


TRAIN, EVAL = "training", "evaluation"
# (case, run, change, what the report must say: the field's reason, and the table whose n the case changes)
CASES = [
    ("label missing", "train-coil-s0", _set("label", ...), "label: missing", TRAIN),
    ("split missing", "eval-coil-s0-test", _set("split", ...), "split: missing", EVAL),
    ("trials a string", "eval-rl-s0-test", _set("trials", "oops"), "trials: not a list", EVAL),
    ("reward a string", "eval-guide-test", _set("trials[0].reward", "600"), "trials[0].reward: not a number", EVAL),
    ("track an object", "eval-oil-test", _set("trials[2].track", {}), "trials[2].track: not a non-empty string",
     EVAL),
    ("label a list", "train-rl-s1", _set("label", ["rl"]), "label: not a non-empty string", TRAIN),
    ("seed a word", "train-rl-s2", _set("seed", "one"), "seed: not an integer", TRAIN),
    ("first success a word", "train-coil-s1", _set("first_success_step", "soon"),
     "first_success_step: not an integer", TRAIN),
    ("NaN in a curve", "train-coil-s2", _set("curve_r[10]", math.nan), "curve_r[10]: not a finite number", TRAIN),
    ("too short a curve", "train-rl-s3", lambda d: {**d, "curve_r": d["curve_r"][:10]},
     "curve_r: 10 points for the 678 steps", TRAIN),
    ("BC MSE a string", "bc", _set("mse", "0.01"), "mse: not a number", None),
    ("bc-tracks folds null", "bc-tracks", _set("folds", None), "folds: not a list", None),
    ("NaN reward", "eval-coil-s1-test", _set("trials[0].reward", math.nan), "trials[0].reward: not a finite number",
     EVAL),
    ("negative lap time", "eval-coil-s2-test", _set("trials[1].lap_times", [-7045.79, 70.1, 70.0]),
     "trials[1].lap_times[0]: -7045.79 is out of range", EVAL),
    ("reward 1e308", "eval-rl-s1-test", _set("trials[0].reward", 1e308), "trials[0].reward: 1e+308 is out of range",
     EVAL),
    ("{} as the result", "eval-coil-s4-train", lambda d: {}, "kind: missing", EVAL),
    ("truncated JSON", "train-rl-s4", lambda d: json.dumps(d)[:200], "not JSON", TRAIN),
    ("a list as the result", "eval-guide-train", lambda d: [d], "the result: not an object", EVAL),
    ("an unknown kind", "demos", _set("kind", "banana"), "kind: 'banana' is not a run kind", None),
    ("another run's result", "train-coil-s4", _other_run, "id: 'train-coil-s5' is another run's result", TRAIN),
    ("no trials", "eval-rl-s5-test", _set("trials", []), "trials: empty", EVAL),
]
# a null max_avg_reward is a sound result (a run in which no episode ended): the seed is not in Table 1, and the
# table says so
NULL_BEST = ("null max_avg_reward", "train-coil-s3", _set("max_avg_reward", None))
# the manifest: the report cannot know its settings or its plan, so it refuses in one line
MANIFEST_CASES = [
    ("manifest config a list", _set("config", [1, 2]), "invalid manifest (config: not an object (a list [1, 2]))"),
    ("manifest world an object", _set("config.world", {"name": "paper"}),
     "invalid manifest (config.world: not a non-empty string (an object {'name': 'paper'}))"),
]


def _report(root: Path, capsys, monkeypatch) -> tuple[int, str, str]:
    from coil_lab.experiments import report

    monkeypatch.setattr(report, "_figure", lambda curves, path, title: bool(curves))  # the figures: a slow test
    rc = main(["report", str(root)])
    out, err = capsys.readouterr()
    return rc, out, err


def test_the_cases_are_24_and_the_untouched_folder_is_sound():
    assert len(CASES) + 1 + len(MANIFEST_CASES) == 24
    for result in (PAPER_SCALE / "runs").glob("*/result.json"):
        assert schema.result_problem(json.loads(result.read_text(encoding="utf-8"))) is None, result
    assert schema.manifest_problem(json.loads((PAPER_SCALE / "manifest.json").read_text(encoding="utf-8"))) is None


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_a_tampered_result_is_left_out_by_name_with_its_field(case, tmp_path, capsys, monkeypatch):
    name, run, change, reason, table = case
    root = _copy(tmp_path)
    _edit(root, run, change)
    rc, out, err = _report(root, capsys, monkeypatch)
    assert rc == 0 and err == "", err
    said = [line for line in out.splitlines() if line.startswith(f"left out {run}:")]
    assert len(said) == 1 and reason in said[0], out
    report = (root / "report.md").read_text(encoding="utf-8")
    assert "## Runs left out" in report
    listed = [line for line in report.splitlines() if line.startswith(f"- `{run}`: ")]
    assert len(listed) == 1 and reason in listed[0], listed
    assert "Runs finished: 42 of 43" in report
    assert json.loads((root / "results.json").read_text(encoding="utf-8"))["left_out"].keys() == {run}
    if table == TRAIN:  # Table 1 says its row has 5 of the 6 planned seeds, and which one is missing and why
        section = report.split("## Table 1")[1].split("## Table 2")[0]
        assert "**n differs from the plan**" in section
        assert f"5 of the 6 planned seeds; {run} (invalid result.json: " in section
        t1 = json.loads((root / "results.json").read_text(encoding="utf-8"))["table1"]
        assert sorted(n for n in (t1["rl"]["n"], t1["coil"]["n"])) == [5, 6]
    elif table == EVAL:
        split = "test" if run.endswith("-test") else "train"
        section = report.split("## Table 2")[1].split("## Steps to the first")[0]
        part = section.split("## The same on the training tracks")[0 if split == "test" else 1]
        assert "**n differs from the plan**" in part and f"{run} (invalid result.json: " in part
    else:
        assert "**n differs from the plan**" not in report


def test_a_null_best_reward_leaves_table1_short_and_it_says_so(tmp_path, capsys, monkeypatch):
    root = _copy(tmp_path)
    _edit(root, NULL_BEST[1], NULL_BEST[2])
    rc, out, err = _report(root, capsys, monkeypatch)
    assert rc == 0 and err == "" and "left out" not in out
    report = (root / "report.md").read_text(encoding="utf-8")
    assert "| COIL | " in report and "| 5 | s0: " in report  # the row's n is 5 ...
    assert ("- COIL: 5 of the 6 planned seeds; train-coil-s3 (no max_avg_reward: no training episode ended)."
            in report)  # ... and the table says why


@pytest.mark.parametrize("case", MANIFEST_CASES, ids=[c[0] for c in MANIFEST_CASES])
def test_a_tampered_manifest_is_refused_in_one_line_before_anything_is_written(case, tmp_path, capsys, monkeypatch):
    name, change, reason = case
    root = _copy(tmp_path)
    _edit(root, "manifest", change)
    rc, out, err = _report(root, capsys, monkeypatch)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"error: {root / 'manifest.json'}: ") and reason in err, err
    assert not (root / "report.md").exists()


def test_an_eval_json_that_fails_its_check_leaves_the_trial_seeds_unused_and_says_so(tmp_path, capsys, monkeypatch):
    root = _copy(tmp_path)
    run = root / "runs" / "eval-coil-s0-test"
    _edit(root, "eval-coil-s0-test", lambda d: {**d, "trials": [
        {k: v for k, v in t.items() if k != "trial_seed"} for t in d["trials"]]})  # an old result: no seeds
    (run / "eval.json").write_text(json.dumps({"records": [{"track": "lagoon", "seed": "x"}]}), encoding="utf-8")
    rc, out, err = _report(root, capsys, monkeypatch)
    assert rc == 0 and err == ""
    assert "note: eval-coil-s0-test/eval.json: records[0].seed: not an integer (a string 'x'); its trials' seeds are not used" \
        in out
    assert "Welch test on the per-trial reward" in (root / "report.md").read_text(encoding="utf-8")


def test_an_empty_result_makes_reproduce_run_that_run_again(tmp_path, monkeypatch):
    """``{}`` as one run's result.json: the sweep runs that run, and only it, again (it is not finished)."""
    from coil_lab.experiments import tasks
    from coil_lab.experiments.config import build_config
    from coil_lab.experiments.sweep import run_sweep

    root = _copy(tmp_path)
    manifest = json.loads((root / "manifest.json").read_text(encoding="utf-8"))
    monkeypatch.setattr(tasks, "environment_versions", lambda: manifest["config"]["versions"])
    _edit(root, "eval-coil-s4-train", lambda d: {})

    class Backend:  # runs a run by putting its committed result back
        workers, name, ran = 2, "test", []

        def submit(self, spec, out):
            self.ran.append(spec["id"])
            shutil.copy(PAPER_SCALE / "runs" / spec["id"] / "result.json", Path(out) / "runs" / spec["id"])
            return spec["id"]

        def wait(self, handles, timeout):
            return list(handles), []

        def result(self, handle):
            return {}

        def shutdown(self, cancel=False):
            pass

    said = []
    m = run_sweep(build_config("paper"), root, Backend(), progress=False, on_invalid=lambda r, p: said.append((r, p)))
    assert Backend.ran == ["eval-coil-s4-train"]
    assert said == [("eval-coil-s4-train", "kind: missing")]
    assert all(entry["state"] == "done" for entry in m.state.values())


def test_reproduce_says_which_invalid_results_it_runs_again(tmp_path, capsys):
    """The command line: the sweep's message for an invalid result, one line per run."""
    from coil_lab.cli import reproduce

    reproduce._say_rerun("train-rl-s0", "seed: not an integer (a string 'one')")
    assert capsys.readouterr().out == \
        "run train-rl-s0: its result.json is invalid (seed: not an integer (a string 'one')); running it again\n"


@pytest.mark.slow  # draws both figures
def test_a_tampered_folder_through_the_command_line_with_its_figures(tmp_path):
    import subprocess
    import sys

    root = _copy(tmp_path)
    _edit(root, "train-coil-s2", _set("curve_r[10]", math.nan))
    _edit(root, "eval-rl-s1-test", _set("trials[0].reward", 1e308))
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve().parents[1] / "main.py"), "report", str(root)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert proc.stdout.splitlines()[:2] == [
        "left out eval-rl-s1-test: invalid result.json (trials[0].reward: 1e+308 is out of range (must be at least "
        "-1e+06 and at most 1e+06))",
        "left out train-coil-s2: invalid result.json (curve_r[10]: not a finite number (nan))"]
    assert (root / "figure6.png").stat().st_size > 1000
