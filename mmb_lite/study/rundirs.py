"""The one place a study reads a run directory: a cell's run, as the sweep sees it.

Everything the sweep needs to know about ``DIR/runs/<cell-id>/`` — did the run finish,
with which resolved scenario, what did it log — comes from :func:`read_run`, a thin use of
:func:`mmb_lite.read_run` (the one reader; docs/run-directory.md). A run the sweep saw fail
also has ``error.txt`` (the worker's traceback), written by :func:`write_error`.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..record import MISSING, Run
from ..runlog import ERROR_FILE, arrays_whole, read_error, write_error  # noqa: F401 (re-exported)


@dataclass
class CellRun:
    """What a study's cell directory holds: its :class:`~mmb_lite.record.Run` (None if it
    holds no readable run) and the sweep's view of it.

    ``status`` is the run's (:data:`mmb_lite.record.STATUSES`: running, finished,
    interrupted, failed, killed), ``failed`` also when the sweep saw the run fail
    (``error.txt``, kept in ``error``), and ``missing`` when the cell holds no readable run
    (never started, damaged, unreadable, or finished with a damaged ``arrays.npz``). Only a
    ``finished`` cell is tabulated and kept; every other is run again.
    """

    path: Path
    status: str
    run: Run | None = None
    scenario: dict[str, Any] | None = None   # the resolved scenario, with the run's seed and backend
    error: str = ""


def read_run(path: str | Path) -> CellRun:
    """Read the cell directory ``path`` (which may not exist, or be half-written).

    The run's own files go through :func:`mmb_lite.runlog.read_run` (which checks that they
    are one run); this adds the sweep's ``error.txt`` and the status ``missing`` (see
    :class:`CellRun`). The run's cycles are always read (its reader checks every event line).
    """
    from ..runlog import RunDirError
    from ..runlog import read_run as read_rundir

    path = Path(path)
    error = read_error(path) if path.is_dir() and not path.is_symlink() else ""
    try:
        run = read_rundir(path, load_arrays=False)
    except (RunDirError, OSError):              # OSError: a directory this process may not read
        return CellRun(path, "failed" if error else MISSING, error=error)
    if run.status == "finished" and not arrays_whole(path):
        status, error = MISSING, "arrays.npz is damaged or missing"        # run again, not tabulated
    elif run.status == "finished":
        status = "finished"
    elif error or run.status == "failed":
        status = "failed"
        error = error or (run.error or "failed")
    else:
        status = run.status                     # running, interrupted or killed
    try:
        scen = tomllib.loads(run.scenario_text)
    except tomllib.TOMLDecodeError:
        scen = None
    if scen is not None:
        scen = _resolved_today(scen, path / "scenario.toml", run.seed, run.backend)
    return CellRun(path, status, run, scen, error)


def _resolved_today(scen: dict[str, Any], source: Path, seed, backend) -> dict[str, Any] | None:
    """A run's scenario as today's code resolves it — what a sweep compares with its cell's
    :func:`~mmb_lite.study.cells.resolved_scenario`. A key added to mmb-lite since the run
    (absent from its scenario.toml) takes its default, which by the rule for new keys is the
    behaviour the run had. A scenario that no longer loads is returned as it was, so it
    matches no cell and its run is done again."""
    from ..errors import ScenarioError
    from ..scenario import from_dict
    from .cells import resolved_scenario

    try:
        return resolved_scenario(from_dict(scen, source=str(source)).to_dict(), seed, backend)
    except (ScenarioError, ValueError, TypeError, KeyError):
        if isinstance(scen.get("scenario"), dict):
            scen["scenario"] = {**scen["scenario"], "seed": seed, "backend": backend}
        return scen
