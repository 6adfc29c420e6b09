"""Lesson 4 exercise: choose what the Random Forest gets to see (a BC feature).

Behavioral Cloning fits a Random Forest that maps what the car sees to what
the guide did. `features` turns one observation (20 numbers: [r1, θ1, ...,
r5, θ5] of the left boundary samples, then the right's, normalised to
[-1, 1]) into the numbers the forest learns from. The check collects the
centre guide's demonstrations on two training tracks, fits a forest on your
features, and lets it drive one lap of each of the 3 unseen test tracks and
of the 2 tracks it was shown.

Right now the forest sees a single number: the distance to the first left
sample. Can it drive with that? Which numbers does it need? Try the 10
angles, the 10 distances, all 20, or a feature you compute yourself (e.g.
the angle of the middle of the track ahead).

Edit only between the EXERCISE markers, then run:

    python main.py lesson check 4
"""

import numpy as np


def features(observation) -> np.ndarray:
    """The numbers the forest learns from, for one observation (a 1-D array, the same length every time)."""
    obs = np.asarray(observation, dtype=float)
    # ===== EXERCISE: write your code below this line =====
    return np.array([obs[0]])
    # ===== end of the exercise =====
