"""A run's learning phases around sensor changes: how long learning took after each change.

A run whose sensors change has *learning phases*: the first from cycle 1, then one from
every cycle at which a change happened — the first cycle a fault of the run's scenario acts
(``start_cycle``, or the first cycle to end at or after ``start_time_s`` of simulated
time; ``scenarios/fault_recovery.toml``), or a cycle whose event carries ``sensor_change``
(a fault placed relative to convergence begins or ends there; ``scenarios/memory_dead.toml``,
``scenarios/memory_sink.toml``).

**When a phase has (re-)converged.** Given the phase's *suitable set* S (the instantiations
that lead to the target under the phase's sensors), at its first cycle after which some
p_k > ``stop_probability`` with k in S. A convergence carried over from before the change
counts when its instantiation is still in S: nothing had to be re-learnt (a detector dies,
the winner did not read it), and the phase converged in its first cycle. A convergence on
an instantiation outside S is no (re-)convergence; the phase goes on looking (its first
such winner is ``strayed``). Without suitable sets, a phase converges at its first cycle
after which some p_k > ``stop_probability`` *having been at or below it* at some cycle of
the phase, so that a convergence carried over from before the change does not count (the
first phase, from uniform p, needs no such drop). For each phase, :class:`Phase`:

* ``start``, ``end`` — its first and last cycle; ``change`` — what changed at ``start``
  (``["I1 dead"]``, ``["I1 begin"]``; None for the first phase);
* ``converged_cycle`` and ``winner`` (k, 1-based), None if the phase ended first;
* ``cycles`` — converged_cycle - start + 1, the learning cycles the phase took, the
  change's own cycle included. A phase that ended without converging is *censored*
  (``censored`` is True): ``cycles`` is then the cycles it was observed, end - start + 1,
  and all that is known is that it needed more (a right-censored time, as
  :func:`~mmb_lite.study.survival.kaplan_meier` takes it);
* ``outcomes`` — the critic's verdict in each of its cycles, in order: ``failures(n)`` are
  the failures among its first n cycles, the cost of the change when n is a fixed
  observation window (``protocol.stop_after_change_cycles``);
* ``trials``, ``successes`` — its evaluations and those the critic passed;
* ``previous_winner`` (the instantiation the learner was converged on when the change came,
  else the phase before's winner) and its trials and successes in this phase: does the old
  winner fail after the change?
* ``suitable`` — True if the phase converged into its suitable set, False if it converged
  only outside it, None without sets or without any convergence.

Comparing the phases of many runs — the arms of a study, their Kaplan-Meier medians,
log-rank tests and failures — is :mod:`mmb_lite.study.phase_report`.

Usage::

    python -m mmb_lite.study.phases RUN_DIR [RUN_DIR ...] [--suitable 2,4,5 4,5,7]
    python -m mmb_lite.study.phases --study STUDY_DIR [--by KEY] [--suitable ...] [--figure PNG]

The first prints one JSON object per run (its phases); the second the study's Markdown
table, one row per part and value of ``--by`` (default ``protocol.after_change``), and
with ``--figure`` its figure.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

from ..errors import ScenarioError
from ..record import Cycle


@dataclass(frozen=True)
class Phase:
    """One learning phase of a run (see the module docstring)."""

    start: int
    end: int
    change: list[str] | None = None
    converged_cycle: int | None = None
    winner: int | None = None
    trials: int = 0
    successes: int = 0
    previous_winner: int | None = None
    previous_winner_trials: int = 0
    previous_winner_successes: int = 0
    suitable: bool | None = None
    outcomes: tuple[bool, ...] = ()
    strayed: int | None = None

    @property
    def censored(self) -> bool:
        """True if the phase ended without (re-)converging: :attr:`cycles` is then the cycles
        it was observed, and it needed more."""
        return self.converged_cycle is None

    @property
    def cycles(self) -> int:
        """Cycles to (re-)convergence, the change's own included; censored, the cycles observed."""
        return self.end - self.start + 1 if self.converged_cycle is None else self.converged_cycle - self.start + 1

    def failures(self, window: int) -> int:
        """The critic's failures among the phase's first ``window`` cycles."""
        return sum(not s for s in self.outcomes[:window])

    def to_dict(self) -> dict[str, Any]:
        return asdict(self) | {"cycles": self.cycles, "censored": self.censored}


@dataclass
class RunPhases:
    """The phases of one run directory."""

    run: str
    seed: Any
    cycles: int                 #: the run's complete cycles
    scenario: dict[str, Any]    #: the run's resolved scenario (every key, defaults included)
    phases: list[Phase] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"run": self.run, "seed": self.seed, "cycles": self.cycles,
                "after_change": self.scenario["protocol"]["after_change"],
                "learner": self.scenario["learner"]["plugin"],
                "phases": [p.to_dict() for p in self.phases]}


def changes(cycles: Sequence[Cycle], sensors: Sequence = ()) -> dict[int, list[str]]:
    """Cycle -> what changed at its start: each fault of ``sensors`` (a scenario's
    ``[[sensors]]``) placed at a fixed cycle or time ("I1 dead"), and each cycle's
    ``sensor_change`` ("I1 begin", "I1 end"). A fault active from the first reading is no
    change; one that never acted in the run is none either."""
    out: dict[int, list[str]] = {}
    ends, t = [], 0.0
    for c in cycles:                     # the simulated time at the end of each cycle
        t += c.sim_time_s
        ends.append((c.cycle, t))
    for s in sensors:
        for f in s.faults:
            if f.after_convergence_cycles >= 0 or (f.start_cycle == 1 and f.start_time_s == 0):
                continue                 # placed by convergence (in the events), or there from the start
            first = next((c for c, end in ends if c >= f.start_cycle and end >= f.start_time_s), None)
            if first is not None and first > 1:
                out.setdefault(first, []).append(f"{s.chemical} {f.kind}")
    for c in cycles:
        if c.sensor_change:
            out.setdefault(c.cycle, []).extend(c.sensor_change)
    return dict(sorted(out.items()))


def phases(cycles: Sequence[Cycle], stop_probability: float = 0.9,
           suitable: Sequence[Sequence[int] | None] | None = None, sensors: Sequence = ()) -> list[Phase]:
    """The learning phases of one run's cycles (:attr:`Run.cycles <mmb_lite.record.Run.cycles>`;
    see the module docstring); ``suitable``: the suitable set of each phase, k 1-based (None,
    or None for a phase: the rule without sets); ``sensors``: the run's ``[[sensors]]``."""
    last = cycles[-1].cycle if cycles else 0
    starts = [(1, None)] + [(c, what) for c, what in changes(cycles, sensors).items() if c > 1]
    out: list[Phase] = []
    for j, (start, change) in enumerate(starts):
        end = starts[j + 1][0] - 1 if j + 1 < len(starts) else last
        mine = [c for c in cycles if start <= c.cycle <= end]
        sj = suitable[j] if suitable is not None and j < len(suitable) else None
        into = None if sj is None else set(sj)
        converged, winner, strayed, left = None, None, None, start == 1
        for c in mine:
            top = max(c.probabilities)
            k = 1 + c.probabilities.index(top)
            if top <= stop_probability:
                left = True
            elif into is None:
                if left:
                    converged, winner = c.cycle, k
                    break
            elif k in into:
                converged, winner = c.cycle, k
                break
            elif left and strayed is None:
                strayed = k                      # converged, but outside the phase's suitable set
        previous = _winner_at_change(cycles, start, stop_probability, out[-1] if out else None)
        old = [c for c in mine if c.k == previous]
        hit = None if into is None else True if converged is not None else False if strayed is not None else None
        out.append(Phase(start, end, change, converged, winner, len(mine), sum(c.success for c in mine),
                         previous, len(old), sum(c.success for c in old), hit,
                         tuple(bool(c.success) for c in mine), strayed))
    return out


def _winner_at_change(cycles: Sequence[Cycle], start: int, stop_probability: float, before: Phase | None) -> int | None:
    """The instantiation the learner was converged on when the phase from ``start`` began
    (some p_k > stop after the cycle before); otherwise the phase before's winner (or the
    one it strayed to). None for the first phase."""
    if before is None:
        return None
    last = next((c for c in cycles if c.cycle == start - 1), None)
    if last is not None and max(last.probabilities) > stop_probability:
        return 1 + last.probabilities.index(max(last.probabilities))
    return before.winner if before.winner is not None else before.strayed


def run_phases(run_dir: str | Path, suitable: Sequence[Sequence[int] | None] | None = None) -> RunPhases:
    """The phases of the run directory ``run_dir`` (read with :func:`mmb_lite.read_run`)."""
    from ..runlog import read_run

    run = read_run(run_dir, load_arrays=False)
    sc = run.scenario()
    return RunPhases(str(run_dir), run.seed, len(run.cycles), sc.to_dict(),
                     phases(run.cycles, sc.learner.stop_probability, suitable, sc.sensors))


def parse_suitable(texts: Sequence[str]) -> list[list[int]]:
    """``["2,5,6", "1,7,8"]`` -> ``[[2, 5, 6], [1, 7, 8]]``."""
    return [[int(k) for k in s.split(",")] for s in texts]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mmb_lite.study.phases", description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="*", help="run directories")
    ap.add_argument("--study", default=None, help="a study's directory: print its Markdown table")
    ap.add_argument("--by", default="protocol.after_change",
                    help="with --study: the scenario key whose values are the arms compared (default protocol.after_change)")
    ap.add_argument("--figure", default=None, help="with --study: also write this figure (PNG)")
    ap.add_argument("--suitable", nargs="*", default=None, help="suitable set of each phase, e.g. 2,4,5 4,5,7")
    args = ap.parse_args(argv)
    try:
        suitable = None if args.suitable is None else parse_suitable(args.suitable)
    except ValueError:
        ap.error(f"--suitable: expected sets of k like 2,5,6, got {' '.join(args.suitable)}")
    try:
        if args.study:
            from .phase_report import figure, study_arms, summary_markdown

            arms = study_arms(args.study, suitable, args.by)
            print(summary_markdown(arms, args.by), end="")
            if args.figure:
                print(f"\nwrote {figure(arms, args.figure, Path(args.study).name, args.by)}")
            return 0
        if not args.runs:
            ap.error("give run directories or --study")
        for r in args.runs:
            print(json.dumps(run_phases(r, suitable).to_dict()))
    except ScenarioError as exc:             # a path that is not a run or a study, a bad --by
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0

if __name__ == "__main__":
    raise SystemExit(main())
