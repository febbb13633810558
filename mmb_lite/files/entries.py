"""An entry on disk, as the rules of :mod:`mmb_lite.files` see it: what kind it is (a file,
a folder, a link, a special file, or missing), the names that are ours in every folder we
write (the manifest, the lock, temporary files), and :class:`FileError`, the one-line
refusal that names the path."""

from __future__ import annotations

import hashlib
import os
import re
import stat
from pathlib import Path
from typing import Any

from ..errors import ScenarioError

MANIFEST = ".mmb-lite-written"
LOCK = ".lock"
#: a temporary file of ours, ``.NAME.<hex>.tmp`` (:meth:`Folder.write_atomic <mmb_lite.files.Folder.write_atomic>`)
TEMPORARY = re.compile(r"^\.(?P<name>.+)\.[0-9a-f]{8}\.tmp$")


class FileError(ScenarioError):
    """A path that cannot be used as asked: one line naming it and why."""

    def __init__(self, path: str | Path, expected: str):
        super().__init__(str(path), "", expected)


class MissingFile(FileError):
    """A file that is not there (where the caller may go on without it)."""

    def __init__(self, path: str | Path):
        super().__init__(path, "no such file")


def file_mode() -> int:
    """The permissions the process umask gives a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def reason(exc: OSError) -> str:
    """The system's reason for ``exc``, in its words."""
    return exc.strerror or str(exc)


def kind_of(st: os.stat_result | None) -> str:
    """``missing``, ``file``, ``folder``, ``symbolic link`` or ``special file``."""
    if st is None:
        return "missing"
    if stat.S_ISREG(st.st_mode):
        return "file"
    if stat.S_ISDIR(st.st_mode):
        return "folder"
    if stat.S_ISLNK(st.st_mode):
        return "symbolic link"
    return "special file (FIFO, socket or device)"


def kind(path: str | Path) -> str:
    """:func:`kind_of` the entry at ``path``, the link itself if it is one."""
    return kind_of(lstat_path(Path(path), str(path)))


def lstat_path(path: Path, label: str) -> os.stat_result | None:
    """``os.lstat(path)``, None if missing; :class:`FileError` naming ``label`` if it cannot be examined."""
    try:
        return os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise FileError(label, f"cannot be examined ({reason(exc)})") from None


def short(v: Any, n: int = 60) -> str:
    """``repr(v)`` cut to ``n`` characters (for messages that quote what was found)."""
    r = repr(v)
    return r if len(r) <= n else r[:n] + "..."


def sha256(data: bytes) -> str:
    """The SHA-256 of ``data``, in hex."""
    return hashlib.sha256(data).hexdigest()
