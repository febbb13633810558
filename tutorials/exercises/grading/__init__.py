"""The exercise grader, as a package: one student's file or a whole class.

* :mod:`grading.runner` — a submission in a sandboxed child process, asked for values as
  JSON (:class:`~grading.runner.Submission`); :func:`~grading.runner.isolation` says
  which sandbox this machine has.
* :mod:`grading.child` — the child's side: loads the file, answers calls, blocks mmb_lite.
* :mod:`grading.checks` — per exercise: the reference, the hidden random cases and the
  list of checks (the property checks are ``check.py``'s, the student's self-check).
* :mod:`grading.classfolder` — who handed in what; :mod:`grading.report` — grades,
  feedback, CSV; :mod:`grading.similarity` — the plagiarism report for the teacher.
* :mod:`grading.vectors` — writes ``public_vectors.json`` for ``check.py``.

``tutorials/exercises/grade.py`` is the command line (:func:`grading.cli.main`).
"""

from __future__ import annotations

import ast
import re
import secrets
import sys
from pathlib import Path

import numpy as np

if str(Path(__file__).resolve().parent.parent) not in sys.path:     # check.py, the self-check, sits beside us
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from check import CheckFailed  # noqa: E402

from .checks import CHECKS  # noqa: E402
from .report import Grade  # noqa: E402
from .runner import ChildGone, StudentError, Submission, isolation  # noqa: E402

DEFAULT_TIMEOUT_S = 30.0


def uses_mmb_lite(source: str) -> str | None:
    """The first line of ``source`` that names mmb_lite in an import or a string, or None.

    A friendly early message only: the child blocks every route to mmb_lite at run time.
    """
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError, MemoryError, RecursionError):    # e.g. nested too deep to parse
        return None                          # the load reports it
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            names = [node.value] if re.match(r"mmb_lite(\.|$)", node.value) else []
        if any(n == "mmb_lite" or n.startswith("mmb_lite.") for n in names):
            return f"line {node.lineno}: {ast.get_source_segment(source, node) or 'mmb_lite'}"
    return None


def new_seed() -> int:
    """A seed for the hidden cases, drawn at grading time (never sent to a submission)."""
    return secrets.randbits(63)


def grade_file(exercise: str, path: Path, student: str | None = None, timeout: float = DEFAULT_TIMEOUT_S,
               seed: int | None = None, mode: str | None = None) -> Grade:
    """Grade one file: every check of ``exercise``, the file run in its own sandboxed child."""
    path = Path(path)
    mode = mode or isolation()
    seed = new_seed() if seed is None else seed
    g = Grade(student or path.stem, exercise, path, isolation=mode)
    checks = CHECKS[exercise]
    where = uses_mmb_lite(path.read_text(encoding="utf-8", errors="replace"))
    if where:
        msg = (f"the file imports mmb_lite ({where}): mmb_lite's own implementation would pass every "
               "check; write the graded code yourself")
        g.verdicts = [{"check": n, "passed": False, "message": msg} for n, _ in checks]
        return g
    with Submission(path, timeout, mode) as sub:
        for i, (name, check) in enumerate(checks):
            try:
                check(sub, np.random.default_rng([seed, i]))
            except CheckFailed as exc:
                g.verdicts.append({"check": name, "passed": False, "message": str(exc)})
            except (StudentError, ChildGone) as exc:
                g.verdicts.append({"check": name, "passed": False, "message": str(exc)})
            except Exception as exc:  # noqa: BLE001 - an answer our checks could not even read
                g.verdicts.append({"check": name, "passed": False,
                                   "message": f"your answer could not be checked ({type(exc).__name__}: {exc})"})
            else:
                g.verdicts.append({"check": name, "passed": True, "message": ""})
    return g

