"""What a run of the protocol produces: a record per learning cycle and the run's summary.

A :class:`CycleResult` is one learning cycle as :meth:`Experiment.run_cycle
<mmb_lite.experiment.Experiment.run_cycle>` returns it; :func:`run_summary` is the outcome
so far (``summary.json``). On disk a cycle is its ``events.jsonl`` line and its arrays
(:func:`mmb_lite.runlog.event_record`, :func:`mmb_lite.runlog.cycle_arrays`);
:func:`cycle_results` turns a run directory back into the records, which is how a resumed
run continues with the cycles it had.

>>> exp = Experiment(load("scenarios/paper_exp1.toml"), seed=1)       # doctest: +SKIP
>>> r = exp.run_cycle(1)                                               # doctest: +SKIP
>>> r.k + 1, r.success, r.min_distance     # the instantiation tried, the verdict, how close  # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: keep every TRACE_EVERY-th communication point of an evaluation path (arrays.npz)
TRACE_EVERY = 5


@dataclass
class CycleResult:
    """One learning cycle: the instantiation tried, the critic's verdict, what it saw.

    ``k`` is 0-based here (``events.jsonl`` and every message write ``k + 1``); ``mode`` is
    ``"learning"`` (k drawn from p, p updated by eqs. 2-3) or ``"converged"`` (the winner
    exploited, p updated only if it fails). ``path`` is the evaluation path, (n, 2), every
    :data:`TRACE_EVERY`-th point; ``probabilities`` is p after the cycle's update.
    """

    cycle: int
    k: int
    success: bool
    min_distance: float
    final_distance: float
    start: tuple[float, float, float]
    path: np.ndarray
    eval_time: float
    sim_time: float
    wall_time: float
    mode: str
    accepted: int               #: accepted Motor Map moves in training
    input_weights: np.ndarray | None = field(repr=False, default=None)
    output_weights: np.ndarray | None = field(repr=False, default=None)
    alpha: tuple = ()           #: the instantiation's vector alpha_k
    probabilities: np.ndarray | None = field(repr=False, default=None)
    sensor_change: list | None = None   #: convergence-relative faults that began/ended this cycle


def run_summary(exp, wall_s: float, status: str, error: str | None = None) -> dict:
    """The outcome of ``exp`` (an :class:`~mmb_lite.experiment.Experiment`) so far, as
    ``summary.json`` holds it (docs/run-directory.md); ``winner`` and ``successful`` are
    1-based k."""
    winner = exp.learner.winner
    ks = [r.k for r in exp.results]
    out = {
        "scenario": exp.scenario.name,
        "backend": exp.backend_name,
        "seed": exp.seed,
        "status": status,
        "finished": status == "finished",
        "converged": winner is not None,
        "winner": None if winner is None else winner + 1,
        "winner_alpha": None if winner is None else exp.rewards.instantiations[winner].tolist(),
        "cycles": len(exp.results),
        "instantiations": exp.rewards.instantiations.tolist(),
        "successful": sorted({r.k + 1 for r in exp.results if r.success}),
        "trials": np.bincount(ks, minlength=exp.rewards.M).tolist(),
        "successes": np.bincount([r.k for r in exp.results if r.success], minlength=exp.rewards.M).tolist(),
        "probabilities": [float(v) for v in exp.learner.p],
        "sim_time_s": sum(r.sim_time for r in exp.results),
        "wall_time_s": wall_s,
    }
    if error:
        out["error"] = error
    return out


def cycle_results(rec) -> list[CycleResult]:
    """The cycles of a run directory (a :class:`~mmb_lite.runlog.RunRecord` read with its
    arrays) as :class:`CycleResult` records."""
    a, out, offset = rec.arrays, [], 0
    for i, e in enumerate(rec.events):
        n = int(a["path_lengths"][i])
        w_in = a["input_weights"][i] if "input_weights" in a else None
        w_out = a["output_weights"][i] if "output_weights" in a else None
        out.append(CycleResult(e["cycle"], e["k"] - 1, bool(e["success"]), e["min_distance_m"],
                               e["final_distance_m"], tuple(float(v) for v in a["start"][i]),
                               a["paths"][offset:offset + n], e["eval_time_s"], float(a["sim_time"][i]),
                               e["wall_time_s"], e["mode"], e["accepted_moves"], w_in, w_out,
                               tuple(e["alpha"]), np.array(e["probabilities"])))
        offset += n
    return out
