"""Lesson 8 exercise, REFERENCE SOLUTION (for the teacher): from a lidar scan to cones.

A real car has no list of cones: it has a spinning lidar that returns one
distance per angle. Most rays hit nothing; the rays that hit a cone come in
small runs of neighbouring points. You get the points of one scan in the
car's frame (x metres forward, y metres to the left), in the order the lidar
swept them (the scan starts straight behind the car). Rays that hit nothing
are left out.

Find the cones: split the points into clusters wherever two neighbouring
points are more than ``gap`` metres apart, and return one centre per
cluster. The mean of a cluster's points is a good start, but the lidar sees
only the cone's near side, so the mean is too close to the car. The point of
a cone nearest the lidar is exactly one radius in front of its centre: keep
the mean's direction and put the centre at (nearest point's distance +
``cone_radius``).

Edit only between the EXERCISE markers, then run:

    python main.py lesson check 8
"""

import numpy as np


def find_cones(points, gap: float, cone_radius: float) -> np.ndarray:
    """points: (N, 2) car-frame metres, in sweep order. Returns (number of cones, 2) centres."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    # ===== EXERCISE: write your code below this line =====
    if not len(points):
        return np.empty((0, 2))
    jumps = np.hypot(*np.diff(points, axis=0).T) > gap     # where one cluster ends and the next begins
    clusters = np.split(points, np.nonzero(jumps)[0] + 1)
    centres = []
    for cluster in clusters:
        mean = cluster.mean(axis=0)
        direction = mean / max(np.hypot(*mean), 1e-9)            # where the cone is, seen from the lidar
        nearest = np.hypot(cluster[:, 0], cluster[:, 1]).min()    # its near side, one radius before its centre
        centres.append(direction * (nearest + cone_radius))
    return np.array(centres)
    # ===== end of the exercise =====
