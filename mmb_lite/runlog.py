"""The run directory (DESIGN §6): what a run leaves behind, written atomically.

``scenario.toml``  the fully resolved scenario actually run
``events.jsonl``   one JSON object per learning cycle
``summary.json``   the outcome (rewritten after every cycle; ``finished`` says if the run ended)
``arrays.npz``     evaluation trajectories, start poses and the trained Motor Maps, for plots

Every file is written to a temporary name in the same directory and renamed over the
old one, so a run killed half-way leaves complete files only.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable

import numpy as np


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old or the new file, never half."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def dumps(obj: Any, indent: int | None = None) -> str:
    return json.dumps(obj, default=_json_default, indent=indent)


class RunDirectory:
    """Writes a run directory; see the module docstring for its files."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.events: list[dict] = []

    def write_text(self, name: str, text: str) -> None:
        atomic_write(self.path / name, text.encode("utf-8"))

    def write_scenario(self, toml_text: str) -> None:
        self.write_text("scenario.toml", toml_text)

    def add_event(self, event: dict) -> None:
        self.events.append(event)
        self.write_text("events.jsonl", "".join(dumps(e) + "\n" for e in self.events))

    def write_summary(self, summary: dict) -> None:
        self.write_text("summary.json", dumps(summary, indent=2) + "\n")

    def write_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        import io

        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        atomic_write(self.path / "arrays.npz", buf.getvalue())


def read_events(path: str | Path) -> list[dict]:
    with open(Path(path) / "events.jsonl", encoding="utf-8") as fh:
        return [json.loads(line) for line in fh if line.strip()]


def read_summary(path: str | Path) -> dict:
    with open(Path(path) / "summary.json", encoding="utf-8") as fh:
        return json.load(fh)


def strip_wall_times(events: Iterable[dict]) -> list[dict]:
    """Events without their wall-clock fields (for determinism comparisons)."""
    return [{k: v for k, v in e.items() if not k.startswith("wall")} for e in events]
