"""The run record: a :class:`Run` and its :class:`Cycle` objects, what every reader of a run uses.

:func:`mmb_lite.read_run` (:func:`mmb_lite.runlog.read_run`) returns a :class:`Run`; a
:class:`Cycle` is one learning cycle, the same type whether :meth:`Experiment.run_cycle
<mmb_lite.experiment.Experiment.run_cycle>` has just returned it or it was read back from
``events.jsonl`` and the cycle's arrays. ``k`` is 1-based everywhere: the instantiation
alpha_k of the paper's eq. (1), as ``events.jsonl``, ``summary.json``, the figures and the
messages write it (only the automaton's own index into p is 0-based, inside it).

>>> run = read_run("runs/paper_exp1-planar-1")                    # doctest: +SKIP
>>> run.status, len(run.cycles), run.winner                       # doctest: +SKIP
('finished', 13, 5)
>>> [(c.cycle, c.k, c.success) for c in run.cycles[:2]]           # doctest: +SKIP
[(1, 7, False), (2, 2, True)]
>>> run.cycles[0].path.shape, run.scenario().protocol.epochs      # doctest: +SKIP
((241, 2), 100)

**Status** — one vocabulary, :data:`STATUSES`: ``running`` (a live process writes the run),
``finished``, ``interrupted`` (SIGINT or SIGTERM), ``failed`` (an exception; ``error`` says
which) and ``killed`` (the summary says running but no live process holds the lock). A
study's cell (:mod:`mmb_lite.study.rundirs`) has its run's status, ``failed`` also when the
sweep saw the run fail (``error.txt``), and ``missing`` when it holds no readable run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

if TYPE_CHECKING:
    from .plugins import Registry
    from .scenario import Scenario

#: a run's status (see the module docstring); ``missing`` only for a study's cell
STATUSES = ("running", "finished", "interrupted", "failed", "killed")
MISSING = "missing"


@dataclass(frozen=True)
class Cycle:
    """One learning cycle: the instantiation tried, the critic's verdict, what it saw.

    ``k`` is 1-based (alpha_k, eq. 1); ``mode`` is ``"learning"`` (k drawn from p, p updated
    by eqs. 2-3) or ``"converged"`` (the winner exploited, p updated only if it fails);
    ``probabilities`` is p after the cycle's update; ``start`` the pose (x, y m, heading
    rad) the cycle trained and was evaluated from. The distances and times carry their unit
    in their name, as in ``events.jsonl``. ``path`` is the evaluation path, (n, 2), every
    ``TRACE_EVERY``-th point, and ``input_weights``/``output_weights``/``amplitudes`` the
    trained Motor Map (with the weights, the amplitudes rebuild it: they decide a tie between
    equally near neurons; ``mmb-lite evaluate``) — None
    for a cycle read without its arrays (``read_run(..., load_arrays=False)``), for a
    behaviour without weights, and ``amplitudes`` for a run written before they were kept.
    A cycle read back with its arrays has the exact ``start`` and ``sim_time_s`` of the
    run (the arrays keep them unrounded; ``events.jsonl`` rounds to 6 decimals).
    """

    cycle: int
    k: int
    alpha: tuple[int, ...]
    mode: str
    success: bool
    min_distance_m: float
    final_distance_m: float
    eval_time_s: float
    start: tuple[float, float, float]
    accepted_moves: int                 #: accepted Motor Map moves in training
    probabilities: tuple[float, ...]
    sim_time_s: float
    wall_time_s: float
    sensor_change: tuple[str, ...] = ()  #: convergence-relative faults that began/ended this cycle
    path: np.ndarray | None = field(default=None, repr=False, compare=False)
    input_weights: np.ndarray | None = field(default=None, repr=False, compare=False)
    output_weights: np.ndarray | None = field(default=None, repr=False, compare=False)
    amplitudes: np.ndarray | None = field(default=None, repr=False, compare=False)

    @classmethod
    def from_event(cls, e: Mapping[str, Any], arrays: Mapping[str, np.ndarray] | None = None, i: int = 0,
                   path: np.ndarray | None = None) -> "Cycle":
        """The cycle of an ``events.jsonl`` line ``e`` (checked by the reader), with, given
        the run's ``arrays`` (the arrays.npz layout) and its index ``i``, its start, its
        simulated time and its Motor Map from them, and its evaluation ``path``."""
        start = tuple(float(v) for v in (arrays["start"][i] if arrays else e["start"]))
        sim = float(arrays["sim_time"][i]) if arrays else e["sim_time_s"]
        w_in = arrays["input_weights"][i] if arrays and "input_weights" in arrays else None
        w_out = arrays["output_weights"][i] if arrays and "output_weights" in arrays else None
        amp = arrays["amplitudes"][i] if arrays and "amplitudes" in arrays else None
        return cls(e["cycle"], e["k"], tuple(e["alpha"]), e["mode"], bool(e["success"]), e["min_distance_m"],
                   e["final_distance_m"], e["eval_time_s"], start, e["accepted_moves"],  # type: ignore[arg-type]
                   tuple(float(v) for v in e["probabilities"]), sim, e["wall_time_s"],
                   tuple(e.get("sensor_change") or ()), path, w_in, w_out, amp)

    def as_event(self, run_id: str) -> dict[str, Any]:
        """This cycle as its ``events.jsonl`` line (docs/run-directory.md)."""
        return {
            "cycle": self.cycle,
            "k": self.k,
            "alpha": list(self.alpha),
            "mode": self.mode,
            "success": self.success,
            "min_distance_m": round(self.min_distance_m, 6),
            "final_distance_m": round(self.final_distance_m, 6),
            "eval_time_s": round(self.eval_time_s, 6),
            "start": [round(v, 6) for v in self.start],
            "accepted_moves": self.accepted_moves,
            "probabilities": [round(float(v), 12) for v in self.probabilities],
            "sim_time_s": round(self.sim_time_s, 6),
            "wall_time_s": round(self.wall_time_s, 4),
            "run_id": run_id,
        } | ({"sensor_change": list(self.sensor_change)} if self.sensor_change else {})


@dataclass(frozen=True, eq=False)
class Run:
    """One run directory, read whole and checked (:func:`mmb_lite.runlog.read_run`).

    ``cycles`` are the complete cycles (a cycle is complete when ``summary.json`` counts
    it); the outcome fields are ``summary.json``'s, checked against them: ``winner`` is k
    (1-based) or None, ``successful`` the k that passed at least once, ``trials`` and
    ``successes`` per k (index k - 1), ``probabilities`` p after the last update. A run
    killed before its first cycle has no instantiations yet (empty tuples). ``arrays`` is the
    arrays.npz layout (``k``, ``success``, ``start``, ``sim_time``, ``path_lengths``,
    ``paths``, ``input_weights``, ``output_weights``, ``amplitudes``) for the figures, empty
    when read with ``load_arrays=False``; ``last_state`` the checkpoint JSON of the last complete cycle of a
    run that has not finished; ``live`` whether a live process holds its lock.
    """

    path: Path
    run_id: str
    status: str
    scenario_name: str | None
    backend: str | None
    seed: int | None
    cycles: tuple[Cycle, ...] = field(repr=False)
    instantiations: tuple[tuple[int, ...], ...] = field(repr=False)
    converged: bool
    winner: int | None
    winner_alpha: tuple[int, ...] | None
    successful: tuple[int, ...]
    trials: tuple[int, ...]
    successes: tuple[int, ...]
    probabilities: tuple[float, ...]
    sim_time_s: float
    wall_time_s: float
    error: str | None
    scenario_sha256: str = field(repr=False)
    scenario_text: str = field(repr=False)
    arrays: Mapping[str, np.ndarray] = field(default_factory=dict, repr=False)
    last_state: str | None = field(default=None, repr=False)
    live: bool = False

    @property
    def scenario_body(self) -> str:
        """The resolved scenario, without the run-id header line."""
        return self.scenario_text.split("\n", 1)[1] if "\n" in self.scenario_text else ""

    def scenario(self, reg: Registry | None = None) -> Scenario:
        """The resolved scenario the run ran, as a :class:`~mmb_lite.scenario.Scenario`."""
        from .scenario import loads

        return loads(self.scenario_text, source=str(self.path / "scenario.toml"), reg=reg)

    @property
    def paths(self) -> list[np.ndarray]:
        """Each cycle's evaluation path, (n, 2); empty if the run was read without arrays."""
        return [c.path for c in self.cycles if c.path is not None]

    def event_records(self) -> list[dict[str, Any]]:
        """The cycles as ``events.jsonl`` holds them (for code that takes the file's layout)."""
        return [c.as_event(self.run_id) for c in self.cycles]

    def summary_record(self) -> dict[str, Any]:
        """The run's outcome as ``summary.json`` holds it (the status on disk: a killed run's
        summary says ``running``)."""
        if not self.instantiations:
            return {"status": "running" if self.status in ("killed", "running") else self.status, "cycles": 0,
                    "run_id": self.run_id, "scenario_sha256": self.scenario_sha256}
        out: dict[str, Any] = {
            "scenario": self.scenario_name, "backend": self.backend, "seed": self.seed,
            "status": "running" if self.status == "killed" else self.status,
            "finished": self.status == "finished", "converged": self.converged, "winner": self.winner,
            "winner_alpha": None if self.winner_alpha is None else list(self.winner_alpha),
            "cycles": len(self.cycles), "instantiations": [list(a) for a in self.instantiations],
            "successful": list(self.successful), "trials": list(self.trials), "successes": list(self.successes),
            "probabilities": list(self.probabilities), "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s, "run_id": self.run_id, "scenario_sha256": self.scenario_sha256,
        }
        if self.error:
            out["error"] = self.error
        return out
