"""The course: lessons open as notebooks that show their figures and run anywhere (each
notebook executed in a kernel: ``-m slow``, a second run of its lesson); ``course
notebooks`` never overwrites what differs or follows a link; the student pack holds no
solution, names only its own files and checks a student's work; the teacher pack grades."""

import json
import os
import re
import shutil
import subprocess
import sys
import venv

import pytest

from helpers import ROOT
from mmb_lite.cli import main

LESSONS_DIR = ROOT / "tutorials"
LESSONS = sorted(p.stem for p in LESSONS_DIR.glob("[0-9][0-9]_*.py"))


def test_notebooks_command_writes_unexecuted_notebooks_with_no_path_of_this_machine(tmp_path):
    pytest.importorskip("jupytext")
    import nbformat

    assert main(["course", "notebooks", str(tmp_path / "nb")]) == 0
    books = sorted((tmp_path / "nb").glob("*.ipynb"))
    assert [b.stem for b in books] == LESSONS
    nb = nbformat.read(books[0], as_version=4)
    assert nb.cells[0].cell_type == "markdown" and nb.cells[0].source.startswith("# Lesson 1")
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")
    for b in books:
        assert str(ROOT) not in b.read_text() and "/work/" not in b.read_text(), b.name
    assert sorted(p.name for p in (tmp_path / "nb" / "scenarios").iterdir()) == \
        sorted(p.name for p in (ROOT / "scenarios").glob("*.toml"))


def test_notebooks_command_never_overwrites_a_changed_notebook_nor_follows_a_link(tmp_path, capsys):
    pytest.importorskip("jupytext")
    out = tmp_path / "nb"
    assert main(["course", "notebooks", str(out)]) == 0
    assert main(["course", "notebooks", str(out)]) == 0                    # the same bytes: nothing to do
    mine = out / "01_cnn_cell.ipynb"
    mine.write_text(mine.read_text() + " ")                                 # a student's edits
    capsys.readouterr()
    assert main(["course", "notebooks", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "01_cnn_cell.ipynb" in err and "--force" in err
    assert mine.read_text().endswith(" ")
    assert main(["course", "notebooks", str(out), "--force"]) == 0 and not mine.read_text().endswith(" ")

    secret = tmp_path / "secret.txt"
    secret.write_text("keep")
    link = out / "02_cpg_gaits.ipynb"
    link.unlink()
    link.symlink_to(secret)
    assert main(["course", "notebooks", str(out), "--force"]) == 2
    assert "02_cpg_gaits.ipynb" in capsys.readouterr().err and secret.read_text() == "keep" and link.is_symlink()
    link.unlink()
    os.mkfifo(link)
    assert main(["course", "notebooks", str(out), "--force"]) == 2
    assert "02_cpg_gaits.ipynb" in capsys.readouterr().err


@pytest.mark.parametrize("bad", ["scenario link", "lesson link", "scenario not TOML"])
def test_notebooks_of_a_pack_never_follow_a_link_in_it_nor_copy_a_non_scenario(tmp_path, capsys, bad):
    """The files a pack holds (not named by the user) are read as regular files of it: a
    link to the machine's files is not copied into what is handed out; one error, nothing written."""
    pytest.importorskip("jupytext")
    pack = tmp_path / "pack"
    (pack / "tutorials").mkdir(parents=True)
    (pack / "scenarios").mkdir()
    (pack / "tutorials" / "01_cnn_cell.py").write_bytes((LESSONS_DIR / "01_cnn_cell.py").read_bytes())
    secret = tmp_path / "secret.txt"
    secret.write_text("root:x:0:0\n")
    if bad == "scenario link":
        (pack / "scenarios" / "paper_exp1.toml").symlink_to(secret)
    elif bad == "lesson link":
        (pack / "tutorials" / "02_cpg_gaits.py").symlink_to(LESSONS_DIR / "02_cpg_gaits.py")
    else:
        (pack / "scenarios" / "paper_exp1.toml").write_bytes(secret.read_bytes())
    out = tmp_path / "nb"
    capsys.readouterr()
    assert main(["course", "notebooks", str(out), "--lessons", str(pack / "tutorials")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    name = "02_cpg_gaits.py" if bad == "lesson link" else "paper_exp1.toml"
    assert len(err) == 1 and err[0].startswith("error: ") and name in err[0], err
    assert not out.exists() and secret.read_text() == "root:x:0:0\n"


@pytest.mark.slow          # a second run of each lesson (tests/test_tutorials.py runs each once by default)
@pytest.mark.parametrize("lesson", LESSONS)
def test_notebooks_run_elsewhere_and_hold_every_figure(lesson, tmp_path):
    pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    if lesson in ("08_dart_backend", "09_backend_comparison"):
        pytest.importorskip("dartpy")
    import nbformat
    from nbclient import NotebookClient

    assert main(["course", "notebooks", str(tmp_path / "made")]) == 0
    here = tmp_path / "elsewhere"                     # the notebooks moved: no path may point back
    shutil.copytree(tmp_path / "made", here)
    shutil.rmtree(tmp_path / "made")
    nb = nbformat.read(here / f"{lesson}.ipynb", as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(here)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    written = list((here / "mmb-lite-lessons").rglob("*.png"))
    assert written and len(images) == len(written), (len(images), [p.name for p in written])


def pack(kind, out, *extra):
    return subprocess.run([sys.executable, str(ROOT / "tutorials" / "pack.py"), f"--{kind}", str(out), *extra],
                          capture_output=True, text=True, timeout=900)


def commands(text):
    """The files ``python FILE`` commands in ``text`` run."""
    return set(re.findall(r"python ([\w./-]+\.py)\b", text))


def named_files(text):
    """Paths a README names: `like/this.py` or `a/folder/` in backticks, and what its commands run."""
    names = set(re.findall(r"`([\w./-]+\.(?:py|md|json|toml|whl))`", text)) | commands(text)
    return names | {m + "/" for m in re.findall(r"`([\w.-]+(?:/[\w.-]+)*)/`", text)}


def pack_names_only_its_files(root):
    """What the pack's READMEs name and its scripts' ``python FILE`` commands run, missing from it."""
    readmes = [root / "README.md", root / "tutorials" / "README.md"]
    named = {p: named_files(p.read_text(encoding="utf-8")) for p in readmes}
    named.update({p: commands(p.read_text(encoding="utf-8")) for p in (root / "tutorials").rglob("*.py")})
    missing = []
    for where, names in named.items():
        for name in names:
            if name.startswith(("mmb-lite-lessons", "SUBMISSIONS", "notebooks", "submissions", "path/")):
                continue                               # what a command writes or the user names
            if not ((root / name).exists() or (root / "tutorials" / name).exists()
                    or (root / "tutorials" / "exercises" / name).exists()):
                missing.append(f"{where.relative_to(root)}: {name}")
    return missing


@pytest.mark.xdist_group("grading")     # one worker grades at a time: the tests count sandbox processes
def test_student_pack_has_no_solution_names_only_its_files_and_checks_work(tmp_path):
    res = pack("student", tmp_path / "student", "--no-wheel")
    assert res.returncode == 0, res.stderr
    s = tmp_path / "student"
    files = [p.relative_to(s).as_posix() for p in s.rglob("*") if p.is_file()]
    assert {"tutorials/exercises/_gap.py", "tutorials/exercises/check.py", "tutorials/exercises/public_vectors.json",
            "README.md"} <= set(files)
    assert not [f for f in files if "solution" in f or "grad" in f or f.endswith("answers.md")]
    solutions = [p.read_text() for p in (ROOT / "tutorials" / "exercises" / "solutions").glob("*.py")]
    for f in files:
        if f.endswith(".py"):
            text = (s / f).read_text()
            assert not any(sol.strip() and sol.strip() in text for sol in solutions), f
    assert pack_names_only_its_files(s) == []
    guide = (s / "tutorials" / "README.md").read_text()
    assert "solutions" not in guide and "grade.py" not in guide and "answers.md" not in guide
    for ex in sorted((s / "tutorials" / "exercises").glob("ex[0-9]_*.py")):
        assert f"python tutorials/exercises/check.py {ex.name[:3]} tutorials/exercises/{ex.name}" in ex.read_text()
    mine = tmp_path / "ex2_lrp.py"                     # a student's right answer, checked in the pack
    mine.write_text((ROOT / "tutorials" / "exercises" / "solutions" / "ex2_lrp.py").read_text())
    run = subprocess.run([sys.executable, "tutorials/exercises/check.py", "ex2", str(mine)], cwd=s,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and "ex2: 4 passed, 0 failed" in run.stdout, run.stdout + run.stderr
    run = subprocess.run([sys.executable, "tutorials/exercises/check.py", "ex2", "tutorials/exercises/ex2_lrp.py"],
                         cwd=s, capture_output=True, text=True, timeout=120)
    assert run.returncode == 1 and "not written yet: lrp_update" in run.stdout


@pytest.mark.xdist_group("grading")     # one worker grades at a time: the tests count sandbox processes
def test_teacher_pack_grades_and_names_only_its_files(tmp_path):
    res = pack("teacher", tmp_path / "teacher", "--no-wheel")
    assert res.returncode == 0, res.stderr
    t = tmp_path / "teacher"
    assert (t / "tutorials" / "answers.md").is_file()
    assert pack_names_only_its_files(t) == []
    g = subprocess.run([sys.executable, str(t / "tutorials" / "exercises" / "grade.py"), "auto",
                        str(t / "tutorials" / "exercises" / "solutions" / "ex2_lrp.py")],
                       capture_output=True, text=True, timeout=120)
    assert g.returncode == 0 and "ex2: 6 passed, 0 failed" in g.stdout, g.stdout + g.stderr


def test_pack_readme_installs_from_its_wheels_only():
    sys.path.insert(0, str(ROOT / "tutorials"))
    import pack as pack_module

    from pathlib import Path

    text = pack_module.readme(Path("mmb_lite-0.1.0-py3-none-any.whl"), ("course",))
    assert 'python -m pip install --no-index --find-links wheels "wheels/mmb_lite-0.1.0-py3-none-any.whl[course]"' \
        in text
    assert "needs a package index" in text                        # only for what the pack does not carry (dart)


@pytest.mark.slow
def test_student_pack_installs_offline_on_a_fresh_venv(tmp_path):
    res = pack("student", tmp_path / "student")
    assert res.returncode == 0, res.stderr
    s = tmp_path / "student"
    readme = (s / "README.md").read_text()
    command = re.search(r"^    (python -m pip install --no-index[^\n]+)$", readme, re.M).group(1)
    venv.create(tmp_path / "venv", with_pip=True)
    py = tmp_path / "venv" / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if not k.startswith("PIP_")}
    env.update(PIP_NO_INDEX="1", PIP_CONFIG_FILE=os.devnull, PIP_FIND_LINKS="")
    run = subprocess.run(command.replace("python", str(py), 1), shell=True, cwd=s, env=env, capture_output=True,
                         text=True, timeout=900)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    mine = tmp_path / "ex3.py"
    mine.write_text((ROOT / "tutorials" / "exercises" / "solutions" / "ex3_exclusivity.py").read_text())
    run = subprocess.run([str(py), "tutorials/exercises/check.py", "ex3", str(mine)], cwd=s, capture_output=True,
                         text=True, timeout=300, env=env)
    assert run.returncode == 0, run.stdout + run.stderr
    lesson = subprocess.run([str(py), "tutorials/01_cnn_cell.py", "--fast"], cwd=s, capture_output=True, text=True,
                            timeout=300, env=env)
    assert lesson.returncode == 0, lesson.stderr
    assert json.loads(json.dumps(sorted(p.name for p in (s / "wheels").iterdir())))


def _pid_and(x):
    import os

    return os.getpid(), x * 2


def _fails():
    raise ValueError("boom")


def _refuses():
    from mmb_lite.errors import ScenarioError

    raise ScenarioError("somewhere", "key", "not ours")


def test_in_background_runs_in_a_second_process_and_returns_its_result():
    import multiprocessing
    import os

    from mmb_lite.course import in_background

    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("no fork on this system: in_background runs inline (the next test)")
    pid, value = in_background(_pid_and, 21)()
    assert value == 42 and pid != os.getpid()
    with pytest.raises(RuntimeError, match="ValueError: boom"):
        in_background(_fails)()
    with pytest.raises(RuntimeError, match="^somewhere: key: not ours$"):      # an mmb-lite error: its line
        in_background(_refuses)()


def test_in_background_runs_inline_in_a_notebook(monkeypatch):
    import os

    from mmb_lite import course

    monkeypatch.setattr(course, "in_notebook", lambda: True)
    result = course.in_background(_pid_and, 1)
    assert result() == (os.getpid(), 2)
