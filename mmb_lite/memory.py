"""Learning phases of a run whose sensors change after convergence (the paper's memory).

A run of a memory scenario (e.g. ``scenarios/memory_sink.toml``) has learning phases
separated by sensor changes: the first from cycle 1, then one from every cycle whose
event carries ``sensor_change``. A phase *re-converges* at the first cycle, from its
change on, after which some p_k > ``stop_probability`` — having been at or below it
at some cycle of the phase (so a convergence carried over from before the change does not
count). For each phase this module reports:

* ``start`` — the cycle of the change (1 for the first phase), ``change`` its description;
* ``converged_cycle``, ``winner`` (k, 1-based) and ``cycles`` = converged_cycle - start + 1,
  the learning cycles the phase took, the change's own cycle included; None if the run
  ended first;
* ``suitable`` — whether the winner is in the phase's suitable set, when one is given;
* ``previous_winner`` and its ``previous_winner_trials`` / ``previous_winner_successes`` in
  this phase (after a change: does the old winner fail?).

Usage::

    python -m mmb_lite.memory RUN_DIR [RUN_DIR ...] [--suitable 2,5,6 1,7,8 2,5,6]

prints one JSON object per run (its phases).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Sequence

from .runlog import read_events
from .scenario import load


def phases(events: Sequence[dict], stop_probability: float = 0.9,
           suitable: Sequence[Sequence[int]] | None = None) -> list[dict]:
    """The learning phases of one run's events (see the module docstring)."""
    starts = [(1, None)] + [(e["cycle"], e["sensor_change"]) for e in events if e.get("sensor_change")]
    out = []
    for j, (start, change) in enumerate(starts):
        end = starts[j + 1][0] if j + 1 < len(starts) else None
        left = start == 1
        ph = {"start": start, "change": change, "converged_cycle": None, "winner": None, "cycles": None}
        for e in events:
            if e["cycle"] < start or (end is not None and e["cycle"] >= end):
                continue
            top = max(e["probabilities"])
            if top <= stop_probability:
                left = True
            elif left:
                ph["converged_cycle"] = e["cycle"]
                ph["winner"] = 1 + e["probabilities"].index(top)
                ph["cycles"] = e["cycle"] - start + 1
                break
        previous = out[-1]["winner"] if out else None
        if previous is not None:                  # how the old winner fared after the change
            tried = [e for e in events if e["cycle"] >= start and (end is None or e["cycle"] < end) and e["k"] == previous]
            ph["previous_winner"] = previous
            ph["previous_winner_trials"] = len(tried)
            ph["previous_winner_successes"] = sum(bool(e["success"]) for e in tried)
        if suitable is not None and j < len(suitable):
            ph["suitable"] = None if ph["winner"] is None else ph["winner"] in suitable[j]
        out.append(ph)
    return out


def run_phases(run_dir: str | Path, suitable: Sequence[Sequence[int]] | None = None) -> dict:
    run_dir = Path(run_dir)
    sc = load(run_dir / "scenario.toml")
    events = read_events(run_dir)
    return {"run": str(run_dir), "seed_cycles": len(events), "after_change": sc.protocol.after_change,
            "learner": sc.learner.plugin,
            "phases": phases(events, sc.learner.stop_probability, suitable)}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mmb_lite.memory", description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="run directories")
    ap.add_argument("--suitable", nargs="*", default=None,
                    help="suitable set of each phase, e.g. 2,5,6 1,7,8 2,5,6")
    args = ap.parse_args(argv)
    suitable = None if args.suitable is None else [[int(k) for k in s.split(",")] for s in args.suitable]
    for r in args.runs:
        print(json.dumps(run_phases(r, suitable)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
