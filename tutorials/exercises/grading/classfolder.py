"""A class folder: one ``.py`` per student, or one sub-folder per student.

The student is the file's name, or the folder's; inside a folder the exercise file is
found by its ``exN`` prefix (or is the folder's only ``.py``). Names starting with ``.``
or ``_`` are skipped. Symbolic links are not followed: a submission is a regular file
inside the folder.

Every name is one submitter's: when two entries would give the same student (``alice.py``
beside a folder ``alice/``), or a student would be named like the similarity report's
solution (:data:`RESERVED`), each such student is named by its entry in the class folder
instead (``alice.py`` and ``alice/``), so that no row, feedback file or similarity pair
is another's.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from check import exercise_of

RESERVED = frozenset({"reference"})       # the similarity report's name for the solution


def _files(folder: Path) -> list[Path]:
    out = []
    for p in sorted(folder.rglob("*.py")):
        rel = p.relative_to(folder)
        if any(part.startswith(("_", ".")) or part == "__pycache__" for part in rel.parts):
            continue
        if p.is_symlink() or not p.is_file():
            continue
        out.append(p)
    return out


def submissions(exercise: str, folder: Path,
                renamed: list | None = None) -> list[tuple[str, str | None, Path | None, str]]:
    """``(student, exercise, file, note)`` for every submission in ``folder``; ``note`` says
    why a submission cannot be graded (then ``file`` or ``exercise`` is None). Each
    student name is one entry's of the folder (see the module doc); ``renamed`` gets
    ``(name, new name, why)`` for every student renamed so."""
    found = []                              # (entry, student, exercise, file, note)
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith((".", "_")) or entry.is_symlink():
            continue
        if entry.is_file() and entry.suffix == ".py":
            ex = exercise_of(entry) if exercise == "auto" else exercise
            found.append((entry, entry.stem, ex, entry,
                          "" if ex else "cannot tell the exercise from the file name (expected exN_...py)"))
        elif entry.is_dir():
            files = _files(entry)
            if exercise == "auto":
                found_here = [(exercise_of(p), p) for p in files if exercise_of(p)]
                if not found_here:
                    found.append((entry, entry.name, None, None, "no exN_*.py file in the folder"))
                seen = set()
                for ex, p in found_here:
                    if ex not in seen:
                        seen.add(ex)
                        found.append((entry, entry.name, ex, p, ""))
            else:
                named = [p for p in files if exercise_of(p) == exercise]
                pick = named[:1] or (files if len(files) == 1 else [])
                found.append((entry, entry.name, exercise, pick[0] if pick else None,
                              "" if pick else f"no {exercise}_*.py file in the folder"))
    entries_of = Counter(student for _, student in {(entry, student) for entry, student, *_ in found})
    names: dict[Path, str] = {}             # one name per entry, given in the folder's order
    used = set(RESERVED)
    for entry, student, *_ in found:
        if entry in names:
            continue
        name = student
        if entries_of[student] > 1 or student in RESERVED:
            name = entry.name + ("/" if entry.is_dir() else "")
        base, n = name, 1
        while name in used:
            n += 1
            name = f"{base} ({n})"
        used.add(name)
        names[entry] = name
        if name != student and renamed is not None:
            renamed.append((student, name, "it is the similarity report's name for the solution"
                            if student in RESERVED else "more than one submission has this name"))
    return [(names[entry], ex, path, note) for entry, _, ex, path, note in found]
