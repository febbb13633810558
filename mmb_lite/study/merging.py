"""Merging (``--merge SRC``) brings in the runs of the same study made elsewhere — other
parts run into another directory, another machine, another backend: before anything runs,
every cell not yet finished here whose ``SRC/runs/<cell>/`` is finished with the cell's
resolved scenario is copied in by :func:`mmb_lite.runlog.copy_run` (under the run's lock,
``summary.json`` last, so a reader never sees half a run). A run that is finished here is
never replaced, and a run directory a live process holds is left alone. SRC is only read.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Sequence

from .. import files
from ..errors import ScenarioError
from ..files import FileError
from .cells import Cell
from .rundirs import read_run
from .study_dir import read_study_json


def merge_sources(merge: Sequence[str | Path], name: str, out: Path) -> list[Path]:
    """The ``--merge`` directories, checked (study directories of the study ``name``, not
    ``out``) and each once; :class:`ScenarioError` for the first that is not."""
    sources: list[Path] = []
    for src in merge:
        flag = f"--merge {src}"
        if not str(src).strip():
            raise ScenarioError("--merge", "", "expected a study folder, got an empty string")
        if Path(src).is_symlink():
            raise FileError(flag, "is a symbolic link where a study folder belongs; name the folder itself")
        path = Path(os.path.abspath(src))
        if path == out:
            raise ScenarioError(flag, "", "is --out itself: expected another study directory to copy runs from")
        meta = read_study_json(path, flag)
        if meta is None or files.kind(path / "runs") != "folder":
            raise ScenarioError(flag, "", "expected a study directory written by mmb-lite sweep "
                                "(with study.json and runs/)")
        if meta.get("study") != name:
            raise ScenarioError(flag, "study", f"holds the study {meta.get('study')!r}, not {name!r}")
        if path not in sources:
            sources.append(path)
    return sources


def merge_plan(src: Path, runs: Path, cells: list[Cell]) -> list[Cell]:
    """The cells whose run is finished in ``src`` with the cell's resolved scenario and not
    finished in ``runs``: what :func:`merge_runs` tries to copy."""
    plan = []
    for c in cells:
        if read_run(runs / c.id).status == "finished":
            continue
        theirs = read_run(src / "runs" / c.id)
        if theirs.status == "finished" and theirs.scenario == c.resolved:
            plan.append(c)
    return plan


def merge_preview(src: Path, runs: Path, cells: list[Cell]) -> list[Cell]:
    """The cells of :func:`merge_plan` that :func:`merge_runs` would copy now (``--dry-run``:
    the same checks, nothing written)."""
    from ..runlog import check_copy

    ok = []
    for c in merge_plan(src, runs, cells):
        with contextlib.suppress(ScenarioError, OSError):
            if check_copy(src / "runs" / c.id, runs / c.id):
                ok.append(c)
    return ok


def merge_runs(src: Path, runs: Path, cells: list[Cell]) -> int:
    """Copy each run of :func:`merge_plan` from ``src`` into ``runs`` (:func:`mmb_lite.runlog.copy_run`:
    under the run's lock, ``summary.json`` last; a run finished here is kept); how many were
    copied. A run that cannot be copied (damaged, unreadable, held by a live process, a
    directory with other files) is left as it was, with a ``warning:`` line; the sweep runs
    that cell itself unless ``--tables-only``."""
    import sys

    from ..runlog import copy_run

    copied = 0
    for c in merge_plan(src, runs, cells):
        try:
            copied += copy_run(src / "runs" / c.id, runs / c.id)
        except (ScenarioError, OSError) as exc:         # RunDirError, FileError: one line naming the file
            why = str(exc) if isinstance(exc, ScenarioError) else (exc.strerror or str(exc))
            from ..errors import _oneline

            print(f"warning: --merge {_oneline(src)}: {c.id} not merged: {_oneline(why)}", file=sys.stderr)
    return copied
