"""The one place a study reads a run directory.

Everything the sweep needs to know about ``DIR/runs/<cell-id>/`` — did the run finish,
with which resolved scenario, what did it log — comes from :func:`read_run`. The files
are those of DESIGN §6 (``summary.json``, ``events.jsonl``, ``scenario.toml``); a run the
sweep saw fail also has ``error.txt`` (the worker's traceback), written by
:func:`write_error`.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..runlog import ERROR_FILE, arrays_whole, read_error, write_error  # noqa: F401 (re-exported)


@dataclass
class RunRecord:
    """What a run directory says about its run."""

    path: Path
    status: str                         # finished | failed | incomplete (killed, running, never started, damaged)
    summary: dict[str, Any] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)
    scenario: dict[str, Any] | None = None   # the resolved scenario, with the run's seed and backend
    error: str = ""


def read_run(path: str | Path, events: bool = True) -> RunRecord:
    """Read the run directory ``path`` (which may not exist, or be half-written).

    The run's own files go through :func:`mmb_lite.runlog.read_run` (the one reader, which
    checks that they are one run); this adds the sweep's view: ``finished``, ``failed``
    (the run said so, or the sweep saw it fail: ``error.txt``) or ``incomplete`` (killed,
    interrupted, running, never started, or unreadable).
    """
    from ..runlog import RunDirError
    from ..runlog import read_run as read_rundir

    path = Path(path)
    error = read_error(path) if path.is_dir() and not path.is_symlink() else ""
    try:
        run = read_rundir(path, load_arrays=False)
    except (RunDirError, OSError):              # OSError: a directory this process may not read
        return RunRecord(path, "failed" if error else "incomplete", error=error)
    summary = run.summary
    if run.status == "finished" and not arrays_whole(path):
        status, error = "incomplete", "arrays.npz is damaged or missing"     # run again, not tabulated
    elif run.status == "finished":
        status = "finished"
    elif error or run.status == "failed":
        status = "failed"
        error = error or str(summary.get("error", "failed"))
    else:
        status = "incomplete"
    rec = RunRecord(path, status, summary, list(run.events) if events else [], error=error)
    try:
        scen = tomllib.loads(run.scenario_text)
    except tomllib.TOMLDecodeError:
        scen = None
    if scen is not None:
        # with the run's own seed and backend (a legacy scenario.toml kept the file's defaults)
        scen = _resolved_today(scen, path / "scenario.toml", summary.get("seed"), summary.get("backend"))
    rec.scenario = scen
    return rec


def _resolved_today(scen: dict[str, Any], source: Path, seed, backend) -> dict[str, Any] | None:
    """A run's scenario as today's code resolves it — what a sweep compares with its cell's
    :func:`~mmb_lite.study.spec.resolved_scenario`. A key added to mmb-lite since the run
    (absent from its scenario.toml) takes its default, which by the rule for new keys is the
    behaviour the run had. A scenario that no longer loads is returned as it was, so it
    matches no cell and its run is done again."""
    from ..errors import ScenarioError
    from ..scenario import from_dict
    from .spec import resolved_scenario

    try:
        return resolved_scenario(from_dict(scen, source=str(source)).to_dict(), seed, backend)
    except (ScenarioError, ValueError, TypeError, KeyError):
        if isinstance(scen.get("scenario"), dict):
            scen["scenario"] = {**scen["scenario"], "seed": seed, "backend": backend}
        return scen
