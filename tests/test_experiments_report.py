import json

from coil_lab.experiments.manifest import write_json
from coil_lab.experiments.report import build_report, collect, table1, verdicts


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


def test_report_for_a_hand_made_folder(tmp_path):
    make_folder(tmp_path)
    report = build_report(tmp_path).read_text()
    assert "| COIL | 478.3 ± 7.6 | 3 | 477.6 |" in report
    assert "| RL (PPO) | 410.0 ± 10.0 | 3 | 414.2 |" in report
    # lap times in simulated seconds, then on the paper's clock (half, in the paper world)
    assert "| OIL (BC) | 48.80 ± 0.00 | 24.40 ± 0.00 | 0.100 ± 0.000 | 257.5 ± 505.6 | 0.50 ± 0.71 | 0.50 ± 0.71 |" in report
    assert "| COIL | 48.35 ± 0.07 | 24.17 ± 0.04 | 0.100 ± 0.000 | 641.0 ± 1.4 | 0.00 ± 0.00 | 1.00 ± 0.00 |" in report
    assert "## Steps to the first 3-lap episode" in report
    assert "0.01230 (paper: 0.01489), from 5,000 demonstration pairs" in report
    assert "![Figure 6](figure6.png)" in report
    assert (tmp_path / "figure6.png").stat().st_size > 1000
    assert "| COIL reaches a higher max average episode reward than RL in training (Table 1) | **holds** |" in report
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
    claims = {c: v for c, v, _ in verdicts(data, 1000)}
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
