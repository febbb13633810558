"""Write what a teacher hands out, and what the teacher keeps.

    python tutorials/pack.py --student OUT     lessons, exercises (with _gap.py), scenarios,
                                               a wheel of mmb-lite, a README: no solutions
    python tutorials/pack.py --teacher OUT     the same, plus the solutions, the grader and
                                               the answer key to every lesson's question

Both packs have the layout of this repository (``tutorials/``, ``tutorials/exercises/``,
``scenarios/``), so every command in the lessons and exercises works from the pack's
folder. ``--no-wheel`` leaves the wheel out (then install mmb-lite from PyPI or a checkout).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

STUDENT_README = """# mmb-lite course pack

Install (Python >= 3.11), from this folder:

    python -m pip install {wheel}

Then run the lessons in order, each one writes its figures under `mmb-lite-lessons/`:

    python tutorials/01_cnn_cell.py

`tutorials/README.md` lists the lessons; `tutorials/exercises/` holds the exercises:
replace every `gap(...)` marked `# >>> EXERCISE` with your code and hand in the file.
Lessons 08 and 09 need the 3-D backend: `python -m pip install "{dart}"`.
To open the lessons as notebooks: `python -m pip install "{course}"`, then
`mmb-lite course notebooks notebooks --lessons tutorials`.
"""

TEACHER_NOTE = """
## For the teacher

* `tutorials/exercises/solutions/`: a solution to every exercise (keep them).
* `tutorials/answers.md`: an answer to every lesson's question.
* Grade a folder of submissions (one file or one folder per student):

      python tutorials/exercises/grade.py auto SUBMISSIONS --csv grades.csv

  one CSV row per student and exercise, one feedback file per student in
  `SUBMISSIONS-feedback/`; each file runs in its own process with a 20 s limit.
"""


def copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(src, dst)


def build_wheel(out: Path) -> Path:
    """``pip wheel`` of this checkout into ``out`` (pip fetches the build backend if needed)."""
    out.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
                          capture_output=True, text=True)
    wheels = sorted(out.glob("mmb_lite-*.whl"))
    if proc.returncode != 0 or not wheels:
        tail = " | ".join(proc.stderr.strip().splitlines()[-3:])
        raise SystemExit(f"error: building the wheel of mmb-lite failed (use --no-wheel to leave it out): {tail}")
    return wheels[-1]


def write_pack(out: Path, teacher: bool, wheel: bool = True) -> list[Path]:
    if out.exists() and any(out.iterdir()):
        raise SystemExit(f"error: {out}: the folder exists and is not empty")
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:           # the wheel first: a failed build writes nothing
        whl = build_wheel(Path(tmp)) if wheel else None
        if whl:
            copy(whl, out / "wheels" / whl.name)
    files = [p for p in HERE.glob("[0-9][0-9]_*.py")] + [HERE / "README.md"]
    ex = HERE / "exercises"
    files += [ex / "_gap.py"] + sorted(ex.glob("ex[0-9]_*.py"))
    if teacher:
        files += [ex / "grade.py", HERE / "answers.md"] + sorted((ex / "solutions").glob("ex[0-9]_*.py"))
    for f in files:
        copy(f, out / f.relative_to(ROOT))
    for f in sorted((ROOT / "scenarios").glob("*.toml")):
        copy(f, out / "scenarios" / f.name)
    whl = f"wheels/{whl.name}" if whl else "mmb-lite"
    readme = STUDENT_README.format(wheel=whl, dart=f"{whl}[dart]" if wheel else "mmb-lite[dart]",
                                   course=f"{whl}[course]" if wheel else "mmb-lite[course]")
    (out / "README.md").write_text(readme + (TEACHER_NOTE if teacher else ""), encoding="utf-8")
    return sorted(p for p in out.rglob("*") if p.is_file())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    kind = ap.add_mutually_exclusive_group(required=True)
    kind.add_argument("--student", metavar="OUT", help="the pack to hand out (no solutions)")
    kind.add_argument("--teacher", metavar="OUT", help="the pack to keep (solutions, grader, answers)")
    ap.add_argument("--no-wheel", action="store_true", help="do not build a wheel of mmb-lite into the pack")
    args = ap.parse_args(argv)
    out = Path(args.student or args.teacher)
    files = write_pack(out, teacher=bool(args.teacher), wheel=not args.no_wheel)
    print(f"wrote {len(files)} files to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
