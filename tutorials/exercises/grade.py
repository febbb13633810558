"""Grade exercise files by their behaviour — one student's file or a whole class.

    python tutorials/exercises/grade.py EXERCISE PATH [--csv FILE] [--feedback DIR] [--timeout S] [--seed N]

EXERCISE is ex1 .. ex5, or ``auto`` (read from each file's name: ``ex2_lrp.py`` -> ex2).
PATH is one file, or a folder of submissions: one ``.py`` file per student (the student
is the file's name) or one sub-folder per student (the student is the folder's name; the
exercise file inside is found by its ``exN`` prefix, or is the folder's only ``.py``). Two
entries that would share a name (``alice.py`` and ``alice/``), or a student named
``reference`` (the solution's name in the similarity report), are named by the entry
instead (``alice.py``), and a ``note:`` line says so: no grade or feedback file is shared.

One file: a ``PASS``/``FAIL`` line per check, ``exN: P passed, F failed`` and the isolation.
A folder: one line per student, a feedback file per student (``DIR/<student>.txt``,
default ``PATH-feedback/``), ``DIR/similarity.csv`` (every pair of submissions and each
against the reference solution, token by token) and a CSV with one row per student and
exercise — student, exercise, passed, failed, isolation, similar_to, one column per
check (``--csv FILE``, default ``DIR/grades.csv``).

How a file is judged (the package :mod:`grading`). Each file is copied alone into a fresh
folder and loaded by a child process — under bubblewrap where this machine has it
(``isolation`` says ``bubblewrap`` or ``none``), with a clean environment, limits on CPU
time, memory, file size and processes, and its process group killed at the end. The
grader draws the inputs (hidden random cases from a seed drawn now, or ``--seed``), sends
them as JSON, and compares the returned values with its reference here, within a
tolerance set by the precision the student computes in; the child never sees a check,
an expected value or the verdict. mmb_lite's own functions raise in the child, however
they are imported. A failing check names the part that is wrong and shows one case with
the expected and the actual value.

Exit code: 0 if every student passed every check, 1 otherwise, 2 for bad arguments
(one ``error:`` line).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from grading.cli import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main())
