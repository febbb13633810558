"""Exercise 5 — design a reward-unit set for a new sensor.

The robot now also carries a *light* sensor. The target sits in the shade of a rock:
the light intensity L is *lowest* at the target (L = 1 - 0.8 exp(-d^2 / (2 * 1.5^2)),
d the distance to the target). There is no useful chemical.

1. ``UNITS``: the basic reward units you give the behaviour (strings like "L" or "1/L").
2. ``CHOICE``: the instantiation (0/1 per unit) you expect the automaton to find, i.e.
   the reward R = sum_j -alpha_j r_j^2 whose maximisation leads the robot to the target.

The grader checks the set is valid (exclusivity rule, no all-zero vector), that CHOICE is
one of its instantiations, and trains a Motor Map with your reward: the robot must then
reach the target from several bearings.
Check your work: python tutorials/exercises/check.py ex5 tutorials/exercises/ex5_reward_design.py
(property checks; the teacher's grader runs the same).
"""

from _gap import gap

# >>> EXERCISE: replace both definitions
UNITS = gap("UNITS")
CHOICE = gap("CHOICE")
