"""Lesson 1 exercise, REFERENCE SOLUTION (for the teacher): the reward's first two objectives, written by you.

The paper's reward (equation 1) has three parts. Fill in the first two:

* survival, r_Ω1 = 70 if the episode is finished, −100 if the car crashed,
  plus 2.5 for every cone seen for the first time this lap;
* speed, r_Ω2 = −0.8 × T if the episode is finished (T: the time the laps
  took, in seconds), else 0.

(The third, smoothness, is lesson 5's exercise.)

Edit only between the EXERCISE markers, then run:

    python main.py lesson check 1
"""

FINISH_BONUS = 70.0
CRASH_PENALTY = 100.0
NEW_CONE_BONUS = 2.5
TIME_COST = 0.8


def survival(finished: bool, crashed: bool, new_cones: int) -> float:
    """r_Ω1 of an episode: the finish bonus, the crash penalty and the new-cone bonus added up."""
    # ===== EXERCISE: write your code below this line =====
    bonus = FINISH_BONUS if finished else 0.0
    penalty = -CRASH_PENALTY if crashed else 0.0
    return bonus + penalty + NEW_CONE_BONUS * new_cones
    # ===== end of the exercise =====


def speed(finished: bool, T: float) -> float:
    """r_Ω2 of an episode: minus the time cost per second of the laps, paid only when the episode is finished."""
    # ===== EXERCISE: write your code below this line =====
    return -TIME_COST * T if finished else 0.0
    # ===== end of the exercise =====
