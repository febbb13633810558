"""Exercise 4 — solution."""

import math


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def learn(mm, x, c, y, delta_reward):
    accepted = delta_reward > mm.reward_averages[c]
    if accepted:
        eta = mm.learning_rate
        mm.input_weights[c] += eta * (x - mm.input_weights[c])
        mm.output_weights[c] = wrap(mm.output_weights[c] + eta * wrap(y - mm.output_weights[c]))
        mm.amplitudes[c] += mm.amplitude_decay * (mm.learning_threshold - mm.amplitudes[c])
    mm.reward_averages[c] += mm.reward_average_rate * (delta_reward - mm.reward_averages[c])
    return bool(accepted)
