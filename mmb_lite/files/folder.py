"""A folder of ours, opened once without following links, every file in it reached through
that descriptor: :class:`Folder`.

One concept over some 300 lines: the folder is the one handle through which a file of ours
is looked at, read (bounded), written (atomically), deleted (only a regular file), listed
as an output in the manifest, or locked. Its methods share the descriptor and the rules of
:mod:`mmb_lite.files`; split apart they would each re-open the folder.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import secrets
import stat
from pathlib import Path
from typing import Any, TextIO

from .bounded import MAX_JSON_BYTES, MAX_NPZ_BYTES, MAX_TEXT_BYTES, load_npz, loads_json
from .entries import LOCK, MANIFEST, TEMPORARY, FileError, MissingFile, file_mode, kind_of, lstat_path, reason, sha256
from .lock import Lock

_O_DIR = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC


class Folder:
    """A directory opened without following links; every file is reached through it.

    ``Folder.open(path)`` opens an existing folder; ``Folder.open(path, create=True)``
    creates it (and its parents) first. Use it as a context manager, or :meth:`close`.
    ``path`` is only what error messages show."""

    fd: int | None                 # None once closed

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
            st = lstat_path(path, label)
            if st is None:
                parent = path.parent
                try:
                    parent.mkdir(parents=True, exist_ok=True)
                    os.mkdir(path, 0o777)
                except FileExistsError:
                    pass
                except OSError as exc:
                    raise FileError(label, f"cannot create the folder ({reason(exc)})") from None
        try:
            fd = os.open(path, _O_DIR & ~os.O_NOFOLLOW if follow else _O_DIR)
        except OSError as exc:
            st = lstat_path(path, label)
            if st is None:
                raise FileError(label, "no such folder") from None
            if not stat.S_ISDIR(st.st_mode):
                raise FileError(label, f"is a {kind_of(st)}, not a folder") from None
            raise FileError(label, f"cannot open the folder ({reason(exc)})") from None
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
            raise FileError(self.label, f"cannot list the folder ({reason(exc)})") from None

    def lstat(self, name: str) -> os.stat_result | None:
        try:
            return os.stat(name, dir_fd=self.fd, follow_symlinks=False)
        except FileNotFoundError:
            return None
        except OSError as exc:
            raise FileError(self.where(name), f"cannot be examined ({reason(exc)})") from None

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
                raise FileError(self.where(name), f"cannot create the folder ({reason(exc)})") from None
        self.expect(name, ("folder",))
        try:
            fd = os.open(name, _O_DIR, dir_fd=self.fd)
        except OSError as exc:
            raise FileError(self.where(name), f"cannot open the folder ({reason(exc)})") from None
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
            raise FileError(self.where(name), f"cannot be read ({reason(exc)})") from None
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
                    raise FileError(self.where(name), f"cannot be read ({reason(exc)})") from None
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
            raise FileError(self.where(name), f"cannot be written ({reason(exc)})") from None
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
                raise FileError(self.where(name), f"cannot be written ({reason(exc)})") from None
            raise

    def open_append(self, name: str) -> TextIO:
        """``name`` (a regular file, created if missing) open for appending, as a text file."""
        self.expect(name, ("missing", "file"), "a file")
        try:
            fd = os.open(name, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK,
                         file_mode(), dir_fd=self.fd)
        except OSError as exc:
            raise FileError(self.where(name), f"cannot be opened for writing ({reason(exc)})") from None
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
            raise FileError(self.where(name), f"cannot be deleted ({reason(exc)})") from None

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
            raise FileError(self.where(name), f"cannot be deleted ({reason(exc)})") from None

    def check_folder(self, name: str, pattern: re.Pattern) -> list[str]:
        """The entries of the sub-folder ``name``; :class:`FileError` naming the first that
        is not a regular file matching ``pattern`` (or a temporary file of ours)."""
        with self.sub(name) as sub:
            names = sub.names()
            for n in names:
                if not (pattern.fullmatch(n) or TEMPORARY.match(n)) or sub.kind(n) != "file":
                    raise FileError(sub.where(n), f"is a {sub.kind(n)} mmb-lite did not write; it is left alone")
            return names

    def remove_temporaries(self, names: set[str]) -> None:
        """Delete the temporary files ``.NAME.<hex>.tmp`` a killed write of ``NAME`` left."""
        for n in self.names():
            m = TEMPORARY.match(n)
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
