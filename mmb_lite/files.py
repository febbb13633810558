"""Every file operation on the directories mmb-lite writes: run, study and output folders.

Paths, folders and files come from outside and are not believed. This module is the one
place that creates, replaces, copies, deletes, locks and reads files in them, by rules that
hold whatever a careless or hostile user left there:

* **Nothing is followed.** A directory is opened once (``O_DIRECTORY | O_NOFOLLOW``) and
  every file in it is reached through that descriptor (``openat`` with ``O_NOFOLLOW``,
  ``unlinkat``, ``renameat``), so a symbolic link, a FIFO or a device where a file or
  folder of ours belongs is :class:`FileError` naming it, never written through, waited
  on or deleted. (The folders *above* the one a user names are the user's choice and are
  followed, as any program does.)
* **Nothing we did not write is replaced or deleted.** Layout files (a run's
  ``summary.json``, ...) are replaced only by their owners' rules (:mod:`mmb_lite.runlog`,
  :mod:`mmb_lite.study.sweep`); every other output (a figure, a table, a report) is written
  with :meth:`Folder.write_output`, which records its name and SHA-256 in the folder's
  manifest ``.mmb-lite-written`` and replaces or deletes a file only while it still has
  the content we wrote. A user's ``fig1.png`` is never touched: writing over it is
  :class:`FileError`.
* **Reads are bounded before anything is loaded.** Only regular files are read, opened
  non-blocking (a FIFO cannot hang a reader); their size is checked against a limit, a JSON
  document's nesting depth is counted before it is parsed, and an ``.npz`` archive's
  members are checked (names, count, declared uncompressed sizes) before any is
  decompressed, so a 2 MB file that inflates to 2 GB is refused, not loaded.
* **Writes are atomic.** A file is written to a temporary name beside it
  (``.NAME.<hex>.tmp``), flushed, and renamed over the old one: readers see the old file
  or the new one, and a kill leaves no half file.
* **One writer at a time.** :meth:`Folder.lock` takes ``flock`` on ``.lock`` (a regular
  file holding the holder's pid, host and what it does); a second process gets
  :class:`FileError` naming the holder, and a file system that cannot lock says so.

Every refusal is a :class:`FileError` (a :class:`~mmb_lite.errors.ScenarioError`: one line,
exit 2 in the CLI) that names the path and what was expected.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import io
import json
import os
import re
import secrets
import socket
import stat
import time
import zipfile
from pathlib import Path
from typing import Any

from .errors import ScenarioError

MANIFEST = ".mmb-lite-written"
LOCK = ".lock"

#: bounds on what is read (bytes, unless named otherwise); generous for anything mmb-lite
#: writes (a 1000-cycle run's events.jsonl is about 1 MB; its arrays.npz, 1000 evaluation
#: paths of some 2500 points, about 40 MB)
MAX_JSON_BYTES = 32 * 2**20
MAX_JSON_DEPTH = 64
MAX_TEXT_BYTES = 1 * 2**30            # events.jsonl, scenario.toml, a study's CSV tables
MAX_NPZ_BYTES = 1 * 2**30             # an .npz file on disk
MAX_NPZ_MEMBER_BYTES = 256 * 2**20   # one array, uncompressed
MAX_NPZ_TOTAL_BYTES = 512 * 2**20    # all arrays of one .npz, uncompressed
MAX_NPZ_MEMBERS = 64

_TMP = re.compile(r"^\.(?P<name>.+)\.[0-9a-f]{8}\.tmp$")
_O_DIR = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC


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


def _reason(exc: OSError) -> str:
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


def short(v: Any, n: int = 60) -> str:
    """``repr(v)`` cut to ``n`` characters (for messages that quote what was found)."""
    r = repr(v)
    return r if len(r) <= n else r[:n] + "..."


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


# --------------------------------------------------------------------------- JSON

def json_depth(data: bytes | str) -> int:
    """The deepest nesting of ``[`` and ``{`` in a JSON text, counted without parsing it
    (brackets inside strings do not count)."""
    import numpy as np

    raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else bytes(data)
    bare = re.sub(rb'"(?:[^"\\]|\\.)*"', b'""', raw)            # strings out: their brackets do not count
    steps = np.zeros(256, dtype=np.int8)
    steps[[ord("["), ord("{")]] = 1
    steps[[ord("]"), ord("}")]] = -1
    depth = np.cumsum(steps[np.frombuffer(bare, dtype=np.uint8)], dtype=np.int64)
    return int(depth.max(initial=0))


def loads_json(data: bytes | str, where: str | Path, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """Parse a JSON document whose depth is first checked against ``max_depth``;
    :class:`FileError` naming ``where`` if it is too deep or does not parse."""
    if json_depth(data) > max_depth:
        raise FileError(where, f"JSON nested deeper than {max_depth} levels: not a file mmb-lite wrote")
    try:
        return json.loads(data)
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise FileError(where, f"does not parse as JSON ({type(exc).__name__})") from None


# --------------------------------------------------------------------------- npz

def load_npz(data: bytes, where: str | Path, max_member: int = MAX_NPZ_MEMBER_BYTES,
             max_total: int = MAX_NPZ_TOTAL_BYTES) -> dict:
    """The arrays of an ``.npz`` archive held in ``data``, its members checked first: at
    most :data:`MAX_NPZ_MEMBERS` plain ``NAME.npy`` members whose declared uncompressed
    sizes are within the bounds (the zip reader never inflates a member past its declared
    size). Never unpickles. :class:`FileError` naming ``where`` otherwise."""
    import numpy as np

    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            infos = z.infolist()
            if len(infos) > MAX_NPZ_MEMBERS:
                raise FileError(where, f"holds {len(infos)} arrays (at most {MAX_NPZ_MEMBERS})")
            total = 0
            for info in infos:
                if not re.fullmatch(r"[A-Za-z0-9_]+\.npy", info.filename):
                    raise FileError(where, f"holds a member {info.filename[:60]!r} that is not an array")
                if info.file_size > max_member:
                    raise FileError(where, f"{info.filename} would inflate to {info.file_size} bytes "
                                           f"(at most {max_member})")
                total += info.file_size
            if total > max_total:
                raise FileError(where, f"would inflate to {total} bytes (at most {max_total})")
            out = {}
            for info in infos:
                with z.open(info) as fh:
                    out[info.filename[:-4]] = np.lib.format.read_array(fh, allow_pickle=False)
            return out
    except FileError:
        raise
    except (zipfile.BadZipFile, ValueError, OSError, EOFError, KeyError, TypeError, MemoryError,
            NotImplementedError, RuntimeError) as exc:
        raise FileError(where, f"is damaged ({type(exc).__name__})") from None


def npz_bytes(arrays: dict) -> bytes:
    import numpy as np

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


# --------------------------------------------------------------------------- folders

class Folder:
    """A directory opened without following links; every file is reached through it.

    ``Folder.open(path)`` opens an existing folder; ``Folder.open(path, create=True)``
    creates it (and its parents) first. Use it as a context manager, or :meth:`close`.
    ``path`` is only what error messages show."""

    def __init__(self, path: Path, fd: int, label: str):
        self.path, self.fd, self.label = path, fd, label

    # -- opening ------------------------------------------------------------------
    @classmethod
    def open(cls, path: str | Path, create: bool = False, label: str | None = None,
             follow: bool = False) -> "Folder":
        """``follow``: the folder itself may be reached through a symbolic link (for a
        folder the user names as the place of an output file, not for one we own)."""
        path = Path(path)
        label = label or str(path)
        if str(path) == "":
            raise FileError(label or "''", "expected a folder path, got an empty string")
        if create:
            st = _lstat(path, label)
            if st is None:
                parent = path.parent
                try:
                    parent.mkdir(parents=True, exist_ok=True)
                    os.mkdir(path, 0o777)
                except FileExistsError:
                    pass
                except OSError as exc:
                    raise FileError(label, f"cannot create the folder ({_reason(exc)})") from None
        try:
            fd = os.open(path, _O_DIR & ~os.O_NOFOLLOW if follow else _O_DIR)
        except OSError as exc:
            st = _lstat(path, label)
            if st is None:
                raise FileError(label, "no such folder") from None
            if not stat.S_ISDIR(st.st_mode):
                raise FileError(label, f"is a {kind_of(st)}, not a folder") from None
            raise FileError(label, f"cannot open the folder ({_reason(exc)})") from None
        return cls(path, fd, label)

    def __enter__(self) -> "Folder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None

    def where(self, name: str) -> str:
        return str(self.path / name)

    # -- looking ------------------------------------------------------------------
    def names(self) -> list[str]:
        try:
            return sorted(os.listdir(self.fd))
        except OSError as exc:
            raise FileError(self.label, f"cannot list the folder ({_reason(exc)})") from None

    def lstat(self, name: str) -> os.stat_result | None:
        try:
            return os.stat(name, dir_fd=self.fd, follow_symlinks=False)
        except FileNotFoundError:
            return None
        except OSError as exc:
            raise FileError(self.where(name), f"cannot be examined ({_reason(exc)})") from None

    def kind(self, name: str) -> str:
        return kind_of(self.lstat(name))

    def expect(self, name: str, kinds: tuple[str, ...], what: str = "") -> str:
        """The kind of ``name``; :class:`FileError` unless it is one of ``kinds``."""
        k = self.kind(name)
        if k not in kinds:
            raise FileError(self.where(name), f"is a {k} where {what or 'a ' + ' or a '.join(kinds)} belongs")
        return k

    def sub(self, name: str, create: bool = False) -> "Folder":
        """The sub-folder ``name`` (not a link); created if ``create`` and missing."""
        if create and self.lstat(name) is None:
            try:
                os.mkdir(name, 0o777, dir_fd=self.fd)
            except FileExistsError:
                pass
            except OSError as exc:
                raise FileError(self.where(name), f"cannot create the folder ({_reason(exc)})") from None
        self.expect(name, ("folder",))
        try:
            fd = os.open(name, _O_DIR, dir_fd=self.fd)
        except OSError as exc:
            raise FileError(self.where(name), f"cannot open the folder ({_reason(exc)})") from None
        return Folder(self.path / name, fd, self.where(name))

    # -- reading ------------------------------------------------------------------
    def _open_regular(self, name: str, limit: int) -> int:
        try:
            fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, dir_fd=self.fd)
        except FileNotFoundError:
            raise MissingFile(self.where(name)) from None
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise FileError(self.where(name), "is a symbolic link where a file belongs") from None
            raise FileError(self.where(name), f"cannot be read ({_reason(exc)})") from None
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            os.close(fd)
            raise FileError(self.where(name), f"is a {kind_of(st)} where a file belongs")
        if st.st_size > limit:
            os.close(fd)
            raise FileError(self.where(name), f"is {st.st_size} bytes (at most {limit} are read)")
        return fd

    def open_read(self, name: str, limit: int = MAX_NPZ_BYTES):
        """The regular file ``name`` (at most ``limit`` bytes) open for reading in binary."""
        return os.fdopen(self._open_regular(name, limit), "rb")

    def read(self, name: str, limit: int = MAX_TEXT_BYTES) -> bytes:
        """The bytes of the regular file ``name``, at most ``limit`` of them."""
        fd = self._open_regular(name, limit)
        try:
            chunks, left = [], limit + 1
            while left > 0:
                try:
                    b = os.read(fd, min(left, 1 << 20))
                except OSError as exc:
                    raise FileError(self.where(name), f"cannot be read ({_reason(exc)})") from None
                if not b:
                    break
                chunks.append(b)
                left -= len(b)
            data = b"".join(chunks)
            if len(data) > limit:
                raise FileError(self.where(name), f"grew past {limit} bytes while read")
            return data
        finally:
            os.close(fd)

    def read_text(self, name: str, limit: int = MAX_TEXT_BYTES) -> str:
        try:
            return self.read(name, limit).decode("utf-8")
        except UnicodeDecodeError:
            raise FileError(self.where(name), "is not UTF-8 text") from None

    def read_json(self, name: str, limit: int = MAX_JSON_BYTES) -> Any:
        return loads_json(self.read(name, limit), self.where(name))

    def read_npz(self, name: str, limit: int = MAX_NPZ_BYTES) -> dict:
        return load_npz(self.read(name, limit), self.where(name))

    # -- writing ------------------------------------------------------------------
    def write_atomic(self, name: str, data: bytes, fsync: bool = True) -> None:
        """Write ``data`` as ``name``: a regular file or nothing may be there (a link, a
        folder or a special file is :class:`FileError`). The caller owns the name."""
        self.expect(name, ("missing", "file"), "a file")
        tmp = f".{name}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC,
                         file_mode(), dir_fd=self.fd)
        except OSError as exc:
            raise FileError(self.where(name), f"cannot be written ({_reason(exc)})") from None
        try:
            try:
                view = memoryview(data)
                while view:
                    view = view[os.write(fd, view):]
                if fsync:
                    os.fsync(fd)
            finally:
                os.close(fd)
            self.expect(name, ("missing", "file"), "a file")
            os.rename(tmp, name, src_dir_fd=self.fd, dst_dir_fd=self.fd)
        except BaseException as exc:
            with contextlib.suppress(OSError):
                os.unlink(tmp, dir_fd=self.fd)
            if isinstance(exc, OSError):
                raise FileError(self.where(name), f"cannot be written ({_reason(exc)})") from None
            raise

    def open_append(self, name: str):
        """``name`` (a regular file, created if missing) open for appending, as a text file."""
        self.expect(name, ("missing", "file"), "a file")
        try:
            fd = os.open(name, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK,
                         file_mode(), dir_fd=self.fd)
        except OSError as exc:
            raise FileError(self.where(name), f"cannot be opened for writing ({_reason(exc)})") from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise FileError(self.where(name), "is not a regular file")
        return os.fdopen(fd, "a", encoding="utf-8")

    def remove(self, name: str) -> None:
        """Delete the regular file ``name`` (a missing one is fine); never a link's target."""
        k = self.kind(name)
        if k == "missing":
            return
        if k != "file":
            raise FileError(self.where(name), f"is a {k}; mmb-lite only deletes files it wrote")
        try:
            os.unlink(name, dir_fd=self.fd)
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise FileError(self.where(name), f"cannot be deleted ({_reason(exc)})") from None

    def remove_folder(self, name: str, pattern: re.Pattern) -> None:
        """Delete the sub-folder ``name`` if it holds only regular files matching ``pattern``
        (and temporary files of ours); :class:`FileError` naming the first that does not."""
        if self.lstat(name) is None:
            return
        names = self.check_folder(name, pattern)
        with self.sub(name) as sub:
            for n in names:
                sub.remove(n)
        try:
            os.rmdir(name, dir_fd=self.fd)
        except OSError as exc:
            raise FileError(self.where(name), f"cannot be deleted ({_reason(exc)})") from None

    def check_folder(self, name: str, pattern: re.Pattern) -> list[str]:
        """The entries of the sub-folder ``name``; :class:`FileError` naming the first that
        is not a regular file matching ``pattern`` (or a temporary file of ours)."""
        with self.sub(name) as sub:
            names = sub.names()
            for n in names:
                if not (pattern.fullmatch(n) or _TMP.match(n)) or sub.kind(n) != "file":
                    raise FileError(sub.where(n), f"is a {sub.kind(n)} mmb-lite did not write; it is left alone")
            return names

    def remove_temporaries(self, names: set[str]) -> None:
        """Delete the temporary files ``.NAME.<hex>.tmp`` a killed write of ``NAME`` left."""
        for n in self.names():
            m = _TMP.match(n)
            if m and m.group("name") in names and self.kind(n) == "file":
                self.remove(n)

    # -- outputs (the manifest) ---------------------------------------------------
    def manifest(self) -> dict[str, dict[str, str]]:
        """Name -> ``{"sha256": ..., "what": ...}`` of each output mmb-lite wrote here
        (:meth:`write_output`); entries of any other shape are ignored."""
        if self.lstat(MANIFEST) is None:
            return {}
        try:
            m = self.read_json(MANIFEST)
        except FileError:
            return {}
        if not isinstance(m, dict):
            return {}
        return {k: v for k, v in m.items() if isinstance(k, str) and isinstance(v, dict)
                and isinstance(v.get("sha256"), str) and isinstance(v.get("what"), str)}

    def owns(self, name: str, manifest: dict | None = None, what: str | None = None) -> bool:
        """True if ``name`` is a regular file with the content mmb-lite last wrote there
        (and, given ``what``, wrote as that kind of output: a report never replaces a table)."""
        manifest = self.manifest() if manifest is None else manifest
        entry = manifest.get(name)
        if entry is None or (what is not None and entry["what"] != what) or self.kind(name) != "file":
            return False
        try:
            return sha256(self.read(name, MAX_NPZ_BYTES)) == entry["sha256"]
        except FileError:
            return False

    def check_outputs(self, outputs: dict[str, str]) -> None:
        """:class:`FileError` for the first output (name -> what) that :meth:`write_output`
        would refuse to replace (checked before the work that makes them)."""
        m = self.manifest()
        for n, what in outputs.items():
            if self.lstat(n) is not None and not self.owns(n, m, what):
                raise FileError(self.where(n), f"exists and is not {what} mmb-lite wrote (or was changed since): "
                                               "it is left alone; move it or write elsewhere")

    def write_output(self, name: str, data: bytes, what: str) -> Path:
        """Write the output ``name``, ``what`` kind of output it is ("a figure", "a table",
        "a report", ...), replacing only a file mmb-lite wrote there as the same kind and
        nobody changed since; records it in the manifest."""
        if not re.fullmatch(r"[\w][\w.+=-]*", name) or name in (MANIFEST, LOCK):
            raise FileError(self.where(name), "expected a plain file name")
        self.check_outputs({name: what})
        m = self.manifest()
        self.write_atomic(name, data)
        m[name] = {"sha256": sha256(data), "what": what}
        self.write_atomic(MANIFEST, (json.dumps(m, indent=0, sort_keys=True) + "\n").encode(), fsync=False)
        return self.path / name

    def forget_outputs(self, names: list[str]) -> None:
        """Drop ``names`` from the manifest (after they were deleted)."""
        m = self.manifest()
        if any(n in m for n in names):
            for n in names:
                m.pop(n, None)
            self.write_atomic(MANIFEST, (json.dumps(m, indent=0, sort_keys=True) + "\n").encode(), fsync=False)

    # -- the lock -----------------------------------------------------------------
    def lock(self, doing: dict, flag: str = "") -> "Lock":
        """Take the folder's lock (:class:`Lock`) for the work described by ``doing``."""
        return Lock(self, doing, flag)

    def lock_record(self) -> dict:
        """What ``.lock`` says of its holder (``{}`` if nothing readable)."""
        if self.kind(LOCK) != "file":
            return {}
        try:
            rec = loads_json(self.read(LOCK, 4096) or b"{}", self.where(LOCK))
        except FileError:
            return {}
        return rec if isinstance(rec, dict) else {}

    def holder(self) -> str:
        """Who holds (or last held) the lock, in words, from ``.lock``'s record."""
        info = self.lock_record()
        if not info:
            return "another process"
        doing = info.get("doing") or (f"run {info['run_id']}" if info.get("run_id") else "a run")
        return f"process {info.get('pid')} on host {info.get('host')} ({doing})"

    def held(self) -> bool:
        """True if some process holds the flock of ``.lock`` (tried, not taken)."""
        import fcntl

        if self.kind(LOCK) != "file":
            return False
        try:
            fd = os.open(LOCK, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, dir_fd=self.fd)
        except OSError:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            return False
        except OSError as exc:
            return exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN)
        finally:
            os.close(fd)


def kind(path: str | Path) -> str:
    """:func:`kind_of` the entry at ``path``, the link itself if it is one."""
    return kind_of(_lstat(Path(path), str(path)))


def _lstat(path: Path, label: str) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise FileError(label, f"cannot be examined ({_reason(exc)})") from None


class Lock:
    """``flock`` on ``FOLDER/.lock``; the file names the holder (pid, host, what it does).

    A second process gets :class:`FileError` naming the holder; a lock left by a killed
    process is held by nobody and is taken over (``previous`` is its record). ``.lock``
    must be a regular file that is empty or holds such a record: anything else there is
    not ours and is refused. A file system without ``flock`` is :class:`FileError`
    saying so (choose a local folder)."""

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
            raise FileError(where, f"cannot be opened ({_reason(exc)})") from None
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
            raise FileError(folder.label, f"this file system cannot lock files ({_reason(exc)}): "
                                          "choose a folder on a local file system") from None
        self.fd = fd
        self.previous = folder.lock_record()
        self.write(doing)

    def write(self, doing: dict) -> None:
        info = {"pid": os.getpid(), "host": socket.gethostname(), **doing,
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

    def __enter__(self) -> "Lock":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except (OverflowError, ValueError, OSError):
        return False
    return True


# --------------------------------------------------------------------------- single files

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
        raise FileError(path, f"cannot be read ({_reason(exc)})") from None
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
        raise FileError(path, f"cannot be read ({_reason(exc)})") from None
    finally:
        os.close(fd)


def read_text(path: str | Path, limit: int = MAX_TEXT_BYTES) -> str:
    """:func:`read_file` decoded as UTF-8."""
    try:
        return read_file(path, limit).decode("utf-8")
    except UnicodeDecodeError:
        raise FileError(path, "is not UTF-8 text") from None
