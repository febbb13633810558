"""The study directory: whose it is (new, empty, or a study folder mmb-lite wrote; held by
one sweep at a time under its ``.lock``) and its record ``study.json`` (the study as run,
every cell and its command, the commands and machines that made its runs)."""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
from pathlib import Path
from typing import Sequence

from .. import files
from ..errors import ScenarioError
from ..files import FileError, Folder
from .cells import Cell
from .machine import machine
from .spec import Study


def study_path(out: str | Path, flag: str = "--out") -> Path:
    """``out`` made absolute; :class:`ScenarioError` for an empty path or a link (the study
    folder itself is never reached through a symbolic link)."""
    if not str(out).strip():
        raise ScenarioError(flag, "", "expected a folder path, got an empty string")
    path = Path(out)
    try:
        os.lstat(path)
    except FileNotFoundError:
        pass
    except OSError as exc:              # a name too long, a file on the way: one line, not a traceback
        raise FileError(f"{flag} {out}", f"cannot be examined ({exc.strerror or exc})") from None
    if path.is_symlink():
        raise FileError(f"{flag} {out}", "is a symbolic link where the study folder belongs; name the folder itself")
    if path.exists() and not path.is_dir():
        raise FileError(f"{flag} {out}", "exists and is not a folder")
    return Path(os.path.abspath(path))


def check_study_dir(out: Path) -> None:
    """What :func:`owned_study_dir` would refuse, checked without writing anything."""
    if files.kind(out) == "missing":
        return
    with Folder.open(out, label=f"--out {out}") as folder:
        _check_study_names(folder)
        if folder.held():
            raise FileError(folder.label, f"in use: {folder.holder()} holds its lock; wait for it, "
                                          "or choose another --out")


def _check_study_names(folder: Folder) -> None:
    """:class:`FileError` unless ``folder`` is empty or a study folder mmb-lite wrote."""
    names = [n for n in folder.names() if n not in (files.LOCK, files.MANIFEST) and not files.TEMPORARY.match(n)]
    if names and "study.json" not in names:
        raise FileError(folder.where(names[0]), "is not a file of a study mmb-lite wrote: --out must be a "
                                                "new or empty folder, or a study folder of mmb-lite sweep")
    if "study.json" in names and not folder.owns("study.json"):
        raise FileError(folder.where("study.json"), "was not written by mmb-lite sweep (or was changed since): "
                                                    "the folder is left alone; choose another --out")


@contextlib.contextmanager
def owned_study_dir(out: Path, name: str):
    """Hold the study folder ``out`` for one sweep (see :mod:`mmb_lite.files`): it is new,
    empty, or a study folder mmb-lite wrote (its ``study.json`` as the manifest says we
    wrote it); a folder holding anything else is refused, naming the first foreign file.
    Its ``.lock`` names the sweep; a second sweep on it is :class:`FileError` naming the
    first. ``runs/`` is created (a real folder, not a link)."""
    folder = Folder.open(out, create=True, label=f"--out {out}")
    try:
        _check_study_names(folder)
        with folder.lock({"doing": f"sweep of the study {name}"}, "--out"):
            folder.sub("runs", create=True).close()
            yield folder
    finally:
        folder.close()


def read_study_json(d: Path, flag: str) -> dict | None:
    """``d/study.json`` as a dict, None if there is none; :class:`ScenarioError` if it is
    there but not a study's (unreadable, not JSON, not an object)."""
    if d.is_symlink():
        raise FileError(f"{flag}", "is a symbolic link where a study folder belongs; name the folder itself")
    if not d.is_dir() or files.kind(d / "study.json") == "missing":
        return None
    try:
        with Folder.open(d, label=flag) as folder:
            meta = folder.read_json("study.json")
    except FileError as exc:
        raise ScenarioError(flag, "study.json", f"{exc.expected}: expected the study.json "
                            "mmb-lite sweep writes") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("study"), str):
        raise ScenarioError(flag, "study.json", "expected a JSON object with the study's name (\"study\")")
    return meta


def write_study_json(path: Path, study: Study, cells: list[Cell], argv, engine: str,
                     commands: Sequence[str] = (), machines: Sequence[dict] = (), **extra) -> None:
    """Write ``study.json`` (an output of ours); ``extra`` (the end of a sweep) keeps the machine facts of its start."""
    old = _json(path) or {}
    data = {
        "study": study.name,
        "title": study.title,
        "description": study.description,
        "source": study.source,
        "command": " ".join(argv) if argv else None,
        "commands": list(commands),     # the sweep commands that made or merged its runs, first first
        "machines": list(machines),     # the machines those runs were made on (host, cores, cpu)
        "engine": engine,
        "machine": machine(),
        "started_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "grid_keys": study.grid_keys,
        "parts": [{"name": p.name, "scenario": p.scenario, "suitable": list(p.suitable) if p.suitable else None,
                   "description": p.description, "sets": list(p.sets), "grid": {k: list(v) for k, v in p.grid}}
                  for p in study.parts],
        "claims": [dict(c) for c in study.claims],
        "cells": [{"id": c.id, "part": c.part, "backend": c.backend, "seed": c.seed,
                   "grid": {k: v for k, v in c.grid}, "overrides": list(c.overrides), "command": c.command()}
                  for c in cells],
        **extra,
    }
    if extra:                           # the end of a sweep: keep the machine facts of its start
        data["machine"], data["started_utc"] = old.get("machine", data["machine"]), old.get("started_utc")
    files.write_output(path, (json.dumps(data, indent=1) + "\n").encode("utf-8"), "a study's study.json")


def machine_key(m: dict) -> dict:
    """What tells machines apart in ``study.json``'s ``machines``: host, cores, CPU."""
    return {k: m.get(k) for k in ("host", "cpus", "cpu")}


def recorded_machines(meta: dict | None) -> list[dict]:
    """The machines a study.json says its runs were made on (``machines``)."""
    ms = meta.get("machines") if meta else None
    return [machine_key(m) for m in ms if isinstance(m, dict)] if isinstance(ms, list) else []


def recorded_commands(meta: dict | None) -> list[str]:
    """The sweep commands a study.json records (``commands``); entries that are not strings
    are dropped."""
    cmds = meta.get("commands") if meta else None
    return [c for c in cmds if isinstance(c, str)] if isinstance(cmds, list) else []


def _json(path: Path) -> dict | None:
    """The JSON object in ``path``; None if it is missing, unreadable or not an object."""
    try:
        with Folder.open(path.parent) as folder:
            meta = folder.read_json(path.name)
    except FileError:
        return None
    return meta if isinstance(meta, dict) else None
