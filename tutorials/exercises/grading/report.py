"""What the teacher reads: one grade per student and exercise, feedback files, the CSV."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

from mmb_lite.files import write_output

ISOLATION_TEXT = {
    "bubblewrap": "bubblewrap (the submission saw only its own file, Python and numpy; no network)",
    "none": "none (no OS sandbox on this machine: a separate process with limits and an audit hook only)",
}


@dataclass
class Grade:
    student: str
    exercise: str
    path: Path | None
    verdicts: list[dict] = field(default_factory=list)
    note: str = ""                  # why the file could not be graded at all
    isolation: str = ""
    similar: list[tuple[str, float]] = field(default_factory=list)    # above the threshold

    @property
    def passed(self) -> int:
        return sum(v["passed"] for v in self.verdicts)

    @property
    def failed(self) -> int:
        return len(self.verdicts) - self.passed if self.verdicts else 1

    def report(self) -> str:
        lines = []
        if self.note:
            lines.append(f"FAIL  {self.note}")
        for v in self.verdicts:
            if v["passed"]:
                lines.append(f"PASS  {v['check']}")
            else:
                msg = v["message"].replace("\n", "\n      ")
                lines.append(f"FAIL  {v['check']}: {msg}")
        lines.append(f"{self.exercise}: {self.passed} passed, {self.failed} failed")
        if self.isolation:
            lines.append(f"isolation: {ISOLATION_TEXT.get(self.isolation, self.isolation)}")
        return "\n".join(lines)


def write_csv(grades: list[Grade], path: Path) -> None:
    """One row per student and exercise: student, exercise, passed, failed, isolation,
    similar_to (names above the similarity threshold, ``reference`` for the solution),
    then one PASS/FAIL column per check."""
    checks: list[str] = []
    for g in grades:
        for v in g.verdicts:
            if v["check"] not in checks:
                checks.append(v["check"])
    fh = io.StringIO(newline="")
    w = csv.writer(fh)
    w.writerow(["student", "exercise", "passed", "failed", "isolation", "similar_to", *checks])
    for g in grades:
        res = {v["check"]: "PASS" if v["passed"] else "FAIL" for v in g.verdicts}
        similar = "; ".join(f"{name} {score:.2f}" for name, score in g.similar)
        w.writerow([g.student, g.exercise or "", g.passed, g.failed, g.isolation or "not run", similar,
                    *(res.get(c, "") for c in checks)])
    path.parent.mkdir(parents=True, exist_ok=True)
    write_output(path, fh.getvalue().encode("utf-8"), "a grades table")


def write_similarity(pairs_by_exercise: dict[str, list[tuple[str, str, float]]], path: Path,
                     threshold: float) -> None:
    """Every pair's similarity, per exercise, the most similar first; flagged above ``threshold``."""
    fh = io.StringIO(newline="")
    w = csv.writer(fh)
    w.writerow(["exercise", "a", "b", "similarity", "flagged"])
    for ex, pairs in sorted(pairs_by_exercise.items()):
        for a, b, s in pairs:
            w.writerow([ex, a, b, f"{s:.3f}", "yes" if s >= threshold else ""])
    write_output(path, fh.getvalue().encode("utf-8"), "a similarity table")
