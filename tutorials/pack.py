"""Write what a teacher hands out, and what the teacher keeps.

    python tutorials/pack.py --student OUT     lessons, exercises with check.py and their public
                                               test vectors, scenarios, wheels, a README: no solutions
    python tutorials/pack.py --teacher OUT     the same, plus the solutions, the grader and
                                               the answer key to every lesson's question

Both packs have the layout of this repository (``tutorials/``, ``tutorials/exercises/``,
``scenarios/``), so every command in the lessons and exercises works from the pack's
folder. ``wheels/`` holds a wheel of mmb-lite and, fetched with ``pip download`` for the
machine the pack is made on, a wheel of every dependency (and of the ``--extras``, default
``course``): the README's install command then needs no package index. ``--no-wheel``
leaves the wheels out (then the README installs mmb-lite from PyPI or a checkout).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
EXTRAS = ("course", "dart")

README = """# mmb-lite course pack

Install (Python >= 3.11), from this folder, in a fresh virtual environment:

    {install}

Then run the lessons in order; each one writes its figures under `mmb-lite-lessons/`:

    python tutorials/01_cnn_cell.py

`tutorials/README.md` lists the lessons. `tutorials/exercises/` holds the exercises:
replace every `gap(...)` marked `# >>> EXERCISE` with your code, then check your work:

    python tutorials/exercises/check.py ex2 tutorials/exercises/ex2_lrp.py

(public test vectors from `tutorials/exercises/public_vectors.json` and property checks;
your teacher's grader runs the same checks and adds hidden random cases). Hand in the file.
{notebooks}{dart}"""

NOTEBOOKS = """
To open the lessons as notebooks (the `course` extra{course_where}):

    mmb-lite course notebooks notebooks --lessons tutorials
"""

TEACHER_NOTE = """
## For the teacher

* `tutorials/exercises/solutions/`: a solution to every exercise (keep them).
* `tutorials/answers.md`: an answer to every lesson's question.
* Grade a folder of submissions (one file or one folder per student), each file in its own
  sandboxed process (`tutorials/exercises/grade.py --help`):

      python tutorials/exercises/grade.py auto SUBMISSIONS --csv grades.csv

  one CSV row per student and exercise (with the `isolation` the machine gave and the
  classmates or reference a file is most similar to), one feedback file per student and
  `similarity.csv` in `SUBMISSIONS-feedback/`.
"""


def copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(src, dst)


def _fail(what: str, proc: subprocess.CompletedProcess) -> SystemExit:
    tail = " | ".join(proc.stderr.strip().splitlines()[-3:])
    return SystemExit(f"error: {what} failed (use --no-wheel to leave the wheels out): {tail}")


def build_wheels(out: Path, extras: tuple[str, ...]) -> Path:
    """The wheel of this checkout and, with ``pip download``, of everything it needs."""
    out.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
                          capture_output=True, text=True)
    wheels = sorted(out.glob("mmb_lite-*.whl"))
    if proc.returncode != 0 or not wheels:
        raise _fail("building the wheel of mmb-lite", proc)
    target = f"{wheels[-1]}[{','.join(extras)}]" if extras else str(wheels[-1])
    proc = subprocess.run([sys.executable, "-m", "pip", "download", "-q", "--only-binary=:all:", "-d", str(out),
                           target], capture_output=True, text=True)
    if proc.returncode != 0:
        raise _fail("pip download of the dependencies", proc)
    return wheels[-1]


def write_pack(out: Path, teacher: bool, wheel: bool = True, extras: tuple[str, ...] = ("course",)) -> list[Path]:
    if out.exists() and any(out.iterdir()):
        raise SystemExit(f"error: {out}: the folder exists and is not empty")
    with tempfile.TemporaryDirectory() as tmp:           # the wheels first: a failed download writes nothing
        whl = build_wheels(Path(tmp), extras) if wheel else None
        if whl:
            for w in sorted(Path(tmp).glob("*.whl")):
                copy(w, out / "wheels" / w.name)
    files = [p for p in HERE.glob("[0-9][0-9]_*.py")] + [HERE / "README.md"]
    ex = HERE / "exercises"
    files += [ex / "_gap.py", ex / "check.py", ex / "public_vectors.json"] + sorted(ex.glob("ex[0-9]_*.py"))
    if teacher:
        files += [ex / "grade.py", HERE / "answers.md"] + sorted((ex / "solutions").glob("ex[0-9]_*.py"))
        files += sorted(p for p in (ex / "grading").rglob("*.py") if "__pycache__" not in p.parts)
    for f in files:
        copy(f, out / f.relative_to(ROOT))
    guide = out / "tutorials" / "README.md"
    guide.write_text(strip_regions(guide.read_text(encoding="utf-8"), ("repo",) if teacher else ("repo", "teacher")),
                     encoding="utf-8")
    for f in sorted((ROOT / "scenarios").glob("*.toml")):
        copy(f, out / "scenarios" / f.name)
    (out / "README.md").write_text(readme(whl, extras) + (TEACHER_NOTE if teacher else ""), encoding="utf-8")
    return sorted(p for p in out.rglob("*") if p.is_file())


def strip_regions(text: str, kinds: tuple[str, ...]) -> str:
    """``text`` without its ``<!-- KIND:begin -->`` .. ``<!-- KIND:end -->`` regions: what names
    files a pack does not hold (the repository's tests and benchmarks; for students, the
    solutions, the grader and the answers)."""
    import re

    for kind in kinds:
        text = re.sub(rf"<!-- {kind}:begin -->.*?<!-- {kind}:end -->\n?", "", text, flags=re.S)
    return text


def readme(whl: Path | None, extras: tuple[str, ...]) -> str:
    if whl:
        spec = f"wheels/{whl.name}" + (f"[{','.join(extras)}]" if extras else "")
        install = f'python -m pip install --no-index --find-links wheels "{spec}"'
        where = " is installed by the command above" if "course" in extras else \
            f': `python -m pip install "wheels/{whl.name}[course]"`, which needs a package index'
    else:
        install = 'python -m pip install "mmb-lite[course]"' if "course" in extras else "python -m pip install mmb-lite"
        where = " is installed by the command above" if "course" in extras else ': `python -m pip install "mmb-lite[course]"`'
    dart = "" if "dart" in extras else (
        "\nLessons 08 and 09 need the 3-D backend, which this pack does not carry: "
        f'`python -m pip install "{"wheels/" + whl.name if whl else "mmb-lite"}[dart]"` (needs a package index).\n')
    return README.format(install=install, notebooks=NOTEBOOKS.format(course_where=where), dart=dart)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    kind = ap.add_mutually_exclusive_group(required=True)
    kind.add_argument("--student", metavar="OUT", help="the pack to hand out (no solutions)")
    kind.add_argument("--teacher", metavar="OUT", help="the pack to keep (solutions, grader, answers)")
    ap.add_argument("--no-wheel", action="store_true", help="no wheels in the pack (install from an index)")
    ap.add_argument("--extras", default="course",
                    help=f"extras whose wheels the pack carries, comma-separated from {', '.join(EXTRAS)} "
                         "(default course; '' for none)")
    args = ap.parse_args(argv)
    extras = tuple(e for e in args.extras.split(",") if e.strip())
    bad = [e for e in extras if e not in EXTRAS]
    if bad:
        print(f"error: --extras: expected names from {', '.join(EXTRAS)}, got {', '.join(bad)}", file=sys.stderr)
        return 2
    out = Path(args.student or args.teacher)
    files = write_pack(out, teacher=bool(args.teacher), wheel=not args.no_wheel, extras=extras)
    print(f"wrote {len(files)} files to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
