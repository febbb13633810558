"""The files a user names: an output file (a figure, an animation, a comparison) written
where the user said, never over a file mmb-lite did not write, and an input file (a
scenario, a study file) read only if it is a regular file, bounded."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .bounded import MAX_TEXT_BYTES
from .entries import FileError, MissingFile, kind, kind_of, reason
from .folder import Folder


def check_outputs(folder: str | Path, outputs: dict[str, str], flag: str = "--out") -> None:
    """Refuse, before the work that makes them, the outputs (name -> what) in ``folder`` (the
    user named it: it may be reached through a link, or not exist yet) that would land on a
    file mmb-lite did not write as that kind of output."""
    folder = Path(folder)
    if kind(folder) == "missing":
        return                              # created when the first output is written
    with Folder.open(folder, follow=True, label=f"{flag} {folder}") as f:
        f.check_outputs(outputs)


def write_output(path: str | Path, data: bytes, what: str) -> Path:
    """Write the output file ``path`` the user named (:meth:`Folder.write_output` in its
    folder, which is created if missing and may be reached through a link)."""
    path = Path(path)
    if not path.name or path.name in (".", ".."):
        raise FileError(str(path) or "''", "expected a file path")
    with Folder.open(path.parent, create=True, follow=True) as f:
        return f.write_output(path.name, data, what)


def read_file(path: str | Path, limit: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of the file ``path`` the user named (a scenario, a study file): it may be
    reached through a link, but must be a regular file (a FIFO or a device is refused, not
    waited on), at most ``limit`` bytes."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise MissingFile(path) from None
    except OSError as exc:
        raise FileError(path, f"cannot be read ({reason(exc)})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise FileError(path, f"is a {kind_of(st)}, not a file")
        if st.st_size > limit:
            raise FileError(path, f"is {st.st_size} bytes (at most {limit} are read)")
        with os.fdopen(os.dup(fd), "rb") as fh:
            data = fh.read(limit + 1)
        if len(data) > limit:
            raise FileError(path, f"grew past {limit} bytes while read")
        return data
    except OSError as exc:
        raise FileError(path, f"cannot be read ({reason(exc)})") from None
    finally:
        os.close(fd)


def read_text(path: str | Path, limit: int = MAX_TEXT_BYTES) -> str:
    """:func:`read_file` decoded as UTF-8."""
    try:
        return read_file(path, limit).decode("utf-8")
    except UnicodeDecodeError:
        raise FileError(path, "is not UTF-8 text") from None
