"""The state of a run at a cycle boundary: what ``mmb-lite run --resume`` restores.

Between two learning cycles everything that will influence the next cycle is saved with
the cycle (in its ``cycles/NNNNNN.npz``, see :mod:`mmb_lite.runlog`), so that a resumed run
is the uninterrupted run, bit for bit. What carries over is:

* every random stream: each generator :class:`~mmb_lite.rng.Streams` handed out, by name;
* the state each component *declares* (the learner's p, the CPG's network state, the
  co-simulation clock, a stuck detector's held reading, ...).

A component declares its state in one of two ways::

    class MyLearner(LearningAutomaton):
        STATE = ("p", "trials")          # attributes that carry over between cycles

    class MyBackend:
        def checkpoint(self) -> dict:    # anything else: a JSON-able dict ...
            ...
        def restore(self, state: dict) -> None:   # ... and how to put it back
            ...

A component that declares nothing is taken to carry nothing across a cycle boundary
except its random generator (which is saved anyway). A backend's ``reset(pose)`` must be
complete — after it nothing of the past may influence the physics — or the backend must
declare what survives it; ``tests/test_resume.py`` checks this for the built-in ones.

Values are saved as JSON: floats by their shortest round-trip repr, so they come back
bit for bit; numpy arrays keep dtype and shape.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np


def capture(component: Any) -> dict | None:
    """The declared state of ``component`` as a JSON-able dict (None if it declares none)."""
    if hasattr(component, "checkpoint") and hasattr(component, "restore"):
        return {"checkpoint": _encode(component.checkpoint())}
    names = getattr(type(component), "STATE", None)
    if names:
        return {"attributes": {n: _encode(getattr(component, n)) for n in names}}
    return None


def restore(component: Any, state: dict | None) -> None:
    """Put back what :func:`capture` took. A saved value that does not fit the component
    (an array of another shape or dtype, a non-finite number, a string for a number: a
    damaged or edited file) is ValueError before the component is changed."""
    if state is None:
        return
    if "checkpoint" in state:
        saved = _decode(state["checkpoint"])
        _check_like(component.checkpoint(), saved, type(component).__name__)
        component.restore(saved)
    else:
        values = {name: _decode(value) for name, value in state["attributes"].items()}
        for name, value in values.items():
            _check_like(getattr(component, name, None), value, f"{type(component).__name__}.{name}")
        for name, value in values.items():
            setattr(component, name, value)


def _check_like(fresh: Any, saved: Any, where: str) -> None:
    """ValueError unless ``saved`` has the kind of ``fresh`` (the component's value now):
    arrays of its shape and dtype kind (finite if it is), numbers for numbers, booleans
    for booleans, strings for strings; dictionaries key by key (None: anything)."""
    import math

    if isinstance(fresh, np.ndarray):
        if (not isinstance(saved, np.ndarray) or saved.shape != fresh.shape
                or saved.dtype.kind != fresh.dtype.kind):
            raise ValueError(f"{where}: expected an array {fresh.dtype}{list(fresh.shape)}")
        if saved.dtype.kind in "fc" and np.isfinite(fresh).all() and not np.isfinite(saved).all():
            raise ValueError(f"{where}: not finite")
    elif isinstance(fresh, (bool, np.bool_)):
        if not isinstance(saved, (bool, np.bool_)):
            raise ValueError(f"{where}: expected a boolean")
    elif isinstance(fresh, (int, float, np.integer, np.floating)):
        if (isinstance(saved, (bool, np.bool_)) or not isinstance(saved, (int, float, np.integer, np.floating))
                or (math.isfinite(fresh) and not math.isfinite(saved))):
            raise ValueError(f"{where}: expected a finite number")
    elif isinstance(fresh, str):
        if not isinstance(saved, str):
            raise ValueError(f"{where}: expected a string")
    elif isinstance(fresh, dict):
        if not isinstance(saved, dict):
            raise ValueError(f"{where}: expected a dictionary")
        for k in fresh.keys() & saved.keys():
            _check_like(fresh[k], saved[k], f"{where}.{k}")


def dumps(state: dict) -> str:
    return json.dumps(state, allow_nan=True, separators=(",", ":"))


def loads(text: str) -> dict:
    """The state saved by :func:`dumps`, its nesting depth checked before it is parsed
    (a hostile file cannot exhaust the parser); ValueError if it is not a JSON object."""
    from .files import FileError, loads_json

    try:
        state = loads_json(text, "saved state", max_depth=256)
    except FileError as exc:
        raise ValueError(exc.expected) from None
    if not isinstance(state, dict):
        raise ValueError("the saved state is not a JSON object")
    return state


def _encode(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return {"__ndarray__": v.dtype.str, "shape": list(v.shape), "data": v.ravel().tolist()}
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, dict):
        return {"__dict__": [[_encode(k), _encode(x)] for k, x in v.items()]}
    if isinstance(v, tuple):
        return {"__tuple__": [_encode(x) for x in v]}
    if isinstance(v, list):
        return [_encode(x) for x in v]
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    raise TypeError(f"cannot save state of type {type(v).__name__} (declare a checkpoint()/restore() pair)")


def _decode(v: Any) -> Any:
    if isinstance(v, list):
        return [_decode(x) for x in v]
    if isinstance(v, dict):
        if "__ndarray__" in v:
            dtype = np.dtype(v["__ndarray__"])
            if dtype.kind not in "biufcU":             # never an object array from a file
                raise ValueError(f"a saved array of dtype {dtype}")
            return np.array(v["data"], dtype=dtype).reshape(v["shape"])
        if "__tuple__" in v:
            return tuple(_decode(x) for x in v["__tuple__"])
        if "__dict__" in v:
            return {_decode(k): _decode(x) for k, x in v["__dict__"]}
        return {k: _decode(x) for k, x in v.items()}
    return v
