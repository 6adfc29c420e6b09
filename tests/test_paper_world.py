"""The paper world's promises: the centre guide (and BC trained on it) laps every shipped and generated track."""

import pytest

from coil_lab.guides import make_guide
from coil_lab.tracks import generate_track, resolve_tracks, track_sets
from tests.helpers import make_env, run_episode

PAPER_TRACKS = track_sets()["train"] + track_sets()["test"]


def _laps(track, driver, laps=3):
    env = make_env(tracks=[track] if not isinstance(track, str) else track, laps=laps)
    _, _, info, _ = run_episode(env, driver)
    return info


@pytest.mark.parametrize("name", PAPER_TRACKS)
@pytest.mark.slow
def test_centre_guide_laps_every_shipped_paper_track_three_times(name):
    info = _laps(name, make_guide("centre"))
    assert info["is_success"] and info["laps"] == 3 and info["crash"] is None, (name, info["crash"])


@pytest.mark.slow
def test_centre_guide_laps_at_least_95_percent_of_twenty_generated_tracks():
    guide = make_guide("centre")
    done = [_laps(generate_track(seed), guide)["is_success"] for seed in range(1000, 1020)]
    assert sum(done) >= 19, done


@pytest.mark.slow
def test_shipped_bc_model_laps_every_shipped_paper_track():
    from coil_lab.agents import load_policy

    bc = load_policy("models/bc.skops")
    assert bc.meta["env"]["config"]["world"] == "paper"
    for track in resolve_tracks("all"):
        info = _laps(track, bc, laps=1)
        assert info["is_success"], (track.name, info["crash"])
