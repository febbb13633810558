"""Writing a run directory: :class:`RunWriter` owns it while a run writes it, and commits
each cycle by the commit rule (cycle file, event line, then the summary)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TextIO

import numpy as np

from .. import files
from ..files import MANIFEST, FileError, Folder, npz_bytes, sha256
from ..record import Run
from .layout import (CYCLE_FILE, DRAWN, DRAWN_KINDS, RUN_FILES, SCENARIO_HEADER, RunDirError, cycle_name, dumps,
                     merge_arrays, new_run_id, open_folder)
from .ownership import clear_previous_run, lock_folder, replace_plan, w_close
from .reading import load_cycle, read_folder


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
        self._events: TextIO | None = None
        self._cycles_dir: Folder | None = None
        self.cycles = 0

    # -- opening ------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | Path, scenario_toml: str, flag: str = "--out") -> "RunWriter":
        label = f"{flag} {path}"
        folder = open_folder(path, label, create=True)
        run_id = new_run_id()
        try:
            replace_plan(folder)                # refuse a foreign folder before writing even a lock
            lock = lock_folder(folder, run_id, flag)
        except BaseException:
            folder.close()
            raise
        try:
            clear_previous_run(folder)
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
        folder = open_folder(path, label)
        try:
            rec = read_folder(folder, load_arrays=False)
            lock = lock_folder(folder, rec.run_id, "--resume")
        except FileError as exc:
            folder.close()
            raise RunDirError(exc.source, exc.expected) from None
        except BaseException:
            folder.close()
            raise
        try:
            rec = read_folder(folder, load_arrays=False)       # again, now that nobody writes
            w = cls(folder, rec.run_id, lock, rec.scenario_sha256)
            w.cycles = len(rec.cycles)
            folder.write_atomic("events.jsonl", "".join(dumps(e) + "\n" for e in rec.event_records()).encode())
            w._cycles_dir = folder.sub("cycles", create=True)
            for n in w._cycles_dir.names():
                if CYCLE_FILE.fullmatch(n) and int(n[:6]) <= w.cycles:
                    continue
                if not (CYCLE_FILE.fullmatch(n) or files.TEMPORARY.match(n)):
                    raise RunDirError(w._cycles_dir.where(n), "is not a cycle file of this run; it is left alone")
                w._cycles_dir.remove(n)
            manifest = folder.manifest()
            drawn = [n for n, what in DRAWN.items() if what in DRAWN_KINDS and folder.owns(n, manifest, what)]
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
        events, cycles_dir = self._events, self._cycles_dir
        assert events is not None and cycles_dir is not None      # opened by create or resume
        cycles_dir.write_atomic(cycle_name(cycle), npz_bytes(data))
        events.write(dumps(event) + "\n")
        events.flush()
        os.fsync(events.fileno())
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
            per_cycle = [load_cycle(self.folder, c, self.run_id)[0] for c in range(1, self.cycles + 1)]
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
