"""``grade.py``'s command line: grade one file, or a class folder into feedback and a CSV."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from mmb_lite.files import FileError, Folder, write_output

from . import DEFAULT_TIMEOUT_S, grade_file, isolation, new_seed, similarity, vectors
from .checks import CHECKS
from .classfolder import submissions
from .report import ISOLATION_TEXT, Grade, write_csv, write_similarity
from .runner import MAX_TIMEOUT_S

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
    """Grade every submission in ``folder`` (one child each, in turn), then compare them.

    Whatever one submission is or does, it is that student's row and feedback (a failure
    the grader did not foresee included): never another's, never the end of the run."""
    mode = mode or isolation()
    seed = new_seed() if seed is None else seed
    grades = []
    renamed: list = []
    found = submissions(exercise, folder, renamed)
    for given, name, why in renamed:
        print(f"note: {given!r} graded as {name!r} ({why})", flush=True)
    feedback.mkdir(parents=True, exist_ok=True)
    sources: dict[int, str] = {}                      # grade's index -> the file's text, for those graded
    for student, ex, path, note in found:             # each file is read once, before any is run
        if ex is None or path is None or ex not in CHECKS:
            grades.append(Grade(student, ex or "?", path, note=note or f"no checks for {ex}"))
            continue
        source = _source(path)
        if source is None:
            note = f"the file cannot be read, or is larger than {MAX_SOURCE_BYTES // 1024 ** 2} MB"
        else:
            sources[len(grades)] = source
        grades.append(Grade(student, ex, path, note=note))
    stems = _feedback_names(grades, exercise == "auto")
    pairs_by_ex: dict[str, list] = {}
    for ex in sorted({grades[i].exercise for i in sources}):
        mine = {grades[i].student: text for i, text in sources.items() if grades[i].exercise == ex}
        try:
            pairs_by_ex[ex] = similarity.report_texts(mine, _reference(ex), _template(ex))
        except Exception as exc:  # noqa: BLE001 - a report for the teacher, never the end of the run
            print(f"warning: no similarity report for {ex} ({type(exc).__name__}: {exc})", flush=True)
            pairs_by_ex[ex] = []
    for i, source in sources.items():
        g = grades[i]
        frozen = _frozen(feedback, stems[i], g, source)     # the grader's own output: its errors are the run's
        try:
            graded = grade_file(g.exercise, frozen, g.student, timeout, seed, mode)
        except Exception as exc:  # noqa: BLE001 - this student's failure, not the class run's
            graded = Grade(g.student, g.exercise, g.path, isolation=mode,
                           note=f"the grader could not grade this file ({type(exc).__name__}: {str(exc)[:300]})")
        graded.path, grades[i] = g.path, graded
        graded.similar = [(b if a == g.student else a, s) for a, b, s in pairs_by_ex.get(g.exercise, [])
                          if s >= threshold and g.student in (a, b)]
    for g, stem in zip(grades, stems):
        text = f"{g.student}: {g.exercise} ({g.path.name if g.path else 'no file'})\n\n{g.report()}\n"
        write_output(feedback / f"{stem}.txt", text.encode("utf-8"), "a feedback file")
        print(f"{g.student:<24} {g.exercise:<4} {g.passed} passed, {g.failed} failed", flush=True)
    write_csv(grades, csv_path)
    write_similarity(pairs_by_ex, feedback / "similarity.csv", threshold)
    return grades


MAX_SOURCE_BYTES = 1024 ** 2              # a submission's file, read by the grader (the similarity report)
STEM_BYTES = 200                          # of a feedback file's name (a file system allows 255)


def _source(path: Path) -> str | None:
    """The submission's text, or None if it cannot be read or is over :data:`MAX_SOURCE_BYTES`."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_SOURCE_BYTES + 1)
    except OSError:
        return None
    return data.decode("utf-8", "replace") if len(data) <= MAX_SOURCE_BYTES else None


def _feedback_names(grades: list[Grade], auto: bool) -> list[str]:
    """One feedback file name (no suffix) per grade, none twice: the student's name (and
    the exercise, in auto mode), made a plain file name."""
    out, used = [], set()
    for g in grades:
        name = g.student.rstrip("/")                      # "alice/": the folder alice
        name = (name if not auto or g.exercise == "?" else f"{name}-{g.exercise}").replace("/", "_") or "_"
        name = name.encode("utf-8")[:STEM_BYTES].decode("utf-8", "ignore")
        if name.startswith("."):
            name = "_" + name[1:]
        stem, n = name, 1
        while stem in used:
            n += 1
            stem = f"{name} ({n})"
        used.add(stem)
        out.append(stem)
    return out


def _frozen(feedback: Path, stem: str, g: Grade, source: str) -> Path:
    """The submission as it was when the class run started (a classmate cannot change it)."""
    Folder.open(feedback / ".submitted", create=True).close()
    return write_output(feedback / ".submitted" / stem / g.path.name, source.encode("utf-8"), "a submission's copy")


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
    if not (math.isfinite(args.timeout) and 0 < args.timeout <= MAX_TIMEOUT_S):
        return _error(f"--timeout: expected a number of seconds in (0, {MAX_TIMEOUT_S:g}], got {args.timeout}")
    if args.seed is not None and args.seed < 0:
        return _error(f"--seed: expected a non-negative integer, got {args.seed}")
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
            try:
                write_csv([g], Path(args.csv))
            except FileError as exc:
                return _error(str(exc))
        return 0 if g.failed == 0 else 1
    if not path.is_dir():
        return _error(f"{path}: no such file or folder")
    feedback = Path(args.feedback) if args.feedback else path.parent / f"{path.name}-feedback"
    csv_path = Path(args.csv) if args.csv else feedback / "grades.csv"
    if not submissions(args.exercise, path):
        return _error(f"{path}: no submissions in the folder")
    print(f"isolation: {ISOLATION_TEXT[mode]}; hidden cases from seed {seed}", flush=True)
    try:
        grades = grade_folder(args.exercise, path, feedback, csv_path, args.timeout, seed, mode,
                              args.similarity_threshold)
    except FileError as exc:        # an output over a file the grader did not write, a link where it belongs
        return _error(str(exc))
    perfect = sum(g.failed == 0 for g in grades)
    flagged = sum(bool(g.similar) for g in grades)
    print(f"{perfect} of {len(grades)} submissions passed every check; {flagged} flagged as similar "
          f"(>= {args.similarity_threshold:g}, {feedback / 'similarity.csv'}); feedback in {feedback}, "
          f"grades in {csv_path}")
    return 0 if perfect == len(grades) else 1
