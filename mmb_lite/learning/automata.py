"""Learning automata over reward-function instantiations (non-associative RL).

On each learning cycle the automaton selects instantiation k with probability p_k; the
Motor Map is trained with it; the critic answers success or failure; the automaton
updates p. The paper's linear reward-penalty rule (L_R-P), with M instantiations::

    success:  p_k <- p_k + beta (1 - p_k),        p_l <- (1 - beta) p_l           (2)
    failure:  p_k <- (1 - gamma) p_k,             p_l <- gamma/(M-1) + (1 - gamma) p_l   (3)

for every l != k, with 0 < beta < 1 and 0 <= gamma < 1. Learning stops when some p_k
exceeds ``stop_probability`` (0.9). With the paper's beta = 0.5, gamma = 0.6 this is a
fast heuristic search, not an epsilon-optimal learner: four consecutive successes of one
instantiation from uniform p (M = 8) already pass 0.9, so whichever suitable
instantiation succeeds first usually wins.

*Memory*: the probability vector is the memory of past trials. After convergence the
experiment keeps using the winner; if it fails, learning resumes from the current p.

Also here, for comparison: L_R-I (gamma = 0: failures leave p alone), L_R-epsilonP
(gamma = epsilon beta: a small penalty) and a pursuit automaton (p moves toward the
instantiation with the best estimated success rate).

*Numbering*: an automaton knows M actions and nothing of reward functions; its action
``i`` is an index into ``p`` (0-based, ``p[i]``). The protocol tries instantiation
k = i + 1 (:class:`~mmb_lite.experiment.Experiment` translates), and k is what every
record, file, figure and message shows.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from ..params import Param, with_defaults


class LearningAutomaton(ABC):
    """Base class: a probability vector over M actions, seeded selection, stop rule."""

    PARAMS: ClassVar[tuple[Param, ...]] = ()
    STATE: ClassVar[tuple[str, ...]] = ("p",)      #: what carries over between learning cycles (mmb_lite.checkpoint)

    def __init__(self, M: int, rng: np.random.Generator, stop_probability: float = 0.9) -> None:
        if M < 2:
            raise ValueError("a learning automaton needs at least two instantiations")
        self.M = int(M)
        self.rng = rng
        self.stop_probability = float(stop_probability)
        self.p = np.full(self.M, 1.0 / self.M)

    def restart(self) -> None:
        """Forget every past trial: p uniform again (learning from scratch)."""
        self.p = np.full(self.M, 1.0 / self.M)

    def select(self) -> int:
        """Draw an action i (an index into p: instantiation k = i + 1) according to p.

        The draw ``rng.choice(M, p=p)`` makes, without its argument checks (p is this
        automaton's own distribution): one uniform number placed on p's cumulative sum.
        Same generator, same draws (a test compares them with ``rng.choice``).
        """
        cdf = self.p.cumsum()
        cdf /= cdf[-1]
        return int(cdf.searchsorted(self.rng.random(), side="right"))

    @property
    def converged(self) -> bool:
        return bool(self.p.max() > self.stop_probability)

    @property
    def winner(self) -> int | None:
        """The converged action i (an index into p: instantiation k = i + 1), or None."""
        return int(np.argmax(self.p)) if self.converged else None

    @abstractmethod
    def update(self, i: int, success: bool) -> None:
        """Update p after action ``i`` (an index into p) got the critic's verdict."""

    def _renormalise(self) -> None:
        # guards against round-off drift over thousands of updates
        self.p = np.maximum(self.p, 0.0)         # np.clip(p, 0, None), without its dispatch
        self.p /= self.p.sum()


_BETA = Param("beta", float, 0.5, "reward step of eq. (2)", low=0.0, high=1.0, low_open=True, high_open=True)


def lrp_update(p: np.ndarray, i: int, success: bool, beta: float, gamma: float) -> np.ndarray:
    """One L_R-P step, eqs. (2)-(3), on a copy of ``p``, after action ``i`` (an index into p)."""
    M = len(p)
    new = np.empty_like(p, dtype=float)
    others = np.arange(M) != i
    if success:
        new[i] = p[i] + beta * (1.0 - p[i])
        new[others] = (1.0 - beta) * p[others]
    else:
        new[i] = (1.0 - gamma) * p[i]
        new[others] = gamma / (M - 1) + (1.0 - gamma) * p[others]
    return new


class LinearRewardPenalty(LearningAutomaton):
    """L_R-P, the paper's rule, eqs. (2)-(3) (``learners`` plugin ``lrp``)."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        _BETA,
        Param("gamma", float, 0.6, "penalty step of eq. (3)", low=0.0, high=1.0, high_open=True),
    )

    def __init__(self, M: int, rng: np.random.Generator, stop_probability: float = 0.9, **params: Any) -> None:
        p = with_defaults(LinearRewardPenalty.PARAMS, params, "LinearRewardPenalty")
        super().__init__(M, rng, stop_probability)
        self.beta, self.gamma = float(p["beta"]), float(p["gamma"])

    def update(self, i: int, success: bool) -> None:
        self.p = lrp_update(self.p, i, success, self.beta, self.gamma)
        self._renormalise()


class LinearRewardInaction(LinearRewardPenalty):
    """L_R-I: eq. (2) on success, no change on failure (``learners`` plugin ``lri``)."""

    PARAMS: ClassVar[tuple[Param, ...]] = (_BETA,)

    def __init__(self, M: int, rng: np.random.Generator, stop_probability: float = 0.9, **params: Any) -> None:
        p = with_defaults(LinearRewardInaction.PARAMS, params, "LinearRewardInaction")
        super().__init__(M, rng, stop_probability, beta=p["beta"], gamma=0.0)


class LinearRewardEpsilonPenalty(LinearRewardPenalty):
    """L_R-epsilonP: eq. (3) with gamma = epsilon * beta (``learners`` plugin ``lrep``)."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        _BETA,
        Param("epsilon", float, 0.1, "penalty as a fraction of beta", low=0.0, high=1.0, high_open=True),
    )

    def __init__(self, M: int, rng: np.random.Generator, stop_probability: float = 0.9, **params: Any) -> None:
        p = with_defaults(LinearRewardEpsilonPenalty.PARAMS, params, "LinearRewardEpsilonPenalty")
        super().__init__(M, rng, stop_probability, beta=p["beta"], gamma=p["epsilon"] * p["beta"])
        self.epsilon = float(p["epsilon"])


class Pursuit(LearningAutomaton):
    """Pursuit automaton (``learners`` plugin ``pursuit``).

    Keeps the success rate d_k of every instantiation (successes / trials, untried ones
    at ``optimism``) and, after every trial, moves p toward the best one::

        p <- p + beta (e_best - p),     best = argmax_k d_k
    """

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("beta", float, 0.3, "step toward the best estimate", low=0.0, high=1.0, low_open=True, high_open=True),
        Param("optimism", float, 1.0, "estimate of an instantiation never tried", low=0.0, high=1.0),
    )
    STATE: ClassVar[tuple[str, ...]] = ("p", "trials", "successes")

    def __init__(self, M: int, rng: np.random.Generator, stop_probability: float = 0.9, **params: Any) -> None:
        p = with_defaults(Pursuit.PARAMS, params, "Pursuit")
        super().__init__(M, rng, stop_probability)
        self.beta, self.optimism = float(p["beta"]), float(p["optimism"])
        self.trials = np.zeros(self.M)
        self.successes = np.zeros(self.M)

    def restart(self) -> None:
        super().restart()
        self.trials = np.zeros(self.M)
        self.successes = np.zeros(self.M)

    @property
    def estimates(self) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            d = self.successes / self.trials
        return np.where(self.trials > 0, d, self.optimism)

    def update(self, i: int, success: bool) -> None:
        self.trials[i] += 1
        self.successes[i] += bool(success)
        d = self.estimates
        best = int(np.flatnonzero(d == d.max())[0])
        target = np.zeros(self.M)
        target[best] = 1.0
        self.p = self.p + self.beta * (target - self.p)
        self._renormalise()
