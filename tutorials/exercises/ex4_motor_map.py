"""Exercise 4 — the Motor Map's learning rule.

``learn(mm, x, c, y, delta_reward)`` is called after winner ``c`` acted with heading ``y``
(rad) on input ``x`` and the reward increased by ``delta_reward``. Update the map's arrays
(``mm.input_weights`` (N, d), ``mm.output_weights`` (N,), ``mm.amplitudes`` (N,),
``mm.reward_averages`` (N,)) in place, winner-take-all:

    if delta_reward > b_c:
        w_c     <- w_c + eta (x - w_c)
        v_c     <- v_c + eta wrap(y - v_c)          wrap to [-pi, pi)
        sigma_c <- sigma_c + lambda (a - sigma_c)
    b_c <- b_c + rho (delta_reward - b_c)

with eta = mm.learning_rate, lambda = mm.amplitude_decay, a = mm.learning_threshold,
rho = mm.reward_average_rate. Return True if the move was accepted.

The grader checks each part of the rule on random maps and moves (input weight, output
weight with the wrap, amplitude, running average, acceptance), then trains a Motor Map
that uses your rule on the kinematic pursuit task and checks that the robot reaches the
target from several bearings. ``mm`` may be a bare object holding only the arrays and
parameters above: use nothing else of it.
Check your work: python tutorials/exercises/check.py ex4 tutorials/exercises/ex4_motor_map.py
(public test vectors and property checks; the teacher's grader adds hidden random cases).
"""

import math

from _gap import gap


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def learn(mm, x, c, y, delta_reward):
    accepted = delta_reward > mm.reward_averages[c]
    # >>> EXERCISE: update the winner's weights when accepted, then the reward average
    return gap("learn(mm, x, c, y, delta_reward)")
