"""Digests of the observation at every step of a centre-guide lap, per track: the shipped tracks (each in its own
world) and the imported files of
``tests/data/tracks`` (the paper's own format, ``orig-*``, and the Formula Student files). ``tests/test_robot_failsafe.py`` checks that they do not change
(perception must keep every shipped model and committed figure valid); ``python tests/observation_digests.py``
rewrites ``tests/data/observation_digests.json`` (only ever from a checkout whose perception is known good), and
``--add`` adds the digests of track files that have none yet, leaving the others untouched.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DIGESTS = ROOT / "tests" / "data" / "observation_digests.json"
DATA = ROOT / "tests" / "data" / "tracks"
IMPORTED = sorted(p.name for p in DATA.glob("*.csv"))  # the paper-format (orig-*) and Formula Student files


def cases() -> list[tuple[str, str]]:
    """(label, world) for every shipped track and every file in ``tests/data/tracks``."""
    from coil_lab.tracks.library import track_sets

    sets = track_sets()
    out = [(name, "paper") for name in sets["train"] + sets["test"]]
    out += [(name, "classic") for name in sets["classic-train"] + sets["classic-test"]]
    out += [(f"data/{name}", "paper") for name in IMPORTED]
    return out


def digest(label: str, world: str) -> dict:
    """sha256 over the float32 observation of the reset and of every step of one centre-guide lap."""
    from coil_lab.agents.rollout import rollout
    from coil_lab.env import ConeTrackEnv
    from coil_lab.guides import make_guide
    from coil_lab.tracks import load_track, read_track_file

    track = read_track_file(DATA / label[5:]) if label.startswith("data/") else load_track(label)
    env = ConeTrackEnv(tracks=[track], laps=1, world=world)
    h = hashlib.sha256()
    steps = [0]

    def on_step(obs, action, reward, info):  # obs: the one the action was chosen on (the reset's first)
        h.update(obs.tobytes())
        steps[0] += 1

    ep = rollout(env, make_guide("centre"), seed=0, on_step=on_step)
    h.update(ep.observation.tobytes())  # and the last
    return {"steps": steps[0], "laps": int(ep.info["laps"]), "crash": ep.info["crash"], "sha256": h.hexdigest()}


def main(argv: list[str]) -> None:
    """No arguments: rewrite every digest. ``--add``: compute only the tracks the file lacks (a new track file),
    leaving every digest already there as it is (a changed one is a change of behaviour, never re-blessed)."""
    if argv not in ([], ["--add"]):
        raise SystemExit("usage: python tests/observation_digests.py [--add]")
    out = json.loads(DIGESTS.read_text()) if argv else {}
    added = {label: digest(label, world) for label, world in cases() if label not in out}
    out.update(added)
    DIGESTS.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"{len(added)} tracks added, {len(out)} in all -> {DIGESTS}", file=sys.stderr)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    main(sys.argv[1:])
