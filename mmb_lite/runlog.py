"""The run directory (docs/run-directory.md): what a run leaves behind, and the one reader.

A run directory holds one run, identified by its *run id*, which every file carries::

    scenario.toml     the fully resolved scenario actually run (seed, backend, every
                      override); first line ``# mmb-lite run <run id>``; runs again as it is
    events.jsonl      one JSON object per learning cycle, appended and flushed per cycle
    summary.json      the outcome so far, rewritten atomically after every cycle: ``status``
                      (running, finished, interrupted, failed), ``cycles`` (the last complete
                      cycle), ``error`` for a failed run
    cycles/NNNNNN.npz the arrays of cycle NNNNNN (evaluation path, start, trained Motor Map)
                      and the state at its end (:mod:`mmb_lite.checkpoint`); while the run
                      lives, and after a kill
    arrays.npz        all cycles' arrays merged, written when the run ends (then cycles/
                      goes once the run has finished)
    .lock             pid, host and run id of the process writing the directory

**The commit rule.** A cycle is complete when ``summary.json`` says so. A cycle is written
in the order cycle file, event line, summary, so after a kill at any instant the files
parse and the summary names the last cycle whose event and arrays are all on disk; an
event line or cycle file beyond it belongs to the cycle in flight and is ignored by
:func:`read_run` (and removed by ``--resume``).

**Ownership.** :class:`RunWriter` writes only into a directory that is new, empty, or
holds an earlier run that is not live; such a run is replaced as a whole: its summary goes
first (from then on the directory holds no run), then its other files, then the new run's
files are written. Files that are not a run's are never deleted: such a directory is
refused. While a run lives, ``.lock`` is held with ``flock``; a second writer gets
:class:`RunDirError` naming the process that holds it; a lock left by a killed process is
not held by anyone and is taken over.

Everything that reads a run directory (``plot``, ``animate``, studies, lessons) goes
through :func:`read_run`.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import secrets
import shutil
import socket
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from .errors import ScenarioError

STATUSES = ("running", "finished", "interrupted", "failed")
SCENARIO_HEADER = "# mmb-lite run "
_RUN_FILES = ("summary.json", "scenario.toml", "events.jsonl", "arrays.npz", "cycles")
_FIGURE = re.compile(r"^[\w.-]+\.(png|gif|svg|pdf|mp4)$")
_ARRAY_KEYS = ("k", "success", "start", "sim_time", "path", "input_weights", "output_weights")


class RunDirError(ScenarioError):
    """A run directory that cannot be written or read: one line naming it and why."""

    def __init__(self, path: str | Path, expected: str):
        super().__init__(str(path), "", expected)


# --------------------------------------------------------------------------- files

def _file_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(path: Path, data: bytes, fsync: bool = True) -> None:
    """Write ``data`` to ``path`` so that readers see the old or the new file, never half.

    The file gets the permissions the process umask gives a new file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            if fsync:
                os.fsync(fh.fileno())
        os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def dumps(obj: Any, indent: int | None = None) -> str:
    return json.dumps(obj, default=_json_default, indent=indent)


def new_run_id() -> str:
    """``20261214T070102Z-3fa9c1``: the UTC start time and six random hex digits."""
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()) + "-" + secrets.token_hex(3)


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _cycle_name(cycle: int) -> str:
    return f"{cycle:06d}.npz"


# --------------------------------------------------------------------------- records

def event_record(run_id: str, r) -> dict:
    """The events.jsonl line of a :class:`~mmb_lite.experiment.CycleResult`."""
    return {
        "cycle": r.cycle,
        "k": r.k + 1,
        "alpha": list(r.alpha),
        "mode": r.mode,
        "success": r.success,
        "min_distance_m": round(r.min_distance, 6),
        "final_distance_m": round(r.final_distance, 6),
        "eval_time_s": round(r.eval_time, 6),
        "start": [round(v, 6) for v in r.start],
        "accepted_moves": r.accepted,
        "probabilities": [round(float(v), 12) for v in r.probabilities],
        "sim_time_s": round(r.sim_time, 6),
        "wall_time_s": round(r.wall_time, 4),
        "run_id": run_id,
    } | ({"sensor_change": list(r.sensor_change)} if getattr(r, "sensor_change", None) else {})


def cycle_arrays(r) -> dict[str, np.ndarray]:
    """The arrays of one cycle, as its cycles/NNNNNN.npz stores them."""
    out = {
        "k": np.array(r.k + 1, dtype=int),
        "success": np.array(r.success, dtype=bool),
        "start": np.asarray(r.start, dtype=float),
        "sim_time": np.array(r.sim_time, dtype=float),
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


# --------------------------------------------------------------------------- the lock

def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except (OverflowError, ValueError, OSError):
        return False
    return True


def _read_lock(path: Path) -> dict:
    try:
        return json.loads((path / ".lock").read_text(encoding="utf-8") or "{}")
    except (OSError, ValueError, UnicodeDecodeError):
        return {}


def lock_is_live(path: Path) -> bool:
    """True if ``path/.lock`` names a process on this host that is still alive."""
    info = _read_lock(Path(path))
    pid = info.get("pid")
    return (isinstance(pid, int) and info.get("host") == socket.gethostname() and _pid_alive(pid)
            and pid != os.getpid())


class _Lock:
    """``flock`` on ``DIR/.lock``; the file names the holder (pid, host, run id)."""

    def __init__(self, path: Path, run_id: str):
        import fcntl

        self.path = path
        fd = os.open(path / ".lock", os.O_RDWR | os.O_CREAT, _file_mode())
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            info = _read_lock(path)
            who = (f"process {info.get('pid')} on host {info.get('host')} (run {info.get('run_id')})"
                   if info else "another process")
            raise RunDirError(path, f"run directory in use: {who} is writing it; "
                                    "wait for it, or choose another --out") from None
        self.fd = fd
        self.previous = _read_lock(path)          # a killed holder's record, if any
        self.write(run_id)

    def write(self, run_id: str) -> None:
        info = {"pid": os.getpid(), "host": socket.gethostname(), "run_id": run_id,
                "since": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        data = (json.dumps(info) + "\n").encode()
        os.ftruncate(self.fd, 0)
        os.pwrite(self.fd, data, 0)

    def release(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(self.fd, 0)
            os.close(self.fd)          # closing drops the flock
            self.fd = None


# --------------------------------------------------------------------------- writing

def prepare_directory(path: Path, flag: str) -> None:
    """Create ``path`` (and parents) and check it can be written; :class:`RunDirError` if not."""
    try:
        if path.is_symlink() and not path.exists():
            raise RunDirError(f"{flag} {path}", "is a dangling symbolic link")
        if path.exists() and not path.is_dir():
            raise RunDirError(f"{flag} {path}", "exists and is not a directory")
        path.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=path, prefix=".probe.", delete=True)
        probe.close()
    except RunDirError:
        raise
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise RunDirError(f"{flag} {path}", f"cannot create or write the run directory ({reason})") from None


class RunWriter:
    """Owns a run directory while a run writes it (see the module docstring).

    ``RunWriter.create(path, scenario_toml)`` starts a new run (replacing an earlier one);
    ``RunWriter.resume(path)`` continues the run there. Then, per cycle,
    :meth:`commit_cycle`; at the end :meth:`close` with the final status.
    """

    def __init__(self, path: Path, run_id: str, lock: _Lock):
        self.path, self.run_id, self._lock = path, run_id, lock
        self.took_over = lock.previous if lock.previous.get("pid") not in (None, os.getpid()) else {}
        self._events = None
        self.cycles = 0

    # -- opening ------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | Path, scenario_toml: str, flag: str = "--out") -> "RunWriter":
        path = Path(path)
        prepare_directory(path, flag)
        run_id = new_run_id()
        lock = _Lock(path, run_id)
        try:
            _clear_previous_run(path)
            w = cls(path, run_id, lock)
            atomic_write(path / "scenario.toml", (f"{SCENARIO_HEADER}{run_id}\n" + scenario_toml).encode())
            atomic_write(path / "events.jsonl", b"")
            (path / "cycles").mkdir()
            w._open_events()
            return w
        except BaseException:
            lock.release()
            raise

    @classmethod
    def resume(cls, path: str | Path) -> tuple["RunWriter", "RunRecord"]:
        """Lock the run at ``path`` for continuing it; the record of what is complete.

        The event lines and cycle files beyond the last complete cycle are removed."""
        path = Path(path)
        if not path.is_dir():
            raise RunDirError(f"--resume {path}", "no such run directory")
        rec = read_run(path, load_arrays=False)
        lock = _Lock(path, rec.run_id)
        try:
            rec = read_run(path, load_arrays=False)       # again, now that nobody writes
            if rec.legacy:
                raise RunDirError(path, "written by an mmb-lite without resume support (no run id); run it again")
            w = cls(path, rec.run_id, lock)
            w.cycles = rec.cycles
            atomic_write(path / "events.jsonl", "".join(dumps(e) + "\n" for e in rec.events).encode())
            cyc = path / "cycles"
            cyc.mkdir(exist_ok=True)
            for f in cyc.iterdir():
                m = re.fullmatch(r"(\d{6})\.npz", f.name)
                if not m or int(m.group(1)) > rec.cycles:
                    f.unlink()
            for f in path.iterdir():          # merged arrays and figures are redone at the end
                if f.name == "arrays.npz" or _FIGURE.match(f.name) or f.name.endswith(".tmp"):
                    f.unlink()
            w._open_events()
            return w, rec
        except BaseException:
            lock.release()
            raise

    def _open_events(self) -> None:
        self._events = open(self.path / "events.jsonl", "a", encoding="utf-8")

    # -- per cycle ------------------------------------------------------------------
    def commit_cycle(self, event: dict, arrays: dict[str, np.ndarray], state: str, summary: dict) -> None:
        """Write one complete cycle: its arrays and end state, its event, then the summary."""
        cycle = int(event["cycle"])
        data = dict(arrays, run_id=np.array(self.run_id), state=np.array(state))
        atomic_write(self.path / "cycles" / _cycle_name(cycle), _npz_bytes(data))
        self._events.write(dumps(event) + "\n")
        self._events.flush()
        os.fsync(self._events.fileno())
        self.cycles = cycle
        self.write_summary(summary)

    def write_summary(self, summary: dict) -> None:
        s = dict(summary, run_id=self.run_id)
        atomic_write(self.path / "summary.json", (dumps(s, indent=2) + "\n").encode())

    def close(self, summary: dict) -> None:
        """End the run: merged arrays.npz, the final summary; cycles/ goes if finished."""
        try:
            if self._events is not None:
                self._events.close()
                self._events = None
            per_cycle = [_load_cycle(self.path, c, self.run_id)[0] for c in range(1, self.cycles + 1)]
            atomic_write(self.path / "arrays.npz",
                         _npz_bytes(dict(merge_arrays(per_cycle), run_id=np.array(self.run_id))))
            self.write_summary(summary)
            if summary.get("status") == "finished":
                shutil.rmtree(self.path / "cycles", ignore_errors=True)
        finally:
            self._lock.release()


def copy_run(src: str | Path, dst: str | Path, flag: str = "--merge") -> bool:
    """Copy the finished run in ``src`` into the run directory ``dst`` as a writer would.

    ``src`` is read whole first (:func:`read_run` with its arrays: a damaged run is
    :class:`RunDirError`) and only read. ``dst`` is taken under its lock, like
    :class:`RunWriter` takes it, so a live run there (on any host the lock reaches) is
    :class:`RunDirError`, and no writer can start there during the copy. A run that has
    finished in ``dst`` is kept: returns False. Otherwise the run there is replaced by the
    ownership rule (files that are not a run's are refused), the copy's files are written
    one by one atomically, and its ``summary.json`` last, so until the copy is complete the
    directory holds no run. Returns True when copied."""
    src, dst = Path(src), Path(dst)
    rec, files = _copyable(src)
    prepare_directory(dst, flag)
    lock = _Lock(dst, rec.run_id or "copy")
    try:
        with contextlib.suppress(RunDirError):
            if read_run(dst, load_arrays=False).status == "finished":
                return False
        _clear_previous_run(dst)
        try:
            for name in files:
                f = src / name
                if not f.is_file():             # not a regular file (a dangling link, a FIFO)
                    if name in _RUN_FILES:
                        raise RunDirError(src, f"{name} is not a regular file")
                    continue
                atomic_write(dst / name, f.read_bytes())
            atomic_write(dst / "summary.json", (src / "summary.json").read_bytes())
        except OSError as exc:
            raise RunDirError(src, f"cannot copy the run ({exc.strerror or exc})") from None
        return True
    finally:
        lock.release()


def check_copy(src: str | Path, dst: str | Path) -> bool:
    """What :func:`copy_run` would do, writing nothing: True if it would copy, False if a
    finished run in ``dst`` would be kept; :class:`RunDirError` if it would refuse."""
    src, dst = Path(src), Path(dst)
    _copyable(src)
    if dst.is_dir():
        if _held(dst):
            info = _read_lock(dst)
            raise RunDirError(dst, f"run directory in use by process {info.get('pid')} on host {info.get('host')}")
        with contextlib.suppress(RunDirError):
            if read_run(dst, load_arrays=False).status == "finished":
                return False
        _check_owned(dst)
    return True


def _copyable(src: Path) -> tuple[RunRecord, list[str]]:
    """The finished run in ``src``, read whole, and the files a copy takes from it."""
    rec = read_run(src, load_arrays=True)
    if rec.status != "finished":
        raise RunDirError(src, f"the run there is {rec.status}, not finished")
    return rec, ["scenario.toml", "events.jsonl", "arrays.npz"] + sorted(n for n in os.listdir(src) if _FIGURE.match(n))


def _held(path: Path) -> bool:
    """True if some process holds the flock of ``path/.lock`` (tried, not taken)."""
    import fcntl

    try:
        fd = os.open(path / ".lock", os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        return False
    except OSError:
        return True
    finally:
        os.close(fd)                    # closing drops a lock taken here


def _check_owned(path: Path) -> list[str]:
    """The names in ``path`` (but ``.lock``); :class:`RunDirError` if some are not a run's."""
    names = [n for n in os.listdir(path) if n != ".lock"]
    foreign = [n for n in names if not (n in _RUN_FILES or _FIGURE.match(n) or n.endswith(".tmp")
                                        or n.startswith(".probe."))]
    if foreign:
        shown = ", ".join(sorted(foreign)[:5]) + (" ..." if len(foreign) > 5 else "")
        raise RunDirError(path, f"holds files that are not a run's ({shown}); mmb-lite only "
                                "replaces an earlier run — choose another --out")
    return names


def _clear_previous_run(path: Path) -> None:
    """Remove an earlier run from ``path`` (we hold its lock): summary first, then the rest."""
    names = _check_owned(path)
    if "summary.json" in names:     # finished, interrupted, failed, or killed: no run from here on
        (path / "summary.json").unlink()
    for n in names:
        p = path / n
        if n == "summary.json" or not os.path.lexists(p):
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()


# --------------------------------------------------------------------------- reading

@dataclass
class RunRecord:
    """What :func:`read_run` returns: one run, consistent across its files.

    ``status`` is the summary's (running, finished, interrupted, failed), except that a
    run whose summary says running while no live process holds its lock is ``killed``.
    ``events`` and ``arrays`` hold exactly the ``cycles`` complete cycles; ``states``
    (with ``load_arrays``) the checkpoint JSON of each cycle file still on disk.
    """

    path: Path
    run_id: str | None
    status: str
    cycles: int
    summary: dict
    events: list[dict]
    scenario_text: str
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    last_state: str | None = None
    legacy: bool = False
    live: bool = False


def _bad(path: Path, what: str) -> RunDirError:
    return RunDirError(path, f"not a readable run directory: {what}")


def _load_cycle(path: Path, cycle: int, run_id: str | None) -> tuple[dict[str, np.ndarray], str | None]:
    f = path / "cycles" / _cycle_name(cycle)
    try:
        with np.load(f, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise _bad(path, f"cycles/{f.name} is missing (the run is truncated)") from None
    except Exception as exc:                      # zipfile / format errors: a damaged file
        raise _bad(path, f"cycles/{f.name} is damaged ({type(exc).__name__})") from None
    if run_id is not None and str(data.get("run_id", "")) != run_id:
        raise _bad(path, f"cycles/{f.name} belongs to run {str(data.get('run_id'))!r}, not {run_id!r}")
    state = str(data.pop("state")) if "state" in data else None
    data.pop("run_id", None)
    missing = [k for k in _ARRAY_KEYS[:5] if k not in data]
    if missing:
        raise _bad(path, f"cycles/{f.name} lacks {', '.join(missing)}")
    return data, state


def read_run(path: str | Path, load_arrays: bool = True) -> RunRecord:
    """Read a run directory, checking that its files are one run; raise :class:`RunDirError`
    (one line, exit 2 in the CLI) for a missing, corrupt, truncated or mixed directory.

    Returns a :class:`RunRecord`: ``summary`` (dict), ``events`` (list of dicts, one per
    complete cycle), ``arrays`` (the arrays.npz layout: ``k``, ``success``, ``start``,
    ``sim_time``, ``path_lengths``, ``paths``, ``input_weights``, ``output_weights``),
    ``scenario_text`` (the resolved TOML), ``status``, ``run_id``, ``cycles``.
    Directories written before run ids existed are read too (``legacy=True``).
    """
    path = Path(path)
    if not path.is_dir():
        raise RunDirError(path, "no such run directory")
    try:
        summary = json.loads((path / "summary.json").read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunDirError(path, "not a run directory (no summary.json; a run may be starting there, "
                                "or its start was killed)") from None
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise _bad(path, f"summary.json does not parse ({type(exc).__name__})") from None
    if not isinstance(summary, dict):
        raise _bad(path, "summary.json is not a JSON object")
    run_id = summary.get("run_id")
    legacy = run_id is None
    if legacy:
        status = "finished" if summary.get("finished") else ("failed" if summary.get("error") else "interrupted")
    else:
        status = summary.get("status")
        if status not in STATUSES or not isinstance(run_id, str):
            raise _bad(path, f"summary.json has no valid status/run_id (status {status!r})")
    cycles = summary.get("cycles")
    if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 0:
        raise _bad(path, f"summary.json: cycles = {cycles!r}")
    live = False
    if status == "running":
        live = lock_is_live(path)
        if not live:
            status = "killed"

    try:
        scenario_text = (path / "scenario.toml").read_text(encoding="utf-8")
    except FileNotFoundError:
        raise _bad(path, "scenario.toml is missing") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise _bad(path, f"scenario.toml cannot be read ({type(exc).__name__})") from None
    if not legacy:
        first = scenario_text.split("\n", 1)[0]
        if first != SCENARIO_HEADER + run_id:
            raise _bad(path, f"scenario.toml belongs to another run ({first[:60]!r}, summary says {run_id!r})")

    events = _read_event_lines(path, cycles, run_id)

    arrays: dict[str, np.ndarray] = {}
    last_state = None
    if load_arrays:
        npz = path / "arrays.npz"
        if status == "finished" or legacy:
            if npz.is_file():
                arrays = _load_merged(path, npz, run_id)
        else:
            per = []
            for c in range(1, cycles + 1):
                data, last_state = _load_cycle(path, c, run_id)
                per.append(data)
            arrays = merge_arrays(per)
        if arrays and len(arrays["k"]) != cycles:
            raise _bad(path, f"arrays hold {len(arrays['k'])} cycles, summary.json {cycles}")
        if arrays and events and [e.get("k") for e in events] != arrays["k"].tolist():
            raise _bad(path, "arrays and events.jsonl disagree on the instantiations tried")
    elif cycles and not legacy and status != "finished":
        _, last_state = _load_cycle(path, cycles, run_id)
    return RunRecord(path, run_id, status, cycles, summary, events, scenario_text, arrays,
                     last_state, legacy, live)


def _read_event_lines(path: Path, cycles: int, run_id: str | None) -> list[dict]:
    try:
        raw = (path / "events.jsonl").read_bytes()
    except FileNotFoundError:
        raise _bad(path, "events.jsonl is missing") from None
    except OSError as exc:
        raise _bad(path, f"events.jsonl cannot be read ({exc.strerror})") from None
    lines = raw.split(b"\n")
    complete = lines[:-1]                           # the part after the last newline is in flight
    if len(complete) < cycles:
        raise _bad(path, f"events.jsonl has {len(complete)} complete lines, summary.json says {cycles} cycles")
    events = []
    for i, line in enumerate(complete[:cycles]):
        try:
            e = json.loads(line.decode("utf-8"))
        except (ValueError, UnicodeDecodeError):
            raise _bad(path, f"events.jsonl line {i + 1} does not parse") from None
        if not isinstance(e, dict) or e.get("cycle") != i + 1:
            raise _bad(path, f"events.jsonl line {i + 1} is not the event of cycle {i + 1}")
        if run_id is not None and e.get("run_id") != run_id:
            raise _bad(path, f"events.jsonl line {i + 1} belongs to run {e.get('run_id')!r}, not {run_id!r}")
        events.append(e)
    return events


def _load_merged(path: Path, npz: Path, run_id: str | None) -> dict[str, np.ndarray]:
    try:
        with np.load(npz, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:
        raise _bad(path, f"arrays.npz is damaged ({type(exc).__name__})") from None
    if run_id is not None and str(arrays.pop("run_id", "")) != run_id:
        raise _bad(path, "arrays.npz belongs to another run")
    arrays.pop("run_id", None)
    for k in ("k", "start", "path_lengths", "paths"):
        if k not in arrays:
            raise _bad(path, f"arrays.npz lacks {k}")
    if int(arrays["path_lengths"].sum()) != len(arrays["paths"]):
        raise _bad(path, "arrays.npz: paths and path_lengths disagree")
    return arrays


# --------------------------------------------------------------------------- helpers

def read_events(path: str | Path) -> list[dict]:
    """The complete cycles' events (through :func:`read_run`)."""
    return read_run(path, load_arrays=False).events


def read_summary(path: str | Path) -> dict:
    """The summary (through :func:`read_run`)."""
    return read_run(path, load_arrays=False).summary


def strip_wall_times(events: Iterable[dict]) -> list[dict]:
    """Events without their wall-clock fields and run id (for determinism comparisons)."""
    return [{k: v for k, v in e.items() if not k.startswith("wall") and k != "run_id"} for e in events]
