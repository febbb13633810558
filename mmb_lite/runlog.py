"""The run directory (docs/run-directory.md): what a run leaves behind, and the one reader.

A run directory holds one run, identified by its *run id*, which every file carries::

    summary.json      the outcome so far, written first and rewritten atomically after every
                      cycle: ``status`` (running, finished, interrupted, failed), ``cycles``
                      (the last complete cycle), ``scenario_sha256`` (the digest of the
                      resolved scenario the run was started with), ``error`` for a failed run
    scenario.toml     the fully resolved scenario actually run (seed, backend, every
                      override); first line ``# mmb-lite run <run id>``; runs again as it is
    events.jsonl      one JSON object per learning cycle, appended and flushed per cycle
    cycles/NNNNNN.npz the arrays of cycle NNNNNN (evaluation path, start, trained Motor Map)
                      and the state at its end (:mod:`mmb_lite.checkpoint`); while the run
                      lives, and after a kill
    arrays.npz        all cycles' arrays merged, written when the run ends (then cycles/
                      goes once the run has finished)
    error.txt         why a study's worker saw the run fail (a sweep's cells only)
    .lock             pid, host and run id of the process writing the directory
    .mmb-lite-written the figures drawn into it and their digests (:mod:`mmb_lite.files`)

**The commit rule.** A cycle is complete when ``summary.json`` says so. A cycle is written
in the order cycle file, event line, summary, so after a kill at any instant the files
parse and the summary names the last cycle whose event and arrays are all on disk; an
event line or cycle file beyond it belongs to the cycle in flight and is ignored by
:func:`read_run` (and removed by ``--resume``).

**Ownership.** Every file operation goes through :mod:`mmb_lite.files` (no link is
followed, reads are bounded). :class:`RunWriter` writes only into a directory that is new,
empty, or holds an earlier run that is not live; such a run is replaced as a whole — its
summary goes first (from then on the directory holds no run), then its layout files and
the figures whose digests the manifest holds — and only when everything in the directory
is one of those: a directory with any other file is refused, naming it, before anything is
deleted. While a run lives, ``.lock`` is held with ``flock``; a second writer gets
:class:`RunDirError` naming the process that holds it; a lock left by a killed process is
not held by anyone and is taken over. ``--resume`` continues only the run that was started
there: the scenario's digest must match the summary's.

Everything that reads a run directory (``plot``, ``animate``, studies, lessons) goes
through :func:`read_run`, which checks every field it returns.
"""

from __future__ import annotations

import math
import os
import re
import secrets
import time
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from . import files
from .files import LOCK, MANIFEST, FileError, Folder, MissingFile, npz_bytes, sha256
from .record import Cycle, Run

#: the statuses summary.json says; :func:`read_run` adds ``killed`` (:data:`mmb_lite.record.STATUSES`)
STATUSES = ("running", "finished", "interrupted", "failed")
SCENARIO_HEADER = "# mmb-lite run "
RUN_FILES = ("summary.json", "scenario.toml", "events.jsonl", "arrays.npz")
ERROR_FILE = "error.txt"
CYCLE_FILE = re.compile(r"\d{6}\.npz")
_RUN_ID = re.compile(r"\d{8}T\d{6}Z-[0-9a-f]{6}")
_ARRAY_KEYS = ("k", "success", "start", "sim_time", "path", "input_weights", "output_weights")
MAX_CYCLES = 1_000_000
MAX_EVENT_BYTES = 2**20         # one events.jsonl line (a cycle's event is about 600 bytes)
#: the figures a run draws into its own directory (``--plots``, ``plot``, ``animate``) and
#: the sweep's error record: the only outputs a replacement deletes, and only while the
#: manifest vouches for their content and kind (a forged manifest cannot name a user's file)
DRAWN = {"probabilities.png": "a figure", "trajectories.png": "a figure", "motor_map.png": "a figure",
         "learning.gif": "an animation", "learning.mp4": "an animation", ERROR_FILE: "an error record"}
_DRAWN_KINDS = ("a figure", "an animation")


class RunDirError(FileError):
    """A run directory that cannot be written or read: one line naming it and why."""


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


def _cycle_name(cycle: int) -> str:
    return f"{cycle:06d}.npz"


def _open(path: str | Path, label: str, create: bool = False) -> Folder:
    try:
        return Folder.open(path, create=create, label=label)
    except FileError as exc:
        raise RunDirError(label, exc.expected) from None


# --------------------------------------------------------------------------- records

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
    return out


def split_paths(arrays: dict[str, np.ndarray]) -> list[np.ndarray]:
    """The evaluation path of each cycle, (n, 2) each, from the arrays.npz layout."""
    ends = np.cumsum(arrays["path_lengths"])
    return np.split(arrays["paths"], ends[:-1]) if len(ends) else []


# --------------------------------------------------------------------------- ownership

def _own_temporary(name: str, outputs: Iterable[str] = ()) -> bool:
    m = files._TMP.match(name)
    return bool(m) and m.group("name") in {*RUN_FILES, ERROR_FILE, MANIFEST, *outputs}


def _replace_plan(folder: Folder) -> tuple[list[str], list[str]]:
    """What replacing the run in ``folder`` deletes: (files, outputs), the summary first.

    :class:`RunDirError` naming the first entry that is not the run's — then nothing is
    deleted. An empty folder (but ``.lock`` and our temporary files) has nothing to delete."""
    names = [n for n in folder.names() if n != LOCK]
    manifest = folder.manifest()
    outputs = [n for n in names if n in manifest and n not in (*RUN_FILES, MANIFEST)]
    rest = [n for n in names if not _own_temporary(n, DRAWN)]
    if not rest:
        return [n for n in names], []
    layout = {*RUN_FILES, MANIFEST, "cycles"}
    foreign = [n for n in rest if n not in layout and not (n in DRAWN and folder.owns(n, manifest, DRAWN[n]))]
    if foreign:
        raise RunDirError(folder.where(foreign[0]), "is not a file of a run mmb-lite wrote; it is left alone "
                                                   "(choose another --out, or move it)")
    for n in rest:
        want = ("folder",) if n == "cycles" else ("file",)
        if folder.kind(n) not in want:
            raise RunDirError(folder.where(n), f"is a {folder.kind(n)} where the run's {n} belongs")
    if "cycles" in rest:
        folder.check_folder("cycles", CYCLE_FILE)
    if "summary.json" not in rest:
        if set(rest) & (layout - {MANIFEST}):
            first = sorted(set(rest) & (layout - {MANIFEST}))[0]
            raise RunDirError(folder.where(first), "belongs to no run (there is no summary.json); it is left alone")
    else:
        summary = folder.read_json("summary.json")
        run_id = summary.get("run_id") if isinstance(summary, dict) else None
        if not isinstance(run_id, str) or not _RUN_ID.fullmatch(run_id) or summary.get("status") not in STATUSES:
            raise RunDirError(folder.where("summary.json"), "is not the summary of a run mmb-lite wrote; "
                                                            "nothing is deleted")
        if "scenario.toml" in rest:
            first = folder.read("scenario.toml", files.MAX_TEXT_BYTES).split(b"\n", 1)[0]
            if first != (SCENARIO_HEADER + run_id).encode():
                raise RunDirError(folder.where("scenario.toml"), "is not the scenario of the run there; "
                                                                 "nothing is deleted")
    order = ["summary.json"] + [n for n in names if n not in ("summary.json", MANIFEST)] + [MANIFEST]
    return [n for n in order if n in names], outputs


def _clear_previous_run(folder: Folder) -> None:
    """Remove an earlier run from ``folder`` (whose lock we hold): summary first, then the
    rest, after checking that every entry is the run's (:func:`_replace_plan`)."""
    delete, _ = _replace_plan(folder)
    for n in delete:
        if n == "cycles":
            folder.remove_folder("cycles", CYCLE_FILE)
        else:
            folder.remove(n)


def check_replaceable(path: str | Path, flag: str = "--out") -> None:
    """Raise :class:`RunDirError` unless a run could be written at ``path`` now: it is
    missing, empty, or holds a run that no live process holds and nothing else."""
    path = Path(path)
    if files.kind(path) == "missing":
        return
    with _open(path, f"{flag} {path}") as folder:
        _check_replaceable(folder)


def _check_replaceable(folder: Folder) -> None:
    if folder.held():
        raise RunDirError(folder.label, f"in use: {folder.holder()} holds its lock")
    folder.expect(LOCK, ("missing", "file"), "the lock file")
    _replace_plan(folder)


def _lock(folder: Folder, run_id: str, flag: str) -> files.Lock:
    try:
        return folder.lock({"run_id": run_id, "doing": f"run {run_id}"}, flag)
    except FileError as exc:
        raise RunDirError(exc.source, exc.expected) from None


# --------------------------------------------------------------------------- writing

class RunWriter:
    """Owns a run directory while a run writes it (see the module docstring).

    ``RunWriter.create(path, scenario_toml)`` starts a new run (replacing an earlier one);
    ``RunWriter.resume(path)`` continues the run there. Then, per cycle,
    :meth:`commit_cycle`; at the end :meth:`close` with the final status.
    """

    def __init__(self, folder: Folder, run_id: str, lock: files.Lock, digest: str):
        self.folder, self.path, self.run_id, self._lock = folder, folder.path, run_id, lock
        self.digest = digest
        prev = lock.previous
        self.took_over = prev if prev.get("pid") not in (None, os.getpid()) else {}
        self._events = None
        self._cycles_dir: Folder | None = None
        self.cycles = 0

    # -- opening ------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | Path, scenario_toml: str, flag: str = "--out") -> "RunWriter":
        label = f"{flag} {path}"
        folder = _open(path, label, create=True)
        run_id = new_run_id()
        try:
            _replace_plan(folder)                # refuse a foreign folder before writing even a lock
            lock = _lock(folder, run_id, flag)
        except BaseException:
            folder.close()
            raise
        try:
            _clear_previous_run(folder)
            w = cls(folder, run_id, lock, sha256(scenario_toml.encode("utf-8")))
            w.write_summary({"status": "running", "cycles": 0})        # first: from now on a run is here
            folder.write_atomic("scenario.toml", (f"{SCENARIO_HEADER}{run_id}\n" + scenario_toml).encode())
            folder.write_atomic("events.jsonl", b"")
            w._cycles_dir = folder.sub("cycles", create=True)
            w._open_events()
            return w
        except FileError as exc:
            lock.release()
            folder.close()
            raise RunDirError(exc.source, exc.expected) from None
        except BaseException:
            lock.release()
            folder.close()
            raise

    @classmethod
    def resume(cls, path: str | Path) -> tuple["RunWriter", Run]:
        """Lock the run at ``path`` for continuing it; the record of what is complete.

        The event lines and cycle files beyond the last complete cycle are removed, and the
        merged arrays and figures (they are drawn again at the end)."""
        label = f"--resume {path}"
        folder = _open(path, label)
        try:
            rec = _read(folder, load_arrays=False)
            lock = _lock(folder, rec.run_id, "--resume")
        except FileError as exc:
            folder.close()
            raise RunDirError(exc.source, exc.expected) from None
        except BaseException:
            folder.close()
            raise
        try:
            rec = _read(folder, load_arrays=False)       # again, now that nobody writes
            w = cls(folder, rec.run_id, lock, rec.scenario_sha256)
            w.cycles = len(rec.cycles)
            folder.write_atomic("events.jsonl", "".join(dumps(e) + "\n" for e in rec.event_records()).encode())
            w._cycles_dir = folder.sub("cycles", create=True)
            for n in w._cycles_dir.names():
                if CYCLE_FILE.fullmatch(n) and int(n[:6]) <= w.cycles:
                    continue
                if not (CYCLE_FILE.fullmatch(n) or files._TMP.match(n)):
                    raise RunDirError(w._cycles_dir.where(n), "is not a cycle file of this run; it is left alone")
                w._cycles_dir.remove(n)
            manifest = folder.manifest()
            drawn = [n for n, what in DRAWN.items() if what in _DRAWN_KINDS and folder.owns(n, manifest, what)]
            for n in ["arrays.npz", *drawn]:
                folder.remove(n)
            folder.forget_outputs(drawn)
            folder.remove_temporaries({*RUN_FILES, MANIFEST, *DRAWN})
            w._open_events()
            return w, rec
        except FileError as exc:
            w_close(lock, folder)
            raise RunDirError(exc.source, exc.expected) from None
        except BaseException:
            w_close(lock, folder)
            raise

    def _open_events(self) -> None:
        self._events = self.folder.open_append("events.jsonl")

    # -- per cycle ------------------------------------------------------------------
    def commit_cycle(self, event: dict, arrays: dict[str, np.ndarray], state: str, summary: dict) -> None:
        """Write one complete cycle: its arrays and end state, its event, then the summary."""
        cycle = int(event["cycle"])
        data = dict(arrays, run_id=np.array(self.run_id), state=np.array(state))
        self._cycles_dir.write_atomic(_cycle_name(cycle), npz_bytes(data))
        self._events.write(dumps(event) + "\n")
        self._events.flush()
        os.fsync(self._events.fileno())
        self.cycles = cycle
        self.write_summary(summary)

    def write_summary(self, summary: dict) -> None:
        s = dict(summary, run_id=self.run_id, scenario_sha256=self.digest)
        self.folder.write_atomic("summary.json", (dumps(s, indent=2) + "\n").encode())

    def close(self, summary: dict) -> None:
        """End the run: merged arrays.npz, the final summary; cycles/ goes if finished."""
        try:
            if self._events is not None:
                self._events.close()
                self._events = None
            per_cycle = [_load_cycle(self.folder, c, self.run_id)[0] for c in range(1, self.cycles + 1)]
            self.folder.write_atomic("arrays.npz", npz_bytes(dict(merge_arrays(per_cycle),
                                                                  run_id=np.array(self.run_id))))
            self.write_summary(summary)
            if summary.get("status") == "finished":
                if self._cycles_dir is not None:
                    self._cycles_dir.close()
                    self._cycles_dir = None
                self.folder.remove_folder("cycles", CYCLE_FILE)
        finally:
            if self._cycles_dir is not None:
                self._cycles_dir.close()
            w_close(self._lock, self.folder)

    def release(self) -> None:
        """Give up the directory without closing the run (it stays as a kill leaves it)."""
        if self._events is not None:
            self._events.close()
            self._events = None
        if self._cycles_dir is not None:
            self._cycles_dir.close()
            self._cycles_dir = None
        w_close(self._lock, self.folder)


def w_close(lock: files.Lock, folder: Folder) -> None:
    lock.release()
    folder.close()


def write_error(path: str | Path, text: str) -> None:
    """Record why the run in ``path`` failed (``error.txt``, a study's file beside the run's
    own, written as an output: it is replaced or deleted only while it is what we wrote)."""
    with _open(path, str(path), create=True) as folder:
        folder.write_output(ERROR_FILE, text.encode("utf-8"), "an error record")


def clear_error(path: str | Path) -> None:
    """Delete the ``error.txt`` :func:`write_error` left in ``path`` (if it is still ours)."""
    if files.kind(path) != "folder":
        return
    with _open(path, str(path)) as folder:
        if folder.owns(ERROR_FILE, what=DRAWN[ERROR_FILE]):
            folder.remove(ERROR_FILE)
            folder.forget_outputs([ERROR_FILE])


def read_error(path: str | Path) -> str:
    """The last line of ``path/error.txt`` ("" if there is none we wrote)."""
    try:
        with _open(path, str(path)) as folder:
            if not folder.owns(ERROR_FILE, what=DRAWN[ERROR_FILE]):
                return ""
            lines = folder.read(ERROR_FILE, 2**20).decode("utf-8", "replace").strip().splitlines()
            return lines[-1] if lines else "failed"
    except FileError:
        return ""


def copy_run(src: str | Path, dst: str | Path, flag: str = "--merge") -> bool:
    """Copy the finished run in ``src`` into the run directory ``dst`` as a writer would.

    ``src`` is read whole first (every file once, bounded, no link followed; a damaged run
    is :class:`RunDirError`) and only read; what is copied is exactly what was checked.
    ``dst`` is taken under its lock, like :class:`RunWriter` takes it, so a live run there
    (on any host the lock reaches) is :class:`RunDirError`, and no writer can start there
    during the copy. A run that has finished in ``dst`` is kept: returns False. Otherwise
    the run there is replaced by the ownership rule (a directory with other files is
    refused), the copy's files are written one by one atomically, and its
    ``summary.json`` last, so until the copy is complete the directory holds no run.
    Returns True when copied."""
    rec, layout, drawn = _copyable(src)
    folder = _open(dst, f"{flag} destination {dst}", create=True)
    try:
        lock = _lock(folder, rec.run_id, flag)
    except BaseException:
        folder.close()
        raise
    try:
        try:
            if _read(folder, load_arrays=False).status == "finished":
                return False
        except FileError:
            pass
        _clear_previous_run(folder)
        for name, raw in layout.items():
            if name != "summary.json":
                folder.write_atomic(name, raw)
        for name, raw in drawn.items():
            folder.write_output(name, raw, DRAWN[name])
        folder.write_atomic("summary.json", layout["summary.json"])
        return True
    except FileError as exc:
        raise RunDirError(exc.source, exc.expected) from None
    finally:
        w_close(lock, folder)


def check_copy(src: str | Path, dst: str | Path) -> bool:
    """What :func:`copy_run` would do, writing nothing: True if it would copy, False if a
    finished run in ``dst`` would be kept; :class:`RunDirError` if it would refuse."""
    _copyable(src)
    dst = Path(dst)
    if files.kind(dst) == "missing":
        return True
    with _open(dst, f"--merge destination {dst}") as folder:
        if folder.held():
            raise RunDirError(folder.label, f"in use: {folder.holder()} holds its lock")
        try:
            if _read(folder, load_arrays=False).status == "finished":
                return False
        except FileError:
            pass
        _check_replaceable(folder)
    return True


def _copyable(src: str | Path) -> tuple[Run, dict[str, bytes], dict[str, bytes]]:
    """The finished run in ``src``, read whole once, and the bytes a copy takes from it:
    its layout files, and the figures it drew that its manifest vouches for."""
    with _open(src, f"--merge source {src}") as folder:
        layout: dict[str, bytes] = {}
        rec = _read(folder, load_arrays=True, raw=layout)
        if rec.status != "finished":
            raise RunDirError(folder.label, f"the run there is {rec.status}, not finished")
        manifest = folder.manifest()
        drawn = {}
        for n, what in DRAWN.items():
            if what in _DRAWN_KINDS and folder.owns(n, manifest, what):
                drawn[n] = folder.read(n, files.MAX_NPZ_BYTES)
        return rec, layout, drawn


# --------------------------------------------------------------------------- reading

def _bad(where: str | Path, what: str) -> RunDirError:
    return RunDirError(where, f"not a readable run directory: {what}")


def _load_cycle(folder: Folder, cycle: int, run_id: str) -> tuple[dict[str, np.ndarray], str | None]:
    name = _cycle_name(cycle)
    try:
        with folder.sub("cycles") as cyc:
            data = cyc.read_npz(name)
    except MissingFile:
        raise _bad(folder.label, f"cycles/{name} is missing (the run is truncated)") from None
    except FileError as exc:
        raise _bad(folder.label, f"cycles/{name}: {exc.expected}") from None
    if str(data.get("run_id", "")) != run_id:
        raise _bad(folder.label, f"cycles/{name} belongs to another run, not {run_id!r}")
    state = data.pop("state", None)
    state = str(state) if state is not None and state.shape == () and state.dtype.kind == "U" else None
    data.pop("run_id", None)
    missing = [k for k in _ARRAY_KEYS[:5] if k not in data]
    if missing:
        raise _bad(folder.label, f"cycles/{name} lacks {', '.join(missing)}")
    try:
        _check_cycle_arrays(data)
    except ValueError as exc:
        raise _bad(folder.label, f"cycles/{name}: {exc}") from None
    return data, state


def _check_cycle_arrays(d: dict) -> None:
    def want(key, kind, shape):
        a = d[key]
        if a.dtype.kind not in kind or (shape is not None and a.shape != shape):
            raise ValueError(f"{key} has dtype {a.dtype} and shape {a.shape}")
    want("k", "iu", ())
    want("success", "b", ())
    want("start", "f", (3,))
    want("sim_time", "f", ())
    a = d["path"]
    if a.dtype.kind != "f" or a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"path has dtype {a.dtype} and shape {a.shape}")
    for key in ("input_weights", "output_weights"):
        if key in d and d[key].dtype.kind not in "fiu":
            raise ValueError(f"{key} has dtype {d[key].dtype}")
    if ("input_weights" in d) != ("output_weights" in d) or ("input_weights" in d and not (
            d["input_weights"].ndim == 2 and d["output_weights"].shape == d["input_weights"].shape[:1])):
        raise ValueError("input_weights and output_weights are not a Motor Map's (neurons x inputs, neurons)")
    for key in ("start", "sim_time", "path", "input_weights", "output_weights"):
        if key in d and not np.isfinite(d[key]).all():
            raise ValueError(f"{key} holds a value that is not finite")


def read_run(path: str | Path, load_arrays: bool = True) -> Run:
    """Read a run directory, checking that its files are one run; raise :class:`RunDirError`
    (one line, exit 2 in the CLI) for a missing, corrupt, truncated, mixed or edited
    directory, a link or special file where a file of it belongs, or a file over its bound.

    Returns a :class:`~mmb_lite.record.Run` with its complete cycles
    (:class:`~mmb_lite.record.Cycle`, k 1-based), the summary's outcome as typed fields,
    ``arrays`` (the arrays.npz layout: ``k``, ``success``, ``start``, ``sim_time``,
    ``path_lengths``, ``paths``, ``input_weights``, ``output_weights``; each cycle's path and
    Motor Map also on its :class:`~mmb_lite.record.Cycle`) unless ``load_arrays`` is False,
    and ``scenario_text`` (the resolved TOML). ``status`` is the summary's (running,
    finished, interrupted, failed), except that a run whose summary says running while no
    live process holds its lock is ``killed``. Every field is checked for its type and range.
    """
    path = Path(path)
    if files.kind(path) == "missing":
        raise RunDirError(path, "no such run directory")
    with _open(path, str(path)) as folder:
        return _read(folder, load_arrays)


def _read(folder: Folder, load_arrays: bool, raw: dict[str, bytes] | None = None) -> Run:
    where = folder.label
    keep = raw if raw is not None else {}

    def read(name: str, limit: int) -> bytes:
        try:
            b = folder.read(name, limit)
        except MissingFile:
            raise
        except FileError as exc:
            raise _bad(where, f"{name} {exc.expected}") from None
        if raw is not None:
            keep[name] = b
        return b

    try:
        summary = files.loads_json(read("summary.json", files.MAX_JSON_BYTES), folder.where("summary.json"))
    except MissingFile:
        raise RunDirError(where, "not a run directory (no summary.json)") from None
    except FileError as exc:
        raise _bad(where, f"summary.json {exc.expected}") from None
    if not isinstance(summary, dict):
        raise _bad(where, "summary.json is not a JSON object")
    run_id, status, cycles = summary.get("run_id"), summary.get("status"), summary.get("cycles")
    if not isinstance(run_id, str) or not _RUN_ID.fullmatch(run_id) or status not in STATUSES:
        raise _bad(where, "summary.json has no valid status and run_id")
    if isinstance(cycles, bool) or not isinstance(cycles, int) or not 0 <= cycles <= MAX_CYCLES:
        raise _bad(where, f"summary.json: cycles = {_short(cycles)}")
    digest = summary.get("scenario_sha256")
    if not isinstance(digest, str) or not re.fullmatch(r"[0-9a-f]{64}", digest):
        raise _bad(where, "summary.json has no scenario digest (scenario_sha256)")
    full = not (status == "running" and cycles == 0)
    if full:
        _check_summary(summary, where)
    live = False
    if status == "running":
        live = folder.held() and folder.lock_record().get("pid") != os.getpid()
        if not live:
            status = "killed"

    try:
        scenario_text = read("scenario.toml", files.MAX_TEXT_BYTES).decode("utf-8")
    except MissingFile:
        raise _bad(where, "scenario.toml is missing") from None
    except UnicodeDecodeError:
        raise _bad(where, "scenario.toml is not UTF-8 text") from None
    first, _, body = scenario_text.partition("\n")
    if first != SCENARIO_HEADER + run_id:
        raise _bad(where, f"scenario.toml belongs to another run ({_short(first)}, summary says {run_id!r})")
    if sha256(body.encode("utf-8")) != digest:
        raise _bad(where, "scenario.toml is not the scenario the run was started with (edited since: "
                          "its digest differs from the summary's)")

    try:
        events = _read_event_lines(read("events.jsonl", files.MAX_TEXT_BYTES), where, cycles, run_id,
                                   len(summary.get("instantiations") or []) if full else 0)
    except MissingFile:
        raise _bad(where, "events.jsonl is missing") from None
    if full:
        _check_agreement(summary, events, body, where)

    arrays: dict[str, np.ndarray] = {}
    last_state = None
    if load_arrays:
        if status == "finished":
            try:
                arrays = _load_merged(folder, read("arrays.npz", files.MAX_NPZ_BYTES), run_id)
            except MissingFile:
                raise _bad(where, "arrays.npz is missing") from None
        else:
            per = []
            for c in range(1, cycles + 1):
                data, last_state = _load_cycle(folder, c, run_id)
                per.append(data)
            arrays = merge_arrays(per)
        if len(arrays["k"]) != cycles:
            raise _bad(where, f"arrays hold {len(arrays['k'])} cycles, summary.json {cycles}")
        if events and [e["k"] for e in events] != arrays["k"].tolist():
            raise _bad(where, "arrays and events.jsonl disagree on the instantiations tried")
    elif cycles and status != "finished":
        _, last_state = _load_cycle(folder, cycles, run_id)
    if status != "finished" and cycles and last_state is None:
        raise _bad(where, f"cycles/{_cycle_name(cycles)} holds no saved state")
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


def _short(v: Any) -> str:
    return files.short(v)


def _finite(v: Any, low: float = -math.inf) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= low


def _check_summary(s: dict, where: str) -> None:
    """The summary's fields have the types and ranges every reader relies on."""
    inst = s.get("instantiations")
    if not (isinstance(inst, list) and 1 <= len(inst) <= 4096 and all(
            isinstance(a, list) and a and all(x in (0, 1) and not isinstance(x, float) for x in a) for a in inst)):
        raise _bad(where, "summary.json: instantiations is not a list of 0/1 vectors")
    m = len(inst)

    def ks(v, exact=False):
        return isinstance(v, list) and (len(v) == m if exact else len(v) <= m) and all(
            isinstance(x, int) and not isinstance(x, bool) and (1 <= x <= m if not exact else x >= 0) for x in v)
    checks = {
        "scenario": lambda v: isinstance(v, str),
        "backend": lambda v: isinstance(v, str),
        "seed": lambda v: isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**63,
        "converged": lambda v: isinstance(v, bool),
        "winner": lambda v: v is None or (isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= m),
        "winner_alpha": lambda v: v is None or v in inst,
        "successful": ks,
        "trials": lambda v: ks(v, exact=True),
        "successes": lambda v: ks(v, exact=True),
        "probabilities": lambda v: isinstance(v, list) and len(v) == m and all(_finite(x, 0.0) and x <= 1.0 for x in v),
        "sim_time_s": lambda v: _finite(v, 0.0),
        "wall_time_s": lambda v: _finite(v, 0.0),
    }
    for key, ok in checks.items():
        if key not in s or not ok(s[key]):
            raise _bad(where, f"summary.json: {key} = {_short(s.get(key))} is not what a run writes")
    if "error" in s and not isinstance(s["error"], str):
        raise _bad(where, "summary.json: error is not a string")


def _check_agreement(s: dict, events: list[dict], scenario_body: str, where: str) -> None:
    """The summary says what its events and its scenario say (an edited summary is refused)."""
    import tomllib

    try:
        meta = tomllib.loads(scenario_body).get("scenario", {})
    except tomllib.TOMLDecodeError:
        raise _bad(where, "scenario.toml is not valid TOML") from None
    for key, toml_key in (("scenario", "name"), ("seed", "seed"), ("backend", "backend")):
        if meta.get(toml_key) != s[key]:
            raise _bad(where, f"summary.json: {key} = {_short(s[key])}, but scenario.toml says {_short(meta.get(toml_key))}")
    m, inst = len(s["instantiations"]), s["instantiations"]
    trials, successes = [0] * m, [0] * m
    for e in events:
        trials[e["k"] - 1] += 1
        successes[e["k"] - 1] += e["success"]
        if e["alpha"] != inst[e["k"] - 1]:
            raise _bad(where, f"events.jsonl cycle {e['cycle']}: alpha is not instantiation k = {e['k']}")
    derived = {"trials": trials, "successes": successes,
               "successful": [k + 1 for k in range(m) if successes[k]],
               "converged": s["winner"] is not None,
               "winner_alpha": None if s["winner"] is None else inst[s["winner"] - 1]}
    for key, want in derived.items():
        if s[key] != want:
            raise _bad(where, f"summary.json: {key} = {_short(s[key])} does not follow from its events ({_short(want)})")
    if events and max(abs(a - b) for a, b in zip(s["probabilities"], events[-1]["probabilities"])) > 1e-9:
        raise _bad(where, "summary.json: probabilities are not those after the last cycle's update")
    if abs(s["sim_time_s"] - sum(e["sim_time_s"] for e in events)) > 1e-5 * (len(events) + 1):
        raise _bad(where, "summary.json: sim_time_s is not the sum of its cycles' simulated times")


_EVENT_CHECKS = {
    "success": lambda v: isinstance(v, bool),
    "alpha": lambda v: isinstance(v, list) and all(x in (0, 1) and not isinstance(x, float) for x in v),
    "mode": lambda v: isinstance(v, str),
    "min_distance_m": lambda v: _finite(v, 0.0),
    "final_distance_m": lambda v: _finite(v, 0.0),
    "eval_time_s": lambda v: _finite(v, 0.0),
    "sim_time_s": lambda v: _finite(v, 0.0),
    "wall_time_s": lambda v: _finite(v, 0.0),
    "accepted_moves": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "start": lambda v: isinstance(v, list) and len(v) == 3 and all(_finite(x) for x in v),
}


def _read_event_lines(raw: bytes, where: str, cycles: int, run_id: str, m: int) -> list[dict]:
    lines = raw.split(b"\n")
    complete = lines[:-1]                           # the part after the last newline is in flight
    long = next((i for i, line in enumerate(complete[:cycles]) if len(line) > MAX_EVENT_BYTES), None)
    if long is not None:
        raise _bad(where, f"events.jsonl line {long + 1} is {len(complete[long])} bytes (an event is at most "
                          f"{MAX_EVENT_BYTES})")
    if len(complete) < cycles:
        raise _bad(where, f"events.jsonl has {len(complete)} complete lines, summary.json says {cycles} cycles")
    events = []
    for i, line in enumerate(complete[:cycles]):
        try:
            e = files.loads_json(line, f"{where}/events.jsonl line {i + 1}")
        except FileError:
            raise _bad(where, f"events.jsonl line {i + 1} does not parse") from None
        if not isinstance(e, dict) or e.get("cycle") != i + 1:
            raise _bad(where, f"events.jsonl line {i + 1} is not the event of cycle {i + 1}")
        if e.get("run_id") != run_id:
            raise _bad(where, f"events.jsonl line {i + 1} belongs to another run, not {run_id!r}")
        k, p = e.get("k"), e.get("probabilities")
        if not (isinstance(k, int) and not isinstance(k, bool) and 1 <= k <= m):
            raise _bad(where, f"events.jsonl line {i + 1}: k = {_short(k)} is not one of 1..{m}")
        if not (isinstance(p, list) and len(p) == m and all(_finite(x, 0.0) and x <= 1.0 for x in p)):
            raise _bad(where, f"events.jsonl line {i + 1}: probabilities are not {m} numbers in [0, 1]")
        for key, ok in _EVENT_CHECKS.items():
            if key not in e or not ok(e[key]):
                raise _bad(where, f"events.jsonl line {i + 1}: {key} = {_short(e.get(key))} is not what a run writes")
        events.append(e)
    return events


def _load_merged(folder: Folder, raw: bytes, run_id: str) -> dict[str, np.ndarray]:
    where = folder.label
    try:
        arrays = files.load_npz(raw, folder.where("arrays.npz"))
    except FileError as exc:
        raise _bad(where, f"arrays.npz {exc.expected}") from None
    rid = arrays.pop("run_id", None)
    if rid is None or str(rid) != run_id:
        raise _bad(where, "arrays.npz belongs to another run")
    for k in ("k", "success", "start", "sim_time", "path_lengths", "paths"):
        if k not in arrays:
            raise _bad(where, f"arrays.npz lacks {k}")
    n = len(arrays["k"]) if arrays["k"].ndim == 1 else -1
    shapes = {"k": ("iu", (n,)), "success": ("b", (n,)), "start": ("f", (n, 3)), "sim_time": ("f", (n,)),
              "path_lengths": ("iu", (n,))}
    for k, (kinds, shape) in shapes.items():
        a = arrays[k]
        if a.dtype.kind not in kinds or a.shape != shape:
            raise _bad(where, f"arrays.npz: {k} has dtype {a.dtype} and shape {a.shape}")
    p = arrays["paths"]
    if p.dtype.kind != "f" or p.ndim != 2 or p.shape[1] != 2:
        raise _bad(where, f"arrays.npz: paths has dtype {p.dtype} and shape {p.shape}")
    if (arrays["path_lengths"] < 0).any() or int(arrays["path_lengths"].sum()) != len(p):
        raise _bad(where, "arrays.npz: paths and path_lengths disagree")
    for k in ("input_weights", "output_weights"):
        if k in arrays and (arrays[k].dtype.kind not in "fiu" or arrays[k].ndim != (3 if k[0] == "i" else 2)
                            or len(arrays[k]) != n):
            raise _bad(where, f"arrays.npz: {k} has dtype {arrays[k].dtype} and shape {arrays[k].shape}")
    if ("input_weights" in arrays) != ("output_weights" in arrays) or ("input_weights" in arrays and (
            arrays["output_weights"].shape != arrays["input_weights"].shape[:2])):
        raise _bad(where, "arrays.npz: input_weights and output_weights are not a Motor Map's")
    for k in ("start", "sim_time", "paths", "input_weights", "output_weights"):
        if k in arrays and not np.isfinite(arrays[k]).all():
            raise _bad(where, f"arrays.npz: {k} holds a value that is not finite")
    return arrays


# --------------------------------------------------------------------------- helpers

def arrays_whole(path: str | Path) -> bool:
    """True if ``path/arrays.npz`` is a regular file and a whole zip archive with arrays in
    it (its central directory read, not its data: cheap enough for every run of a study)."""
    import zipfile

    try:
        with _open(path, str(path)) as folder, folder.open_read("arrays.npz") as fh, zipfile.ZipFile(fh) as z:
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
