"""Copying a finished run into another run directory (``mmb-lite sweep --merge``), by the
rules a writer follows: the source read whole and only read, the destination taken under
its lock and replaced by the ownership rule, its summary written last."""

from __future__ import annotations

from pathlib import Path

from .. import files
from ..files import FileError
from ..record import Run
from .layout import DRAWN, DRAWN_KINDS, RunDirError, open_folder
from .ownership import check_replaceable_folder, clear_previous_run, lock_folder, w_close
from .reading import read_folder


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
    folder = open_folder(dst, f"{flag} destination {dst}", create=True)
    try:
        lock = lock_folder(folder, rec.run_id, flag)
    except BaseException:
        folder.close()
        raise
    try:
        if _holds_finished_run(folder):
            return False
        clear_previous_run(folder)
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
    with open_folder(dst, f"--merge destination {dst}") as folder:
        if folder.held():
            raise RunDirError(folder.label, f"in use: {folder.holder()} holds its lock")
        if _holds_finished_run(folder):
            return False
        check_replaceable_folder(folder)
    return True


def _holds_finished_run(folder) -> bool:
    """True if ``folder`` holds a finished run (kept by a merge); an unreadable one is not."""
    try:
        return read_folder(folder, load_arrays=False).status == "finished"
    except FileError:
        return False


def _copyable(src: str | Path) -> tuple[Run, dict[str, bytes], dict[str, bytes]]:
    """The finished run in ``src``, read whole once, and the bytes a copy takes from it:
    its layout files, and the figures it drew that its manifest vouches for."""
    with open_folder(src, f"--merge source {src}") as folder:
        layout: dict[str, bytes] = {}
        rec = read_folder(folder, load_arrays=True, raw=layout)
        if rec.status != "finished":
            raise RunDirError(folder.label, f"the run there is {rec.status}, not finished")
        manifest = folder.manifest()
        drawn = {}
        for n, what in DRAWN.items():
            if what in DRAWN_KINDS and folder.owns(n, manifest, what):
                drawn[n] = folder.read(n, files.MAX_NPZ_BYTES)
        return rec, layout, drawn
