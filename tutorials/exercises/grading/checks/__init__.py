"""The checks of every exercise, as the grader runs them: ``CHECKS[exercise]`` is a list of
``(name, check)``; ``check(student, rng)`` raises :class:`check.CheckFailed` on a wrong
answer. ``student`` is a :class:`grading.runner.Submission` (or a
:class:`check.LocalStudent`); ``rng`` draws the hidden random cases at grading time.

Each exercise module holds its reference (which never reaches a submission), the hidden
random cases and :func:`public_cases`, from which ``public_vectors.json`` is written
(:mod:`grading.vectors`). The property checks are the student's own (``check.py``), so a
student's self-check and the grade agree on them.
"""

from . import ex1, ex2, ex3, ex4, ex5

MODULES = {"ex1": ex1, "ex2": ex2, "ex3": ex3, "ex4": ex4, "ex5": ex5}
CHECKS = {name: m.CHECKS for name, m in MODULES.items()}
