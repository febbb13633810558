"""What a run directory holds: its files' names, the statuses its summary says, the
arrays of a cycle (``cycles/NNNNNN.npz``) and of the whole run (``arrays.npz``), and the
error every reader and writer raises, :class:`RunDirError`."""

from __future__ import annotations

import re
import secrets
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..files import FileError, Folder
from ..record import Cycle

#: the statuses summary.json says; :func:`read_run` adds ``killed`` (:data:`mmb_lite.record.STATUSES`)
STATUSES = ("running", "finished", "interrupted", "failed")
SCENARIO_HEADER = "# mmb-lite run "
RUN_FILES = ("summary.json", "scenario.toml", "events.jsonl", "arrays.npz")
ERROR_FILE = "error.txt"
CYCLE_FILE = re.compile(r"\d{6}\.npz")
RUN_ID = re.compile(r"\d{8}T\d{6}Z-[0-9a-f]{6}")
ARRAY_KEYS = ("k", "success", "start", "sim_time", "path", "input_weights", "output_weights", "amplitudes")
MAX_CYCLES = 1_000_000
MAX_EVENT_BYTES = 2**20         # one events.jsonl line (a cycle's event is a few hundred bytes)
#: the figures a run draws into its own directory (``--plots``, ``plot``, ``animate``) and
#: the sweep's error record: the only outputs a replacement deletes, and only while the
#: manifest vouches for their content and kind (a forged manifest cannot name a user's file)
DRAWN = {"probabilities.png": "a figure", "trajectories.png": "a figure", "motor_map.png": "a figure",
         "learning.gif": "an animation", "learning.mp4": "an animation", ERROR_FILE: "an error record"}
DRAWN_KINDS = ("a figure", "an animation")


class RunDirError(FileError):
    """A run directory that cannot be written or read: one line naming it and why."""


def bad(where: str | Path, what: str) -> RunDirError:
    """The :class:`RunDirError` of a directory that is not a readable run."""
    return RunDirError(where, f"not a readable run directory: {what}")


def dumps(obj: Any, indent: int | None = None) -> str:
    import json

    def default(o: Any) -> Any:
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        raise TypeError(f"not JSON serialisable: {type(o).__name__}")
    return json.dumps(obj, default=default, indent=indent)


def new_run_id() -> str:
    """``20261214T070102Z-3fa9c1``: the UTC start time and six random hex digits."""
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()) + "-" + secrets.token_hex(3)


def cycle_name(cycle: int) -> str:
    """``000012.npz``: the file of cycle 12 in ``cycles/``."""
    return f"{cycle:06d}.npz"


def open_folder(path: str | Path, label: str, create: bool = False) -> Folder:
    """The run directory ``path`` opened (:class:`~mmb_lite.files.Folder`); a
    :class:`~mmb_lite.files.FileError` becomes :class:`RunDirError`."""
    try:
        return Folder.open(path, create=create, label=label)
    except FileError as exc:
        raise RunDirError(label, exc.expected) from None


# --------------------------------------------------------------------------- the records of a cycle

def event_record(run_id: str, r: Cycle) -> dict:
    """The events.jsonl line of a :class:`~mmb_lite.record.Cycle` (:meth:`Cycle.as_event
    <mmb_lite.record.Cycle.as_event>`)."""
    return r.as_event(run_id)


def cycle_arrays(r: Cycle) -> dict[str, np.ndarray]:
    """The arrays of one cycle, as its cycles/NNNNNN.npz stores them."""
    out = {
        "k": np.array(r.k, dtype=int),
        "success": np.array(r.success, dtype=bool),
        "start": np.asarray(r.start, dtype=float),
        "sim_time": np.array(r.sim_time_s, dtype=float),
        "path": np.asarray(r.path, dtype=float).reshape(-1, 2),
    }
    if r.input_weights is not None:
        out["input_weights"] = np.asarray(r.input_weights)
        out["output_weights"] = np.asarray(r.output_weights)
        if r.amplitudes is not None:
            out["amplitudes"] = np.asarray(r.amplitudes)
    return out


def merge_arrays(per_cycle: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The arrays.npz layout from per-cycle arrays (what the figures read)."""
    rs = per_cycle
    out = {
        "k": np.array([int(r["k"]) for r in rs], dtype=int),
        "success": np.array([bool(r["success"]) for r in rs], dtype=bool),
        "start": np.array([r["start"] for r in rs], dtype=float).reshape(-1, 3),
        "sim_time": np.array([float(r["sim_time"]) for r in rs], dtype=float),
        "path_lengths": np.array([len(r["path"]) for r in rs], dtype=int),
        "paths": np.concatenate([r["path"] for r in rs]) if rs else np.zeros((0, 2)),
    }
    if rs and "input_weights" in rs[0]:
        out["input_weights"] = np.stack([r["input_weights"] for r in rs])
        out["output_weights"] = np.stack([r["output_weights"] for r in rs])
        if all("amplitudes" in r for r in rs):
            out["amplitudes"] = np.stack([r["amplitudes"] for r in rs])
    return out


def split_paths(arrays: dict[str, np.ndarray]) -> list[np.ndarray]:
    """The evaluation path of each cycle, (n, 2) each, from the arrays.npz layout."""
    ends = np.cumsum(arrays["path_lengths"])
    return np.split(arrays["paths"], ends[:-1]) if len(ends) else []
