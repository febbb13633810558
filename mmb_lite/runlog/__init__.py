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

The package, one part of the run directory each: :mod:`.layout` (its files, statuses and
arrays), :mod:`.ownership` (what a replacement may delete; the lock), :mod:`.writer`
(:class:`RunWriter`), :mod:`.reading` (:func:`read_run`) with :mod:`.checks` (what each
file must hold), :mod:`.copying` (:func:`copy_run`, for ``sweep --merge``) and
:mod:`.error_record` (a study cell's ``error.txt``).
"""

from .copying import check_copy, copy_run
from .error_record import clear_error, read_error, write_error
from .layout import (CYCLE_FILE, DRAWN, ERROR_FILE, MAX_CYCLES, MAX_EVENT_BYTES, RUN_FILES, SCENARIO_HEADER,
                     STATUSES, RunDirError, cycle_arrays, dumps, event_record, merge_arrays, new_run_id, split_paths)
from .ownership import check_replaceable
from .reading import arrays_whole, read_events, read_run, read_summary, strip_wall_times
from .writer import RunWriter

__all__ = [
    "RunWriter", "RunDirError", "read_run", "read_events", "read_summary", "strip_wall_times", "arrays_whole",
    "check_replaceable", "copy_run", "check_copy", "write_error", "clear_error", "read_error",
    "event_record", "cycle_arrays", "merge_arrays", "split_paths", "dumps", "new_run_id",
    "STATUSES", "SCENARIO_HEADER", "RUN_FILES", "ERROR_FILE", "CYCLE_FILE", "MAX_CYCLES", "MAX_EVENT_BYTES", "DRAWN",
]
