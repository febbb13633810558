"""Reading a run directory: :func:`read_run`, the one reader every command, study and
lesson goes through, returning a typed :class:`~mmb_lite.record.Run` after checking that
the files are one run (:mod:`.checks`)."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Iterable

import numpy as np

from .. import files
from ..files import Folder, MissingFile, FileError, sha256
from ..record import Cycle, Run
from .checks import (check_agreement, check_arrays_agree, check_cycle_arrays, check_cycles_alike, check_merged_arrays,
                     check_summary, read_event_lines)
from .layout import (ARRAY_KEYS, MAX_CYCLES, RUN_ID, SCENARIO_HEADER, STATUSES, RunDirError, bad, cycle_name,
                     merge_arrays, open_folder, split_paths)


def read_run(path: str | Path, load_arrays: bool = True) -> Run:
    """Read a run directory, checking that its files are one run; raise :class:`RunDirError`
    (one line, exit 2 in the CLI) for a missing, corrupt, truncated, mixed or edited
    directory, a link or special file where a file of it belongs, or a file over its bound.

    Returns a :class:`~mmb_lite.record.Run` with its complete cycles
    (:class:`~mmb_lite.record.Cycle`, k 1-based), the summary's outcome as typed fields,
    ``arrays`` (the arrays.npz layout: ``k``, ``success``, ``start``, ``sim_time``,
    ``path_lengths``, ``paths``, ``input_weights``, ``output_weights``, ``amplitudes``; each
    cycle's path and Motor Map also on its :class:`~mmb_lite.record.Cycle`) unless ``load_arrays`` is False,
    and ``scenario_text`` (the resolved TOML). ``status`` is the summary's (running,
    finished, interrupted, failed), except that a run whose summary says running while no
    live process holds its lock is ``killed``. Every field is checked for its type and range.
    """
    path = Path(path)
    if files.kind(path) == "missing":
        raise RunDirError(path, "no such run directory")
    with open_folder(path, str(path)) as folder:
        return read_folder(folder, load_arrays)


def read_folder(folder: Folder, load_arrays: bool, raw: dict[str, bytes] | None = None) -> Run:
    """:func:`read_run` of an open folder; with ``raw``, the bytes of every file read are kept in it."""
    where = folder.label
    keep = raw if raw is not None else {}

    def read(name: str, limit: int) -> bytes:
        try:
            b = folder.read(name, limit)
        except MissingFile:
            raise
        except FileError as exc:
            raise bad(where, f"{name} {exc.expected}") from None
        if raw is not None:
            keep[name] = b
        return b

    try:
        summary = files.loads_json(read("summary.json", files.MAX_JSON_BYTES), folder.where("summary.json"))
    except MissingFile:
        raise RunDirError(where, "not a run directory (no summary.json)") from None
    except FileError as exc:
        raise bad(where, f"summary.json {exc.expected}") from None
    if not isinstance(summary, dict):
        raise bad(where, "summary.json is not a JSON object")
    run_id, status, cycles = summary.get("run_id"), summary.get("status"), summary.get("cycles")
    if not isinstance(run_id, str) or not RUN_ID.fullmatch(run_id) or status not in STATUSES:
        raise bad(where, "summary.json has no valid status and run_id")
    if isinstance(cycles, bool) or not isinstance(cycles, int) or not 0 <= cycles <= MAX_CYCLES:
        raise bad(where, f"summary.json: cycles = {files.short(cycles)}")
    digest = summary.get("scenario_sha256")
    if not isinstance(digest, str) or not re.fullmatch(r"[0-9a-f]{64}", digest):
        raise bad(where, "summary.json has no scenario digest (scenario_sha256)")
    full = not (status == "running" and cycles == 0)
    if full:
        check_summary(summary, where)
    live = False
    if status == "running":
        live = folder.held() and folder.lock_record().get("pid") != os.getpid()
        if not live:
            status = "killed"

    try:
        scenario_text = read("scenario.toml", files.MAX_TEXT_BYTES).decode("utf-8")
    except MissingFile:
        raise bad(where, "scenario.toml is missing") from None
    except UnicodeDecodeError:
        raise bad(where, "scenario.toml is not UTF-8 text") from None
    first, _, body = scenario_text.partition("\n")
    if first != SCENARIO_HEADER + run_id:
        raise bad(where, f"scenario.toml belongs to another run ({files.short(first)}, summary says {run_id!r})")
    if sha256(body.encode("utf-8")) != digest:
        raise bad(where, "scenario.toml is not the scenario the run was started with (edited since: "
                          "its digest differs from the summary's)")

    try:
        events = read_event_lines(read("events.jsonl", files.MAX_TEXT_BYTES), where, cycles, run_id,
                                   len(summary.get("instantiations") or []) if full else 0)
    except MissingFile:
        raise bad(where, "events.jsonl is missing") from None
    if full:
        check_agreement(summary, events, body, where)

    arrays: dict[str, np.ndarray] = {}
    last_state = None
    if load_arrays:
        if status == "finished":
            try:
                arrays = _load_merged(folder, read("arrays.npz", files.MAX_NPZ_BYTES), run_id)
            except MissingFile:
                raise bad(where, "arrays.npz is missing") from None
        else:
            per = []
            for c in range(1, cycles + 1):
                data, last_state = load_cycle(folder, c, run_id)
                per.append(data)
            check_cycles_alike(per, where)
            arrays = merge_arrays(per)
        if len(arrays["k"]) != cycles:
            raise bad(where, f"arrays hold {len(arrays['k'])} cycles, summary.json {cycles}")
        check_arrays_agree(arrays, events, where)
    elif cycles and status != "finished":
        _, last_state = load_cycle(folder, cycles, run_id)
    if status != "finished" and cycles and last_state is None:
        raise bad(where, f"cycles/{cycle_name(cycles)} holds no saved state")
    paths = split_paths(arrays) if arrays else [None] * len(events)
    return Run(
        path=folder.path, run_id=run_id, status=status, scenario_name=summary.get("scenario"),
        backend=summary.get("backend"), seed=summary.get("seed"),
        cycles=tuple(Cycle.from_event(e, arrays or None, i, paths[i]) for i, e in enumerate(events)),
        instantiations=tuple(tuple(a) for a in summary.get("instantiations") or ()),
        converged=bool(summary.get("converged")), winner=summary.get("winner"),
        winner_alpha=None if summary.get("winner_alpha") is None else tuple(summary["winner_alpha"]),
        successful=tuple(summary.get("successful") or ()), trials=tuple(summary.get("trials") or ()),
        successes=tuple(summary.get("successes") or ()),
        probabilities=tuple(float(v) for v in summary.get("probabilities") or ()),
        sim_time_s=float(summary.get("sim_time_s", 0.0)), wall_time_s=float(summary.get("wall_time_s", 0.0)),
        error=summary.get("error"), scenario_sha256=digest, scenario_text=scenario_text, arrays=arrays,
        last_state=last_state, live=live)


def load_cycle(folder: Folder, cycle: int, run_id: str) -> tuple[dict[str, np.ndarray], str | None]:
    """The arrays of ``cycles/NNNNNN.npz`` and the state saved with them (None if none)."""
    name = cycle_name(cycle)
    try:
        with folder.sub("cycles") as cyc:
            data = cyc.read_npz(name)
    except MissingFile:
        raise bad(folder.label, f"cycles/{name} is missing (the run is truncated)") from None
    except FileError as exc:
        raise bad(folder.label, f"cycles/{name}: {exc.expected}") from None
    if str(data.get("run_id", "")) != run_id:
        raise bad(folder.label, f"cycles/{name} belongs to another run, not {run_id!r}")
    state = data.pop("state", None)
    state = str(state) if state is not None and state.shape == () and state.dtype.kind == "U" else None
    data.pop("run_id", None)
    missing = [k for k in ARRAY_KEYS[:5] if k not in data]
    if missing:
        raise bad(folder.label, f"cycles/{name} lacks {', '.join(missing)}")
    try:
        check_cycle_arrays(data)
    except ValueError as exc:
        raise bad(folder.label, f"cycles/{name}: {exc}") from None
    return data, state


def _load_merged(folder: Folder, raw: bytes, run_id: str) -> dict[str, np.ndarray]:
    where = folder.label
    try:
        arrays = files.load_npz(raw, folder.where("arrays.npz"))
    except FileError as exc:
        raise bad(where, f"arrays.npz {exc.expected}") from None
    rid = arrays.pop("run_id", None)
    if rid is None or str(rid) != run_id:
        raise bad(where, "arrays.npz belongs to another run")
    check_merged_arrays(arrays, where)
    return arrays


def arrays_whole(path: str | Path) -> bool:
    """True if ``path/arrays.npz`` is a regular file and a whole zip archive with arrays in
    it (its central directory read, not its data: cheap enough for every run of a study)."""
    import zipfile

    try:
        with open_folder(path, str(path)) as folder, folder.open_read("arrays.npz") as fh, zipfile.ZipFile(fh) as z:
            return bool(z.namelist())
    except (FileError, OSError, zipfile.BadZipFile, ValueError):
        return False


def read_events(path: str | Path) -> list[dict]:
    """The complete cycles' events, as events.jsonl holds them (through :func:`read_run`)."""
    return read_run(path, load_arrays=False).event_records()


def read_summary(path: str | Path) -> dict:
    """The summary, as summary.json holds it (through :func:`read_run`)."""
    return read_run(path, load_arrays=False).summary_record()


def strip_wall_times(events: Iterable[dict]) -> list[dict]:
    """Events without their wall-clock fields and run id (for determinism comparisons)."""
    return [{k: v for k, v in e.items() if not k.startswith("wall") and k != "run_id"} for e in events]
