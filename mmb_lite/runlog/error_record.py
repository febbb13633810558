"""The error record of a study's cell: ``error.txt``, beside the run's own files, why a
worker saw the run fail; written as an output, so it is replaced or deleted only while it
is what mmb-lite wrote."""

from __future__ import annotations

from pathlib import Path

from .. import files
from ..files import FileError
from .layout import DRAWN, ERROR_FILE, open_folder


def write_error(path: str | Path, text: str) -> None:
    """Record why the run in ``path`` failed (``error.txt``, a study's file beside the run's
    own, written as an output: it is replaced or deleted only while it is what we wrote)."""
    with open_folder(path, str(path), create=True) as folder:
        folder.write_output(ERROR_FILE, text.encode("utf-8"), "an error record")


def clear_error(path: str | Path) -> None:
    """Delete the ``error.txt`` :func:`write_error` left in ``path`` (if it is still ours)."""
    if files.kind(path) != "folder":
        return
    with open_folder(path, str(path)) as folder:
        if folder.owns(ERROR_FILE, what=DRAWN[ERROR_FILE]):
            folder.remove(ERROR_FILE)
            folder.forget_outputs([ERROR_FILE])


def read_error(path: str | Path) -> str:
    """The last line of ``path/error.txt`` ("" if there is none we wrote)."""
    try:
        with open_folder(path, str(path)) as folder:
            if not folder.owns(ERROR_FILE, what=DRAWN[ERROR_FILE]):
                return ""
            lines = folder.read(ERROR_FILE, 2**20).decode("utf-8", "replace").strip().splitlines()
            return lines[-1] if lines else "failed"
    except FileError:
        return ""
