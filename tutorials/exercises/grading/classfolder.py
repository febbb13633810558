"""A class folder: one ``.py`` per student, or one sub-folder per student.

The student is the file's name, or the folder's; inside a folder the exercise file is
found by its ``exN`` prefix (or is the folder's only ``.py``). Names starting with ``.``
or ``_`` are skipped. Symbolic links are not followed: a submission is a regular file
inside the folder.
"""

from __future__ import annotations

from pathlib import Path

from check import exercise_of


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


def submissions(exercise: str, folder: Path) -> list[tuple[str, str | None, Path | None, str]]:
    """``(student, exercise, file, note)`` for every submission in ``folder``; ``note`` says
    why a submission cannot be graded (then ``file`` or ``exercise`` is None)."""
    out = []
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith((".", "_")) or entry.is_symlink():
            continue
        if entry.is_file() and entry.suffix == ".py":
            ex = exercise_of(entry) if exercise == "auto" else exercise
            out.append((entry.stem, ex, entry, "" if ex else "cannot tell the exercise from the file name"))
        elif entry.is_dir():
            files = _files(entry)
            if exercise == "auto":
                found = [(exercise_of(p), p) for p in files if exercise_of(p)]
                if not found:
                    out.append((entry.name, None, None, "no exN_*.py file in the folder"))
                seen = set()
                for ex, p in found:
                    if ex not in seen:
                        seen.add(ex)
                        out.append((entry.name, ex, p, ""))
            else:
                named = [p for p in files if exercise_of(p) == exercise]
                pick = named[:1] or (files if len(files) == 1 else [])
                out.append((entry.name, exercise, pick[0] if pick else None,
                            "" if pick else f"no {exercise}_*.py file in the folder"))
    return out
