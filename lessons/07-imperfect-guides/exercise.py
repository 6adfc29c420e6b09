"""Lesson 7 exercise: which guide is the agent listening to?

With two guides (say centre and racing) the agent sees two suggestions every
step. To find out whom it follows, compare its steering with each suggestion:
at each step, the guide whose suggestion is CLOSEST to the agent's steering
is the one it "listened to" — if that closest suggestion is within
``tolerance`` degrees. (If it is farther than that, the agent listened to
nobody that step.)

Return, for each guide, the share of the steps (0 to 1) in which it was the
one listened to. The shares add up to at most 1. If two guides are equally
close, count the one that comes first in ``suggestions``.

Example: agent [0, 10, 30], centre [1, 0, 0], racing [5, 9, 0], tolerance 2
  step 1: centre is 1° away (racing 5°)  -> centre
  step 2: racing is 1° away (centre 10°) -> racing
  step 3: both are 30° away              -> nobody
  -> {"centre": 1/3, "racing": 1/3}

Edit only between the EXERCISE markers, then run:

    python main.py lesson check 7
"""

import numpy as np


def listening_share(agent_deg, suggestions: dict, tolerance: float = 2.0) -> dict:
    """agent_deg: N steering angles; suggestions: {guide name: N suggested angles}. Returns {guide name: share}."""
    agent = np.asarray(agent_deg, dtype=float)  # noqa: F841 - yours to use
    names = list(suggestions)
    table = np.array([np.asarray(suggestions[name], dtype=float) for name in names])  # noqa: F841 (guides, N)
    # ===== EXERCISE: write your code below this line =====
    return {name: 0.0 for name in names}
    # ===== end of the exercise =====
