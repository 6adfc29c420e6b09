"""``python main.py study``: every study runs at the smoke scale, resumes, and says what it is (issue 16, item 9)."""

import json
import os
from pathlib import Path

import pytest

from coil_lab.cli import main
from coil_lab.experiments.studies import STUDIES, available, common, load_study

MINE = ("guide-quality", "methods", "algorithms", "trainable-guide", "lunar", "stability")


def test_the_registry_names_every_study_and_each_has_its_interface():
    assert set(STUDIES) == {"ablation", "listening", "guide-quality", "methods", "algorithms", "trainable-guide",
                            "lunar", "stability"}
    found = available()
    for name in MINE:
        module = load_study(name)
        assert callable(module.run) and found[name] == module.DESCRIPTION
        assert set(module.SCALES) == {"smoke", "quick", "full"}
    with pytest.raises(ValueError, match="unknown study 'nope'"):
        load_study("nope")


def test_study_list_and_bad_names(capsys):
    assert main(["study", "list"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in STUDIES)
    with pytest.raises(SystemExit):
        main(["study", "nope"])


def test_statistics_helpers():
    m, half, n = common.mean_ci([1.0, 2.0, 3.0])
    assert (m, n) == (2.0, 3) and half == pytest.approx(2.484, abs=1e-3)  # t(0.975, 2) * 1 / sqrt(3)
    assert common.fmt_ci([]) == "–" and common.fmt_ci([5.0]) == "5.0 (n=1)"
    assert common.welch_p([1, 2, 3], [1, 2, 3]) == pytest.approx(1.0)
    assert common.fmt_steps([None, 100, 300], 1000) == "200 (median; 2/3 seeds)"
    assert common.fmt_steps([None], 1000) == "none within 1,000"


def test_a_study_runs_its_jobs_once_and_records_failures(tmp_path):
    from coil_lab.experiments.manifest import RunSpec

    calls = tmp_path / "calls"
    jobs = [RunSpec("a", common.call(_job), {"x": 1, "log": str(calls)}),
            RunSpec("b", common.call(_job), {"x": -1, "log": str(calls)}),
            RunSpec("c", common.call(_job), {"x": 2, "log": str(calls)}, depends=("b",))]
    m = common.run_jobs(tmp_path / "s", {"k": 1}, jobs, workers=1, progress=False)
    assert m.state["a"]["state"] == "done" and m.state["b"]["state"] == "failed"
    assert m.state["c"]["state"] == "blocked" and "x must be positive" in m.state["b"]["error"]
    common.run_jobs(tmp_path / "s", {"k": 1}, jobs[:1], workers=1, progress=False)  # done: not run again
    assert calls.read_text().split() == ["1", "-1"]
    with pytest.raises(ValueError, match="different settings"):
        common.run_jobs(tmp_path / "s", {"k": 2}, jobs, workers=1, progress=False)


def _job(params, run_dir, root):
    with open(params["log"], "a") as fh:
        fh.write(f"{params['x']}\n")
    if params["x"] < 0:
        raise ValueError("x must be positive")
    return {"y": 2 * params["x"]}


@pytest.mark.slow
def test_every_study_runs_at_smoke_scale_and_resumes(tmp_path, capsys):
    try:
        import Box2D  # noqa: F401
        names = list(STUDIES)
    except ImportError:  # the lunar study needs the optional box2d extra
        names = [n for n in STUDIES if n != "lunar"]
    names = [n for n in names if available()[n] != "(not available yet)"]
    assert set(MINE) - {"lunar"} <= set(names)
    for name in names:
        out = tmp_path / name
        assert main(["study", name, "--scale", "smoke", "--out", str(out), "--workers", "1"]) == 0, name
        results = json.loads((out / "results.json").read_text())
        assert results["study"] == name and results["failed"] == {}, (name, results["failed"])
        report = (out / "report.md").read_text()
        assert report.startswith("<!-- written by") and "Verdict" in report or "verdict" in report, name
        done = {p: os.stat(p).st_mtime_ns for p in out.glob("runs/*/result.json")}
        assert done, name
        assert main(["study", name, "--scale", "smoke", "--out", str(out), "--workers", "1"]) == 0
        assert {p: os.stat(p).st_mtime_ns for p in out.glob("runs/*/result.json")} == done, name  # resumed: none redone


COMMITTED = Path(__file__).resolve().parent.parent / "docs" / "results" / "studies"


@pytest.mark.parametrize("folder", sorted(p.parent.name for p in COMMITTED.glob("*/runs")))
def test_a_committed_quick_report_is_what_the_report_code_makes_of_its_runs_results(folder, tmp_path):
    """A study report committed with its runs' ``result.json`` files is rebuilt from them by the report code as
    it is: a change to the report's tables, statistics or verdicts shows here. A report that draws figures draws
    them again (into a scratch folder: the committed images are not compared, their lines in the report are)."""
    import inspect

    d = COMMITTED / folder
    saved = json.loads((d / "results.json").read_text(encoding="utf-8"))
    mod = load_study(saved["study"])
    cfg = {"study": saved["study"], "scale": saved["scale"], **mod.SCALES[saved["scale"]]}
    assert cfg == saved["config"], "the study's settings for this scale changed since the report was made"
    results = common.results(d)
    assert len(results) == len(mod.plan(cfg)), "every run of the study has its result committed"
    figures = {"out_dir": tmp_path} if "out_dir" in inspect.signature(mod.report).parameters else {}
    markdown, _ = mod.report(cfg, results, **figures)
    committed = (d / "report.md").read_text(encoding="utf-8")
    assert committed.startswith("<!-- written by `python main.py study " + saved["study"])
    assert committed.split("\n", 1)[1] == markdown
