"""The one training loop and the one evaluation loop, on a world that records every call."""

import numpy as np

from mmb_lite.training import evaluate, train


class LogWorld:
    """A world whose reading is the number of decisions taken since the last placement."""

    def __init__(self, runs_for=None):
        self.calls, self.decisions, self.runs_for = [], 0, runs_for
        self.running = True

    def place(self, start):
        self.calls.append(("place", start))
        self.decisions = 0
        self.running = True

    def sense(self):
        self.calls.append(("sense",))
        return np.array([float(self.decisions)])

    def inputs(self, reading):
        return reading / 10.0

    def act(self, heading):
        self.calls.append(("act", heading))
        self.decisions += 1
        if self.runs_for is not None and self.decisions >= self.runs_for:
            self.running = False


class LogMap:
    def __init__(self):
        self.log = []

    def reset(self, first_input):
        self.log.append(("reset", first_input.tolist()))

    def act(self, x, explore=True):
        self.log.append(("act", x.tolist(), explore))
        return 0.5, 3

    def learn(self, x, c, y, delta_reward):
        self.log.append(("learn", x.tolist(), c, y, delta_reward))
        return delta_reward > 0


def test_train_is_epochs_of_decisions_from_the_start_with_one_reading_per_state():
    world, mm, seen = LogWorld(), LogMap(), []
    accepted = train(mm, world, (1.0, 2.0, 0.0), reward=lambda z: 2.0 * z[0], epochs=3, decisions=4,
                     observe=lambda *step: seen.append(step))
    assert len(seen) == 12 and seen[0][1:] == (3, 0.5, 2.0, True)
    assert accepted == 12                                    # every dR = +2 was accepted
    assert mm.log[0] == ("reset", [0.0])                     # reset at the start's input
    assert [c[0] for c in world.calls].count("place") == 1 + 3
    assert [c[0] for c in world.calls].count("act") == 3 * 4
    # per epoch: place, then one reading before the first decision and one after each
    epoch = world.calls[2:2 + 1 + 1 + 2 * 4]
    assert [c[0] for c in epoch] == ["place", "sense"] + ["act", "sense"] * 4
    learns = [e for e in mm.log if e[0] == "learn"]
    assert [e[1] for e in learns[:4]] == [[0.0], [0.1], [0.2], [0.3]]    # x before each action
    assert all(e[4] == 2.0 for e in learns)                               # R(after) - R(before)
    assert all(e[2] is True for e in mm.log if e[0] == "act")             # exploring


def test_evaluate_is_greedy_and_stops_with_the_world_or_the_decision_limit():
    world, mm = LogWorld(runs_for=5), LogMap()
    assert evaluate(mm, world, (0.0, 0.0)) == 5
    assert all(e[2] is False for e in mm.log if e[0] == "act")            # no exploration
    assert not any(e[0] == "learn" for e in mm.log)                       # no learning
    assert evaluate(LogMap(), LogWorld(), (0.0, 0.0), max_decisions=7) == 7
