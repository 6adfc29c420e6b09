"""The listening measure (coil_lab.agents.listening): a guide-copying driver listens ~100 %, a random one does not;
corners and straights from the track's shape; the same figures from ``eval --json``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from coil_lab.agents.listening import CornerMap, EpisodeListener, ListeningMeter, merge
from coil_lab.tracks import load_track


def test_a_driver_within_the_tolerance_counts_and_one_outside_does_not():
    m = ListeningMeter(["centre"])
    assert m.add(10.0, [11.5], corner=True) == (1.5, 0)
    m.add(10.0, [13.0], corner=True)
    m.add(0.0, [0.0], corner=False)
    s = m.summary()
    assert s["steps"] == 3 and s["within"] == pytest.approx(2 / 3)
    assert s["corners"]["within"] == 0.5 and s["straights"]["within"] == 1.0
    assert s["corners"]["mean_abs_deg"] == pytest.approx(2.25)


def test_with_several_guides_it_counts_which_one_is_followed():
    m = ListeningMeter(["centre", "racing"])
    for a in (1.0, 2.0, 9.0, 10.0):
        m.add(a, [1.0, 10.0], corner=False)
    s = m.summary()
    assert s["closest"] == {"centre": 0.5, "racing": 0.5} and s["within"] == 1.0


def test_summaries_merge_exactly():
    a, b = ListeningMeter(["centre"]), ListeningMeter(["centre"])
    for v in (0.0, 5.0):
        a.add(v, [0.0], corner=True)
    b.add(0.0, [0.0], corner=False)
    both = merge([a.summary(), b.summary()])
    assert both["steps"] == 3 and both["within"] == pytest.approx(2 / 3) and both["corners"]["steps"] == 2
    assert merge([]) is None


def test_the_oval_has_its_two_turns_as_corners_and_its_straights_as_straights():
    track = load_track("oval")
    corners = CornerMap(track)
    assert 0.3 < corners.corner_share < 0.6
    # the middle of the start straight is a straight; a point on the far turn is a corner
    assert not corners.is_corner(track.start_position)
    far = track.centre_line[np.argmax(np.abs(track.centre_line[:, 0] - track.start_position[0]))]
    assert corners.is_corner(far)


def _episode(driver, track="lagoon", laps=1):
    from coil_lab.agents.rollout import Rollout
    from coil_lab.env import ConeTrackEnv

    env = ConeTrackEnv(tracks=track, laps=laps)
    listener = EpisodeListener(env.tracks[0], ["centre"], seed=0)
    run = Rollout(env, driver, on_step=listener.on_step)
    listener.start(*run.reset(seed=0, options={"track": env.tracks[0].name}))
    run.run()
    return listener.summary()


def test_a_guide_copying_driver_listens_about_100_percent_and_a_random_driver_does_not():
    from coil_lab.guides import guide_from_spec

    copy = _episode(guide_from_spec("centre"))
    assert copy["within"] > 0.99 and copy["straights"]["within"] > 0.99 and copy["corners"]["within"] > 0.99
    assert copy["straights"]["steps"] > 50 and copy["corners"]["steps"] > 50
    rnd = _episode(guide_from_spec("random:3"))
    assert rnd["steps"] > 10 and rnd["within"] < 0.3


def test_eval_json_reports_the_listening_figures(tmp_path):
    from coil_lab.cli import main

    out = tmp_path / "eval.json"
    assert main(["eval", "--policy", "guide:centre", "--tracks", "lagoon", "--trials", "1", "--laps", "1",
                 "--workers", "1", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    ls = data["overall"]["listening"]["agreement"]
    assert ls["guides"] == ["centre"] and ls["tolerance_deg"] == 2.0
    assert ls["within"] > 0.99 and ls["straights"]["within"] > 0.99 and ls["corners"]["within"] > 0.99
    assert data["records"][0]["listening"]["agreement"]["steps"] == data["records"][0]["steps"]
    assert data["per_track"]["lagoon"]["listening"]["agreement"]["steps"] == ls["steps"]
    assert data["overall"]["listening"]["influence"]["applicable"] is False


# ---------------------------------------------------------------- influence (coil_lab.agents.influence)
def _linear_coil(guide_weight: float, obs_weight: float = 0.0):
    """A real COIL-shaped PPO policy, one linear layer: action = guide_weight × guide input + obs_weight × obs[1].

    With guide_weight 1 its steering *is* its guide input (the centre guide's suggestion, in degrees); with
    0 it never looks at it.
    """
    import copy

    import torch

    from coil_lab.agents.model_driver import ModelDriver
    from coil_lab.agents.modelfile import read_metadata
    from coil_lab.agents.safe_load import build_policy

    meta = copy.deepcopy(read_metadata("models/coil.zip"))
    meta["hyperparameters"]["policy_kwargs"]["net_arch"] = {"pi": [], "vf": []}
    policy = build_policy(meta, "linear")
    with torch.no_grad():
        w = torch.zeros_like(policy.action_net.weight)
        w[0, 20] = guide_weight
        w[0, 1] = obs_weight
        policy.action_net.weight.copy_(w)
        policy.action_net.bias.zero_()
    return ModelDriver(policy, meta, "linear.zip")


@pytest.mark.slow
def test_influence_is_one_degree_per_degree_for_a_driver_whose_action_is_its_guide_input_and_0_if_ignored():
    from coil_lab.agents.influence import InfluenceProbe

    x = np.zeros(21, dtype=np.float32)
    x[1], x[20] = 0.3, 0.2  # the guide suggests 16°
    a, sens, neutral = InfluenceProbe(_linear_coil(1.0)).measure(x)
    assert a == pytest.approx(16.0, abs=1e-4) and sens[0] == pytest.approx(1.0, abs=1e-3)
    assert neutral[0] == pytest.approx(16.0, abs=1e-4)  # the suggestion replaced by 0: straight ahead
    a, sens, neutral = InfluenceProbe(_linear_coil(0.0, obs_weight=0.5)).measure(x)
    assert a == pytest.approx(12.0, abs=1e-4) and sens[0] == 0.0 and neutral[0] == 0.0
    # half the weight, half the influence; the action saturated at the limit moves with nothing
    assert InfluenceProbe(_linear_coil(0.5)).measure(x)[1][0] == pytest.approx(0.5, abs=1e-3)
    x[1] = 1.0
    assert InfluenceProbe(_linear_coil(1.0, obs_weight=1.0)).measure(x)[1][0] == 0.0


def _drive_listening(driver, track="lagoon", steps=400):
    """Up to ``steps`` control steps of one episode, measured (agreement and influence)."""
    from coil_lab.agents.listening import EpisodeListener
    from coil_lab.agents.rollout import Rollout
    from coil_lab.env import ConeTrackEnv

    env = ConeTrackEnv(tracks=track, laps=1)
    listener = EpisodeListener(env.tracks[0], ["centre"], seed=0, driver=driver)
    run = Rollout(env, driver, on_step=listener.on_step)
    listener.start(*run.reset(seed=0, options={"track": env.tracks[0].name}))
    for _ in range(steps):
        if run.done:
            break
        run.step()
    return listener.report()


@pytest.mark.slow
def test_influence_over_a_real_drive_copying_ignoring_and_no_guide_input():
    from coil_lab.guides import guide_from_spec

    copy = _drive_listening(_linear_coil(1.0))
    inf = copy["influence"]["per_guide"]["centre"]
    assert copy["influence"]["applicable"] and copy["influence"]["steps"] == 400  # it drives like its guide
    assert inf["mean_abs_deg_per_deg"] > 0.95 and inf["uses"] > 0.95
    assert copy["agreement"]["within"] > 0.99  # it copies, so it agrees too
    ignore = _drive_listening(_linear_coil(0.0, obs_weight=0.2))
    assert ignore["influence"]["steps"] > 10
    assert ignore["influence"]["per_guide"]["centre"]["mean_abs_deg_per_deg"] == 0.0
    assert ignore["influence"]["per_guide"]["centre"]["neutral_mean_abs_deg"] == 0.0
    none = _drive_listening(guide_from_spec("centre"), steps=20)
    assert none["influence"]["applicable"] is False and "not applicable" in none["influence"]["reason"]


def test_influence_summaries_merge_exactly():
    from coil_lab.agents.influence import InfluenceMeter, merge

    a, b = InfluenceMeter(["centre"]), InfluenceMeter(["centre"])
    a.add([1.0], [4.0], corner=True)
    a.add([0.0], [0.0], corner=False)
    b.add([-0.5], [1.0], corner=True)
    m = merge([a.summary(), b.summary()])
    g = m["per_guide"]["centre"]
    assert m["steps"] == 3 and g["mean_abs_deg_per_deg"] == pytest.approx(0.5)
    assert g["mean_deg_per_deg"] == pytest.approx(0.5 / 3) and g["uses"] == pytest.approx(2 / 3)
    assert g["neutral_moves"] == pytest.approx(1 / 3) and m["corners"]["centre"]["steps"] == 2
    assert merge([]) is None


# ---------------------------------------------------------------- guide ablation (coil_lab.agents.guide_input)
def test_guide_inputs_replace_the_suggestion_and_nothing_else():
    from coil_lab.agents.guide_input import parse_guide_input, parse_guide_inputs

    g = np.array([0.25, -0.9], dtype=np.float32)
    assert parse_guide_input("real")(g, 80.0).tolist() == pytest.approx([0.25, -0.9])
    assert parse_guide_input("zero")(g, 80.0).tolist() == [0.0, 0.0]
    assert parse_guide_input("flip")(g, 80.0).tolist() == pytest.approx([-0.25, 0.9])
    assert parse_guide_input("offset:-20")(g, 80.0).tolist() == pytest.approx([0.0, -1.0])  # clipped
    noisy = parse_guide_input("noise:8")
    noisy.seed(3)
    first = noisy(g, 80.0)
    noisy.seed(3)
    assert np.array_equal(first, noisy(g, 80.0)) and not np.allclose(first, g)
    rnd = parse_guide_input("random")
    rnd.seed(1)
    draws = np.concatenate([rnd(g, 80.0) for _ in range(200)])
    assert draws.min() < -0.8 and draws.max() > 0.8 and np.abs(draws).max() <= 1.0
    assert [x.spec for x in parse_guide_inputs("real, zero,noise:5,offset:+20")] == \
        ["real", "zero", "noise:5", "offset:20"]
    for bad, word in [("bogus", "unknown"), ("noise", "needs a number"), ("noise:0", "> 0"), ("zero:1", "no value"),
                      ("offset:nan", "finite"), ("flip,flip", "twice"), (",", "empty")]:
        with pytest.raises(ValueError, match=word):
            parse_guide_inputs(bad)


@pytest.mark.slow
def test_a_driver_with_its_guide_input_flipped_steers_the_other_way():
    driver = _linear_coil(1.0)
    from coil_lab.agents.guide_input import parse_guide_input
    from coil_lab.env import ConeTrackEnv

    env = ConeTrackEnv(tracks="lagoon")
    obs, info = env.reset(seed=0)
    for _ in range(30):
        obs, *_, info = env.step([0.0])
    real = driver.act(obs, info)
    driver.guide_input = parse_guide_input("flip")
    assert driver.act(obs, info) == pytest.approx(-real) and abs(real) > 0.1
    assert driver.last_suggestions_deg[0] == pytest.approx(real, abs=1e-4)  # what the guide said stays the real one
    assert driver.last_input[:20].tolist() == pytest.approx(np.asarray(obs).tolist())  # the rest is untouched


@pytest.mark.slow
def test_guide_input_is_refused_for_a_driver_without_one():
    from coil_lab.agents.evaluate import evaluate

    with pytest.raises(ValueError, match="no guide input"):
        evaluate("models/ppo.zip", "oval", trials=1, laps=1, guide_input="flip")


@pytest.mark.slow
def test_eval_guide_input_table_and_json_on_the_shipped_coil(tmp_path, capsys):
    from coil_lab.cli import main

    out = tmp_path / "abl.json"
    assert main(["eval", "--policy", "models/coil.zip", "--tracks", "lagoon", "--trials", "1", "--laps", "1",
                 "--workers", "1", "--guide-input", "zero,flip", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "the real suggestion" in text and "sign flipped" in text and "zero (straight ahead)" in text
    data = json.loads(out.read_text())
    assert data["guide_inputs"] == ["real", "zero", "flip"]
    real, flip = data["results"]["real"], data["results"]["flip"]
    assert real["guide_input"] == "real" and flip["guide_input"] == "flip"
    assert real["records"][0]["guide_input"] == "real"
    assert real["overall"]["reward"]["mean"] != flip["overall"]["reward"]["mean"]
    inf = real["overall"]["listening"]["influence"]
    assert inf["applicable"] and inf["per_guide"]["centre"]["mean_abs_deg_per_deg"] > 0.05
    assert real["per_track"]["lagoon"]["listening"]["agreement"]["steps"] == real["records"][0]["steps"]


@pytest.mark.slow
def test_influence_on_the_first_trials_only_leaves_every_other_figure_as_it_was():
    from coil_lab.agents.evaluate import evaluate

    args = dict(tracks="oval", trials=2, laps=1, seed=3, config={"time_limit_factor": 0.15})  # part of a lap
    every = evaluate("models/coil.zip", **args)
    first = evaluate("models/coil.zip", influence_trials=1, **args)
    assert every["influence_trials"] == 2 and first["influence_trials"] == 1
    a, b = first["records"]
    assert a["listening"]["influence"]["applicable"] and a["listening"]["influence"]["steps"] == a["steps"]
    assert b["listening"]["influence"] is None and b["listening"]["agreement"]["steps"] == b["steps"]
    assert first["overall"]["listening"]["influence"] == a["listening"]["influence"]  # only what was measured
    for x, y in zip(every["records"], first["records"], strict=True):  # measuring does not change the drive
        assert (x["reward"], x["lap_times"], x["listening"]["agreement"]) == (
            y["reward"], y["lap_times"], y["listening"]["agreement"])
    with pytest.raises(ValueError, match="influence_trials"):
        evaluate("models/coil.zip", influence_trials=-1, **args)


# ---------------------------------------------------------------- the app's listening map, both colourings
def _count_any(app, colours) -> int:
    import pygame

    px = pygame.surfarray.array3d(app.screen.subsurface(app.view_rect)).reshape(-1, 3)
    return int(sum(np.all(px == np.array(c), axis=1).sum() for c in set(colours)))


@pytest.mark.slow
def test_the_app_colours_a_coil_path_by_influence_and_shift_l_switches_to_agreement():
    import pygame

    from coil_lab.app.listening_map import _BIN_COLOURS, _INFLUENCE_COLOURS
    from tests.helpers.app_window import frames, make, tap, until

    app = make(mode="watch", drivers=["coil"], track="lagoon")
    until(app, lambda: len(app.run.path) > 300, 200, steps_per_frame=30)
    frames(app, 2)
    shown = app.painter.listening.shown
    assert shown["mode"] == "influence" and shown["points"] > 300
    lines = shown["lines"]
    assert lines[0].startswith("so far: straights ") and lines[1] == "(° the steering moves per ° of advice)"
    straights = float(lines[0].split("straights ")[1].split(" ")[0])
    assert 0.1 < straights < 1.0  # the shipped COIL's steering moves with its guide's advice
    on_influence = _count_any(app, _INFLUENCE_COLOURS)
    assert on_influence > 100
    tap(app, pygame.K_l, unicode="L", mod=pygame.KMOD_SHIFT, n=2)  # the real key press
    assert app.painter.listening.shown["mode"] == "agreement" and app.painter.listening.colouring == "agreement"
    assert app.painter.listening.shown["lines"][0].startswith("this lap within 2°: straights ")
    assert _count_any(app, _BIN_COLOURS) > 100 and _count_any(app, _INFLUENCE_COLOURS) < on_influence // 4
    assert app.overlays.on("listening")  # Shift+L switches the colouring; it does not hide the map (L does)
    tap(app, pygame.K_l, unicode="L", mod=pygame.KMOD_SHIFT, n=2)
    assert app.painter.listening.shown["mode"] == "influence"


@pytest.mark.slow
def test_a_driver_without_guide_input_is_coloured_by_agreement_and_says_influence_does_not_apply():
    import pygame

    from tests.helpers.app_window import frames, make, tap

    app = make(mode="watch", drivers=["guide:centre"], track="lagoon")
    frames(app, 30)
    assert app.painter.listening.shown["mode"] == "agreement"
    tap(app, pygame.K_l, unicode="L", mod=pygame.KMOD_SHIFT, n=2)
    assert app.painter.listening.shown["mode"] == "agreement"
    assert "influence does not apply" in app.painter.listening.shown["lines"][0]


# ---------------------------------------------------------------- the studies `ablation` and `listening` (smoke)
@pytest.mark.slow
@pytest.mark.parametrize("name", ["ablation", "listening"])
def test_the_study_runs_at_smoke_scale_writes_its_report_and_resumes(name, tmp_path):
    from coil_lab.experiments.studies import load_study

    study = load_study(name)
    assert set(study.SCALES) == {"smoke", "quick", "full"} and study.DESCRIPTION
    report = study.run("smoke", tmp_path, 1)
    text = report.read_text()
    data = json.loads((tmp_path / "results.json").read_text())
    assert "## Verdict" in text and data["study"] == name and not data["failed"]
    assert list(tmp_path.glob("*.png")), "no figure"
    if name == "ablation":
        rows = data["ablation"]["shipped"]
        assert set(rows) == {"real", "flip"} and rows["real"]["influence_deg_per_deg"] > 0.05
        assert rows["flip"]["reward"][0] < rows["real"]["reward"][0]
    else:
        assert set(data["series"]) == {"128", "256"} and len(data["flip_at_end"]) == 1
    done = {str(p): p.stat().st_mtime_ns for p in (tmp_path / "runs").glob("*/result.json")}
    study.run("smoke", tmp_path, 1)  # resumes: nothing is run again
    assert {str(p): p.stat().st_mtime_ns for p in (tmp_path / "runs").glob("*/result.json")} == done and done
