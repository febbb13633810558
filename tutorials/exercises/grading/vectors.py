"""Write ``public_vectors.json``: the public test vectors of ``check.py``, as data.

    python tutorials/exercises/grade.py --write-vectors

The inputs come from a fixed public seed (:data:`PUBLIC_SEED`), the outputs from each
exercise's reference in :mod:`grading.checks`; the file holds values only. The grader's
hidden cases are drawn from another seed at grading time. ``tests/test_grader.py`` checks
that the committed file is what this module writes.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .checks import MODULES
from .child import encode

PUBLIC_SEED = 20261217
PATH = Path(__file__).resolve().parent.parent / "public_vectors.json"


def build() -> dict:
    rng = np.random.default_rng(PUBLIC_SEED)
    out = {}
    for name, module in MODULES.items():
        out[name] = {fn: [{k: _enc(v) for k, v in case.items()} for case in cases]
                     for fn, cases in module.public_cases(rng).items()}
    return out


def _enc(v):
    import types

    if isinstance(v, list):
        return [_enc(x) for x in v]
    if isinstance(v, types.SimpleNamespace):
        return {"__ns__": {k: _enc(x) for k, x in vars(v).items()}}
    return encode(v)


def text() -> str:
    return json.dumps(build(), indent=1) + "\n"


def write(path: Path = PATH) -> Path:
    path.write_text(text(), encoding="utf-8")
    return path
