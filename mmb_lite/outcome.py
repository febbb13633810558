"""What a run of the protocol produces: a :class:`~mmb_lite.record.Cycle` per learning cycle
and the run's summary.

:meth:`Experiment.run_cycle <mmb_lite.experiment.Experiment.run_cycle>` returns a
:class:`~mmb_lite.record.Cycle` (``k`` 1-based), the same type :func:`mmb_lite.read_run`
reads back from a run directory, which is how a resumed run continues with the cycles it
had; :func:`run_summary` is the outcome so far (``summary.json``). On disk a cycle is its
``events.jsonl`` line and its arrays (:func:`mmb_lite.runlog.event_record`,
:func:`mmb_lite.runlog.cycle_arrays`).

>>> exp = Experiment(load("scenarios/paper_exp1.toml"), seed=1)       # doctest: +SKIP
>>> c = exp.run_cycle(1)                                               # doctest: +SKIP
>>> c.k, c.success, c.min_distance_m     # the instantiation tried, the verdict, how close  # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np

from .record import Cycle  # noqa: F401  (the record of a cycle; re-exported)

#: keep every TRACE_EVERY-th communication point of an evaluation path (arrays.npz)
TRACE_EVERY = 5


def run_summary(exp, wall_s: float, status: str, error: str | None = None) -> dict:
    """The outcome of ``exp`` (an :class:`~mmb_lite.experiment.Experiment`) so far, as
    ``summary.json`` holds it (docs/run-directory.md); ``winner`` and ``successful`` are
    1-based k."""
    winner = exp.learner.winner
    ks = [r.k - 1 for r in exp.results]          # 0-based: an index into the counts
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
        "successful": sorted({r.k for r in exp.results if r.success}),
        "trials": np.bincount(ks, minlength=exp.rewards.M).tolist(),
        "successes": np.bincount([r.k - 1 for r in exp.results if r.success], minlength=exp.rewards.M).tolist(),
        "probabilities": [float(v) for v in exp.learner.p],
        "sim_time_s": sum(r.sim_time_s for r in exp.results),
        "wall_time_s": wall_s,
    }
    if error:
        out["error"] = error
    return out

