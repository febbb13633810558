"""What each file of a run directory must hold for :func:`~.reading.read_run` to believe
it: the summary's fields and their ranges, its agreement with the events and the scenario,
each event line, and the arrays of a cycle and of the whole run. A check that fails
raises :class:`~.layout.RunDirError` (or ValueError for a cycle's arrays) naming the file
and the field."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import files
from ..files import FileError
from .layout import MAX_EVENT_BYTES, bad


def _finite(v: Any, low: float = -math.inf) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= low


def check_summary(s: dict, where: str) -> None:
    """The summary's fields have the types and ranges every reader relies on."""
    inst = s.get("instantiations")
    if not (isinstance(inst, list) and 1 <= len(inst) <= 4096 and all(
            isinstance(a, list) and a and all(x in (0, 1) and not isinstance(x, float) for x in a) for a in inst)):
        raise bad(where, "summary.json: instantiations is not a list of 0/1 vectors")
    m = len(inst)

    def ks(v, exact=False):
        return isinstance(v, list) and (len(v) == m if exact else len(v) <= m) and all(
            isinstance(x, int) and not isinstance(x, bool) and (1 <= x <= m if not exact else x >= 0) for x in v)
    checks = {
        "scenario": lambda v: isinstance(v, str),
        "backend": lambda v: isinstance(v, str),
        "seed": lambda v: isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**63,
        "converged": lambda v: isinstance(v, bool),
        "winner": lambda v: v is None or (isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= m),
        "winner_alpha": lambda v: v is None or v in inst,
        "successful": ks,
        "trials": lambda v: ks(v, exact=True),
        "successes": lambda v: ks(v, exact=True),
        "probabilities": lambda v: isinstance(v, list) and len(v) == m and all(_finite(x, 0.0) and x <= 1.0 for x in v),
        "sim_time_s": lambda v: _finite(v, 0.0),
        "wall_time_s": lambda v: _finite(v, 0.0),
    }
    for key, ok in checks.items():
        if key not in s or not ok(s[key]):
            raise bad(where, f"summary.json: {key} = {files.short(s.get(key))} is not what a run writes")
    if "error" in s and not isinstance(s["error"], str):
        raise bad(where, "summary.json: error is not a string")


def check_agreement(s: dict, events: list[dict], scenario_body: str, where: str) -> None:
    """The summary says what its events and its scenario say (an edited summary is refused)."""
    import tomllib

    try:
        meta = tomllib.loads(scenario_body).get("scenario", {})
    except tomllib.TOMLDecodeError:
        raise bad(where, "scenario.toml is not valid TOML") from None
    for key, toml_key in (("scenario", "name"), ("seed", "seed"), ("backend", "backend")):
        if meta.get(toml_key) != s[key]:
            raise bad(where, f"summary.json: {key} = {files.short(s[key])}, but scenario.toml says {files.short(meta.get(toml_key))}")
    m, inst = len(s["instantiations"]), s["instantiations"]
    trials, successes = [0] * m, [0] * m
    for e in events:
        trials[e["k"] - 1] += 1
        successes[e["k"] - 1] += e["success"]
        if e["alpha"] != inst[e["k"] - 1]:
            raise bad(where, f"events.jsonl cycle {e['cycle']}: alpha is not instantiation k = {e['k']}")
    derived = {"trials": trials, "successes": successes,
               "successful": [k + 1 for k in range(m) if successes[k]],
               "converged": s["winner"] is not None,
               "winner_alpha": None if s["winner"] is None else inst[s["winner"] - 1]}
    for key, want in derived.items():
        if s[key] != want:
            raise bad(where, f"summary.json: {key} = {files.short(s[key])} does not follow from its events ({files.short(want)})")
    if events and max(abs(a - b) for a, b in zip(s["probabilities"], events[-1]["probabilities"])) > 1e-9:
        raise bad(where, "summary.json: probabilities are not those after the last cycle's update")
    if abs(s["sim_time_s"] - sum(e["sim_time_s"] for e in events)) > 1e-5 * (len(events) + 1):
        raise bad(where, "summary.json: sim_time_s is not the sum of its cycles' simulated times")


_EVENT_CHECKS = {
    "success": lambda v: isinstance(v, bool),
    "alpha": lambda v: isinstance(v, list) and all(x in (0, 1) and not isinstance(x, float) for x in v),
    "mode": lambda v: isinstance(v, str),
    "min_distance_m": lambda v: _finite(v, 0.0),
    "final_distance_m": lambda v: _finite(v, 0.0),
    "eval_time_s": lambda v: _finite(v, 0.0),
    "sim_time_s": lambda v: _finite(v, 0.0),
    "wall_time_s": lambda v: _finite(v, 0.0),
    "accepted_moves": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "start": lambda v: isinstance(v, list) and len(v) == 3 and all(_finite(x) for x in v),
}


def read_event_lines(raw: bytes, where: str, cycles: int, run_id: str, m: int) -> list[dict]:
    lines = raw.split(b"\n")
    complete = lines[:-1]                           # the part after the last newline is in flight
    long = next((i for i, line in enumerate(complete[:cycles]) if len(line) > MAX_EVENT_BYTES), None)
    if long is not None:
        raise bad(where, f"events.jsonl line {long + 1} is {len(complete[long])} bytes (an event is at most "
                          f"{MAX_EVENT_BYTES})")
    if len(complete) < cycles:
        raise bad(where, f"events.jsonl has {len(complete)} complete lines, summary.json says {cycles} cycles")
    events = []
    for i, line in enumerate(complete[:cycles]):
        try:
            e = files.loads_json(line, f"{where}/events.jsonl line {i + 1}")
        except FileError:
            raise bad(where, f"events.jsonl line {i + 1} does not parse") from None
        if not isinstance(e, dict) or e.get("cycle") != i + 1:
            raise bad(where, f"events.jsonl line {i + 1} is not the event of cycle {i + 1}")
        if e.get("run_id") != run_id:
            raise bad(where, f"events.jsonl line {i + 1} belongs to another run, not {run_id!r}")
        k, p = e.get("k"), e.get("probabilities")
        if not (isinstance(k, int) and not isinstance(k, bool) and 1 <= k <= m):
            raise bad(where, f"events.jsonl line {i + 1}: k = {files.short(k)} is not one of 1..{m}")
        if not (isinstance(p, list) and len(p) == m and all(_finite(x, 0.0) and x <= 1.0 for x in p)):
            raise bad(where, f"events.jsonl line {i + 1}: probabilities are not {m} numbers in [0, 1]")
        for key, ok in _EVENT_CHECKS.items():
            if key not in e or not ok(e[key]):
                raise bad(where, f"events.jsonl line {i + 1}: {key} = {files.short(e.get(key))} is not what a run writes")
        events.append(e)
    return events


def check_cycle_arrays(d: dict) -> None:
    def want(key, kind, shape):
        a = d[key]
        if a.dtype.kind not in kind or (shape is not None and a.shape != shape):
            raise ValueError(f"{key} has dtype {a.dtype} and shape {a.shape}")
    want("k", "iu", ())
    want("success", "b", ())
    want("start", "f", (3,))
    want("sim_time", "f", ())
    a = d["path"]
    if a.dtype.kind != "f" or a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"path has dtype {a.dtype} and shape {a.shape}")
    for key in ("input_weights", "output_weights"):
        if key in d and d[key].dtype.kind not in "fiu":
            raise ValueError(f"{key} has dtype {d[key].dtype}")
    if ("input_weights" in d) != ("output_weights" in d) or ("input_weights" in d and not (
            d["input_weights"].ndim == 2 and d["output_weights"].shape == d["input_weights"].shape[:1])):
        raise ValueError("input_weights and output_weights are not a Motor Map's (neurons x inputs, neurons)")
    if "amplitudes" in d and ("output_weights" not in d or d["amplitudes"].dtype.kind != "f"
                              or d["amplitudes"].shape != d["output_weights"].shape):
        raise ValueError(f"amplitudes has dtype {d['amplitudes'].dtype} and shape {d['amplitudes'].shape}: not the Motor Map's")
    for key in ("start", "sim_time", "path", "input_weights", "output_weights", "amplitudes"):
        if key in d and not np.isfinite(d[key]).all():
            raise ValueError(f"{key} holds a value that is not finite")


def check_merged_arrays(arrays: dict[str, np.ndarray], where: str) -> None:
    """``arrays.npz``'s arrays (run id removed) are the layout :func:`~.layout.merge_arrays` writes."""
    for k in ("k", "success", "start", "sim_time", "path_lengths", "paths"):
        if k not in arrays:
            raise bad(where, f"arrays.npz lacks {k}")
    n = len(arrays["k"]) if arrays["k"].ndim == 1 else -1
    shapes = {"k": ("iu", (n,)), "success": ("b", (n,)), "start": ("f", (n, 3)), "sim_time": ("f", (n,)),
              "path_lengths": ("iu", (n,))}
    for k, (kinds, shape) in shapes.items():
        a = arrays[k]
        if a.dtype.kind not in kinds or a.shape != shape:
            raise bad(where, f"arrays.npz: {k} has dtype {a.dtype} and shape {a.shape}")
    p = arrays["paths"]
    if p.dtype.kind != "f" or p.ndim != 2 or p.shape[1] != 2:
        raise bad(where, f"arrays.npz: paths has dtype {p.dtype} and shape {p.shape}")
    if (arrays["path_lengths"] < 0).any() or int(arrays["path_lengths"].sum()) != len(p):
        raise bad(where, "arrays.npz: paths and path_lengths disagree")
    for k in ("input_weights", "output_weights"):
        if k in arrays and (arrays[k].dtype.kind not in "fiu" or arrays[k].ndim != (3 if k[0] == "i" else 2)
                            or len(arrays[k]) != n):
            raise bad(where, f"arrays.npz: {k} has dtype {arrays[k].dtype} and shape {arrays[k].shape}")
    if ("input_weights" in arrays) != ("output_weights" in arrays) or ("input_weights" in arrays and (
            arrays["output_weights"].shape != arrays["input_weights"].shape[:2])):
        raise bad(where, "arrays.npz: input_weights and output_weights are not a Motor Map's")
    if "amplitudes" in arrays and ("output_weights" not in arrays or arrays["amplitudes"].dtype.kind != "f"
                                   or arrays["amplitudes"].shape != arrays["output_weights"].shape):
        raise bad(where, f"arrays.npz: amplitudes has dtype {arrays['amplitudes'].dtype} and shape "
                         f"{arrays['amplitudes'].shape}: not the Motor Map's")
    for k in ("start", "sim_time", "paths", "input_weights", "output_weights", "amplitudes"):
        if k in arrays and not np.isfinite(arrays[k]).all():
            raise bad(where, f"arrays.npz: {k} holds a value that is not finite")


MAP_KEYS = ("input_weights", "output_weights", "amplitudes")


def check_cycles_alike(per_cycle: list[dict[str, np.ndarray]], where: str) -> None:
    """Every cycle file holds the same Motor Map as the first (the same arrays, of the same
    shapes): they are one run's, and :func:`~.layout.merge_arrays` can stack them."""
    if not per_cycle:
        return
    first = {k: per_cycle[0][k].shape for k in MAP_KEYS if k in per_cycle[0]}
    for c, d in enumerate(per_cycle[1:], start=2):
        mine = {k: d[k].shape for k in MAP_KEYS if k in d}
        if mine != first:
            raise bad(where, f"cycles/{c:06d}.npz: its Motor Map ({files.short(mine)}) is not cycle 1's "
                             f"({files.short(first)}): not one run's cycle files")


def check_arrays_agree(arrays: dict[str, np.ndarray], events: list[dict], where: str) -> None:
    """The arrays say what ``events.jsonl`` says, cycle by cycle: the instantiation tried,
    the critic's verdict, the start and the simulated time (the events keep 6 decimals)."""
    for i, e in enumerate(events):
        what = None
        if int(arrays["k"][i]) != e["k"]:
            what = "the instantiation tried"
        elif bool(arrays["success"][i]) != e["success"]:
            what = "the critic's verdict"
        elif not np.allclose(arrays["start"][i], e["start"], rtol=0.0, atol=1e-6):
            what = "the start"
        elif abs(float(arrays["sim_time"][i]) - e["sim_time_s"]) > 1e-6:
            what = "the simulated time"
        if what:
            raise bad(where, f"the arrays and events.jsonl disagree on {what} of cycle {e['cycle']}")
