"""Untrusted bytes parsed within bounds: a JSON document's nesting is counted before it is
parsed, an ``.npz`` archive's members (names, count, declared sizes) are checked before any
is inflated, and every kind of file has a size past which it is not read."""

from __future__ import annotations

import io
import json
import re
import zipfile
from pathlib import Path
from typing import Any

from .entries import FileError

#: bounds on what is read (bytes, unless named otherwise), far above what a run or a study
#: writes: they stop a file that is not ours from exhausting memory, nothing else
MAX_JSON_BYTES = 32 * 2**20
MAX_JSON_DEPTH = 64
MAX_TEXT_BYTES = 1 * 2**30            # events.jsonl, scenario.toml, a study's CSV tables
MAX_NPZ_BYTES = 1 * 2**30             # an .npz file on disk
MAX_NPZ_MEMBER_BYTES = 256 * 2**20   # one array, uncompressed
MAX_NPZ_TOTAL_BYTES = 512 * 2**20    # all arrays of one .npz, uncompressed
MAX_NPZ_MEMBERS = 64


def json_depth(data: bytes | str) -> int:
    """The deepest nesting of ``[`` and ``{`` in a JSON text, counted without parsing it
    (brackets inside strings do not count), in time linear in its length whatever it holds.

    A ``"`` opens or closes a string unless an odd number of backslashes precedes it; a
    bracket is inside a string when an odd number of such quotes comes before it. (An
    unterminated string hides the brackets after it: such a text does not parse anyway.)"""
    import numpy as np

    raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else bytes(data)
    b = np.frombuffer(raw, dtype=np.uint8)
    if b.size == 0:
        return 0
    idx = np.arange(b.size, dtype=np.int32 if b.size < 2**31 else np.int64)
    backslash = b == ord("\\")
    last_other = np.maximum.accumulate(np.where(backslash, -1, idx))      # the last non-backslash up to i
    odd_run_before = np.zeros(b.size, dtype=bool)                        # an odd run of backslashes just before i
    odd_run_before[1:] = (idx[:-1] - last_other[:-1]) % 2 == 1
    quote = (b == ord('"')) & ~odd_run_before
    outside = np.logical_xor.accumulate(quote) == 0                      # after an even number of quotes
    steps = np.zeros(256, dtype=np.int8)
    steps[[ord("["), ord("{")]] = 1
    steps[[ord("]"), ord("}")]] = -1
    depth = np.cumsum(steps[b] * outside, dtype=np.int32 if b.size < 2**31 else np.int64)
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
    """``arrays`` as the bytes of an ``.npz`` archive (uncompressed)."""
    import numpy as np

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()
