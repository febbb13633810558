"""The course: lessons open as notebooks (Jupytext percent format) and run through
nbclient; the student pack holds no solution; the grader works from the teacher pack."""

import subprocess
import sys
import pytest

from conftest import ROOT
from mmb_lite.cli import main


def test_notebooks_command_writes_unexecuted_notebooks(tmp_path):
    pytest.importorskip("jupytext")
    import nbformat

    assert main(["course", "notebooks", str(tmp_path / "nb")]) == 0
    books = sorted((tmp_path / "nb").glob("*.ipynb"))
    assert [b.stem for b in books] == sorted(p.stem for p in (ROOT / "tutorials").glob("[0-9][0-9]_*.py"))
    nb = nbformat.read(books[0], as_version=4)
    assert nb.cells[0].cell_type == "markdown" and nb.cells[0].source.startswith("# Lesson 1")
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")


@pytest.mark.parametrize("lesson", ["01_cnn_cell", pytest.param("05_learning_automaton", marks=pytest.mark.slow)])
def test_lessons_execute_as_notebooks(lesson, tmp_path):
    pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    from nbclient import NotebookClient

    from mmb_lite.course import lesson_notebook

    nb = lesson_notebook(ROOT / "tutorials" / f"{lesson}.py")
    NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "figures in" in text and not any(o.get("output_type") == "error" for c in nb.cells
                                           for o in c.get("outputs", []))
    assert list((tmp_path / "mmb-lite-lessons").rglob("*.png"))


def pack(kind, out):
    return subprocess.run([sys.executable, str(ROOT / "tutorials" / "pack.py"), f"--{kind}", str(out), "--no-wheel"],
                          capture_output=True, text=True, timeout=300)


def test_student_pack_has_no_solution_and_teacher_pack_grades(tmp_path):
    res = pack("student", tmp_path / "student")
    assert res.returncode == 0, res.stderr
    files = [p.relative_to(tmp_path / "student").as_posix() for p in (tmp_path / "student").rglob("*") if p.is_file()]
    assert "tutorials/exercises/_gap.py" in files and "README.md" in files
    assert not [f for f in files if "solution" in f or f.endswith("grade.py") or f.endswith("answers.md")]
    solutions = [p.read_text() for p in (ROOT / "tutorials" / "exercises" / "solutions").glob("*.py")]
    for f in files:
        if f.endswith(".py"):
            text = (tmp_path / "student" / f).read_text()
            assert not any(s.strip() and s.strip() in text for s in solutions), f

    res = pack("teacher", tmp_path / "teacher")
    assert res.returncode == 0, res.stderr
    t = tmp_path / "teacher"
    assert (t / "tutorials" / "answers.md").is_file()
    g = subprocess.run([sys.executable, str(t / "tutorials" / "exercises" / "grade.py"), "auto",
                        str(t / "tutorials" / "exercises" / "solutions" / "ex2_lrp.py")],
                       capture_output=True, text=True, timeout=120)
    assert g.returncode == 0 and "ex2: 5 passed, 0 failed" in g.stdout, g.stdout + g.stderr
