"""What a study's worker does with a cell: :func:`run_cell` runs it into its run directory
(the same :class:`~mmb_lite.experiment.Experiment` as ``mmb-lite run``) and returns a small
outcome record; :func:`lost` is the outcome of a run whose worker died under it."""

from __future__ import annotations

import contextlib
import os
import socket
import time
import traceback
from pathlib import Path

from ..errors import ScenarioError


def run_cell(task: dict) -> dict:
    """Run one cell in this process; never raises for a failed run (it is an outcome)."""
    from ..experiment import Experiment
    from ..runlog import clear_error, write_error
    from ..scenario import loads

    t0 = time.perf_counter()
    out = Path(task["out"])
    # A stale run of this cell (killed, interrupted, failed) is replaced as a whole by the
    # run's own writer, which refuses a directory a live run holds; the sweep's own record
    # of an earlier failure goes first.
    with contextlib.suppress(OSError, ScenarioError):
        clear_error(out)
    outcome = {"id": task["id"], "host": socket.gethostname(), "pid": os.getpid(), "status": "finished",
               "error": "", "run_wall_s": 0.0}
    try:
        sc = loads(task["text"], source=task["source"], overrides=task["overrides"])
        exp = Experiment(sc, backend=task["backend"], seed=task["seed"])
        t1 = time.perf_counter()
        exp.run(out=str(out), quiet=True)
        outcome["run_wall_s"] = time.perf_counter() - t1
    except Exception as exc:            # noqa: BLE001 -- a failed run is recorded, the study goes on
        outcome["status"] = "failed"
        outcome["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0]
        with contextlib.suppress(OSError):     # an unwritable --out: the table still records it
            write_error(out, traceback.format_exc())
    outcome["cell_wall_s"] = time.perf_counter() - t0
    return outcome


def lost(task: dict, why: str) -> dict:
    """The outcome of a run whose worker died under it."""
    return {"id": task["id"], "host": "", "pid": 0, "status": "failed", "error": why,
            "run_wall_s": 0.0, "cell_wall_s": 0.0}
