"""The Motor Map on its own (no physics): it learns the right action for the inputs
it visits, only the winner learns under winner-take-all, exploration decays to the floor."""

import math

import numpy as np
import pytest

from mmb_lite.control.motor_map import MotorMap
from mmb_lite.training import evaluate, train
from mmb_lite.world.kinematic import KinematicPursuit, inverse_intensity_reward


def _angle_error(a, b):
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def test_learns_the_rewarded_action_for_each_visited_input():
    """Synthetic task: two inputs, each with its own rewarded heading (dR = cos of the error).

    All input weights start at the first input, so neurons tie there; with the
    ``most_trained`` tie-break one neuron keeps serving each input and converges."""
    goals = {0: math.radians(100.0), 1: math.radians(-40.0)}
    inputs = {0: np.array([0.2, 1.0]), 1: np.array([0.7, 1.0])}
    for seed in range(5):
        rng = np.random.default_rng(seed)
        mm = MotorMap(n_inputs=2, rng=np.random.default_rng(100 + seed), amplitude_decay=0.05,
                      tie_break="most_trained")
        mm.reset(first_input=inputs[0])
        for t in range(400):                       # 100 epochs x 4 decisions
            which = int(rng.integers(2))
            x = inputs[which]
            y, c = mm.act(x)
            delta_r = math.cos(y - goals[which]) + 0.05 * rng.standard_normal()
            mm.learn(x, c, y, delta_r)
        for which in (0, 1):
            y, _ = mm.act(inputs[which], explore=False)
            assert _angle_error(y, goals[which]) < math.radians(25), (seed, which, math.degrees(y))


@pytest.mark.parametrize("bearing_deg", [90, 180, *(pytest.param(b, marks=pytest.mark.slow) for b in (0, 270))])
def test_kinematic_pursuit_reaches_the_target_from_every_bearing(bearing_deg):
    """By default a turn to the left and the target behind the start (the heading wraps at
    +-180 deg); straight ahead and to the right under -m slow (the same code, 12 seeds each)."""
    b = math.radians(bearing_deg)
    target = (2.5 * math.cos(b), 2.5 * math.sin(b))
    reached, errors = 0, []
    seeds = range(12)
    for seed in seeds:
        task = KinematicPursuit(target=target, rng=np.random.default_rng(1000 + seed))
        mm = MotorMap(n_inputs=1, rng=np.random.default_rng(seed))
        train(mm, task, (0.0, 0.0), inverse_intensity_reward)      # 100 epochs x 4 decisions
        assert evaluate(mm, task, (0.0, 0.0), max_decisions=12) == 12
        reached += task.distances().min() <= 1.0
        y, _ = mm.act(np.array([math.exp(-2.5 ** 2 / 4.5)]), explore=False)
        errors.append(_angle_error(y, b))
    assert reached >= 7                           # of 12 seeds
    assert np.median(errors) < math.radians(40)   # the first heading points at the target


def test_an_untrained_map_does_not_reach_the_target():
    reached = 0
    for seed in range(20):
        task = KinematicPursuit(target=(2.5, 0.0), rng=np.random.default_rng(seed))
        mm = MotorMap(n_inputs=1, rng=np.random.default_rng(seed), learning_rate=0.0)
        train(mm, task, (0.0, 0.0), inverse_intensity_reward)
        evaluate(mm, task, (0.0, 0.0), max_decisions=12)
        reached += task.distances().min() <= 1.0
    assert reached <= 5


def test_winner_take_all_changes_only_the_winner():
    mm = MotorMap(n_inputs=2, rng=np.random.default_rng(0), input_init="random")
    before = (mm.input_weights.copy(), mm.output_weights.copy(), mm.amplitudes.copy(), mm.reward_averages.copy())
    x = np.array([0.3, 0.6])
    y, c = mm.act(x)
    assert mm.learn(x, c, y, delta_reward=1.0)
    others = np.arange(mm.neurons) != c
    for old, new in zip(before, (mm.input_weights, mm.output_weights, mm.amplitudes, mm.reward_averages)):
        assert np.array_equal(old[others], new[others])
        assert not np.array_equal(old[c], new[c])
    # eta = 0.5: the winner moved half way toward the input and the action
    assert np.allclose(mm.input_weights[c], before[0][c] + 0.5 * (x - before[0][c]))


def test_a_lattice_neighbourhood_moves_neighbours_less():
    mm = MotorMap(n_inputs=1, rng=np.random.default_rng(0), neighbourhood="lattice", neighbourhood_width=1.0,
                  input_init="random")
    w0 = mm.input_weights.copy()
    mm.learn(np.array([2.0]), 5, 0.0, 1.0)
    moved = np.abs(mm.input_weights - w0)[:, 0] / np.abs(2.0 - w0[:, 0])
    assert moved[5] == pytest.approx(0.5)
    assert moved[4] == pytest.approx(0.5 * math.exp(-0.5)) and moved[6] == pytest.approx(0.5 * math.exp(-0.5))
    assert moved[0] < 0.01


def test_rejected_moves_do_not_change_weights_and_the_average_tracks_the_increase():
    mm = MotorMap(n_inputs=1, rng=np.random.default_rng(0), reward_average_rate=0.25)
    mm.reward_averages[:] = 1.0
    w, v = mm.input_weights.copy(), mm.output_weights.copy()
    assert not mm.learn(np.array([0.5]), 3, 1.0, delta_reward=0.2)
    assert np.array_equal(w, mm.input_weights) and np.array_equal(v, mm.output_weights)
    assert mm.reward_averages[3] == pytest.approx(1.0 + 0.25 * (0.2 - 1.0))


def test_exploration_decays_to_the_learning_threshold():
    mm = MotorMap(n_inputs=1, rng=np.random.default_rng(0), learning_threshold=0.01, amplitude_decay=0.02)
    for _ in range(2000):
        mm.reward_averages[0] = -1e9
        mm.learn(np.array([0.5]), 0, 0.0, delta_reward=1.0)
    assert mm.amplitudes[0] == pytest.approx(0.01, abs=1e-6)
    assert mm.amplitudes[0] >= 0.01              # residual plasticity: never below a


def test_learning_rate_zero_freezes_the_map_and_reset_starts_at_the_first_input():
    mm = MotorMap(n_inputs=2, rng=np.random.default_rng(0), learning_rate=0.0)
    mm.reset(first_input=np.array([0.2, 0.4]))
    assert np.array_equal(mm.input_weights, np.tile([0.2, 0.4], (12, 1)))
    assert np.all(np.abs(mm.output_weights) <= math.pi) and np.ptp(mm.output_weights) > 1.0
    w, v = mm.input_weights.copy(), mm.output_weights.copy()
    for _ in range(50):
        y, c = mm.act(np.array([0.3, 0.4]))
        mm.learn(np.array([0.3, 0.4]), c, y, 10.0)
    assert np.array_equal(w, mm.input_weights) and np.array_equal(v, mm.output_weights)


def test_ties_are_broken_at_random_so_every_neuron_can_win():
    mm = MotorMap(n_inputs=2, rng=np.random.default_rng(0), tie_break="random")
    mm.reset(first_input=np.array([0.2, 1.0]))
    winners = {mm.winner(np.array([0.2, 1.0])) for _ in range(300)}
    assert winners == set(range(12))
    mm = MotorMap(n_inputs=2, rng=np.random.default_rng(0), tie_break="most_trained")
    mm.reset(first_input=np.array([0.2, 1.0]))
    mm.amplitudes[7] = 0.5
    assert {mm.winner(np.array([0.2, 1.0])) for _ in range(50)} == {7}


@pytest.mark.parametrize("reset_each_cycle", [True, False])
def test_reset_each_cycle_decides_whether_a_second_learning_example_starts_fresh(reset_each_cycle):
    """The protocol calls reset at every learning cycle: by default the map starts over; with
    ``reset_each_cycle = false`` the weights and amplitudes of the first cycle carry over."""
    mm = MotorMap(n_inputs=2, rng=np.random.default_rng(3), reset_each_cycle=reset_each_cycle)
    mm.reset(first_input=np.array([0.2, 1.0]))
    for _ in range(50):
        y, c = mm.act(np.array([0.2, 1.0]))
        mm.learn(np.array([0.2, 1.0]), c, y, math.cos(y - 1.0))
    learnt = (mm.output_weights.copy(), mm.amplitudes.copy())
    assert learnt[1].min() < 1.0                       # something was learnt
    mm.reset(first_input=np.array([0.7, 1.0]))
    kept = np.array_equal(mm.output_weights, learnt[0]) and np.array_equal(mm.amplitudes, learnt[1])
    assert kept is (not reset_each_cycle)
    assert np.allclose(mm.input_weights[:, 0], 0.7) is reset_each_cycle
