"""Lesson 3 exercise, REFERENCE SOLUTION (for the teacher): your own steering rule, from the 20 numbers alone.

The centre guide (the paper's "safety policy") works on the spline boundaries
and steers, by pure pursuit, towards a point of the estimated centre path.
Write a rule of your own that drives using ONLY the observation: 20 numbers,
[r1, θ1, ..., r5, θ5] of the left boundary's samples, then the right's, each
normalised (r_n = 2r/7.03 − 1, θ_n = θ/90°; θ > 0 means to the left).

Return a steering angle in degrees, between -80 and 80 (positive = left).
Your rule passes when it drives one lap of the test track lagoon and of each
of the 7 training tracks without touching a cone.

Ideas: the middle of the track ahead is between a left sample and the right
sample with the same number; its angle tells you where to steer. Try a
proportional rule, steer = gain × angle. What happens with a small gain? A big one?

Edit only between the EXERCISE markers, then run:

    python main.py lesson check 3
"""

import math

import numpy as np

VIEW_RANGE = 7.03125


def decode(observation):
    """The 10 sample points, (x forward, y left) in metres, left side's 5 first (a helper you may use)."""
    obs = np.asarray(observation, dtype=float)[:20].reshape(10, 2)
    r = (obs[:, 0] + 1.0) * VIEW_RANGE / 2.0
    theta = np.radians(obs[:, 1] * 90.0)
    return np.column_stack([r * np.cos(theta), r * np.sin(theta)])


def steer(observation) -> float:
    """Steering angle in degrees (positive = left) for this observation."""
    points = decode(observation)
    left, right = points[:5], points[5:]
    # ===== EXERCISE: write your code below this line =====
    middle = (left[1] + right[1]) / 2.0          # the centre of the track about 1.5 m ahead
    angle = math.degrees(math.atan2(middle[1], middle[0]))
    return float(np.clip(2.5 * angle, -80.0, 80.0))
    # ===== end of the exercise =====
