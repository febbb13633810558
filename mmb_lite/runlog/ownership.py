"""Whose a run directory is: which files replacing an earlier run may delete (the run's
own layout and the figures its manifest vouches for, nothing else, summary first), and
the ``.lock`` a live run holds (a second writer is refused, naming the holder; a lock left
by a killed process is taken over)."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

from .. import files
from ..files import LOCK, MANIFEST, FileError, Folder
from .layout import (CYCLE_FILE, DRAWN, ERROR_FILE, RUN_FILES, RUN_ID, SCENARIO_HEADER, STATUSES, RunDirError,
                     open_folder)


def _own_temporary(name: str, outputs: Iterable[str] = ()) -> bool:
    m = files.TEMPORARY.match(name)
    return m is not None and m.group("name") in {*RUN_FILES, ERROR_FILE, MANIFEST, *outputs}


def replace_plan(folder: Folder) -> tuple[list[str], list[str]]:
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
        if not isinstance(run_id, str) or not RUN_ID.fullmatch(run_id) or summary.get("status") not in STATUSES:
            raise RunDirError(folder.where("summary.json"), "is not the summary of a run mmb-lite wrote; "
                                                            "nothing is deleted")
        if "scenario.toml" in rest:
            header = folder.read("scenario.toml", files.MAX_TEXT_BYTES).split(b"\n", 1)[0]
            if header != (SCENARIO_HEADER + run_id).encode():
                raise RunDirError(folder.where("scenario.toml"), "is not the scenario of the run there; "
                                                                 "nothing is deleted")
    order = ["summary.json"] + [n for n in names if n not in ("summary.json", MANIFEST)] + [MANIFEST]
    return [n for n in order if n in names], outputs


def clear_previous_run(folder: Folder) -> None:
    """Remove an earlier run from ``folder`` (whose lock we hold): summary first, then the
    rest, after checking that every entry is the run's (:func:`replace_plan`)."""
    delete, _ = replace_plan(folder)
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
    with open_folder(path, f"{flag} {path}") as folder:
        check_replaceable_folder(folder)


def check_replaceable_folder(folder: Folder) -> None:
    """:func:`check_replaceable` of an open folder."""
    if folder.held():
        raise RunDirError(folder.label, f"in use: {folder.holder()} holds its lock")
    folder.expect(LOCK, ("missing", "file"), "the lock file")
    replace_plan(folder)


def lock_folder(folder: Folder, run_id: str, flag: str) -> files.Lock:
    """Take ``folder``'s lock for the run ``run_id`` (:class:`RunDirError` if it is held)."""
    try:
        return folder.lock({"run_id": run_id, "doing": f"run {run_id}"}, flag)
    except FileError as exc:
        raise RunDirError(exc.source, exc.expected) from None


def w_close(lock: files.Lock, folder: Folder) -> None:
    """Release ``lock`` and close ``folder``."""
    lock.release()
    folder.close()
