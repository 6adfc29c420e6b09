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
    ls = data["overall"]["listening"]
    assert ls["guides"] == ["centre"] and ls["tolerance_deg"] == 2.0
    assert ls["within"] > 0.99 and ls["straights"]["within"] > 0.99 and ls["corners"]["within"] > 0.99
    assert data["records"][0]["listening"]["steps"] == data["records"][0]["steps"]
    assert data["per_track"]["lagoon"]["listening"]["steps"] == ls["steps"]
