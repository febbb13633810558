"""One writer at a time: :class:`Lock`, ``flock`` on a folder's ``.lock``, which names its
holder; a lock held by another process is told from a file system that cannot lock."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import socket
import stat
import time
import weakref
from typing import TYPE_CHECKING

from .bounded import loads_json
from .entries import LOCK, FileError, file_mode, reason

if TYPE_CHECKING:
    from .folder import Folder


class Lock:
    """``flock`` on ``FOLDER/.lock``; the file names the holder (pid, host, what it does).

    A second process gets :class:`FileError` naming the holder; a lock left by a killed
    process is held by nobody and is taken over (``previous`` is its record). ``.lock``
    must be a regular file that is empty or holds such a record: anything else there is
    not ours and is refused. A file system without ``flock`` is :class:`FileError`
    saying so (choose a local folder).

    A process forked while a lock is held (a sweep's pool worker) closes its copy of the
    descriptor at once: the copy would otherwise keep the ``flock`` after this process
    releases it, until the child exits, and a sweep started right after the last one
    would find its folder "in use" by a worker that is only shutting down."""

    def __init__(self, folder: Folder, doing: dict, flag: str = ""):
        import fcntl

        self.folder = folder
        where = folder.where(LOCK)
        folder.expect(LOCK, ("missing", "file"), "the lock file")
        if folder.kind(LOCK) == "file":
            raw = folder.read(LOCK, 4096)
            rec = None
            with contextlib.suppress(FileError):
                rec = loads_json(raw, where) if raw.strip() else {}
            if not isinstance(rec, dict) or (rec and "pid" not in rec):
                raise FileError(where, "is not a lock file mmb-lite wrote: it is left alone; choose another folder")
        try:
            fd = os.open(LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC,
                         file_mode(), dir_fd=folder.fd)
        except OSError as exc:
            raise FileError(where, f"cannot be opened ({reason(exc)})") from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise FileError(where, "is not a regular file")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise FileError(folder.label, f"in use: {folder.holder()} holds its lock; wait for it, or "
                                              f"choose another {flag or 'folder'}") from None
            raise FileError(folder.label, f"this file system cannot lock files ({reason(exc)}): "
                                          "choose a folder on a local file system") from None
        self.fd: int | None = fd       # None once released
        _HELD.add(self)
        self.previous = folder.lock_record()
        self.write(doing)

    def write(self, doing: dict) -> None:
        info = {"pid": os.getpid(), "host": socket.gethostname(), **doing,
                "since": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
        data = (json.dumps(info) + "\n").encode()
        fd = self.fd
        assert fd is not None, "write() on a released lock"
        os.ftruncate(fd, 0)
        os.pwrite(fd, data, 0)

    def release(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(self.fd, 0)
            os.close(self.fd)          # closing drops the flock
            self.fd = None
            _HELD.discard(self)

    def __enter__(self) -> "Lock":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


_HELD: "weakref.WeakSet[Lock]" = weakref.WeakSet()
"""The locks this process holds (what a forked child must not keep)."""


def _close_inherited_locks() -> None:
    """In a forked child: close the descriptors of the parent's locks (see :class:`Lock`);
    the parent still holds them."""
    for lock in list(_HELD):
        if lock.fd is not None:
            with contextlib.suppress(OSError):
                os.close(lock.fd)
            lock.fd = None
    _HELD.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_close_inherited_locks)


def pid_alive(pid: int) -> bool:
    """True if a process ``pid`` exists on this host (it may be another user's)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except (OverflowError, ValueError, OSError):
        return False
    return True
