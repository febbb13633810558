"""The child side of grading: load one student's file and answer calls, nothing more.

This file runs inside the sandbox, in a fresh folder that holds only a copy of the
student's file, ``_gap.py`` and this file (``python -I -S child.py FILE SITE``). It knows no
check, no expected value, no seed and no verdict: it reads one JSON request per line on
stdin (``{"op": "call", "name": ..., "args": [...]}``, ``{"op": "map", "name": ..., "calls":
[[...], ...]}`` for many independent calls, ``{"op": "heun", "name": ..., "x0": ..., "step": h,
"steps": n}`` for a derivative's Heun steps, which the grader then checks call by call, or
``{"op": "get", "name": ...}``),
runs the student's function and writes one JSON answer per line on the descriptor that
was stdout when it started (the student's own prints go to stderr). The grader draws the
inputs, keeps the reference and compares. Whatever the student's code does to this
process — patch numpy, replace this module's functions, forge files — changes only the
answers it sends back, which the grader then judges.

Before the student's file is loaded, every ``mmb_lite`` import (direct, by a computed
name or through importlib) is answered by a stub whose every function raises
:class:`ReferenceBlocked`, and an audit hook (:func:`sys.addaudithook`, which cannot be
removed) refuses to read files outside this folder, Python's own library and numpy, to
write or delete outside this folder, to start processes and to open sockets. Under
bubblewrap the rest of the machine is not even in view; without it, this hook and the
resource limits are all the protection there is (the grade report says which).

The JSON codec (:func:`encode` / :func:`decode`) is shared with the grader: numpy arrays
keep their dtype (``{"__nd__": [...], "dtype": "float32"}``), tuples and plain objects
(``{"__ns__": {...}}``, e.g. the Motor Map's arrays and parameters) travel as data, never as
pickles.
"""

from __future__ import annotations

import json
import os
import sys
import traceback
import types

MAX_LINE = 16 * 1024 * 1024          # bytes in one request or answer


# ------------------------------------------------------------------ the codec (grader and child)
DTYPES = frozenset({"bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64",
                    "float16", "float32", "float64"})
"""The only dtypes :func:`decode` builds (what :func:`encode` names); anything else is refused."""
MAX_ELEMENTS = 2_000_000             # values (array elements, list items, ...) :func:`decode` builds per call
MAX_DEPTH = 100                      # nesting of lists, tuples, dicts and namespaces
_DTYPE_NAMES: dict = {}               # str(dtype) takes some 30 us: asked once per dtype


def _dtype_name(dtype) -> str | None:
    """The name :func:`decode` knows ``dtype`` by (byte order made native), or None."""
    name = _DTYPE_NAMES.get(dtype)
    if name is None:
        name = str(dtype)
        if name not in DTYPES and dtype.kind in "biuf":        # e.g. '>f8', a big-endian float64
            import numpy as np

            name = str(np.dtype(f"{dtype.kind}{dtype.itemsize}"))
        name = _DTYPE_NAMES[dtype] = name if name in DTYPES else ""
    return name or None


def encode(v):
    """A JSON-able form of ``v`` that :func:`decode` turns back into the same value and type."""
    np = sys.modules.get("numpy")
    if isinstance(v, (bool, int, float, str)) or v is None:
        return v
    if np is not None and isinstance(v, np.ndarray):
        name = _dtype_name(v.dtype)
        if name is None:
            return {"__repr__": f"an array of dtype {v.dtype}"}
        return {"__nd__": v.tolist(), "dtype": name, "shape": list(v.shape)}
    if np is not None and isinstance(v, np.generic):
        name = _dtype_name(v.dtype)
        if name is None:
            return {"__repr__": f"a numpy {v.dtype} scalar"}
        return {"__np__": v.item(), "dtype": name}
    if isinstance(v, tuple):
        return {"__tuple__": [encode(x) for x in v]}
    if isinstance(v, list):
        return [encode(x) for x in v]
    if isinstance(v, dict) and all(isinstance(k, str) for k in v):
        return {"__dict__": {k: encode(x) for k, x in v.items()}}
    if isinstance(v, types.SimpleNamespace):
        return {"__ns__": {k: encode(x) for k, x in vars(v).items()}}
    if isinstance(v, (set, frozenset, range)) or type(v).__name__ in ("generator", "map", "filter", "zip"):
        return [encode(x) for x in v]
    return {"__repr__": f"a {type(v).__name__}"}


def decode(v):
    """The value :func:`encode` encoded (arrays with their dtype).

    What arrives is untrusted (the grader decodes what a student's process sent): only
    what :func:`encode` writes is decoded — arrays and numpy scalars of the :data:`DTYPES`,
    at most :data:`MAX_ELEMENTS` values in all and :data:`MAX_DEPTH` levels of nesting —
    and anything else raises :class:`ValueError`, never a costlier value.
    """
    try:
        return _Decoder().decode(v, 0)
    except ValueError:
        raise
    except (TypeError, KeyError, AttributeError, OverflowError, MemoryError, RecursionError) as exc:
        raise ValueError(f"not an encoded value ({type(exc).__name__}: {exc})") from None


def _name(v: dict) -> str:
    name = v.get("dtype")
    if not isinstance(name, str) or name not in DTYPES:
        raise ValueError(f"not an encoded value: dtype {str(name)[:40]!r}")
    return name


class _Decoder:
    """One :func:`decode` call: counts what it builds against :data:`MAX_ELEMENTS`."""

    def __init__(self):
        self.left = MAX_ELEMENTS

    def spend(self, n: int) -> None:
        self.left -= n
        if self.left < 0:
            raise ValueError(f"not an encoded value: more than {MAX_ELEMENTS} values")

    def decode(self, v, depth: int):
        self.spend(1)
        if depth > MAX_DEPTH:
            raise ValueError(f"not an encoded value: nested more than {MAX_DEPTH} deep")
        if isinstance(v, list):
            return [self.decode(x, depth + 1) for x in v]
        if not isinstance(v, dict):
            if v is None or isinstance(v, (bool, int, float, str)):
                return v
            raise ValueError(f"not an encoded value: a {type(v).__name__}")
        if "__nd__" in v:
            return self.array(v)
        if "__np__" in v:
            import numpy as np

            x = v["__np__"]
            if not isinstance(x, (bool, int, float)):
                raise ValueError(f"not an encoded value: a numpy scalar of a {type(x).__name__}")
            return np.dtype(_name(v)).type(x)
        if "__tuple__" in v:
            return tuple(self.decode(x, depth + 1) for x in self.kind(v["__tuple__"], list))
        if "__dict__" in v:
            return {k: self.decode(x, depth + 1) for k, x in self.kind(v["__dict__"], dict).items()}
        if "__ns__" in v:
            return types.SimpleNamespace(**{k: self.decode(x, depth + 1)
                                            for k, x in self.kind(v["__ns__"], dict).items()})
        if "__repr__" in v:
            return Unencodable(str(v["__repr__"])[:200])
        raise ValueError(f"not an encoded value: {sorted(v)[:10]}")

    @staticmethod
    def kind(x, want: type):
        if not isinstance(x, want):
            raise ValueError(f"not an encoded value: a {type(x).__name__} where a {want.__name__} goes")
        return x

    def array(self, v: dict):
        import numpy as np

        name, shape = _name(v), v.get("shape")
        if not isinstance(shape, list) or len(shape) > 32 or \
                not all(isinstance(n, int) and not isinstance(n, bool) and 0 <= n <= MAX_ELEMENTS for n in shape):
            raise ValueError(f"not an encoded value: shape {str(shape)[:40]}")
        size = 1
        for n in shape:
            size *= n
        self.spend(size)                         # bounded before anything is built
        data = v["__nd__"]
        if not (isinstance(data, list) and shape and len(data) == shape[0]
                or isinstance(data, (bool, int, float)) and not shape):
            raise ValueError(f"not an encoded value: array data that is not of shape {shape}")
        raw = np.array(data)                     # numbers only: strings or objects give another kind
        if raw.dtype.kind not in "biuf" or raw.size != size:
            raise ValueError(f"not an encoded value: array data of {raw.size} {raw.dtype} values for shape {shape}")
        with np.errstate(all="ignore"):          # a forged value out of the dtype's range wraps, as numpy casts
            return raw.astype(name).reshape(shape)


class Unencodable:
    """What a student's function returned that is not data (a function, a file, ...)."""

    def __init__(self, what: str):
        self.what = what

    def __repr__(self) -> str:
        return f"<{self.what}>"


# ------------------------------------------------------------------ the reference, blocked
class ReferenceBlocked(RuntimeError):
    """Raised by every function of the stub ``mmb_lite`` a submission sees while graded."""


class _Blocked:
    """A name of the stub mmb_lite: calling it, or anything reached from it, raises."""

    def __init__(self, name: str):
        self._name = name

    def _raise(self, *a, **k):
        raise ReferenceBlocked(f"{self._name} is mmb-lite's reference: it cannot be used while your "
                               "work is graded; write the code yourself")

    __call__ = _raise

    def __getattr__(self, attr):
        if attr.startswith("__"):
            raise AttributeError(attr)
        return _Blocked(f"{self._name}.{attr}")

    def __mro_entries__(self, bases):
        self._raise()


class _StubModule(types.ModuleType):
    def __getattr__(self, attr):
        if attr.startswith("__"):
            raise AttributeError(attr)
        return _Blocked(f"{self.__name__}.{attr}")


class _BlockReference:
    """A meta-path finder that answers every ``mmb_lite`` import with a stub."""

    @staticmethod
    def _mine(name: str) -> bool:
        return name == "mmb_lite" or name.startswith("mmb_lite.")

    def find_spec(self, name, path=None, target=None):
        if self._mine(name):
            import importlib.machinery

            return importlib.machinery.ModuleSpec(name, self, is_package=True)
        return None

    def create_module(self, spec):
        mod = _StubModule(spec.name)
        mod.__path__ = []
        return mod

    def exec_module(self, module):
        pass


# ------------------------------------------------------------------ the audit hook
def install_guard(sandbox: str, readable: list[str]) -> None:
    """Refuse, from now on, what a graded function has no business doing (see the module doc)."""
    sandbox = os.path.abspath(sandbox)
    readable = [os.path.abspath(r) for r in readable] + [sandbox]
    devices = ("/dev/null", "/dev/urandom", "/dev/random", "/dev/zero")
    forbidden = ("os.system", "os.exec", "os.posix_spawn", "os.spawn", "os.fork", "os.forkpty",
                 "subprocess.Popen", "pty.spawn", "socket.", "ctypes.", "os.kill", "os.killpg",
                 "signal.pthread_kill", "os.setuid", "os.setgid", "sys.remote_exec", "mmap.__new__",
                 "winreg", "os.startfile", "webbrowser.open", "urllib.Request", "ftplib.", "http.")
    modifying = ("os.remove", "os.rmdir", "os.rename", "shutil.rmtree", "shutil.move", "shutil.copy",
                 "shutil.copyfile", "shutil.copytree", "os.chmod", "os.chown", "os.link", "os.symlink",
                 "os.truncate", "os.mkdir", "os.utime", "os.chflags", "os.setxattr", "os.removexattr",
                 "os.mkfifo", "os.mknod")

    def inside(p, roots) -> bool:
        if isinstance(p, int):
            return True
        try:
            p = os.fsdecode(p)
        except TypeError:
            return False
        p = os.path.normpath(os.path.join(sandbox, p))
        return any(p == r or p.startswith(r + os.sep) for r in roots) or p in devices

    def hook(event, args):
        if event.startswith(forbidden):
            raise PermissionError(f"not allowed while graded: {event}")
        if event == "open":
            path, mode, flags = (list(args) + [None, None, 0])[:3]
            writes = (isinstance(mode, str) and any(c in mode for c in "wax+")) or \
                     (isinstance(flags, int) and flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC))
            if not inside(path, [sandbox] if writes else readable):
                raise PermissionError(f"not allowed while graded: open {path!r}")
        elif event.startswith(modifying):
            for p in args[:2]:
                if isinstance(p, (str, bytes, os.PathLike)) and not inside(p, [sandbox]):
                    raise PermissionError(f"not allowed while graded: {event} {p!r}")
        elif event in ("os.listdir", "os.scandir", "glob.glob", "os.chdir"):
            if args and isinstance(args[0], (str, bytes, os.PathLike)) and not inside(args[0], readable):
                raise PermissionError(f"not allowed while graded: {event} {args[0]!r}")

    sys.addaudithook(hook)


# ------------------------------------------------------------------ the student's answers
def excerpt(exc: BaseException, filename: str, lines: int = 6) -> str:
    """The student's frames of a traceback and the error, at most ``lines`` lines."""
    tb = traceback.extract_tb(exc.__traceback__)
    frames = [f for f in tb if os.path.basename(f.filename) == filename]
    if not frames and not isinstance(exc, SyntaxError):
        frames = tb[-1:]
    out = [f"  {os.path.basename(f.filename)}, line {f.lineno}, in {f.name}: {(f.line or '').strip()}"
           for f in frames[-(lines - 1):]]
    out.append(f"  {type(exc).__name__}: {exc}")
    return "\n".join(out)


def serve(filename: str, answers) -> None:
    """Load ``filename`` (in the current folder) and answer requests from stdin until EOF."""
    import importlib.util

    def send(msg: dict) -> None:
        try:
            line = json.dumps(msg, allow_nan=True)
        except (TypeError, ValueError) as exc:
            line = json.dumps({"ok": False, "error": f"  the answer is not data: {exc}"})
        answers.write(line + "\n")
        answers.flush()

    try:
        spec = importlib.util.spec_from_file_location("submission", os.path.abspath(filename))
        module = importlib.util.module_from_spec(spec)
        sys.modules["submission"] = module
        spec.loader.exec_module(module)
    except BaseException as exc:  # noqa: BLE001 - any error in the student's file is their failed load
        send({"ready": False, "error": excerpt(exc, filename)})
        return
    send({"ready": True})
    for line in sys.stdin:
        try:
            req = json.loads(line)
            name = req["name"]
            obj = getattr(module, name)
        except AttributeError:
            send({"ok": False, "error": f"  AttributeError: your file defines no {req['name']!r}"})
            continue
        try:
            if req["op"] == "get":
                send({"ok": True, "result": encode(obj)})
                continue
            if req["op"] == "map":                  # independent calls, one answer
                results = []
                for i, raw in enumerate(req["calls"]):
                    args = [decode(a) for a in raw]
                    try:
                        result = obj(*args)
                    except BaseException as exc:  # noqa: BLE001
                        send({"ok": False, "index": i, "error": excerpt(exc, filename)})
                        break
                    results.append({"result": encode(result), "args_after": [encode(a) for a in args]})
                else:
                    send({"ok": True, "results": results})
                continue
            if req["op"] == "heun":                 # Heun steps of a derivative, which the grader re-checks
                import numpy

                x, h = numpy.asarray(decode(req["x0"]), dtype=float), float(req["step"])
                states = [encode(x)]
                for _ in range(int(req["steps"])):
                    try:
                        k1 = numpy.asarray(obj(x.copy()), dtype=float)
                        k2 = numpy.asarray(obj(x + h * k1), dtype=float)
                        x = x + h / 2 * (k1 + k2)
                    except BaseException:  # noqa: BLE001 - the grader's calls one at a time report it
                        break
                    states.append(encode(x))
                send({"ok": True, "states": states})
                continue
            args = [decode(a) for a in req.get("args", [])]
            result = obj(*args)
            send({"ok": True, "result": encode(result), "args_after": [encode(a) for a in args]})
        except BaseException as exc:  # noqa: BLE001
            send({"ok": False, "error": excerpt(exc, filename)})


def main() -> None:
    filename, site = sys.argv[1], sys.argv[2]
    answers = os.fdopen(os.dup(1), "w", encoding="utf-8")
    os.dup2(2, 1)                                   # the student's prints go to stderr
    sys.path[:] = [os.getcwd(), site] + [p for p in sys.path[1:] if p]
    import numpy      # the codec's arrays; numpy.testing, some 0.2 s more, only if the student imports it

    sys.meta_path.insert(0, _BlockReference())
    import sysconfig

    stdlib = [sysconfig.get_paths()["stdlib"], sysconfig.get_paths()["platstdlib"],
              os.path.dirname(os.__file__), os.path.dirname(os.path.dirname(numpy.__file__))]
    install_guard(os.getcwd(), stdlib + [site])
    serve(filename, answers)


if __name__ == "__main__":
    main()
