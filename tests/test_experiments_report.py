import json
from pathlib import Path

import pytest

from coil_lab.experiments.manifest import write_json
from coil_lab.experiments.report import build_report, collect, render_markdown, table1, verdicts


def _trial(track, reward, laps, crashed=False, smooth=0.1):
    return {"track": track, "completed": not crashed, "crashed": crashed, "lap_times": laps,
            "smoothness": smooth, "reward": reward}


def make_folder(root):
    runs = root / "runs"
    write_json(root / "manifest.json", {"config": {"scale": "hand", "world": "paper", "seeds": 3, "steps": 1000, "preset": "fast",
                                                   "guides": ["centre"], "trials": 2, "laps": 1,
                                                   "curve_steps": 1000, "train_tracks": "train",
                                                   "test_tracks": "test"}})
    for seed, (rl, coil) in enumerate([(400.0, 470.0), (410.0, 480.0), (420.0, 485.0)]):
        for label, best in (("rl", rl), ("coil", coil)):
            write_json(runs / f"train-{label}-s{seed}" / "result.json", {
                "kind": "train", "label": label, "seed": seed, "steps": 1000, "max_avg_reward": best,
                "curve_t": [0, 500, 1000], "curve_r": [0.0, best / (2 if label == "rl" else 1.5), best]})
    evals = {
        "guide": [_trial("a", 600.0, [48.8]), _trial("b", 610.0, [48.9])],
        "oil": [_trial("a", 615.0, [48.8]), _trial("b", -100.0, [], crashed=True)],
        "rl": [_trial("a", 612.0, [48.6]), _trial("b", 613.0, [48.5])],
        "coil": [_trial("a", 640.0, [48.4]), _trial("b", 642.0, [48.3])],
    }
    for driver, trials in evals.items():
        write_json(runs / f"eval-{driver}-test" / "result.json",
                   {"kind": "eval", "driver": driver, "split": "test", "seed": 0, "trials": trials})
    write_json(runs / "bc" / "result.json", {"kind": "bc", "mse": 0.0123, "pairs": 5000})
    (runs / "train-rl-s9").mkdir(parents=True)  # an unfinished run: no result.json, ignored


@pytest.mark.slow  # draws both figures
def test_report_for_a_hand_made_folder(tmp_path):
    make_folder(tmp_path)
    report = build_report(tmp_path).read_text()
    assert "| COIL | 478.3 ± 7.6 | 3 | s0: 470.0, s1: 480.0, s2: 485.0 | 477.6 |" in report
    assert "| RL (PPO) | 410.0 ± 10.0 | 3 | s0: 400.0, s1: 410.0, s2: 420.0 | 414.2 |" in report
    # lap times in simulated seconds, then on the paper's clock (half, in the paper world)
    assert "| OIL (BC) | 48.80 ± 0.00 | 24.40 ± 0.00 | 0.100 ± 0.000 | 257.5 ± 505.6 | 0.50 ± 0.71 | 0.50 ± 0.71 |" in report
    assert "| COIL | 48.35 ± 0.07 | 24.17 ± 0.04 | 0.100 ± 0.000 | 641.0 ± 1.4 | 0.00 ± 0.00 | 1.00 ± 0.00 |" in report
    assert "## Steps to the first 3-lap episode" in report
    assert "| random 20 % of the pairs | 0.01230 | 5,000 | 0.01489 (16,510 pairs, split and units not described) |" in report
    assert "The track-wise split has not run yet" in report
    assert "![Figure 6](figure6.png)" in report and "![Figure 6 over the whole run](figure6-full.png)" in report
    for name in ("figure6.png", "figure6-full.png"):
        assert (tmp_path / name).stat().st_size > 1000
    assert "diagnostics" not in report and not (tmp_path / "diagnostics.png").exists()  # its runs have no iterations.csv
    assert "| COIL reaches a higher max average episode reward than RL in training (Table 1) | **holds** |" in report
    assert "| COIL 477.6 vs RL 414.2 (6 seeds each), p = 0.034 |" in report  # the paper's value beside the verdict
    assert "| COIL has the lowest mean lap time of the four drivers (Table 2) | **" in report
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["table1"]["coil_values"] == [470.0, 480.0, 485.0]
    assert results["table1"]["p_coil_greater"] < 0.01
    assert (tmp_path / "table2_test.csv").read_text().startswith("driver,metric,mean,std,n")


def test_verdicts_say_does_not_hold_when_rl_wins(tmp_path):
    make_folder(tmp_path)
    data = collect(tmp_path)
    data["training"]["rl"], data["training"]["coil"] = data["training"]["coil"], data["training"]["rl"]
    t1 = table1(data)
    assert t1["p"] > 0.99
    claims = {c: v for c, v, _, _ in verdicts(data, 1000)}
    assert claims["COIL reaches a higher max average episode reward than RL in training (Table 1)"] == "does not hold"


def test_unfinished_and_broken_results_are_ignored(tmp_path):
    make_folder(tmp_path)
    (tmp_path / "runs" / "train-coil-s0" / "result.json").write_text("{ truncated")
    data = collect(tmp_path)
    assert [r["seed"] for r in data["training"]["coil"]] == [1, 2]


def test_table2_pairs_trials_with_the_same_start():
    from coil_lab.experiments.report import coil_vs_rl

    # Track differences (100 vs 500) swamp a Welch test; pairing by start pose exposes COIL's +1 per trial.
    rl = [{"seed": s, "track": tr, "trial_seed": k, "reward": base + k * 0.1}
          for s in (0, 1) for tr, base in (("a", 100.0), ("b", 500.0)) for k in range(3)]
    coil = [dict(t, reward=t["reward"] + 1.0 + 0.01 * i) for i, t in enumerate(rl)]
    p, test = coil_vs_rl(coil, rl)
    assert test.startswith("paired") and p < 1e-6
    p_welch, test = coil_vs_rl([dict(t, trial_seed=None) for t in coil], rl)
    assert test == "Welch test" and p_welch > 0.4


def test_trial_seeds_are_backfilled_from_eval_json(tmp_path):
    make_folder(tmp_path)
    for driver in ("rl", "coil"):
        run = tmp_path / "runs" / f"eval-{driver}-test"
        trials = json.loads((run / "result.json").read_text())["trials"]
        write_json(run / "eval.json", {"records": [{"track": t["track"], "seed": 100 + i} for i, t in enumerate(trials)]})
    data = collect(tmp_path)
    assert [t["trial_seed"] for t in data["eval"]["test"]["coil"]] == [100, 101]
    from coil_lab.experiments.report import table2

    assert table2(data, "test")["test"].startswith("paired")


def _claims(root):
    return {c: (v, e) for c, v, e, _ in verdicts(collect(root), 1000)}


def _set_first_success(root, rl, coil):
    for label, steps in (("rl", rl), ("coil", coil)):
        for seed, step in enumerate(steps):
            f = root / "runs" / f"train-{label}-s{seed}" / "result.json"
            write_json(f, dict(json.loads(f.read_text()), first_success_step=step))


def test_first_3_lap_episode_verdict_follows_the_numbers(tmp_path):
    from coil_lab.experiments.verdicts import CLAIM_FIRST

    make_folder(tmp_path)
    assert _claims(tmp_path)[CLAIM_FIRST][0] == "not testable at this scale"  # no seed of either got there
    _set_first_success(tmp_path, rl=[120_000, 130_000, 126_000], coil=[59_000, 61_000, 57_000])
    verdict, evidence = _claims(tmp_path)[CLAIM_FIRST]
    assert verdict == "holds" and "COIL median 59,000 (3 of 3 seeds) vs RL median 126,000 (3 of 3 seeds)" in evidence
    report = render_markdown(collect(tmp_path))
    assert "| COIL | 59,000, 61,000, 57,000 | 59,000 | 3 of 3 |" in report
    assert f"| {CLAIM_FIRST} | **holds** |" in report
    _set_first_success(tmp_path, rl=[59_000, 61_000, 57_000], coil=[120_000, 130_000, 126_000])
    assert _claims(tmp_path)[CLAIM_FIRST][0] == "does not hold"
    _set_first_success(tmp_path, rl=[59_000, 61_000, 57_000], coil=[None, None, None])
    assert _claims(tmp_path)[CLAIM_FIRST][0] == "does not hold"
    _set_first_success(tmp_path, rl=[None, None, None], coil=[90_000, None, None])  # only COIL ever got there
    assert _claims(tmp_path)[CLAIM_FIRST][0] == "holds"


def _bc_tracks_result(root, mses):
    folds = [{"track": f"t{i}", "pairs": 100, "train_pairs": 100 * (len(mses) - 1), "mse": m, "mse_zero": 0.03}
             for i, m in enumerate(mses)]
    write_json(root / "runs" / "bc-tracks" / "result.json", {
        "kind": "bc-tracks", "folds": folds, "mse_mean": sum(mses) / len(mses), "mse_pooled": sum(mses) / len(mses),
        "pairs": 100 * len(mses), "demos_rebuilt": True})


def test_bc_track_wise_split_in_the_report_and_its_verdict(tmp_path):
    from coil_lab.experiments.verdicts import CLAIM_BC

    make_folder(tmp_path)
    _bc_tracks_result(tmp_path, [0.01, 0.03, 0.02])
    report = render_markdown(collect(tmp_path))
    assert "| leave one training track out (mean over 3 tracks) | 0.02000 | 300 | – |" in report
    assert "| t1 | 100 | 0.03000 | 0.03000 |" in report
    assert "rebuilt for this split" in report
    # random split 0.0123 is under the paper's 0.01489, the track-wise 0.02 is not: the stricter one decides
    assert f"| {CLAIM_BC} | **does not hold (higher error)** | random split 0.01230; leave-one-track-out 0.02000" in report
    _bc_tracks_result(tmp_path, [0.01, 0.012])
    assert _claims(tmp_path)[CLAIM_BC][0] == "holds"


@pytest.mark.slow
def test_whole_run_figure_and_partial_folder(tmp_path):
    from coil_lab.experiments.verdicts import CLAIM_BC, CLAIM_CURVE, CLAIM_CURVE_FULL

    make_folder(tmp_path)
    _bc_tracks_result(tmp_path, [0.01, 0.03, 0.02])
    # COIL ahead over the first 1000 steps, RL far ahead afterwards: the two windows give opposite verdicts
    for seed in range(3):
        for label, late in (("rl", 900.0), ("coil", 300.0)):
            f = tmp_path / "runs" / f"train-{label}-s{seed}" / "result.json"
            r = json.loads(f.read_text())
            write_json(f, dict(r, curve_t=r["curve_t"] + [5000, 10000],
                               curve_r=r["curve_r"] + [late + seed, late + 2 * seed]))
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    manifest["runs"] = [{"id": i} for i in ("bc", "train-rl-s0", "train-rl-s9", "bc-tracks")]
    write_json(tmp_path / "manifest.json", manifest)
    report = build_report(tmp_path).read_text()
    claims = _claims(tmp_path)
    assert claims[CLAIM_CURVE][0] == "holds" and claims[CLAIM_CURVE_FULL][0] == "does not hold"
    assert "The same over the whole run: to 10,000 steps" in report
    assert "Runs finished: 3 of 4 — a partial report; still to run: train-rl-s9." in report
    full = (tmp_path / "curves-full.csv").read_text().splitlines()
    assert full[0] == "method,steps,mean,std" and full[-1].startswith("coil,10000.0,")
    assert (tmp_path / "figure6-full.png").stat().st_size > 1000
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["bc_tracks"]["mse_mean"] == 0.02
    assert {v["claim"] for v in results["verdicts"]} >= {CLAIM_BC} and all("paper" in v for v in results["verdicts"])


@pytest.mark.slow
def test_leave_one_track_out_scores_each_track_unseen():
    import numpy as np

    from coil_lab.experiments.bc_tracks import leave_one_track_out

    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (300, 3)).astype(np.float32)
    same = {"observations": X, "actions": 0.5 * X[:, 0], "track_index": np.repeat([0, 1, 2], 100),
            "meta": {"tracks": ["a", "b", "c"]}}
    out = leave_one_track_out(same)
    assert [f["track"] for f in out["folds"]] == ["a", "b", "c"] and out["pairs"] == 300
    assert all(f["pairs"] == 100 and f["train_pairs"] == 200 for f in out["folds"])
    assert out["mse_mean"] < 0.01  # one steering rule on every track: learnt from the others
    on_c = same["track_index"] == 2
    X2 = X.copy()
    X2[:, 1] = np.where(on_c, 0.6 + 0.4 * (X[:, 1] + 1) / 2, -(X[:, 1] + 1) / 2)  # c's states lie apart
    flipped = dict(same, observations=X2, actions=np.where(on_c, -0.5, 0.5) * X[:, 0])
    out = leave_one_track_out(flipped)
    by = {f["track"]: f["mse"] for f in out["folds"]}
    assert by["c"] > 0.2 and by["c"] > 5 * by["a"]  # track c steers the other way: no other track teaches it
    assert out["mse_pooled"] == pytest.approx(np.mean(list(by.values())))  # equal folds: pooled = mean
    with pytest.raises(ValueError, match="2 tracks or more"):
        leave_one_track_out(dict(same, track_index=np.zeros(300, int)))
    with pytest.raises(ValueError, match="track_index"):
        leave_one_track_out({"observations": X, "actions": X[:, 0]})


def test_a_paper_scale_folder_continues_and_gains_only_the_bc_tracks_run(tmp_path):
    from coil_lab.experiments.config import build_config
    from coil_lab.experiments.manifest import Manifest
    from coil_lab.experiments.sweep import plan

    cfg = build_config("paper")
    config = {**cfg.to_dict(), "versions": {"torch": "x"}}
    new = plan(cfg)
    old = [r for r in new if r.id != "bc-tracks"]  # the plan folders were started with
    Manifest(tmp_path, config, old)
    for done, fields in (("demos", {"pairs": 100}), ("bc", {"mse": 0.01, "pairs": 100})):  # its finished runs
        write_json(tmp_path / "runs" / done / "result.json", {"kind": done, **fields})
    m = Manifest(tmp_path, config, new)  # no "started with different settings"
    assert set(m.state) - {r.id for r in old} == {"bc-tracks"} and m.state["bc-tracks"]["state"] == "pending"
    assert m.state["demos"]["state"] == m.state["bc"]["state"] == "done"  # kept, not redone
    assert "bc-tracks" in [r.id for r in m.ready()]  # its one dependency is done: it runs on this continue
    # the committed paper-scale folder: same settings, the same runs (ids and specs) plus bc-tracks
    from pathlib import Path

    committed = Path(__file__).resolve().parents[1] / "runs" / "paper-scale" / "manifest.json"
    if committed.exists():
        blob = json.loads(committed.read_text())
        assert {k: v for k, v in blob["config"].items() if k != "versions"} == cfg.to_dict()
        specs = {r.id: r.to_dict() for r in new}
        assert {r["id"] for r in blob["runs"]} <= set(specs)  # continued: the whole plan, bc-tracks included
        assert set(specs) - {r["id"] for r in blob["runs"]} <= {"bc-tracks"}
        for r in blob["runs"]:
            assert specs[r["id"]] == r, r["id"]


@pytest.mark.slow
def test_bc_tracks_run_at_smoke_scale_rebuilds_missing_demos_to_the_same_numbers(tmp_path):
    from coil_lab.experiments.config import build_config
    from coil_lab.experiments.sweep import plan
    from coil_lab.experiments.tasks import run_task

    specs = {r.id: r.to_dict() for r in plan(build_config("smoke"))}
    assert specs["bc-tracks"]["depends"] == ["demos"]
    run_task(specs["demos"], str(tmp_path))
    with_file = run_task(specs["bc-tracks"], str(tmp_path))
    assert not with_file["demos_rebuilt"] and [f["track"] for f in with_file["folds"]] == ["lagoon", "delta"]
    assert with_file["pairs"] == json.loads((tmp_path / "runs" / "demos" / "result.json").read_text())["pairs"]
    (tmp_path / "runs" / "demos" / "demos.npz").unlink()  # a committed folder leaves the demonstrations out
    rebuilt = run_task(specs["bc-tracks"], str(tmp_path))
    assert rebuilt["demos_rebuilt"] and rebuilt["folds"] == with_file["folds"]
    from coil_lab.agents.bc import collect_demos, save_demos

    old = collect_demos(tracks="lagoon,delta", laps=1, config={"world": "paper"})
    assert len(old["actions"]) == rebuilt["pairs"]
    old.pop("track_index")  # a demonstrations file from before pairs named their track
    save_demos(tmp_path / "runs" / "demos" / "demos.npz", old)
    assert run_task(specs["bc-tracks"], str(tmp_path))["demos_rebuilt"]
    data = collect(tmp_path)
    assert data["bc_tracks"]["mse_mean"] == rebuilt["mse_mean"]
    assert "| lagoon |" in render_markdown(data)
    one = dict(specs["bc-tracks"], params=dict(specs["bc-tracks"]["params"], tracks="lagoon"))
    skipped = run_task(one, str(tmp_path / "one-track"))  # no demos run there either: rebuilt, then skipped
    assert skipped["folds"] == [] and "needs 2 training tracks or more" in skipped["skipped"]
    report = render_markdown(collect(tmp_path / "one-track"))
    assert "No track-wise split: leave-one-track-out needs 2 training tracks or more" in report


def test_claims_whose_runs_have_not_finished_say_not_run_yet(tmp_path):
    from coil_lab.experiments.verdicts import CLAIM_LAP, CLAIM_REWARD, CLAIM_TABLE1

    make_folder(tmp_path)
    for run in ("train-coil-s0", "train-coil-s1", "train-coil-s2", "eval-coil-test"):
        (tmp_path / "runs" / run / "result.json").unlink()
    claims = _claims(tmp_path)
    assert claims[CLAIM_TABLE1][0] == claims[CLAIM_REWARD][0] == claims[CLAIM_LAP][0] == "not run yet"
    assert claims[CLAIM_LAP][1] == "COIL not evaluated yet"


def test_table2_on_the_training_tracks_follows_its_numbers(tmp_path):
    make_folder(tmp_path)
    for driver, reward, laps in (("rl", 100.0, [60.0]), ("coil", 300.0, [50.0, 52.0])):
        write_json(tmp_path / "runs" / f"eval-{driver}-train" / "result.json",
                   {"kind": "eval", "driver": driver, "split": "train", "seed": 0,
                    "trials": [_trial("c", reward, laps), _trial("d", reward + 10.0, laps)]})
    report = render_markdown(collect(tmp_path))
    train = report.split("## The same on the training tracks (generalisation gap)", 1)[1].split("## Steps", 1)[0]
    assert "| RL (PPO) | 60.00 ± 0.00 | 30.00 ± 0.00 |" in train  # both clocks: simulated, then the paper's
    assert "| COIL | 51.00 ± 1.15 | 25.50 ± 0.58 | 0.100 ± 0.000 | 305.0 ± 7.1 |" in train
    assert "paper lap time" not in train  # the paper gives no training-track values


def test_figure6_verdict_is_not_testable_when_a_method_has_no_episode_in_the_window(tmp_path):
    from coil_lab.experiments.verdicts import CLAIM_CURVE

    make_folder(tmp_path)
    data = collect(tmp_path)
    for r in data["training"]["rl"]:  # RL's first iteration ends after the window: no value there
        r["curve_t"], r["curve_r"] = [2000, 3000], [1.0, 2.0]
    claims = {c: v for c, v, _, _ in verdicts(data, 1000)}
    assert claims[CLAIM_CURVE] == "not testable at this scale"


PAPER_SCALE_RUNS = Path(__file__).resolve().parent.parent / "runs" / "paper-scale"
PAPER_SCALE_REPORT = Path(__file__).resolve().parent.parent / "docs" / "results" / "paper-scale"


@pytest.mark.slow  # draws both figures
def test_the_committed_paper_scale_report_is_rebuilt_from_its_runs(tmp_path):
    """docs/results/paper-scale/ is what `python main.py report runs/paper-scale` writes from the committed runs'
    results, with the report code as it is: a change to a table, a statistic or a verdict shows here."""
    import shutil

    assert (PAPER_SCALE_REPORT / "report.md").is_file(), "the paper-scale report is committed"
    shutil.copy(PAPER_SCALE_RUNS / "manifest.json", tmp_path / "manifest.json")
    for result in (PAPER_SCALE_RUNS / "runs").glob("*/result.json"):
        dest = tmp_path / "runs" / result.parent.name
        dest.mkdir(parents=True)
        for name in ("result.json", "eval.json"):
            if (result.parent / name).is_file():
                shutil.copy(result.parent / name, dest / name)
    build_report(tmp_path)
    data = collect(tmp_path)
    assert not set(data["planned"]) - set(data["finished"]), "every run of the paper-scale sweep has its result"
    assert [len(data["training"][m]) for m in ("rl", "coil")] == [6, 6]
    assert all(r["steps"] >= 2_000_000 for runs in data["training"].values() for r in runs)
    assert (tmp_path / "report.md").read_text(encoding="utf-8") == \
        (PAPER_SCALE_REPORT / "report.md").read_text(encoding="utf-8")
    for name in ("results.json", "table1.csv", "table2_test.csv", "table2_train.csv", "curves.csv",
                 "curves-full.csv"):
        assert (tmp_path / name).read_text(encoding="utf-8") == (PAPER_SCALE_REPORT / name).read_text(
            encoding="utf-8"), f"{name} differs from the committed paper-scale report's"
