"""Lesson 5 exercise: the reward's smoothness term, r_Ω3.

Each step the car's heading θ (radians) is compared with θ̄, an exponentially
weighted moving average of its earlier headings:

    r_Ω3 = −|θ − θ̄|                     (a penalty: never positive)
    then θ̄ ← α·θ + (1 − α)·θ̄             (α = 0.2: the newest heading counts 20 %)

A car that weaves pays at every step; a car that turns steadily pays a little;
a car driving straight pays nothing. Return both the penalty and the updated
average: the environment calls this once per step, in order.

Edit only between the EXERCISE markers, then run:

    python main.py lesson check 5
"""

ALPHA = 0.2


def smoothness(theta: float, theta_bar: float, alpha: float = ALPHA) -> tuple[float, float]:
    """(r_Ω3 of this step, the new θ̄) for heading ``theta`` and the average ``theta_bar`` before this step."""
    # ===== EXERCISE: write your code below this line =====
    return 0.0, theta_bar
    # ===== end of the exercise =====
