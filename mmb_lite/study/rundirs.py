"""The one place a study reads a run directory.

Everything the sweep needs to know about ``DIR/runs/<cell-id>/`` — did the run finish,
with which resolved scenario, what did it log — comes from :func:`read_run`. The files
are those of DESIGN §6 (``summary.json``, ``events.jsonl``, ``scenario.toml``); a run the
sweep saw fail also has ``error.txt`` (the worker's traceback), written by
:func:`write_error`.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..runlog import atomic_write

ERROR_FILE = "error.txt"


@dataclass
class RunRecord:
    """What a run directory says about its run."""

    path: Path
    status: str                         # finished | failed | incomplete (killed, running, or never started)
    summary: dict[str, Any] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)
    scenario: dict[str, Any] | None = None   # the resolved scenario, with the run's seed and backend
    error: str = ""


def read_run(path: str | Path, events: bool = True) -> RunRecord:
    """Read the run directory ``path`` (which may not exist, or be half-written)."""
    path = Path(path)
    summary = _json(path / "summary.json")
    error = ""
    if (path / ERROR_FILE).is_file():
        text = (path / ERROR_FILE).read_text(encoding="utf-8", errors="replace").strip().splitlines()
        error = text[-1] if text else "failed"
    if summary is None:
        return RunRecord(path, "failed" if error else "incomplete", error=error)
    if summary.get("status") == "finished" or summary.get("finished") is True:
        status = "finished"
    elif error or summary.get("error") or summary.get("status") == "failed":
        status = "failed"
        error = error or str(summary.get("error", "failed"))
    else:
        status = "incomplete"
    rec = RunRecord(path, status, summary, error=error)
    if events and (path / "events.jsonl").is_file():
        with open(path / "events.jsonl", encoding="utf-8") as fh:
            for line in fh:
                try:
                    rec.events.append(json.loads(line))
                except json.JSONDecodeError:     # a line cut by a kill: the cycle was in flight
                    break
    try:
        scen = tomllib.loads((path / "scenario.toml").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        scen = None
    if scen is not None and isinstance(scen.get("scenario"), dict):
        # the run's own seed and backend (today's scenario.toml keeps the file's defaults)
        scen["scenario"] = {**scen["scenario"], "seed": summary.get("seed"), "backend": summary.get("backend")}
    rec.scenario = scen
    return rec


def write_error(path: str | Path, text: str) -> None:
    """Record why the run in ``path`` failed (a sweep-owned file beside the run's own)."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    atomic_write(path / ERROR_FILE, text.encode("utf-8"))


def _json(path: Path) -> dict | None:
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) else None
