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

The package: :mod:`.entries` (what is on disk; :class:`FileError`), :mod:`.bounded`
(JSON and ``.npz`` parsed within bounds), :mod:`.folder` (:class:`Folder`), :mod:`.lock`
(:class:`Lock`) and :mod:`.user_files` (a file the user names, to write or to read).
"""

from .bounded import (MAX_JSON_BYTES, MAX_JSON_DEPTH, MAX_NPZ_BYTES, MAX_NPZ_MEMBER_BYTES, MAX_NPZ_MEMBERS,
                      MAX_NPZ_TOTAL_BYTES, MAX_TEXT_BYTES, json_depth, load_npz, loads_json, npz_bytes)
from .entries import (LOCK, MANIFEST, TEMPORARY, FileError, MissingFile, file_mode, kind, kind_of, reason, sha256,
                      short)
from .folder import Folder
from .lock import Lock, pid_alive
from .user_files import check_outputs, read_file, read_text, write_output

__all__ = [
    "FileError", "MissingFile", "Folder", "Lock", "check_outputs", "write_output", "read_file", "read_text",
    "kind", "kind_of", "short", "sha256", "file_mode", "reason", "pid_alive", "json_depth", "loads_json",
    "load_npz", "npz_bytes", "MANIFEST", "LOCK", "TEMPORARY", "MAX_JSON_BYTES", "MAX_JSON_DEPTH",
    "MAX_TEXT_BYTES", "MAX_NPZ_BYTES", "MAX_NPZ_MEMBER_BYTES", "MAX_NPZ_TOTAL_BYTES", "MAX_NPZ_MEMBERS",
]
