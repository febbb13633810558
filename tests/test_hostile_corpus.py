"""Every command against a hostile corpus: no traceback, the right exit code, one
``error:`` line, and nothing outside the paths given touched.

The corpus lives in one temporary tree that also holds *canaries*: ``canary/secret.txt``,
``canary/dir/keep.txt`` (what symbolic links in the corpus point at) and the folders of a
user's own files. After every case each canary must be byte-identical, with the same inode
and modification time (so not replaced by a copy either), and no file may have appeared or
vanished in the canary folders.

Cases are grouped by classes of hostile input (``CLASS:case`` in the test ids). Each asserts:
no traceback; the case's exit code (2 for bad input; 0 where the input is refused in part by
design, e.g. a damaged run a ``--merge`` leaves out with a ``warning:``); on exit 2 stderr
ends in exactly one ``error:`` line (notes before it are one line each) with no raw control
character; the canaries untouched. Most run in-process through :func:`mmb_lite.cli.main`;
the FIFO cases run in a forked child (the package already imported) killed after a
timeout, so a command that waits on a FIFO fails its case instead of hanging the suite.
Figures are built from what the command read but not drawn (:func:`helpers.no_raster`: a
PNG is a stub): drawing valid figures is tested elsewhere, here it would cost seconds a case.
Where it fits, hypothesis generates the input (random summary fields, random bytes as a
summary, random results.csv cells and study.json keys, random override strings); the plot
and report ones take a few examples by default and more under ``-m slow``.

The same hostile input through a second command is marked ``slow`` (``-m slow``); the
read-only cases are skipped when running as root (root ignores permissions).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shutil
import signal
import stat
import struct
import sys
import tempfile
import time
import traceback
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mmb_lite import cli

from helpers import examples, no_raster

pytestmark = pytest.mark.xdist_group("hostile-corpus")     # one test process makes its world once

ROOT = Path(__file__).resolve().parent.parent
EXP1 = ROOT / "scenarios" / "paper_exp1.toml"
TINY = ["protocol.epochs=1", "protocol.leg_cycles_per_epoch=1", "protocol.t_max_s=2", "protocol.max_cycles=1"]
USER_FILES = {"paper.pdf": b"%PDF-1.4 a thesis", "fig1.png": b"\x89PNG\r\n\x1a\n figure", "talk.gif": b"GIF89a talk",
              "logo.svg": b"<svg/>", "defense.mp4": b"\x00\x00\x00\x18ftypmp42", "draft.tmp": b"draft"}
CELL = "paper_exp1-planar-1"
LONG = "n" * 300                     # one path component longer than NAME_MAX (255)
AS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0
FORK_TIMEOUT_S = 10.0


# --------------------------------------------------------------------------- calling the CLI

def _call(argv: list[str], cwd: Path | None = None) -> tuple[int, str, str]:
    """``mmb-lite ARGV`` in this process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), no_raster():
            try:
                code = cli.main([str(a) for a in argv])
            except SystemExit as exc:            # argparse
                code = exc.code
    finally:
        os.chdir(old)
    return code, out.getvalue(), err.getvalue()


def _forked(argv: list[str], cwd: Path | None = None, timeout: float = FORK_TIMEOUT_S) -> tuple[int, str, str]:
    """``mmb-lite ARGV`` in a forked child (the package is already imported: no start-up
    cost), killed after ``timeout`` s: a hang is exit code "hang", not a stuck suite."""
    with tempfile.TemporaryFile() as fo, tempfile.TemporaryFile() as fe:
        pid = os.fork()
        if pid == 0:                                    # the child: never returns
            code = 70
            try:
                os.dup2(fo.fileno(), 1)
                os.dup2(fe.fileno(), 2)
                sys.stdout = open(1, "w", closefd=False)
                sys.stderr = open(2, "w", closefd=False)
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                if cwd is not None:
                    os.chdir(cwd)
                try:
                    with no_raster():
                        code = cli.main([str(a) for a in argv])
                except SystemExit as exc:
                    code = exc.code if isinstance(exc.code, int) else 2
            except BaseException:
                traceback.print_exc()
                code = 70
            finally:
                with contextlib.suppress(Exception):
                    sys.stdout.flush()
                    sys.stderr.flush()
                os._exit(code if isinstance(code, int) else 70)
        deadline = time.monotonic() + timeout
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                code = os.waitstatus_to_exitcode(status)
                break
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                code = "hang"
                break
            time.sleep(0.01)
        fo.seek(0)
        fe.seek(0)
        return code, fo.read().decode("utf-8", "replace"), fe.read().decode("utf-8", "replace")


#: stderr lines a failing command may print before its error line
_NOTES = ("note: ", "resuming ", "warning: ")


def assert_handled(code, err: str, want, what="") -> None:
    """No traceback; exit ``want`` (an int or a set); on exit 2 stderr ends in exactly one
    ``error:`` line and says nothing else but notes."""
    assert code != "hang", f"{what}: hung (killed after {FORK_TIMEOUT_S} s)\n{err}"
    assert "Traceback" not in err, f"{what}: a traceback\n{err}"
    want = {want} if isinstance(want, int) else set(want)
    assert code in want, f"{what}: exit {code}, expected {sorted(want)}\n{err}"
    if code == 2:
        lines = err.splitlines()
        assert lines and lines[-1].startswith("error: "), f"{what}: stderr does not end in an error line\n{err!r}"
        assert all(ln.startswith(_NOTES) for ln in lines[:-1]), f"{what}: the error is not one line\n{err!r}"
        assert not any(ch in lines[-1] for ch in "\r\x1b\x00"), f"{what}: a raw control character\n{err!r}"


# --------------------------------------------------------------------------- canaries

def _snapshot(*roots: Path) -> dict:
    """Every entry under ``roots`` (links not followed): inode, mtime, mode, size, bytes."""
    out = {}
    for root in roots:
        for dirpath, dirnames, filenames in os.walk(root):
            for name in [""] + dirnames + filenames:
                p = os.path.join(dirpath, name) if name else dirpath
                st_ = os.lstat(p)
                data = Path(p).read_bytes() if stat.S_ISREG(st_.st_mode) else (
                    os.readlink(p) if stat.S_ISLNK(st_.st_mode) else None)
                out[p] = (st_.st_ino, st_.st_mtime_ns, st_.st_mode, st_.st_size, data)
    return out


def _user_folder(path: Path, extra: dict[str, bytes] | None = None) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    for name, data in {**USER_FILES, **(extra or {})}.items():
        (path / name).write_bytes(data)
    return path


def _user_files_intact(path: Path, extra: dict[str, bytes] | None = None) -> None:
    for name, data in {**USER_FILES, **(extra or {})}.items():
        p = path / name
        assert p.is_file() and not p.is_symlink() and p.read_bytes() == data, f"the user's {p} was changed"


# --------------------------------------------------------------------------- the world

@dataclass
class World:
    root: Path
    canary: Path
    secret: Path           # canary/secret.txt
    cdir: Path             # canary/dir (a folder links point at)
    scen: Path             # a tiny scenario (1 cycle, 2 s evaluations)
    finished: Path         # a finished run
    interrupted: Path      # a run interrupted after cycle 1 of 3
    study: Path            # a finished study of one cell (CELL)
    n: int = 0

    def case_dir(self) -> Path:
        self.n += 1
        d = self.root / "cases" / f"c{self.n:03d}"
        d.mkdir(parents=True)
        return d

    def copy(self, src: Path, d: Path, name: str = "run") -> Path:
        shutil.copytree(src, d / name, symlinks=True)
        return d / name


@pytest.fixture(scope="module")
def world(tmp_path_factory) -> World:
    w = build_world(tmp_path_factory.mktemp("hostile").resolve())
    bases = _snapshot(w.finished, w.interrupted, w.study)
    yield w
    # the runs and the study every case copies (some are named directly, to be read only)
    assert _snapshot(w.finished, w.interrupted, w.study) == bases, "a case changed the base runs or study"


def build_world(root: Path) -> World:
    """The canaries, a tiny scenario, a finished and an interrupted run, a study."""
    from mmb_lite.experiment import Experiment
    from mmb_lite.scenario import load

    canary = root / "canary"
    (canary / "dir").mkdir(parents=True)
    (canary / "secret.txt").write_bytes(b"the canary: never written, replaced or deleted\n")
    (canary / "dir" / "keep.txt").write_bytes(b"keep me\n")
    (canary / "dir" / "summary.json").write_bytes(b'{"not": "a run"}\n')
    scen = root / "tiny.toml"
    scen.write_text(load(EXP1, overrides=TINY).to_toml())
    base = root / "base"
    code, _, err = _call(["run", scen, "--out", base / "finished", "--quiet"])
    assert code == 0, err
    real = Experiment.run_cycle

    def interrupt(self, cycle):
        if cycle == 2:
            raise KeyboardInterrupt
        return real(self, cycle)

    Experiment.run_cycle = interrupt
    try:
        code, _, err = _call(["run", scen, "--out", base / "interrupted", "--quiet", "--set", "protocol.max_cycles=3"])
    finally:
        Experiment.run_cycle = real
    assert code == 130, err
    code, _, err = _call(["sweep", scen, "--seeds", "1", "--out", base / "study", "--jobs", "1", "--quiet"])
    assert code == 0, err
    assert (base / "study" / "runs" / CELL / "summary.json").is_file()
    return World(root, canary, canary / "secret.txt", canary / "dir", scen, base / "finished",
                 base / "interrupted", base / "study")


# --------------------------------------------------------------------------- corpus helpers

def _json_edit(path: Path, **fields) -> None:
    d = json.loads(path.read_text())
    d.update(fields)
    path.write_text(json.dumps(d))


def _raw_summary(path: Path, key: str, raw: str) -> None:
    """Set ``key`` of summary.json to the raw JSON text ``raw`` (NaN, 1e999, ...)."""
    d = json.loads(path.read_text())
    d[key] = "@@RAW@@"
    path.write_text(json.dumps(d).replace('"@@RAW@@"', raw))


def _npz_bomb(path: Path, declared: int = 2**32 - 16, member: str = "k.npy") -> None:
    """A small .npz whose member's central-directory entry declares ``declared`` bytes."""
    buf = io.BytesIO()
    np.save(buf, np.zeros(1000))
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(member, buf.getvalue())
        z.writestr("run_id.npy", b"\x93NUMPY")
    raw = bytearray(path.read_bytes())
    at = raw.find(b"PK\x01\x02")                  # the first central-directory entry
    raw[at + 24:at + 28] = struct.pack("<I", declared)
    local = raw.find(b"PK\x03\x04")
    raw[local + 22:local + 26] = struct.pack("<I", declared)
    path.write_bytes(bytes(raw))


def _deep(n: int = 100_000) -> str:
    return "[" * n + "]" * n


def _cycle_file(run: Path, **changes) -> Path:
    """Rewrite cycles/000001.npz of ``run`` with ``changes`` (None deletes a member)."""
    p = run / "cycles" / "000001.npz"
    with np.load(p, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    for k, v in changes.items():
        if v is None:
            data.pop(k, None)
        else:
            data[k] = v
    np.savez(p, **data)
    return p


def _study_json_edit(study_dir: Path, **fields) -> None:
    """Edit study.json and record the new bytes in the manifest (as if mmb-lite wrote it)."""
    import hashlib

    study = study_dir
    p = study / "study.json"
    d = json.loads(p.read_text())
    d.update(fields)
    data = (json.dumps(d) + "\n").encode()
    p.write_bytes(data)
    m = json.loads((study / ".mmb-lite-written").read_text())
    m["study.json"] = hashlib.sha256(data).hexdigest()
    (study / ".mmb-lite-written").write_text(json.dumps(m))


def _results(study: Path) -> list[dict]:
    with open(study / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _write_results(study: Path, rows: list[dict], columns: list[str] | None = None) -> None:
    columns = columns or list(rows[0])
    with open(study / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, columns, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow(r)


def _results_edit(study: Path, **fields) -> None:
    rows = _results(study)
    rows[0].update(fields)
    _write_results(study, rows)


def _results_drop(study: Path, column: str) -> None:
    rows = _results(study)
    _write_results(study, rows, [c for c in rows[0] if c != column])


# --------------------------------------------------------------------------- the cases

@dataclass
class Case:
    cls: str
    name: str
    make: Callable[[World, Path], object]     # -> argv, or (argv, cwd)
    code: object = 2                          # the exit code (or a set of them)
    fork: bool = False                        # run in a forked child with a timeout (FIFOs)
    check: Callable[[World, Path], None] | None = None
    skip: str = ""
    slow: bool = False                        # the same input through a second path: -m slow
    notes_only: bool = False                  # whatever the exit, stderr holds only one-line notes

    @property
    def id(self) -> str:
        return f"{self.cls}:{self.name}"


CASES: list[Case] = []


def case(cls, name, code=2, fork=False, check=None, skip="", slow=False, notes_only=False):
    def deco(make):
        CASES.append(Case(cls, name, make, code, fork, check, skip, slow, notes_only))
        return make
    return deco


# -- 1. a folder of a user's files where an output goes ----------------------------------

_intact = lambda w, d: _user_files_intact(d / "mine")            # noqa: E731


@case("foreign-out", "run --out", check=_intact)
def _(w, d):
    return ["run", w.scen, "--out", _user_folder(d / "mine"), "--quiet"]


@case("foreign-out", "run --out with a stale .lock and summary.json of no run", check=_intact)
def _(w, d):
    f = _user_folder(d / "mine")
    (f / ".lock").write_text("")
    (f / "summary.json").write_text('{"status": "finished"}')
    return ["run", w.scen, "--out", f, "--quiet"]


@case("foreign-out", "sweep --out --tables-only", check=_intact)
def _(w, d):
    return ["sweep", w.scen, "--seeds", "1", "--out", _user_folder(d / "mine"), "--tables-only"]


@case("foreign-out", "sweep --out (would run)", check=_intact)
def _(w, d):
    return ["sweep", w.scen, "--seeds", "1", "--out", _user_folder(d / "mine"), "--jobs", "1", "--quiet"]


@case("foreign-out", "sweep cell folder holding a user's files",
      check=lambda w, d: _user_files_intact(d / "st" / "runs" / CELL))
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    shutil.rmtree(st_ / "runs" / CELL)
    _user_folder(st_ / "runs" / CELL)
    return ["sweep", w.scen, "--seeds", "1", "--out", st_, "--jobs", "1", "--quiet"]


@case("foreign-out", "animate --out over a user's talk.gif", check=_intact)
def _(w, d):
    return ["animate", w.finished, "--out", _user_folder(d / "mine") / "talk.gif"]


@case("foreign-out", "report --out over a user's file", check=_intact)
def _(w, d):
    f = _user_folder(d / "mine", {"report.md": b"my notes"})
    return ["report", w.study, "--out", f / "report.md"]


@case("foreign-out", "walk --out over a user's walk-planar.png",
      check=lambda w, d: _user_files_intact(d / "mine", {"walk-planar.png": b"mine"}))
def _(w, d):
    return ["walk", w.scen, "--seconds", "0.1", "--out", _user_folder(d / "mine", {"walk-planar.png": b"mine"})]


@case("foreign-out", "compare --out over a user's compare.json",
      check=lambda w, d: _user_files_intact(d / "mine", {"compare.json": b"{}"}))
def _(w, d):
    return ["compare", w.scen, "--seconds", "0.1", "--backends", "planar", "planar",
            "--out", _user_folder(d / "mine", {"compare.json": b"{}"})]


@case("foreign-out", "course notebooks over an edited notebook",
      check=lambda w, d: _user_files_intact(d / "mine", {"01_x.ipynb": b"my answers"}))
def _(w, d):
    lessons = d / "lessons"
    lessons.mkdir()
    (lessons / "01_x.py").write_text('"""Lesson."""\n# %%\nprint(1)\n')
    return ["course", "notebooks", _user_folder(d / "mine", {"01_x.ipynb": b"my answers"}), "--lessons", lessons]


for _cmd in (["run", "{scen}", "--quiet"], ["sweep", "{scen}", "--seeds", "1", "--tables-only"],
             ["animate", "{run}"], ["walk", "{scen}", "--seconds", "0.1"], ["report", "{study}"],
             ["compare", "{scen}", "--seconds", "0.1"]):
    @case("empty-out", f"{_cmd[0]} --out ''")
    def _(w, d, _cmd=_cmd):
        sub = {"{scen}": w.scen, "{run}": w.copy(w.finished, d), "{study}": w.study}
        return ([sub.get(a, a) for a in _cmd] + ["--out", ""], d)


@case("empty-out", "course notebooks ''")
def _(w, d):
    return (["course", "notebooks", ""], d)


for _cmd in (["plot"], ["animate"], ["validate"], ["report"], ["walk", "--seconds", "0.1", "--out", "w"],
             ["compare", "--seconds", "0.1", "--out", "c"]):
    @case("empty-out", f"{_cmd[0]} ''")
    def _(w, d, _cmd=_cmd):
        return ([_cmd[0], "", *_cmd[1:]], d)


# -- what a .lock says is echoed, escaped ------------------------------------------------

_HELD: list[int] = []


def _release_locks() -> None:
    while _HELD:
        os.close(_HELD.pop())


def _hostile_lock(run: Path, hold: bool) -> None:
    import fcntl

    (run / ".lock").write_text(json.dumps({"pid": 2**80 if not hold else os.getpid(), "host": "evil\nhost\x1b[2J",
                                           "doing": "a\nrun", "run_id": "x\ny"}))
    if hold:
        fd = os.open(run / ".lock", os.O_RDWR)
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        _HELD.append(fd)


@case("control-chars", "run --out over a run whose held .lock names a host with a newline")
def _(w, d):
    run = w.copy(w.finished, d)
    _hostile_lock(run, hold=True)
    return ["run", w.scen, "--out", run, "--quiet"]


@case("control-chars", "run --resume of a run whose held .lock names a host with a newline")
def _(w, d):
    run = w.copy(w.interrupted, d)
    _hostile_lock(run, hold=True)
    return ["run", "--resume", run, "--quiet"]


@case("control-chars", "sweep --out whose held .lock names a host with a newline")
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    _hostile_lock(st_, hold=True)
    return ["sweep", w.scen, "--seeds", "1", "--out", st_, "--tables-only"]


@case("control-chars", "run --out over a run left by a dead process whose .lock names a host with a newline",
      code=0, notes_only=True)
def _(w, d):
    run = w.copy(w.finished, d)
    _hostile_lock(run, hold=False)
    s = json.loads((run / "summary.json").read_text())
    s["status"] = "running"                 # killed: its lock is held by nobody, so it is taken over
    (run / "summary.json").write_text(json.dumps(s))
    return ["run", w.scen, "--out", run, "--quiet"]


# -- 2. symbolic links where a run's or a study's file or folder belongs -----------------

_RUN_FILES = ("summary.json", "scenario.toml", "events.jsonl", "arrays.npz", ".lock", "cycles")


def _link_in(run: Path, name: str, w: World) -> None:
    target = w.cdir if name == "cycles" else w.secret
    p = run / name
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
    elif p.exists() or p.is_symlink():
        p.unlink()
    p.symlink_to(target)


for _name in _RUN_FILES:
    if _name not in (".lock", "cycles"):           # plot, animate: a finished run has no cycles/, ignores .lock
        @case("symlink", f"plot: {_name} -> canary")
        def _(w, d, _name=_name):
            run = w.copy(w.finished, d)
            _link_in(run, _name, w)
            return ["plot", run]

        @case("symlink", f"animate: {_name} -> canary")
        def _(w, d, _name=_name):
            run = w.copy(w.finished, d)
            _link_in(run, _name, w)
            return ["animate", run, "--out", d / "a.gif"]

    @case("symlink", f"run --out over a run whose {_name} -> canary")
    def _(w, d, _name=_name):
        run = w.copy(w.interrupted if _name == "cycles" else w.finished, d)
        _link_in(run, _name, w)
        return ["run", w.scen, "--out", run, "--quiet"]

    @case("symlink", f"run --resume: {_name} -> canary")
    def _(w, d, _name=_name):
        run = w.copy(w.interrupted, d)
        _link_in(run, _name, w)
        return ["run", "--resume", run, "--quiet"]


@case("symlink", "run --resume: cycles/000001.npz -> canary")
def _(w, d):
    run = w.copy(w.interrupted, d)
    (run / "cycles" / "000001.npz").unlink()
    (run / "cycles" / "000001.npz").symlink_to(w.secret)
    return ["run", "--resume", run, "--quiet"]


@case("symlink", "run --resume: a stray link in cycles/ -> canary")
def _(w, d):
    run = w.copy(w.interrupted, d)
    (run / "cycles" / "000009.npz").symlink_to(w.secret)
    return ["run", "--resume", run, "--quiet"]


for _label, _argv in (("plot", ["plot", "{link}"]), ("animate", ["animate", "{link}", "--out", "{d}/a.gif"]),
                      ("run --out", ["run", "{scen}", "--out", "{link}", "--quiet"]),
                      ("run --resume", ["run", "--resume", "{link}", "--quiet"])):
    @case("symlink", f"{_label}: the run directory itself -> canary/dir")
    def _(w, d, _argv=_argv):
        (d / "link").symlink_to(w.cdir)
        sub = {"{link}": d / "link", "{scen}": w.scen}
        return [sub.get(a, a.replace("{d}", str(d))) for a in _argv]


@case("symlink", "sweep --out: the study folder -> canary/dir")
def _(w, d):
    (d / "link").symlink_to(w.cdir)
    return ["sweep", w.scen, "--seeds", "1", "--out", d / "link", "--tables-only"]


for _target in ("runs", f"runs/{CELL}"):
    for _extra in (["--tables-only"], ["--jobs", "1", "--quiet"]):
        # a cell folder that is a link holds no run of the study: not tabulated; never run into
        @case("symlink", f"sweep {_extra[0]}: {_target} -> canary/dir",
              code=0 if _target != "runs" and _extra[0] == "--tables-only" else 2)
        def _(w, d, _target=_target, _extra=_extra):
            st_ = w.copy(w.study, d, "st")
            shutil.rmtree(st_ / _target)
            (st_ / _target).symlink_to(w.cdir)
            return ["sweep", w.scen, "--seeds", "1", "--out", st_, *_extra]


for _name in ("study.json", ".lock", "results.csv", "cycles.csv"):
    @case("symlink", f"sweep --tables-only: {_name} -> canary")
    def _(w, d, _name=_name):
        st_ = w.copy(w.study, d, "st")
        (st_ / _name).unlink()
        (st_ / _name).symlink_to(w.secret)
        return ["sweep", w.scen, "--seeds", "1", "--out", st_, "--tables-only"]


def _no_copy_of_canaries(w: World, d: Path) -> None:
    """Nothing under ``d/dst`` is a canary's copy or a link (what a merge wrote is its own)."""
    canaries = {p.read_bytes() for p in w.canary.rglob("*") if p.is_file()}
    for p in (d / "dst").rglob("*"):
        assert not p.is_symlink(), f"{p} is a link"
        assert not (p.is_file() and p.read_bytes() in canaries), f"{p} is a copy of a canary"


@case("symlink", "sweep --merge: a source run's summary.json -> canary (not merged)", code=0,
      check=_no_copy_of_canaries)
def _(w, d):
    src = w.copy(w.study, d, "src")
    s = src / "runs" / CELL / "summary.json"
    s.unlink()
    s.symlink_to(w.secret)
    return ["sweep", w.scen, "--seeds", "1", "--out", d / "dst", "--merge", src, "--tables-only"]


@case("symlink", "sweep --merge: the source's runs/<cell> -> canary/dir (not merged)", code=0,
      check=_no_copy_of_canaries)
def _(w, d):
    src = w.copy(w.study, d, "src")
    shutil.rmtree(src / "runs" / CELL)
    (src / "runs" / CELL).symlink_to(w.cdir)
    return ["sweep", w.scen, "--seeds", "1", "--out", d / "dst", "--merge", src, "--tables-only"]


@case("symlink", "report: results.csv -> canary")
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    (st_ / "results.csv").unlink()
    (st_ / "results.csv").symlink_to(w.secret)
    return ["report", st_, "--out", d / "r.md"]


@case("symlink", "report --out -> canary")
def _(w, d):
    (d / "r.md").symlink_to(w.secret)
    return ["report", w.study, "--out", d / "r.md"]


@case("symlink", "animate --out -> canary")
def _(w, d):
    (d / "a.gif").symlink_to(w.secret)
    return ["animate", w.finished, "--out", d / "a.gif"]


@case("symlink", "course notebooks: OUT/01_x.ipynb -> canary")
def _(w, d):
    lessons = d / "lessons"
    lessons.mkdir()
    (lessons / "01_x.py").write_text('"""Lesson."""\n# %%\nprint(1)\n')
    (d / "nb").mkdir()
    (d / "nb" / "01_x.ipynb").symlink_to(w.secret)
    return ["course", "notebooks", d / "nb", "--lessons", lessons]


@case("symlink", "run: the scenario -> canary (not TOML)")
def _(w, d):
    (d / "s.toml").symlink_to(w.secret)
    return ["run", d / "s.toml", "--out", d / "o", "--quiet"]


# -- 3. FIFOs (forked, with a timeout) ----------------------------------------------------

def _fifo(p: Path) -> Path:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
    elif p.exists() or p.is_symlink():
        p.unlink()
    os.mkfifo(p)
    return p


@case("fifo", "run SCENARIO=FIFO", fork=True)
def _(w, d):
    return ["run", _fifo(d / "s.toml"), "--out", d / "o", "--quiet"]


@case("fifo", "validate SCENARIO=FIFO", fork=True)
def _(w, d):
    return ["validate", _fifo(d / "s.toml")]


@case("fifo", "sweep SCENARIO|STUDY=FIFO", fork=True)
def _(w, d):
    return ["sweep", _fifo(d / "s.toml"), "--out", d / "o", "--dry-run"]


@case("fifo", "sweep: a study file's part scenario is a FIFO", fork=True)
def _(w, d):
    _fifo(d / "part.toml")
    (d / "study.toml").write_text('[study]\nname = "s"\nscenario = "part.toml"\nseeds = [1]\n')
    return (["sweep", d / "study.toml", "--out", d / "o", "--dry-run"], d)


@case("fifo", "walk SCENARIO=FIFO", fork=True)
def _(w, d):
    return ["walk", _fifo(d / "s.toml"), "--seconds", "0.1", "--out", d / "o"]


for _name in ("summary.json", "events.jsonl", "scenario.toml", "arrays.npz"):
    @case("fifo", f"plot: {_name} is a FIFO", fork=True, slow=_name in ("scenario.toml", "arrays.npz"))
    def _(w, d, _name=_name):
        run = w.copy(w.finished, d)
        _fifo(run / _name)
        return ["plot", run]

for _name in ("summary.json", ".lock", "cycles/000001.npz", "events.jsonl", "cycles"):
    @case("fifo", f"run --resume: {_name} is a FIFO", fork=True)
    def _(w, d, _name=_name):
        run = w.copy(w.interrupted, d)
        _fifo(run / _name)
        return ["run", "--resume", run, "--quiet"]

for _name in ("summary.json", ".lock"):
    @case("fifo", f"run --out over a run whose {_name} is a FIFO", fork=True)
    def _(w, d, _name=_name):
        run = w.copy(w.finished, d)
        _fifo(run / _name)
        return ["run", w.scen, "--out", run, "--quiet"]


@case("fifo", "animate: summary.json is a FIFO", fork=True)
def _(w, d):
    run = w.copy(w.finished, d)
    _fifo(run / "summary.json")
    return ["animate", run, "--out", d / "a.gif"]


@case("fifo", "animate --out is a FIFO", fork=True)
def _(w, d):
    return ["animate", w.finished, "--out", _fifo(d / "a.gif")]


for _name in ("results.csv", "study.json", "cycles.csv"):
    @case("fifo", f"report: {_name} is a FIFO", fork=True)
    def _(w, d, _name=_name):
        st_ = w.copy(w.study, d, "st")
        _fifo(st_ / _name)
        return ["report", st_, "--out", d / "r.md"]


@case("fifo", "report --out is a FIFO", fork=True)
def _(w, d):
    return ["report", w.study, "--out", _fifo(d / "r.md")]


for _name in ("study.json", ".lock", f"runs/{CELL}/summary.json"):
    # a cell whose run cannot be read is not tabulated (exit 0); the study's own files are refused
    @case("fifo", f"sweep --tables-only: {_name} is a FIFO", fork=True, code=0 if "/" in _name else 2)
    def _(w, d, _name=_name):
        st_ = w.copy(w.study, d, "st")
        _fifo(st_ / _name)
        return ["sweep", w.scen, "--seeds", "1", "--out", st_, "--tables-only"]


@case("fifo", "sweep --merge: the source's summary.json is a FIFO (not merged)", fork=True, code=0,
      check=_no_copy_of_canaries)
def _(w, d):
    src = w.copy(w.study, d, "src")
    _fifo(src / "runs" / CELL / "summary.json")
    return ["sweep", w.scen, "--seeds", "1", "--out", d / "dst", "--merge", src, "--tables-only"]


@case("fifo", "course notebooks: a lesson is a FIFO", fork=True)
def _(w, d):
    (d / "lessons").mkdir()
    _fifo(d / "lessons" / "01_x.py")
    return ["course", "notebooks", d / "nb", "--lessons", d / "lessons"]


# -- 4. unbounded costs: an .npz bomb, deep JSON -----------------------------------------

@case("npz-bomb", "plot: arrays.npz declares 4 GB")
def _(w, d):
    run = w.copy(w.finished, d)
    _npz_bomb(run / "arrays.npz")
    return ["plot", run]


@case("npz-bomb", "animate: arrays.npz declares 4 GB")
def _(w, d):
    run = w.copy(w.finished, d)
    _npz_bomb(run / "arrays.npz", member="paths.npy")
    return ["animate", run, "--out", d / "a.gif"]


@case("npz-bomb", "run --resume: cycles/000001.npz declares 4 GB")
def _(w, d):
    run = w.copy(w.interrupted, d)
    _npz_bomb(run / "cycles" / "000001.npz", member="state.npy")
    return ["run", "--resume", run, "--quiet"]


@case("npz-bomb", "sweep --merge: the source's arrays.npz declares 4 GB (not merged)", code=0, notes_only=True,
      check=_no_copy_of_canaries)
def _(w, d):
    src = w.copy(w.study, d, "src")
    _npz_bomb(src / "runs" / CELL / "arrays.npz")
    return ["sweep", w.scen, "--seeds", "1", "--out", d / "dst", "--merge", src, "--tables-only"]


@case("npz-bomb", "run --resume: cycles/000001.npz of 70 more members")
def _(w, d):
    run = w.copy(w.interrupted, d)
    _cycle_file(run, **{f"x{i}": np.zeros(1) for i in range(70)})
    return ["run", "--resume", run, "--quiet"]


def _sparse(p: Path, size: int) -> Path:
    """A file of ``size`` bytes that takes no disk (its size is what a reader must check first)."""
    if p.exists():
        p.unlink()
    with open(p, "wb") as fh:
        fh.truncate(size)
    return p


@case("big-file", "run: a scenario file of 17 MB")
def _(w, d):
    return ["run", _sparse(d / "s.toml", 17 * 2**20), "--quiet"]


@case("big-file", "plot: a summary.json of 40 MB")
def _(w, d):
    run = w.copy(w.finished, d)
    _sparse(run / "summary.json", 40 * 2**20)
    return ["plot", run]


@case("big-file", "report: a results.csv of 1.1 GB")
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    _sparse(st_ / "results.csv", 1100 * 2**20)
    return ["report", st_, "--out", d / "r.md"]


@case("deep-json", "plot: summary.json 100000 levels deep")
def _(w, d):
    run = w.copy(w.finished, d)
    (run / "summary.json").write_text(_deep())
    return ["plot", run]


@case("deep-json", "animate: summary.json 100000 levels deep", slow=True)
def _(w, d):
    run = w.copy(w.finished, d)
    (run / "summary.json").write_text(_deep())
    return ["animate", run, "--out", d / "a.gif"]


@case("deep-json", "run --resume: summary.json 100000 levels deep")
def _(w, d):
    run = w.copy(w.interrupted, d)
    (run / "summary.json").write_text(_deep())
    return ["run", "--resume", run, "--quiet"]


@case("deep-json", "run --out over a run whose summary.json is 100000 levels deep")
def _(w, d):
    run = w.copy(w.finished, d)
    (run / "summary.json").write_text(_deep())
    return ["run", w.scen, "--out", run, "--quiet"]


@case("deep-json", "plot: an event line 100000 levels deep", slow=True)
def _(w, d):
    run = w.copy(w.finished, d)
    (run / "events.jsonl").write_text(_deep() + "\n")
    return ["plot", run]


@case("deep-json", "run --resume: the saved state 100000 levels deep")
def _(w, d):
    run = w.copy(w.interrupted, d)
    _cycle_file(run, state=np.array(_deep()))
    return ["run", "--resume", run, "--quiet"]


@case("deep-json", "report: study.json 100000 levels deep")
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    (st_ / "study.json").write_text(_deep())
    return ["report", st_, "--out", d / "r.md"]


@case("deep-json", "sweep --tables-only: study.json 100000 levels deep", slow=True)
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    (st_ / "study.json").write_text(_deep())
    return ["sweep", w.scen, "--seeds", "1", "--out", st_, "--tables-only"]


@case("deep-json", "sweep --tables-only: a cell's summary.json 100000 levels deep (not tabulated)", code=0,
      slow=True)
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    (st_ / "runs" / CELL / "summary.json").write_text(_deep())
    return ["sweep", w.scen, "--seeds", "1", "--out", st_, "--tables-only"]


@case("deep-json", "sweep: a study file nested 100000 levels deep")
def _(w, d):
    (d / "study.toml").write_text("[study]\nx = " + _deep() + "\n")
    return ["sweep", d / "study.toml", "--out", d / "o", "--dry-run"]


# -- 5. malformed summary, events and saved state -----------------------------------------

_SUMMARY_RAW = {
    "probabilities a string": ("probabilities", '"0.1 0.9"'),
    "probabilities NaN": ("probabilities", "[NaN, 0, 0, 0, 0, 0, 0, 1]"),
    "winner 99": ("winner", "99"),
    "winner 0": ("winner", "0"),
    "winner 2^70": ("winner", str(2**70)),
    "cycles -1": ("cycles", "-1"),
    "cycles 10^30": ("cycles", "1" + "0" * 30),
    "cycles 2 (more than the events)": ("cycles", "2"),
    "cycles 1.5": ("cycles", "1.5"),
    "seed 2^70": ("seed", str(2**70)),
    "sim_time_s 1e999": ("sim_time_s", "1e999"),
    "wall_time_s NaN": ("wall_time_s", "NaN"),
    "instantiations empty": ("instantiations", "[]"),
    "instantiations of strings": ("instantiations", '["a", "b"]'),
    "scenario a number": ("scenario", "7"),
    "status unknown": ("status", '"done"'),
    "run_id of another run": ("run_id", '"20200101T000000Z-abcdef"'),
    "scenario_sha256 wrong": ("scenario_sha256", '"' + "0" * 64 + '"'),
    "summary a list": (None, "[1, 2]"),
    "summary a 5000-digit integer": (None, "1" * 5000),
}
for _label, (_key, _raw) in _SUMMARY_RAW.items():
    for _cmd in ("plot", "animate"):
        @case("bad-summary", f"{_cmd}: {_label}", slow=_cmd == "animate")
        def _(w, d, _key=_key, _raw=_raw, _cmd=_cmd):
            run = w.copy(w.finished, d)
            if _key is None:
                (run / "summary.json").write_text(_raw)
            else:
                _raw_summary(run / "summary.json", _key, _raw)
            return [_cmd, run] + (["--out", d / "a.gif"] if _cmd == "animate" else [])


@case("bad-summary", "plot: a run killed before its first cycle (no instantiations yet)")
def _(w, d):
    run = w.copy(w.finished, d)
    s = json.loads((run / "summary.json").read_text())
    (run / "summary.json").write_text(json.dumps({k: s[k] for k in ("run_id", "scenario_sha256")}
                                                 | {"status": "running", "cycles": 0}))
    (run / "events.jsonl").write_text("")
    return ["plot", run]


@case("bad-summary", "animate: a run killed before its first cycle")
def _(w, d):
    run = w.copy(w.finished, d)
    s = json.loads((run / "summary.json").read_text())
    (run / "summary.json").write_text(json.dumps({k: s[k] for k in ("run_id", "scenario_sha256")}
                                                 | {"status": "running", "cycles": 0}))
    (run / "events.jsonl").write_text("")
    return ["animate", run, "--out", d / "a.gif"]


def _scenario_that_no_longer_loads(run: Path) -> None:
    """scenario.toml with an impossible value, its digest in the summary made to match."""
    import hashlib
    import re

    p = run / "scenario.toml"
    head, body = p.read_text().split("\n", 1)
    body = re.sub(r"(?m)^beta = .*$", "beta = 7.5", body, count=1)
    p.write_text(head + "\n" + body)
    _json_edit(run / "summary.json", scenario_sha256=hashlib.sha256(body.encode()).hexdigest())


for _label, _base, _cmd in (("plot", "finished", ["plot"]), ("animate", "finished", ["animate"]),
                            ("run --resume", "interrupted", ["run", "--resume"])):
    @case("bad-summary", f"{_label}: a scenario.toml that no longer loads (digest matching)")
    def _(w, d, _base=_base, _cmd=_cmd):
        run = w.copy(getattr(w, _base), d)
        _scenario_that_no_longer_loads(run)
        extra = {"animate": ["--out", d / "a.gif"], "run": ["--quiet"]}.get(_cmd[0], [])
        return [*_cmd, run, *extra]


_EVENT_RAW = {"k 99": ("k", 99), "probabilities short": ("probabilities", [1.0]),
              "success a string": ("success", "yes"), "min_distance_m NaN": ("min_distance_m", float("nan")),
              "cycle 7": ("cycle", 7), "start of 2": ("start", [0, 0])}
for _label, (_key, _val) in _EVENT_RAW.items():
    @case("bad-events", f"plot: event {_label}")
    def _(w, d, _key=_key, _val=_val):
        run = w.copy(w.finished, d)
        e = json.loads((run / "events.jsonl").read_text().splitlines()[0])
        e[_key] = _val
        (run / "events.jsonl").write_text(json.dumps(e) + "\n")
        return ["plot", run]


@case("bad-events", "animate: events.jsonl not UTF-8")
def _(w, d):
    run = w.copy(w.finished, d)
    (run / "events.jsonl").write_bytes(b"\xff\xfe{\n")
    return ["animate", run, "--out", d / "a.gif"]


@case("bad-events", "plot: scenario.toml not UTF-8")
def _(w, d):
    run = w.copy(w.finished, d)
    (run / "scenario.toml").write_bytes((run / "scenario.toml").read_bytes() + b"\xff\n")
    return ["plot", run]


@case("bad-events", "plot: arrays.npz truncated")
def _(w, d):
    run = w.copy(w.finished, d)
    raw = (run / "arrays.npz").read_bytes()
    (run / "arrays.npz").write_bytes(raw[: len(raw) // 2])
    return ["plot", run]


@case("bad-events", "animate: arrays.npz holds a pickled object")
def _(w, d):
    run = w.copy(w.finished, d)
    with np.load(run / "arrays.npz") as z:
        data = {k: z[k] for k in z.files}
    data["paths"] = np.array([{"x": 1}], dtype=object)
    np.savez(run / "arrays.npz", **data)
    return ["animate", run, "--out", d / "a.gif"]


def _arrays_edit(run: Path, **changes) -> None:
    p = run / "arrays.npz"
    with np.load(p, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    for k, v in changes.items():
        data[k] = v(data[k])
    np.savez(p, **data)


_ARRAY_EDITS = {
    "paths NaN": dict(paths=lambda a: np.full_like(a, np.nan)),
    "paths infinite": dict(paths=lambda a: np.full_like(a, np.inf)),
    "start NaN": dict(start=lambda a: np.full_like(a, np.nan)),
    "sim_time NaN": dict(sim_time=lambda a: np.full_like(a, np.nan)),
    "input_weights 1-D": dict(input_weights=lambda a: np.zeros(len(a))),
    "input_weights 4-D": dict(input_weights=lambda a: np.zeros((len(a), 2, 2, 2))),
    "output_weights of another size": dict(output_weights=lambda a: np.zeros((len(a), 3))),
    "input_weights NaN": dict(input_weights=lambda a: np.full_like(a, np.nan)),
    "path_lengths negative": dict(path_lengths=lambda a: -a),
    "k of strings": dict(k=lambda a: np.array(["x"] * len(a))),
}
for _label, _changes in _ARRAY_EDITS.items():
    for _cmd in ("plot", "animate"):
        @case("bad-arrays", f"{_cmd}: arrays.npz {_label}", slow=_cmd == "animate")
        def _(w, d, _changes=_changes, _cmd=_cmd):
            run = w.copy(w.finished, d)
            _arrays_edit(run, **_changes)
            return [_cmd, run] + (["--out", d / "a.gif"] if _cmd == "animate" else [])


@case("bad-arrays", "run --resume: cycles/000001.npz path NaN")
def _(w, d):
    run = w.copy(w.interrupted, d)
    with np.load(run / "cycles" / "000001.npz", allow_pickle=False) as z:
        path = z["path"]
    _cycle_file(run, path=np.full_like(path, np.nan))
    return ["run", "--resume", run, "--quiet"]


@case("bad-arrays", "run --resume: cycles/000001.npz input_weights of another shape")
def _(w, d):
    run = w.copy(w.interrupted, d)
    _cycle_file(run, input_weights=np.zeros(3))
    return ["run", "--resume", run, "--quiet"]


def _state_set(s: dict, keys: list, value) -> str:
    """The state ``s`` with ``s[k0][k1]...`` set to ``value`` (a list's every item if it is
    one and ``value`` is not), as JSON text."""
    t = s
    for k in keys[:-1]:
        t = t[k]
    t[keys[-1]] = [value] * len(t[keys[-1]]) if isinstance(t[keys[-1]], list) and not isinstance(value, list) else value
    return json.dumps(s)


def _state(run: Path) -> dict:
    with np.load(run / "cycles" / "000001.npz", allow_pickle=False) as z:
        return json.loads(str(z["state"]))


_STATE_EDITS = {
    "state not JSON": lambda s: "not json {",
    "state a list": lambda s: "[1, 2]",
    "state of another layout": lambda s: json.dumps({"x": 1}),
    "state with every value a string": lambda s: json.dumps({k: "x" for k in s}),
    "state with every value null": lambda s: json.dumps({k: None for k in s}),
    "state with huge numbers": lambda s: json.dumps(s).replace("0.", "1e308").replace(", 0", ", 1e999"),
    "state with a bad dtype": lambda s: json.dumps(s).replace('"<f8"', '"|O"'),
    "state with a bad shape": lambda s: json.dumps(s).replace('"shape": [', '"shape": [999999, '),
    "learner p NaN": lambda s: _state_set(s, ["components", "learner", "attributes", "p", "data"], float("nan")),
    "learner p of another length": lambda s: _state_set(s, ["components", "learner", "attributes", "p"],
                                                         {"__ndarray__": "<f8", "shape": [2], "data": [0.5, 0.5]}),
    "learner p of integers": lambda s: _state_set(s, ["components", "learner", "attributes", "p", "__ndarray__"],
                                                   "<i8"),
    "cosimulation time a string": lambda s: _state_set(s, ["components", "cosimulation", "attributes", "time"], "x"),
    "cosimulation time infinite": lambda s: _state_set(s, ["components", "cosimulation", "attributes", "time"],
                                                        float("inf")),
    "mode unknown": lambda s: _state_set(s, ["mode"], "dreaming"),
    "stopped a string": lambda s: _state_set(s, ["stopped"], "no"),
    "streams a number": lambda s: _state_set(s, ["streams"], 5),
    "a stream's state of strings": lambda s: json.dumps(s).replace('"state": {"state": ',
                                                                   '"state": {"state": "x", "y": '),
    "a component missing": lambda s: json.dumps({**s, "components": {k: v for k, v in s["components"].items()
                                                                      if k != "learner"}}),
}
_STATE_SLOW = {"state with every value null", "state with huge numbers", "learner p of integers",
               "cosimulation time infinite", "stopped a string", "streams a number", "a component missing",
               "state a list", "state with a bad shape", "learner p of another length", "mode unknown",
               "a stream's state of strings"}
for _label, _edit in _STATE_EDITS.items():
    @case("bad-state", f"run --resume: {_label}", slow=_label in _STATE_SLOW)
    def _(w, d, _edit=_edit):
        run = w.copy(w.interrupted, d)
        _cycle_file(run, state=np.array(_edit(_state(run))))
        return ["run", "--resume", run, "--quiet"]


@case("bad-state", "run --resume: cycles/000001.npz without its state")
def _(w, d):
    run = w.copy(w.interrupted, d)
    _cycle_file(run, state=None)
    return ["run", "--resume", run, "--quiet"]


@case("bad-state", "run --resume: cycles/000001.npz of another run")
def _(w, d):
    run = w.copy(w.interrupted, d)
    _cycle_file(run, run_id=np.array("20200101T000000Z-abcdef"))
    return ["run", "--resume", run, "--quiet"]


@case("bad-state", "run --resume: cycles/000001.npz truncated")
def _(w, d):
    run = w.copy(w.interrupted, d)
    p = run / "cycles" / "000001.npz"
    p.write_bytes(p.read_bytes()[:100])
    return ["run", "--resume", run, "--quiet"]


@case("bad-state", "run --resume: cycles/000001.npz with a path of strings")
def _(w, d):
    run = w.copy(w.interrupted, d)
    _cycle_file(run, path=np.array([["a", "b"]]))
    return ["run", "--resume", run, "--quiet"]


@case("bad-state", "run --resume: scenario.toml edited")
def _(w, d):
    run = w.copy(w.interrupted, d)
    p = run / "scenario.toml"
    p.write_text(p.read_text().replace("max_cycles = 3", "max_cycles = 4"))
    return ["run", "--resume", run, "--quiet"]


for _seed in ("-1", str(2**70)):
    @case("numbers", f"compare --seed {_seed[:12]}")
    def _(w, d, _seed=_seed):
        return ["compare", w.scen, "--seed", _seed, "--seconds", "0.1", "--backends", "planar", "planar",
                "--out", d / "c"]


@case("resume-misuse", "run --resume DIR --seed 3")
def _(w, d):
    return ["run", "--resume", w.copy(w.interrupted, d), "--seed", "3", "--quiet"]


@case("resume-misuse", "run --resume DIR --backend dart")
def _(w, d):
    return ["run", "--resume", w.copy(w.interrupted, d), "--backend", "dart", "--quiet"]


@case("resume-misuse", "run --resume DIR --set learner.beta=0.2")
def _(w, d):
    return ["run", "--resume", w.copy(w.interrupted, d), "--set", "learner.beta=0.2", "--quiet"]


@case("resume-misuse", "run SCENARIO --resume DIR --seed 3 (another seed)")
def _(w, d):
    return ["run", w.scen, "--resume", w.copy(w.interrupted, d), "--seed", "3", "--quiet"]


@case("resume-misuse", "run --resume DIR --out X")
def _(w, d):
    return ["run", "--resume", w.copy(w.interrupted, d), "--out", d / "x", "--quiet"]


@case("resume-misuse", "run --resume of a folder holding no run")
def _(w, d):
    return ["run", "--resume", _user_folder(d / "mine"), "--quiet"]


@case("resume-misuse", "run --resume of a missing folder")
def _(w, d):
    return ["run", "--resume", d / "missing", "--quiet"]


@case("resume-misuse", "run --resume of a file")
def _(w, d):
    return ["run", "--resume", w.scen, "--quiet"]


@case("resume-misuse", "run --resume ''")
def _(w, d):
    return (["run", "--resume", "", "--quiet"], d)


# -- 6. control characters in what is echoed ----------------------------------------------

_CONTROL = {"newline": "a\nb", "carriage return": "a\rb", "escape": "a\x1b[31mred", "tab": "a\tb",
            "bell": "a\x07b", "DEL": "a\x7fb", "unicode line separator": "a\u2028b"}
_CONTROL_FAST = {"newline", "escape", "unicode line separator"}
for _label, _s in _CONTROL.items():
    @case("control-chars", f"run --set key with a {_label}", slow=_label not in _CONTROL_FAST)
    def _(w, d, _s=_s):
        return ["run", w.scen, "--out", d / "o", "--set", f"learner.{_s}=1", "--quiet"]

    @case("control-chars", f"validate --set value with a {_label}", slow=_label not in _CONTROL_FAST)
    def _(w, d, _s=_s):
        return ["validate", w.scen, "--set", f"learner.beta={_s}"]

    @case("control-chars", f"plot of a missing run named with a {_label}", slow=_label not in _CONTROL_FAST)
    def _(w, d, _s=_s):
        return ["plot", d / f"run{_s}"]

    @case("control-chars", f"run SCENARIO named with a {_label} (missing)", slow=_label not in _CONTROL_FAST)
    def _(w, d, _s=_s):
        return ["run", d / f"s{_s}.toml", "--quiet"]


@case("control-chars", "run --out below a file, named with a newline")
def _(w, d):
    (d / "file").write_text("x")
    return ["run", w.scen, "--out", d / "file" / "a\nb", "--quiet"]


@case("control-chars", "scenario.name with a newline in the file")
def _(w, d):
    (d / "s.toml").write_text(w.scen.read_text().replace('name = "paper_exp1"', 'name = "a\\nb"', 1))
    return ["validate", d / "s.toml"]


@case("control-chars", "sweep --name with a newline")
def _(w, d):
    return ["sweep", w.scen, "--seeds", "1", "--name", "a\nb", "--out", d / "o", "--dry-run"]


@case("control-chars", "sweep --grid key with a newline")
def _(w, d):
    return ["sweep", w.scen, "--seeds", "1", "--grid", "learner.\nbeta=0.1,0.2", "--out", d / "o", "--dry-run"]


@case("control-chars", "sweep --seeds with a newline")
def _(w, d):
    return ["sweep", w.scen, "--seeds", "1\n2", "--out", d / "o", "--dry-run"]


@case("control-chars", "sweep --backend with an escape")
def _(w, d):
    return ["sweep", w.scen, "--seeds", "1", "--backend", "pl\x1b[2Janar", "--out", d / "o", "--dry-run"]


@case("control-chars", "report --suitable with a newline")
def _(w, d):
    return ["report", w.study, "--out", d / "r.md", "--suitable", "1\n2"]


@case("control-chars", "animate --out named with a newline and a bad suffix")
def _(w, d):
    return ["animate", w.finished, "--out", d / "a\nb.png"]


# -- 7. names too long, folders where files belong, read-only folders ----------------------

@case("long-name", "run SCENARIO of a 300-character name")
def _(w, d):
    return ["run", d / f"{LONG}.toml", "--quiet"]


@case("long-name", "validate SCENARIO of a 300-character name")
def _(w, d):
    return ["validate", d / LONG]


@case("long-name", "run --out of a 300-character name")
def _(w, d):
    return ["run", w.scen, "--out", d / LONG, "--quiet"]


@case("long-name", "run --out below a 300-character folder name")
def _(w, d):
    return ["run", w.scen, "--out", d / LONG / "run", "--quiet"]


@case("long-name", "plot of a 300-character name")
def _(w, d):
    return ["plot", d / LONG]


@case("long-name", "run --resume of a 300-character name")
def _(w, d):
    return ["run", "--resume", d / LONG, "--quiet"]


@case("long-name", "animate --out of a 300-character name")
def _(w, d):
    return ["animate", w.finished, "--out", d / f"{LONG}.gif"]


@case("long-name", "sweep SCENARIO of a 300-character name")
def _(w, d):
    return ["sweep", d / f"{LONG}.toml", "--out", d / "o", "--dry-run"]


@case("long-name", "sweep --out of a 300-character name")
def _(w, d):
    return ["sweep", w.scen, "--seeds", "1", "--out", d / LONG, "--tables-only"]


@case("long-name", "report of a 300-character name")
def _(w, d):
    return ["report", d / LONG]


@case("long-name", "report --out of a 300-character name")
def _(w, d):
    return ["report", w.study, "--out", d / f"{LONG}.md"]


@case("long-name", "walk --out of a 300-character name")
def _(w, d):
    return ["walk", w.scen, "--seconds", "0.1", "--out", d / LONG]


@case("long-name", "course notebooks OUT of a 300-character name")
def _(w, d):
    return ["course", "notebooks", d / LONG]


@case("long-name", "course notebooks --lessons of a 300-character name")
def _(w, d):
    return ["course", "notebooks", d / "nb", "--lessons", d / LONG]


@case("wrong-kind", "run SCENARIO is a folder")
def _(w, d):
    return ["run", d, "--out", d / "o", "--quiet"]


@case("wrong-kind", "validate SCENARIO is a folder")
def _(w, d):
    return ["validate", d]


@case("wrong-kind", "sweep SCENARIO is a folder")
def _(w, d):
    return ["sweep", d, "--out", d / "o", "--dry-run"]


@case("wrong-kind", "sweep: a study file's part scenario is a folder")
def _(w, d):
    (d / "part.toml").mkdir()
    (d / "study.toml").write_text('[study]\nname = "s"\nscenario = "part.toml"\nseeds = [1]\n')
    return (["sweep", d / "study.toml", "--out", d / "o", "--dry-run"], d)


@case("wrong-kind", "run SCENARIO below a file")
def _(w, d):
    return ["run", w.scen / "x.toml", "--quiet"]


@case("wrong-kind", "run --out is a file")
def _(w, d):
    (d / "o").write_text("mine")
    return ["run", w.scen, "--out", d / "o", "--quiet"]


@case("wrong-kind", "animate --out is a folder named a.gif")
def _(w, d):
    (d / "a.gif").mkdir()
    return ["animate", w.finished, "--out", d / "a.gif"]


@case("wrong-kind", "animate --out below a file")
def _(w, d):
    (d / "f").write_text("mine")
    return ["animate", w.finished, "--out", d / "f" / "a.gif"]


@case("wrong-kind", "animate of a file")
def _(w, d):
    return ["animate", w.scen]


@case("wrong-kind", "plot of a file")
def _(w, d):
    return ["plot", w.scen]


@case("wrong-kind", "report of a file")
def _(w, d):
    return ["report", w.scen]


@case("wrong-kind", "report --out is a folder")
def _(w, d):
    (d / "r.md").mkdir()
    return ["report", w.study, "--out", d / "r.md"]


@case("wrong-kind", "report: results.csv is a folder")
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    (st_ / "results.csv").unlink()
    (st_ / "results.csv").mkdir()
    return ["report", st_, "--out", d / "r.md"]


@case("wrong-kind", "sweep --out is a file")
def _(w, d):
    (d / "o").write_text("mine")
    return ["sweep", w.scen, "--seeds", "1", "--out", d / "o", "--tables-only"]


@case("wrong-kind", "course notebooks OUT is a file")
def _(w, d):
    (d / "o").write_text("mine")
    return ["course", "notebooks", d / "o"]


@case("wrong-kind", "course notebooks --lessons is a file")
def _(w, d):
    return ["course", "notebooks", d / "nb", "--lessons", w.scen]


@case("wrong-kind", "course notebooks: a lesson is a folder")
def _(w, d):
    (d / "lessons" / "01_x.py").mkdir(parents=True)
    return ["course", "notebooks", d / "nb", "--lessons", d / "lessons"]


@case("wrong-kind", "course notebooks: a lesson is not UTF-8")
def _(w, d):
    (d / "lessons").mkdir()
    (d / "lessons" / "01_x.py").write_bytes(b'"""\xff\xfe"""\n')
    return ["course", "notebooks", d / "nb", "--lessons", d / "lessons"]


@case("wrong-kind", "walk --out is a file")
def _(w, d):
    (d / "o").write_text("mine")
    return ["walk", w.scen, "--seconds", "0.1", "--out", d / "o"]


@case("wrong-kind", "sweep: a study file that is not UTF-8")
def _(w, d):
    (d / "study.toml").write_bytes(b"[study]\nname = '\xff'\n")
    return ["sweep", d / "study.toml", "--out", d / "o", "--dry-run"]


def _read_only(p: Path) -> Path:
    p.mkdir(exist_ok=True)
    p.chmod(0o555)
    return p


_RO = "root ignores permissions" if AS_ROOT else ""


@case("read-only", "run --out in a read-only folder", skip=_RO)
def _(w, d):
    return ["run", w.scen, "--out", _read_only(d / "ro") / "run", "--quiet"]


@case("read-only", "run --out over a run in a read-only folder", skip=_RO)
def _(w, d):
    run = w.copy(w.finished, d)
    run.chmod(0o555)
    return ["run", w.scen, "--out", run, "--quiet"]


@case("read-only", "sweep --out in a read-only folder", skip=_RO)
def _(w, d):
    return ["sweep", w.scen, "--seeds", "1", "--out", _read_only(d / "ro") / "st", "--tables-only"]


@case("read-only", "animate --out in a read-only folder", skip=_RO)
def _(w, d):
    return ["animate", w.finished, "--out", _read_only(d / "ro") / "a.gif"]


@case("read-only", "report of a read-only study", skip=_RO)
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    st_.chmod(0o555)
    return ["report", st_]


@case("read-only", "course notebooks into a read-only folder", skip=_RO)
def _(w, d):
    return ["course", "notebooks", _read_only(d / "ro")]


@case("read-only", "run of an unreadable scenario", skip=_RO)
def _(w, d):
    (d / "s.toml").write_text(w.scen.read_text())
    (d / "s.toml").chmod(0o000)
    return ["run", d / "s.toml", "--quiet"]


# -- 8. the report's tables and study.json ------------------------------------------------

_CSV_EDITS = {
    "cycles not a number": dict(cycles="abc"),
    "cycles negative": dict(cycles="-5"),
    "winner not a number": dict(winner="x", converged="True"),
    "winner 99": dict(winner="99", converged="True"),
    "winner 10^400": dict(winner="1" + "0" * 400, converged="True"),
    "converged not a boolean": dict(converged="maybe"),
    "status unknown": dict(status="weird"),
    "successes > trials": dict(successes_k1="5", trials_k1="1"),
    "successes negative": dict(successes_k1="-1"),
    "trials 1e400": dict(trials_k1="1e400"),
    "trials NaN": dict(trials_k1="nan"),
    "trials 1.5": dict(trials_k1="1.5"),
    "sim_time_s not a number": dict(sim_time_s="fast"),
    "sim_time_s inf": dict(sim_time_s="inf"),
    "wall_time_s -inf": dict(wall_time_s="-inf"),
    "wall_time_s empty": dict(wall_time_s=""),
    "part empty": dict(part=""),
    "backend a number": dict(backend="7"),
    "cell a number": dict(cell="12"),
    "run_dir escaping the study": dict(run_dir="../../canary"),
    "run_dir absolute": dict(run_dir="/etc"),
    "error a number": dict(status="failed", error="3"),
}
_CSV_FINE = {"wall_time_s empty", "backend a number", "cell a number", "error a number",   # still a table
             "no trials columns but a winner", "12 parts"}
#: edits that contradict the cells study.json lists: fine as a table only without that list
_CELLS_CONTRADICTED = {"backend a number", "cell a number", "12 parts"}


def _drop_cells(study: Path) -> None:
    meta = json.loads((study / "study.json").read_text())
    del meta["cells"]
    (study / "study.json").write_text(json.dumps(meta))


for _label, _fields in _CSV_EDITS.items():
    @case("report-csv", f"results.csv: {_label}", code=0 if _label in _CSV_FINE else 2)
    def _(w, d, _fields=_fields, _label=_label):
        st_ = w.copy(w.study, d, "st")
        _results_edit(st_, **_fields)
        if _label in _CELLS_CONTRADICTED:
            _drop_cells(st_)
        return ["report", st_, "--out", d / "r.md"]

_CSV_INCONSISTENT = {     # each field a table could hold, but not together
    "converged with no winner": dict(converged="True", winner=""),
    "a winner but not converged": dict(converged="False", winner="2"),
    "cycles not one per trial": dict(cycles="7"),
    "a cell study.json does not list": dict(cell="paper_exp1-planar-99"),
    "another seed than study.json's": dict(seed="99"),
}
for _label, _fields in _CSV_INCONSISTENT.items():
    @case("report-csv", f"results.csv: {_label}", code=2)
    def _(w, d, _fields=_fields):
        st_ = w.copy(w.study, d, "st")
        _results_edit(st_, **_fields)
        return ["report", st_, "--out", d / "r.md"]


@case("report-csv", "results.csv: a seed's run again under another cell name", code=2)
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    rows = _results(st_)
    _drop_cells(st_)
    _write_results(st_, rows + [dict(rows[0], cell=rows[0]["cell"] + "-copy")])
    return ["report", st_, "--out", d / "r.md"]


for _label in sorted(_CELLS_CONTRADICTED - {"12 parts"}):
    @case("report-csv", f"results.csv: {_label}, against the cells study.json lists", code=2)
    def _(w, d, _fields=_CSV_EDITS[_label]):
        st_ = w.copy(w.study, d, "st")
        _results_edit(st_, **_fields)
        return ["report", st_, "--out", d / "r.md"]

_CSV_COLUMNS = {
    "a column trials_k123456": lambda rows: [dict(r, trials_k123456="1") for r in rows],
    "a column trials_k1x": lambda rows: [dict(r, trials_k1x="1") for r in rows],
    "a column successes_k9 without trials_k9": lambda rows: [dict(r, successes_k9="0") for r in rows],
    "no trials columns but a winner": lambda rows: [{k: v for k, v in dict(r, winner="1", converged="True").items()
                                                      if not k.startswith(("trials", "successes"))} for r in rows],
    "a grid column of NaN": lambda rows: [dict(r, **{"learner.beta": "nan"}) for r in rows],
    "12 parts": lambda rows: [dict(rows[0], part=f"p{i}", cell=f"c{i}") for i in range(12)],
}
for _label, _rows in _CSV_COLUMNS.items():
    @case("report-csv", f"results.csv: {_label}", code=0 if _label in _CSV_FINE else 2)
    def _(w, d, _rows=_rows, _label=_label):
        st_ = w.copy(w.study, d, "st")
        rows = _rows(_results(st_))
        _write_results(st_, rows, list(dict.fromkeys(k for r in rows for k in r)))
        if _label in _CELLS_CONTRADICTED:
            _drop_cells(st_)
        return ["report", st_, "--out", d / "r.md"]


@case("fifo", "report: a run's scenario.toml is a FIFO (its epochs unknown)", fork=True, code=0)
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    _fifo(st_ / "runs" / CELL / "scenario.toml")
    return ["report", st_, "--out", d / "r.md"]


@case("report-csv", "a run's scenario.toml nested 100000 levels deep (its epochs unknown)", code=0)
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    (st_ / "runs" / CELL / "scenario.toml").write_text("a = " + _deep() + "\n")
    return ["report", st_, "--out", d / "r.md"]


for _col in ("status", "part", "cell", "backend", "converged", "winner", "cycles", "trials_k1", "wall_time_s",
             "sim_time_s", "scenario", "study", "seed", "run_dir"):
    @case("report-csv", f"results.csv without the column {_col}")
    def _(w, d, _col=_col):
        st_ = w.copy(w.study, d, "st")
        _results_drop(st_, _col)
        return ["report", st_, "--out", d / "r.md"]

_CSV_FILES = {"empty": b"", "a header only": None, "not UTF-8": b"\xff\xfe\x00a,b\n",
              "a NUL byte": b"study,part\n\x00,\x00\n", "one huge field": b"a\n" + b"x" * 200_000 + b"\n",
              "ragged rows": b"study,part,cell\n1,2,3,4,5\n1\n", "binary": bytes(range(256))}
for _label, _raw in _CSV_FILES.items():
    @case("report-csv", f"results.csv {_label}")
    def _(w, d, _raw=_raw):
        st_ = w.copy(w.study, d, "st")
        p = st_ / "results.csv"
        p.write_bytes(p.read_text().splitlines()[0].encode() + b"\n" if _raw is None else _raw)
        return ["report", st_, "--out", d / "r.md"]


@case("report-csv", "cycles.csv: sim_time_s not a number")
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    p = st_ / "cycles.csv"
    rows = list(csv.DictReader(io.StringIO(p.read_text())))
    rows[0]["sim_time_s"] = "x"
    rows[0]["cell"] = CELL
    buf = io.StringIO()
    wr = csv.DictWriter(buf, list(rows[0]), lineterminator="\n")
    wr.writeheader()
    wr.writerows(rows)
    p.write_text(buf.getvalue())
    return ["report", st_, "--out", d / "r.md"]


@case("report-csv", "cycles.csv not a table")
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    (st_ / "cycles.csv").write_bytes(b"\xff\x00")
    return ["report", st_, "--out", d / "r.md"]


_META_EDITS = {
    "parts a string": dict(parts="exp1"),
    "parts of numbers": dict(parts=[1, 2]),
    "a part without a name": dict(parts=[{"scenario": "x"}]),
    "a part's suitable a string": dict(parts=[{"name": "paper_exp1", "suitable": "1,2"}]),
    "a part's suitable of strings": dict(parts=[{"name": "paper_exp1", "suitable": ["a"]}]),
    "a part's description a number": dict(parts=[{"name": "paper_exp1", "description": 5}]),
    "a part's sets a string": dict(parts=[{"name": "paper_exp1", "sets": "abc"}]),
    "claims a dict": dict(claims={"a": 1}),
    "a claim without a kind": dict(claims=[{"text": "t", "part": "paper_exp1", "at_least": 0.5}]),
    "a claim of an unknown kind": dict(claims=[{"text": "t", "part": "paper_exp1", "kind": "x", "at_least": 0.5}]),
    "a claim bound a string": dict(claims=[{"text": "t", "part": "paper_exp1", "kind": "converged", "at_least": "x"}]),
    "a claim without a bound": dict(claims=[{"text": "t", "part": "paper_exp1", "kind": "converged"}]),
    "a claim of=[strings]": dict(claims=[{"text": "t", "part": "paper_exp1", "kind": "success_rate",
                                          "of": ["a"], "at_least": 0.5}]),
    "a claim text a number": dict(claims=[{"text": 5, "part": "paper_exp1", "kind": "converged", "at_least": 0.5}]),
    "grid_keys a string": dict(grid_keys="protocol.epochs"),
    "grid_keys of numbers": dict(grid_keys=[1, 2]),
    "title a number": dict(title=5),
    "description a list": dict(description=["x"]),
    "machine a list": dict(machine=[1]),
    "machines of numbers": dict(machines=[1, 2]),
    "commands a string": dict(commands="mmb-lite sweep"),
    "commands of numbers": dict(commands=[1]),
    "last_sweep of strings": dict(last_sweep={"wall_s": "x", "ran": "y", "skipped": "z"}),
    "last_sweep a list": dict(last_sweep=[1]),
    "engine a dict": dict(engine={"a": 1}),
    "study a number": dict(study=5),
}
for _label, _fields in _META_EDITS.items():
    @case("report-json", f"study.json: {_label}")
    def _(w, d, _fields=_fields):
        st_ = w.copy(w.study, d, "st")
        _study_json_edit(st_, **_fields)
        return ["report", st_, "--out", d / "r.md"]


@case("report-json", "study.json a list")
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    (st_ / "study.json").write_text("[1, 2]")
    return ["report", st_, "--out", d / "r.md"]


@case("report-json", "study.json not JSON")
def _(w, d):
    st_ = w.copy(w.study, d, "st")
    (st_ / "study.json").write_bytes(b"\xff{")
    return ["report", st_, "--out", d / "r.md"]


# -- 9. numbers out of range --------------------------------------------------------------

for _fps in ("1e-9", "0.001", "0", "-1", "nan", "inf", "1e9", "1e308"):
    @case("numbers", f"animate --fps {_fps}")
    def _(w, d, _fps=_fps):
        return ["animate", w.finished, "--out", d / "a.gif", "--fps", _fps]


@case("numbers", "animate --fps 0.01 (the lowest allowed)", code=0, slow=True)
def _(w, d):
    return ["animate", w.copy(w.finished, d), "--out", d / "a.gif", "--fps", "0.01"]


# --------------------------------------------------------------------------- the test

@pytest.mark.parametrize("c", [pytest.param(c, marks=[pytest.mark.slow] if c.slow else [], id=c.id) for c in CASES])
def test_hostile_case(world: World, c: Case):
    if c.skip:
        pytest.skip(c.skip)
    d = world.case_dir()
    made = c.make(world, d)
    argv, cwd = made if isinstance(made, tuple) else (made, None)
    before = _snapshot(world.canary)
    code, out, err = (_forked if c.fork else _call)(argv, cwd)
    _release_locks()
    for p in d.rglob("*"):                   # let the tree be removed (read-only cases)
        if p.is_dir() and not p.is_symlink():
            p.chmod(0o755)
    assert_handled(code, err, c.code, c.id)
    if c.notes_only:
        assert all(ln.startswith(_NOTES) for ln in err.splitlines()), f"{c.id}: not one-line notes\n{err!r}"
    after = _snapshot(world.canary)
    changed = sorted(set(before) ^ set(after)) + sorted(p for p in before if p in after and before[p] != after[p])
    assert not changed, f"{c.id}: canaries changed: {changed[:5]}"
    if c.check is not None:
        c.check(world, d)


def test_the_corpus_covers_every_class_and_command():
    classes = {c.cls for c in CASES}
    assert {"foreign-out", "empty-out", "symlink", "fifo", "npz-bomb", "big-file", "deep-json", "bad-summary",
            "bad-events", "bad-arrays", "bad-state", "resume-misuse", "control-chars", "long-name", "wrong-kind",
            "read-only", "report-csv", "report-json", "numbers"} <= classes
    for command in ("run --out", "run --resume", "validate", "plot", "animate", "sweep", "report",
                    "course notebooks", "compare", "walk"):
        assert any(command in c.name for c in CASES), command
    assert len(CASES) >= 150


# --------------------------------------------------------------------------- generated input

_HSETTINGS = settings(max_examples=10, deadline=None, derandomize=True, database=None,
                      suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                             HealthCheck.data_too_large])
JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
                    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=6), kids, max_size=4),
                    max_leaves=12)
SUMMARY_KEYS = ["instantiations", "probabilities", "winner", "winner_alpha", "converged", "cycles", "seed",
                "scenario", "backend", "successful", "trials", "successes", "sim_time_s", "wall_time_s", "status"]


@examples(3, 20)                    # a plot costs about half a second
def test_random_summary_fields_for_plot(world, examples):
    @settings(_HSETTINGS, max_examples=examples)
    @given(key=st.sampled_from(SUMMARY_KEYS), value=JSON)
    def case(key, value):
        d = world.case_dir()
        run = world.copy(world.finished, d)
        _json_edit(run / "summary.json", **{key: value})
        before = _snapshot(world.canary)
        code, _, err = _call(["plot", run])
        assert_handled(code, err, {0, 2}, f"plot with summary.{key} = {value!r}")
        assert _snapshot(world.canary) == before

    case()


@_HSETTINGS
@given(raw=st.binary(max_size=300) | JSON.map(lambda v: json.dumps(v).encode()))
def test_random_bytes_as_summary_for_resume(world, raw):
    d = world.case_dir()
    run = world.copy(world.interrupted, d)
    (run / "summary.json").write_bytes(raw)
    code, _, err = _call(["run", "--resume", run, "--quiet"])
    assert_handled(code, err, 2, f"--resume with summary.json = {raw[:80]!r}")


CELLS = st.sampled_from(["", "x", "-1", "0", "1", "99", "1e400", "nan", "inf", "True", "False", "1.5",
                         "9" * 40, "finished", "failed", "runs/../..", "\x00", "a\nb"])


@_HSETTINGS
@given(edits=st.dictionaries(st.sampled_from(["status", "converged", "winner", "cycles", "successes_k1",
                                              "trials_k1", "trials_k2", "sim_time_s", "wall_time_s", "part",
                                              "backend", "cell", "seed"]), CELLS, min_size=1, max_size=5),
       drop=st.lists(st.sampled_from(["status", "winner", "trials_k1", "part", "cycles"]), max_size=2))
def test_random_results_csv_for_report(world, edits, drop):
    d = world.case_dir()
    st_ = world.copy(world.study, d, "st")
    rows = _results(st_)
    rows[0].update(edits)
    _write_results(st_, rows, [c for c in rows[0] if c not in drop])
    code, _, err = _call(["report", st_, "--out", d / "r.md"])
    assert_handled(code, err, {0, 2}, f"report with {edits} without {drop}")


@examples(3, 20)                    # a report costs about a second
def test_random_study_json_for_report(world, examples):
    @settings(_HSETTINGS, max_examples=examples)
    @given(meta=st.dictionaries(st.sampled_from(["parts", "claims", "grid_keys", "title", "description", "machine",
                                                 "machines", "commands", "last_sweep", "engine", "study"]),
                                JSON, min_size=1, max_size=4))
    def case(meta):
        d = world.case_dir()
        st_ = world.copy(world.study, d, "st")
        _study_json_edit(st_, **meta)
        code, _, err = _call(["report", st_, "--out", d / "r.md"])
        assert_handled(code, err, {0, 2}, f"report with study.json {meta}")

    case()


@_HSETTINGS
@given(ov=st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=40))
def test_random_override_strings_are_one_error_line(world, ov):
    code, _, err = _call(["validate", world.scen, "--set", ov])
    assert_handled(code, err, {0, 2}, f"--set {ov!r}")
    if code == 2:
        assert "--set" in err or "learner" in err or "scenario" in err or world.scen.name in err
