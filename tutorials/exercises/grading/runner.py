"""Run one submission in a child process of its own, and talk to it as data.

:class:`Submission` copies the student's one file (and ``_gap.py`` and
:mod:`grading.child`) into a fresh temporary folder, starts ``python -I -S child.py`` there
with a clean environment and resource limits, and then asks it for values:
``sub.call("lrp_update", p, i, True, 0.5, 0.6)`` sends the inputs as JSON and returns the
student's result and the arguments as the function left them. The checks, the reference
and the verdict never leave this process.

Isolation, chosen by :func:`isolation` at run time:

* ``bubblewrap`` — the child runs under ``bwrap`` with new mount, PID, network, IPC and UTS
  namespaces: it sees read-only ``/usr`` (and the ``/lib``, ``/bin`` links), Python's own
  installation and numpy, a private writable folder holding its file, an empty ``/tmp``,
  no network and nothing else of the machine (no class folder, no grader, no solutions).
  Run as root, the child drops to ``nobody`` with no capabilities (``setpriv``).
* ``none`` — no OS sandbox: the child still is a separate process with a clean
  environment, resource limits, an audit hook (:func:`grading.child.install_guard`) and a
  killed process group, but it runs with the grader's user and could, with enough effort
  (ctypes is refused; C extensions are not), reach the machine's files. Grade reports
  and the CSV say ``none`` in the ``isolation`` column.

Resource limits (``setrlimit`` before the child starts): CPU seconds (``--timeout`` + 1),
address space (:data:`MEMORY_BYTES`), size of any file it writes (:data:`FILE_BYTES`), open
files, and processes (:data:`PROCESSES` more than the child's user already has — the
kernel applies this limit to every user but root, hence the drop to ``nobody``). Every
request has a wall-clock deadline (at most :data:`MAX_TIMEOUT_S`), for writing the request
(non-blocking: a child that stops reading cannot hold the grader) as for reading the
answer: past the time limit the child's whole process group is killed (``killpg``), and it
is killed in any case when the submission is closed.

Every message from the child is untrusted: a JSON object of the expected shape, whose
values :func:`grading.child.decode` rebuilds within its limits (a few dtypes, a bounded
number of values), or the submission fails with "not an answer" — never the grader.

One concept over some 300 lines, the child a submission runs in: its sandbox, its limits
and the one conversation with it (:class:`Submission`) belong together, because each
request must stay inside the same process, limits and deadline.
"""

from __future__ import annotations

import json
import math
import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from functools import lru_cache
from pathlib import Path

from . import child as codec

HERE = Path(__file__).resolve().parent
EXERCISES = HERE.parent
MEMORY_BYTES = 2 * 1024 ** 3
FILE_BYTES = 8 * 1024 ** 2
PROCESSES = 16
OPEN_FILES = 256
STDERR_KEEP = 4000                        # characters of the child's stderr (or error text) kept for feedback
MAX_TIMEOUT_S = 3600.0                    # the longest deadline a submission may be given
NOT_AN_ANSWER = "the graded process sent something that is not an answer"
NOBODY = 65534
ISOLATION_ENV = "MMB_GRADE_ISOLATION"     # "none" forces the fallback (the tests use it)


class ChildGone(Exception):
    """The child stopped answering: it ended, crashed, hit a limit or ran out of time."""


class StudentError(Exception):
    """The student's function raised; the message is an excerpt of its traceback."""


def _numpy_dir() -> Path:
    import numpy

    return Path(numpy.__file__).resolve().parent


def _python() -> tuple[str, Path]:
    exe = os.path.realpath(sys.executable)
    return exe, Path(sys.base_prefix).resolve()


def _bwrap_command(sandbox: Path, site: Path) -> list[str]:
    exe, prefix = _python()
    cmd = ["bwrap", "--die-with-parent", "--unshare-pid", "--unshare-net", "--unshare-ipc",
           "--unshare-uts", "--unshare-cgroup-try", "--new-session",
           "--ro-bind", "/usr", "/usr", "--proc", "/proc", "--dev", "/dev", "--tmpfs", "/tmp"]
    for link in ("lib", "lib64", "bin", "sbin", "lib32"):
        p = Path("/") / link
        if p.is_symlink():
            cmd += ["--symlink", os.readlink(p), str(p)]
        elif p.is_dir():
            cmd += ["--ro-bind", str(p), str(p)]
    made: set[str] = set()

    def bind(src, dst, kind="--ro-bind"):
        for parent in reversed(Path(dst).parents):        # bwrap would make them 0700
            if str(parent) != "/" and str(parent) not in made and not str(parent).startswith("/usr"):
                made.add(str(parent))
                cmd.extend(["--perms", "0755", "--dir", str(parent)])
        cmd.extend([kind, str(src), str(dst)])

    if not str(prefix).startswith("/usr/"):
        bind(prefix, prefix)
    exe_dir = str(Path(exe).parent)
    if not exe_dir.startswith(("/usr/", str(prefix))):
        bind(exe_dir, exe_dir)
    np_dir = _numpy_dir()
    bind(np_dir, "/site/numpy")
    libs = np_dir.parent / "numpy.libs"
    if libs.is_dir():
        bind(libs, "/site/numpy.libs")
    bind(sandbox, "/sandbox", "--bind")
    cmd += ["--chdir", "/sandbox", "--clearenv"]
    for k, v in _child_env("/sandbox").items():
        cmd += ["--setenv", k, v]
    if os.geteuid() == 0:
        cmd += ["--cap-add", "CAP_SETUID", "--cap-add", "CAP_SETGID", "--",
                "setpriv", f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups", "--inh-caps=-all",
                "--bounding-set=-all"]
    else:
        cmd += ["--unshare-user", "--"]
    return cmd + [exe, "-I", "-S", "-B", "child.py"]


def _child_env(home: str) -> dict[str, str]:
    return {"PATH": "/usr/bin:/bin", "HOME": home, "LANG": "C.UTF-8", "PYTHONHASHSEED": "0",
            "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "MPLBACKEND": "Agg", "TMPDIR": home}


@lru_cache(maxsize=None)
def _bwrap_works() -> bool:
    if not shutil.which("bwrap") or not shutil.which("setpriv") and os.geteuid() == 0:
        return False
    with tempfile.TemporaryDirectory(prefix="mmb-grade-probe-") as tmp:
        sandbox, site = Path(tmp) / "s", Path(tmp) / "site"
        sandbox.mkdir()
        site.mkdir()
        (sandbox / "child.py").write_text("import sys\nsys.path.insert(0, '/site')\nimport numpy\nprint('ok')\n")
        _open_up(sandbox)
        try:
            proc = subprocess.run(_bwrap_command(sandbox, site), capture_output=True, text=True, timeout=60,
                                  stdin=subprocess.DEVNULL)
        except (OSError, subprocess.SubprocessError):
            return False
        return proc.returncode == 0 and proc.stdout.strip() == "ok"


def isolation() -> str:
    """``"bubblewrap"`` if the child can run under bwrap on this machine, else ``"none"``."""
    if os.environ.get(ISOLATION_ENV) == "none":
        return "none"
    return "bubblewrap" if _bwrap_works() else "none"


def _open_up(sandbox: Path) -> None:
    """Make the sandbox folder the child's own (``nobody`` when the grader is root)."""
    if os.geteuid() == 0:
        for p in [sandbox, *sandbox.iterdir()]:
            os.chown(p, NOBODY, NOBODY)


def _count_processes(uid: int) -> int:
    n = 0
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                n += os.stat(f"/proc/{d}").st_uid == uid
            except OSError:
                pass
    return n


def _limits(cpu_s: int, uid: int):
    import resource

    nproc = _count_processes(uid) + PROCESSES

    def apply():
        os.setsid()
        for what, value in ((resource.RLIMIT_CPU, cpu_s), (resource.RLIMIT_AS, MEMORY_BYTES),
                            (resource.RLIMIT_FSIZE, FILE_BYTES), (resource.RLIMIT_NOFILE, OPEN_FILES),
                            (resource.RLIMIT_NPROC, nproc), (resource.RLIMIT_CORE, 0)):
            resource.setrlimit(what, (value, value))
    return apply


class Submission:
    """One student's file, loaded in a sandboxed child; ``call`` and ``get`` its names.

    Use as a context manager: the child is killed (its whole process group) on exit.
    ``deadline_s`` is the wall-clock budget of everything asked of this child.
    """

    def __init__(self, path: Path, deadline_s: float, mode: str | None = None):
        deadline_s = float(deadline_s)
        if not (math.isfinite(deadline_s) and 0 < deadline_s <= MAX_TIMEOUT_S):
            raise ValueError(f"deadline_s: expected a number of seconds in (0, {MAX_TIMEOUT_S:g}], got {deadline_s}")
        self.path = Path(path)
        self.mode = mode or isolation()
        self.deadline = time.monotonic() + deadline_s
        self.budget_s = deadline_s
        self.proc: subprocess.Popen | None = None
        self.gone: str | None = None
        self.load_error: str | None = None
        self._stderr: list[str] = []
        self._buf = b""
        self._tmp = tempfile.TemporaryDirectory(prefix="mmb-grade-")

    # -------------------------------------------------------------- life cycle
    def __enter__(self) -> "Submission":
        tmp = Path(self._tmp.name)
        sandbox, site = tmp / "sandbox", tmp / "site"
        sandbox.mkdir()
        site.mkdir()
        name = "submission.py"
        shutil.copyfile(self.path, sandbox / name)
        shutil.copyfile(EXERCISES / "_gap.py", sandbox / "_gap.py")
        shutil.copyfile(HERE / "child.py", sandbox / "child.py")
        if self.mode == "bubblewrap":
            _open_up(sandbox)
            cmd, cwd, env = _bwrap_command(sandbox, site) + [name, "/site"], str(sandbox), {}
            uid = NOBODY if os.geteuid() == 0 else os.geteuid()
        else:
            os.symlink(_numpy_dir(), site / "numpy")
            exe, _ = _python()
            cmd, cwd = [exe, "-I", "-S", "-B", "child.py", name, str(site)], str(sandbox)
            env, uid = _child_env(str(sandbox)), os.geteuid()
        cpu = int(self.budget_s) + 1
        self.proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, preexec_fn=_limits(cpu, uid), close_fds=True)
        os.set_blocking(self.proc.stdin.fileno(), False)     # every write waits for the deadline at most
        threading.Thread(target=self._drain, daemon=True).start()
        try:
            first = self._receive()
            if not isinstance(first.get("ready"), bool):
                raise self._fail(f"{NOT_AN_ANSWER} (its first message does not say whether the file loaded)")
        except ChildGone:                       # remembered in self.gone: every check reports it
            return self
        if not first["ready"]:
            self.load_error = self._named(str(first.get("error", ""))[:STDERR_KEEP])
        return self

    def _named(self, text: str) -> str:
        """The child's message with the student's own file name."""
        return text.replace("submission.py", self.path.name)

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.proc is not None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            self.proc.wait()
            for f in (self.proc.stdin, self.proc.stdout):
                try:
                    f.close()
                except OSError:
                    pass
            self.proc = None
        self._tmp.cleanup()

    def _drain(self) -> None:
        for chunk in iter(lambda: self.proc.stderr.read1(4096) if self.proc else b"", b""):
            self._stderr.append(chunk.decode("utf-8", "replace"))
            text = "".join(self._stderr)
            self._stderr = [text[-STDERR_KEEP:]]

    def stderr_tail(self, lines: int = 6) -> str:
        return "\n".join("".join(self._stderr).strip().splitlines()[-lines:])

    # -------------------------------------------------------------- the protocol
    def _fail(self, why: str) -> ChildGone:
        if self.gone is None:
            if self.proc is not None:
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
                code = self.proc.wait()
                if why == "ended":
                    sig = -code if code < 0 else None
                    why = {signal.SIGXCPU: "it used up its CPU time", signal.SIGXFSZ: "it wrote a file over the size "
                           "limit", signal.SIGKILL: "it was killed (memory?)"}.get(sig, f"it ended with exit code {code}")
                    tail = self.stderr_tail()
                    why = "the graded process stopped before answering: " + why + (f"\n{tail}" if tail else "")
            self.gone = why
        return ChildGone(self.gone)

    def _too_late(self) -> ChildGone:
        return self._fail(f"no result within the time limit of {self.budget_s:g} s (an endless loop?)")

    def _send(self, data: bytes) -> None:
        """Write ``data`` to the child's stdin (non-blocking) by the deadline, else fail."""
        fd, view = self.proc.stdin.fileno(), memoryview(data)
        while view:
            left = self.deadline - time.monotonic()
            if left <= 0:
                raise self._too_late()
            _, ready, _ = select.select([], [fd], [], left)
            if not ready:
                continue
            try:
                view = view[os.write(fd, view[:1 << 16]):]
            except BlockingIOError:
                continue
            except OSError:                     # BrokenPipeError: the child is gone
                raise self._fail("ended") from None

    def _receive(self) -> dict:
        """The child's next message: a JSON object, by the deadline, else the child fails."""
        fd = self.proc.stdout.fileno()
        while b"\n" not in self._buf:
            left = self.deadline - time.monotonic()
            if left <= 0:
                raise self._too_late()
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                raise self._fail("ended")
            self._buf += chunk
            if len(self._buf) > codec.MAX_LINE:
                raise self._fail("the answer was larger than the limit of 16 MB")
        line, _, self._buf = self._buf.partition(b"\n")
        try:
            message = json.loads(line)
        except (ValueError, RecursionError, MemoryError):     # not JSON, nested too deep, too big
            raise self._fail(f"{NOT_AN_ANSWER} (not JSON)") from None
        if not isinstance(message, dict):
            raise self._fail(f"{NOT_AN_ANSWER} (a JSON {type(message).__name__}, not an object)")
        return message

    def _ask(self, request: dict) -> dict:
        if self.gone is not None:
            raise ChildGone(self.gone)
        if self.load_error is not None:
            raise StudentError("the file does not load:\n" + self.load_error)
        self._send((json.dumps(request) + "\n").encode("utf-8"))
        answer = self._receive()
        if not isinstance(answer.get("ok"), bool):
            raise self._fail(f"{NOT_AN_ANSWER} (no ok: true or false)")
        if not answer["ok"]:
            index = answer.get("index")
            case = f" (case {index + 1})" if type(index) is int and 0 <= index < 10 ** 9 else ""
            raise StudentError(f"your code raised an error{case}:\n"
                               + self._named(str(answer.get("error", ""))[:STDERR_KEEP]))
        return answer

    def _decoded(self, value, what: str):
        """``codec.decode(value)``, or this submission fails: the answer is not data we sent back."""
        try:
            return codec.decode(value)
        except ValueError as exc:
            raise self._fail(f"{NOT_AN_ANSWER} ({what}: {str(exc)[:200]})") from None

    def call(self, name: str, *args):
        """``(result, args_after)`` of the student's ``name(*args)``, as data."""
        answer = self._ask({"op": "call", "name": name, "args": [codec.encode(a) for a in args]})
        after = answer.get("args_after", [])
        if not isinstance(after, list) or len(after) != len(args) or "result" not in answer:
            raise self._fail(f"{NOT_AN_ANSWER} (not a result and the {len(args)} arguments after the call)")
        result, *after = self._decoded([answer["result"], *after], "the result")
        return result, after

    def map(self, name: str, calls) -> list:
        """``[(result, args_after), ...]`` of independent calls ``name(*args)``, in one exchange."""
        calls = [list(args) for args in calls]
        answer = self._ask({"op": "map", "name": name, "calls": [[codec.encode(a) for a in args] for args in calls]})
        results = answer.get("results")
        if not (isinstance(results, list) and len(results) == len(calls)
                and all(isinstance(r, dict) and "result" in r and isinstance(r.get("args_after"), list)
                        and len(r["args_after"]) == len(args) for r, args in zip(results, calls))):
            raise self._fail(f"{NOT_AN_ANSWER} (not a result and the arguments after the call for each of the "
                             f"{len(calls)} calls)")
        decoded = self._decoded([[r["result"], *r["args_after"]] for r in results], "the results")
        return [(d[0], d[1:]) for d in decoded]

    def heun(self, name: str, x0, step: float, steps: int) -> list:
        """The states ``x0``, x1, ... of ``steps`` Heun steps of the student's derivative ``name``,
        integrated in the child in one exchange (it stops at a step that raises). A
        prediction: :func:`grading.checks.ex1.predicted_heun` checks every step before use."""
        answer = self._ask({"op": "heun", "name": name, "x0": codec.encode(x0), "step": step, "steps": steps})
        states = answer.get("states")
        if not isinstance(states, list) or len(states) > steps + 1:
            raise self._fail(f"{NOT_AN_ANSWER} (not a list of at most {steps + 1} states)")
        return self._decoded(states, "the states")

    def get(self, name: str):
        """The value of the student's module-level ``name``, as data."""
        answer = self._ask({"op": "get", "name": name})
        if "result" not in answer:
            raise self._fail(f"{NOT_AN_ANSWER} (no result)")
        return self._decoded(answer["result"], "the result")
