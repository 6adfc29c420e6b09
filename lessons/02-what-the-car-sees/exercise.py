"""Lesson 2 exercise: turn the 10 boundary samples into the car's 20 numbers.

The car's perception fits a spline through the cones it sees on each side and
takes 5 equally spaced samples along each spline. You get those 10 sample
points in the CAR'S FRAME (x metres forward, y metres to the left), left side
first. Return the observation the agent is given:

    [r1, θ1, r2, θ2, ..., r5, θ5]  for the left side, then the same for the right

where for each point r is its distance from the car and θ its angle from the
car's heading (positive = to the left), normalised as

    r_n = 2·r / VIEW_RANGE − 1        θ_n = θ / 90°

and each number clipped to [-1, 1]. (Hint: numpy's hypot, arctan2, degrees, clip.)

Edit only between the EXERCISE markers, then run:

    python main.py lesson check 2
"""

import numpy as np

VIEW_RANGE = 7.03125  # metres: how far the car sees (225 px / 32 px per unit in the paper's simulator)
THETA_SCALE_DEG = 90.0


def encode(points) -> np.ndarray:
    """points: (10, 2) array of (x forward, y left) in metres, left side's 5 first. Returns 20 numbers."""
    points = np.asarray(points, dtype=float)
    # ===== EXERCISE: write your code below this line =====
    return np.zeros(20)
    # ===== end of the exercise =====
