"""The Motor Map (Ritter-Martinetz-Schulten), as the paper's Motor Map Behavior uses it.

A Motor Map is a Kohonen network whose neurons also carry an output. Neuron i has

* an input weight ``w_i`` (compared with the sensor input ``x``, shape (d,)),
* an output weight ``v_i`` (a heading set-point in the world frame, rad; with
  ``output = "relative"`` a turn relative to the body's heading at the decision),
* an exploration amplitude ``sigma_i`` (fraction of a half turn, pi rad),
* a running average ``b_i`` of the reward increase it obtained.

One decision and its learning step (the paper does not print the equations; this is
the classical Motor Map rule in the reading with which its claims hold on 60 held-out
seeds, docs/reproduction.md)::

    c   = argmin_i ||x - w_i||                      winner (ties: see below)
    y   = wrap(v_c + pi sigma_c xi),  xi ~ U(-1, 1)  action: output plus exploration
    ... the robot acts; the behaviour measures dR = R(after) - R(before) (eq. 1)
    if dR > b_c:                                     accepted: move towards what worked
        w_i     <- w_i + eta h_ci (x - w_i)
        v_i     <- v_i + eta h_ci wrap(y - v_i)
        sigma_i <- sigma_i + lambda h_ci (a - sigma_i)      shrink toward the floor a
    b_c <- b_c + rho (dR - b_c)

``h_ci`` is the neighbourhood: 1 for the winner and 0 otherwise under the paper's
winner-take-all ("unitary neighbourhood"), or ``exp(-(i - c)^2 / (2 width^2))`` on a
1-D lattice. ``eta`` is the learning rate (paper: 0.5; 0 switches learning off),
``a`` the learning threshold (paper: 0.01) — the floor of the exploration amplitude, so
a residual plasticity remains — and ``lambda`` the shrink rate (0.02; other rates: studies/readings.toml).

Output frame. The paper's map outputs "yaw"; read as an absolute world heading
(``output = "absolute"``, the default) a map trained from one start learns a compass
course. With ``output = "relative"`` the output is a turn: the loops of
:mod:`mmb_lite.training` ask the world for ``wrap(heading + y)`` (the map's ``frame`` is
``"body"``), and the map learns turns; the rule above is unchanged.

Initialisation at :meth:`reset`: all input weights at the first input of the learning
example (so every neuron can win; random ones let untrained neurons take over), output
weights uniform over +-180 deg (or zero), amplitudes ``initial_amplitude``, averages 0.

Ties. With all input weights equal, the start input is equally near to many neurons.
``tie_break = "most_trained"`` (default) gives it to the one with the smallest
amplitude (the most accepted moves), random among equals, so one neuron keeps serving
the start configuration and the greedy evaluation uses the trained one;
``"random"`` spreads it over all of them. Measured on the planar robot (paper_exp1,
k = 2 and 6, 2 seeds x 10 cycles): evaluation success 0.85 with most_trained and
rho = 0.3, 0.75 with random and rho = 0.1.

Usage, in MiniSom's spirit::

    mm = MotorMap(n_inputs=2, rng=np.random.default_rng(0))
    mm.reset(first_input=x0)
    c = mm.winner(x)
    y, c = mm.act(x)                 # explore around v_c
    mm.learn(x, c, y, delta_reward)
    mm.input_weights, mm.output_weights, mm.amplitudes, mm.reward_averages
"""

from __future__ import annotations

import math

import numpy as np

from ..angles import wrap_angle
from ..params import Param, with_defaults


class MotorMap:
    """Motor Map Behavior (``mmb_lite.behaviors`` plugin ``motor_map``)."""

    PARAMS = (
        Param("neurons", int, 12, "number of neurons N (paper: 12)", low=1, high=10000),
        Param("learning_rate", float, 0.5, "eta; 0 switches learning off (paper: 0.5)", low=0.0, high=1.0),
        Param("learning_threshold", float, 0.01, "a: floor of the exploration amplitude (paper: 0.01)", low=0.0, high=1.0),
        Param("amplitude_decay", float, 0.02, "lambda: shrink of the amplitude toward a per accepted move", low=0.0, high=1.0),
        Param("initial_amplitude", float, 1.0, "exploration amplitude at reset (1 = +-180 deg)", low=0.0, high=1.0),
        Param("reward_average_rate", float, 0.3, "rho: rate of the running average of dR", low=0.0, high=1.0),
        Param("neighbourhood", str, "winner_take_all", "who learns with the winner", choices=("winner_take_all", "lattice")),
        Param("neighbourhood_width", float, 1.0, "lattice neighbourhood width (neurons)", low=0.0, high=1e4, low_open=True),
        Param("input_init", str, "first_input", "input weights at reset", choices=("first_input", "random")),
        Param("output_init", str, "random", "output weights at reset", choices=("random", "zero")),
        Param("tie_break", str, "most_trained", "winner among equally near neurons: the most trained (smallest amplitude), or random",
              choices=("random", "most_trained")),
        Param("output", str, "absolute", "what the output means: a world heading (absolute, the paper's yaw read as a heading) "
              "or a turn relative to the body's heading (relative)", choices=("absolute", "relative")),
        Param("reset_each_cycle", bool, True, "fresh weights at every learning cycle (false: the map keeps what it learnt "
              "under earlier instantiations, and the residual plasticity a is reached)"),
    )

    #: what a checkpoint saves (mmb_lite.checkpoint); with ``reset_each_cycle = false`` the
    #: map carries all of it from one learning cycle to the next
    STATE = ("input_weights", "output_weights", "amplitudes", "reward_averages", "accepted", "trained")

    def __init__(self, n_inputs: int, rng: np.random.Generator, **params):
        p = with_defaults(self.PARAMS, params, "MotorMap")
        self.n_inputs = int(n_inputs)
        self.rng = rng
        self.neurons = int(p["neurons"])
        self.learning_rate = p["learning_rate"]
        self.learning_threshold = p["learning_threshold"]
        self.amplitude_decay = p["amplitude_decay"]
        self.initial_amplitude = p["initial_amplitude"]
        self.reward_average_rate = p["reward_average_rate"]
        self.neighbourhood = p["neighbourhood"]
        self.neighbourhood_width = p["neighbourhood_width"]
        self.input_init = p["input_init"]
        self.output_init = p["output_init"]
        self.tie_break = p["tie_break"]
        self.reset_each_cycle = bool(p["reset_each_cycle"])
        self.output = p["output"]
        #: what :meth:`act`'s set-point is relative to (:func:`mmb_lite.training.set_point`)
        self.frame = "body" if self.output == "relative" else "world"
        self.trained = False
        self.reset(np.zeros(self.n_inputs))

    def reset(self, first_input: np.ndarray) -> None:
        """Fresh weights for a new learning example starting at ``first_input``.

        With ``reset_each_cycle = false`` only the first learning example gets fresh
        weights: later calls keep the map as it is.
        """
        if self.trained and not self.reset_each_cycle:
            return
        n, d = self.neurons, self.n_inputs
        if self.input_init == "first_input":
            self.input_weights = np.tile(np.asarray(first_input, dtype=float), (n, 1))
        else:
            self.input_weights = self.rng.uniform(0.0, 1.0, (n, d))
        if self.output_init == "random":
            self.output_weights = self.rng.uniform(-np.pi, np.pi, n)
        else:
            self.output_weights = np.zeros(n)
        self.amplitudes = np.full(n, float(self.initial_amplitude))
        self.reward_averages = np.zeros(n)
        self.accepted = np.zeros(n, dtype=int)

    def set_weights(self, input_weights: np.ndarray, output_weights: np.ndarray, amplitudes: np.ndarray) -> None:
        """Put in a trained map (what a run keeps of each cycle: ``mmb_lite.read_run``'s
        ``Cycle.input_weights``, ``output_weights`` and ``amplitudes``); its greedy decisions
        (:meth:`act` with ``explore=False``) are then that map's: the same winner wherever the
        nearest neuron is one after the amplitudes break ties, and where neurons stay equal
        (untrained ones: the first input, the initial amplitude) one drawn from this map's
        generator, as the original draws from its own."""
        W = np.array(input_weights, dtype=float)
        V = np.array(output_weights, dtype=float)
        A = np.array(amplitudes, dtype=float)
        if W.shape != (self.neurons, self.n_inputs) or V.shape != (self.neurons,) or A.shape != (self.neurons,):
            raise ValueError(f"weights of shapes {W.shape}, {V.shape}, {A.shape} do not fit a map of {self.neurons} "
                             f"neurons with {self.n_inputs} inputs")
        self.input_weights, self.output_weights, self.amplitudes = W, V, A
        self.trained = True

    def winner(self, x: np.ndarray) -> int:
        """Index of the neuron whose input weight is nearest ``x`` (random among ties)."""
        d = np.sum((self.input_weights - np.asarray(x, dtype=float)) ** 2, axis=1)
        ties = np.flatnonzero(d <= d.min() + 1e-12)
        if len(ties) > 1 and self.tie_break == "most_trained":
            amp = self.amplitudes[ties]
            ties = ties[amp <= amp.min() + 1e-12]
        return int(ties[0]) if len(ties) == 1 else int(ties[self.rng.integers(len(ties))])

    def act(self, x: np.ndarray, explore: bool = True) -> tuple[float, int]:
        """The yaw set-point (rad; world frame, or a turn with ``output = "relative"``) for
        input ``x`` and the winner's index."""
        c = self.winner(x)
        y = self.output_weights[c]
        if explore:
            y = y + math.pi * self.amplitudes[c] * self.rng.uniform(-1.0, 1.0)
        return float(wrap_angle(y)), c

    def neighbourhood_of(self, c: int) -> np.ndarray:
        """h_ci over i, shape (N,)."""
        if self.neighbourhood == "winner_take_all":
            h = np.zeros(self.neurons)
            h[c] = 1.0
            return h
        i = np.arange(self.neurons)
        return np.exp(-((i - c) ** 2) / (2.0 * self.neighbourhood_width ** 2))

    def learn(self, x: np.ndarray, c: int, y: float, delta_reward: float) -> bool:
        """Apply the learning rule for winner ``c`` after action ``y``; True if accepted."""
        accepted = delta_reward > self.reward_averages[c]
        self.trained = True
        if accepted and self.learning_rate > 0.0:
            h = self.neighbourhood_of(c)
            eta_h = self.learning_rate * h
            self.input_weights += eta_h[:, None] * (np.asarray(x, dtype=float) - self.input_weights)
            self.output_weights = wrap_angle(self.output_weights + eta_h * wrap_angle(y - self.output_weights))
            self.amplitudes += self.amplitude_decay * h * (self.learning_threshold - self.amplitudes)
            self.accepted[h > 0.5] += 1
        self.reward_averages[c] += self.reward_average_rate * (delta_reward - self.reward_averages[c])
        return bool(accepted)
