"""``grade.py``'s command line: grade one file, or a class folder into feedback and a CSV."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import DEFAULT_TIMEOUT_S, grade_file, isolation, new_seed, similarity, vectors
from .checks import CHECKS
from .classfolder import submissions
from .report import ISOLATION_TEXT, Grade, write_csv, write_similarity

EXERCISES = Path(__file__).resolve().parent.parent
SOLUTIONS = EXERCISES / "solutions"
DEFAULT_THRESHOLD = 0.8


def _template(ex: str) -> Path | None:
    found = sorted(EXERCISES.glob(f"{ex}_*.py"))
    return found[0] if found else None


def _reference(ex: str) -> Path | None:
    found = sorted(SOLUTIONS.glob(f"{ex}_*.py"))
    return found[0] if found else None


def grade_folder(exercise: str, folder: Path, feedback: Path, csv_path: Path, timeout: float = DEFAULT_TIMEOUT_S,
                 seed: int | None = None, mode: str | None = None,
                 threshold: float = DEFAULT_THRESHOLD) -> list[Grade]:
    """Grade every submission in ``folder`` (one child each, in turn), then compare them."""
    mode = mode or isolation()
    seed = new_seed() if seed is None else seed
    grades = []
    found = submissions(exercise, folder)
    feedback.mkdir(parents=True, exist_ok=True)
    for student, ex, path, note in found:             # each file is read once, before any is run
        if ex is None or path is None:
            grades.append(Grade(student, ex or "?", path, note=note))
        else:
            grades.append(Grade(student, ex, path, note=path.read_bytes().decode("utf-8", "replace")))
    pairs_by_ex: dict[str, list] = {}
    for ex in sorted({g.exercise for g in grades if g.path is not None}):
        mine = {g.student: g.note for g in grades if g.exercise == ex and g.path is not None}
        pairs_by_ex[ex] = similarity.report_texts(mine, _reference(ex), _template(ex))
    for i, g in enumerate(grades):
        if g.path is None:
            continue
        source, g.note = g.note, ""
        graded = grade_file(g.exercise, _frozen(feedback, g, source), g.student, timeout, seed, mode)
        graded.path, grades[i] = g.path, graded
        graded.similar = [(b if a == g.student else a, s) for a, b, s in pairs_by_ex.get(g.exercise, [])
                          if s >= threshold and g.student in (a, b)]
    for g in grades:
        name = g.student if exercise != "auto" or g.exercise == "?" else f"{g.student}-{g.exercise}"
        text = f"{g.student}: {g.exercise} ({g.path.name if g.path else 'no file'})\n\n{g.report()}\n"
        (feedback / f"{name}.txt").write_text(text, encoding="utf-8")
        print(f"{g.student:<24} {g.exercise:<4} {g.passed} passed, {g.failed} failed", flush=True)
    write_csv(grades, csv_path)
    write_similarity(pairs_by_ex, feedback / "similarity.csv", threshold)
    return grades


def _frozen(feedback: Path, g: Grade, source: str) -> Path:
    """The submission as it was when the class run started (a classmate cannot change it)."""
    d = feedback / ".submitted" / g.student
    d.mkdir(parents=True, exist_ok=True)
    p = d / g.path.name
    p.write_text(source, encoding="utf-8")
    return p


def _error(msg: str) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return 2


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="grade.py", description="Grade exercise files by their behaviour, each in "
                                 "its own sandboxed process: one student's file or a whole class folder.")
    ap.add_argument("exercise", nargs="?", help="ex1 .. ex5, or auto (from each file's name)")
    ap.add_argument("path", nargs="?", help="a student's file, or a folder of submissions")
    ap.add_argument("--csv", help="CSV of the grades (default FEEDBACK/grades.csv for a folder)")
    ap.add_argument("--feedback", help="folder for one feedback file per student (default PATH-feedback)")
    ap.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S,
                    help=f"seconds per exercise and student (default {DEFAULT_TIMEOUT_S:g})")
    ap.add_argument("--seed", type=int, help="seed of the hidden random cases (default: drawn now, and printed)")
    ap.add_argument("--similarity-threshold", type=float, default=DEFAULT_THRESHOLD,
                    help=f"flag pairs of submissions at least this similar (0-1, default {DEFAULT_THRESHOLD})")
    ap.add_argument("--isolation", choices=("auto", "none"), default="auto",
                    help="auto: bubblewrap where it works; none: no OS sandbox (said so in the report)")
    ap.add_argument("--write-vectors", action="store_true", help="rewrite public_vectors.json and exit")
    args = ap.parse_args(argv)
    if args.write_vectors:
        print(f"wrote {vectors.write()}")
        return 0
    if args.exercise is None or args.path is None:
        return _error("expected EXERCISE and PATH (see --help)")
    if args.exercise not in CHECKS and args.exercise != "auto":
        return _error(f"EXERCISE: expected one of {', '.join(CHECKS)} or auto, got {args.exercise!r}")
    if not args.timeout > 0:
        return _error(f"--timeout: expected a positive number of seconds, got {args.timeout}")
    if not 0 <= args.similarity_threshold <= 1:
        return _error(f"--similarity-threshold: expected a number in [0, 1], got {args.similarity_threshold}")
    mode = "none" if args.isolation == "none" else isolation()
    seed = new_seed() if args.seed is None else args.seed
    path = Path(args.path)
    if path.is_file():
        from check import exercise_of

        ex = exercise_of(path) if args.exercise == "auto" else args.exercise
        if ex is None:
            return _error(f"{path}: cannot tell the exercise from the file name (expected exN_...py); name it")
        g = grade_file(ex, path, timeout=args.timeout, seed=seed, mode=mode)
        print(g.report())
        if args.csv:
            write_csv([g], Path(args.csv))
        return 0 if g.failed == 0 else 1
    if not path.is_dir():
        return _error(f"{path}: no such file or folder")
    feedback = Path(args.feedback) if args.feedback else path.parent / f"{path.name}-feedback"
    csv_path = Path(args.csv) if args.csv else feedback / "grades.csv"
    if not submissions(args.exercise, path):
        return _error(f"{path}: no submissions in the folder")
    print(f"isolation: {ISOLATION_TEXT[mode]}; hidden cases from seed {seed}", flush=True)
    grades = grade_folder(args.exercise, path, feedback, csv_path, args.timeout, seed, mode,
                          args.similarity_threshold)
    perfect = sum(g.failed == 0 for g in grades)
    flagged = sum(bool(g.similar) for g in grades)
    print(f"{perfect} of {len(grades)} submissions passed every check; {flagged} flagged as similar "
          f"(>= {args.similarity_threshold:g}, {feedback / 'similarity.csv'}); feedback in {feedback}, "
          f"grades in {csv_path}")
    return 0 if perfect == len(grades) else 1
