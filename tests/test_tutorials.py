"""Every lesson runs headless and writes its figures; the exercise grader passes the
solutions and fails the untouched exercise files."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

TUTORIALS = ROOT / "tutorials"
EXERCISES = TUTORIALS / "exercises"

LESSONS = {
    "01_cnn_cell": ["cell.png", "no_cycle.png"],
    "02_cpg_gaits": ["gaits.png", "compare_cpgs.png"],
    "03_planar_walking": ["walk-planar.png", "walk-planar.gif", "setpoints.png"],
    "04_motor_map": ["motor_map.png"],
    "05_learning_automaton": ["fig2_lrp.png", "automata.png"],
    "06_paper_experiment1": ["probabilities.png", "trajectories.png", "motor_map.png", "events.jsonl"],
    "07_experiment2_and_faults": ["noise.png", "fault/probabilities.png"],
    "08_dart_backend": ["walk-dart.png", "walk-dart.gif", "run/probabilities.png"],
    "09_backend_comparison": ["compare.png", "compare.json"],
}


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(f"lesson_{path.stem}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_lesson_is_listed():
    assert sorted(p.stem for p in TUTORIALS.glob("[0-9][0-9]_*.py")) == sorted(LESSONS)


@pytest.mark.parametrize("lesson", sorted(LESSONS))
def test_lesson_runs_headless_and_writes_its_figures(lesson, tmp_path):
    if lesson in ("08_dart_backend", "09_backend_comparison"):
        pytest.importorskip("dartpy")
    mod = _load(TUTORIALS / f"{lesson}.py")
    assert mod.__doc__ and "Question" in mod.__doc__          # every lesson teaches
    out = mod.main(["--out", str(tmp_path / lesson), "--fast"])
    for name in LESSONS[lesson]:
        f = Path(out) / name
        assert f.is_file() and f.stat().st_size > 0, name


def test_lessons_use_only_the_public_api():
    for path in TUTORIALS.glob("[0-9][0-9]_*.py"):
        text = path.read_text()
        assert "mmb_lite._" not in text and "import _" not in text, path.name


EXERCISE_FILES = sorted(p for p in EXERCISES.glob("ex[0-9]_*.py") if not p.stem.endswith("_solution"))


def _grade(exercise: str, path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(EXERCISES / "grade.py"), exercise, str(path)],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("path", EXERCISE_FILES, ids=[p.stem for p in EXERCISE_FILES])
def test_grader_passes_the_solution(path):
    ex = path.stem.split("_")[0]
    res = _grade(ex, path.with_name(path.stem + "_solution.py"))
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.strip().splitlines()[-1].endswith(" 0 failed")


@pytest.mark.parametrize("path", EXERCISE_FILES, ids=[p.stem for p in EXERCISE_FILES])
def test_grader_fails_the_untouched_exercise(path):
    ex = path.stem.split("_")[0]
    res = _grade(ex, path)
    assert res.returncode == 1, res.stdout + res.stderr
    assert "FAIL" in res.stdout and "passed, 0 failed" not in res.stdout


def test_grader_rejects_a_wrong_reward_design(tmp_path):
    wrong = tmp_path / "wrong.py"
    wrong.write_text('UNITS = ["L", "1/L"]\nCHOICE = (0, 1)\n')     # maximises L: away from the shade
    res = _grade("ex5", wrong)
    assert res.returncode == 1 and "did not learn to reach the target" in res.stdout


def test_at_least_four_exercises_with_solutions():
    assert len(EXERCISE_FILES) >= 4
    for p in EXERCISE_FILES:
        assert p.with_name(p.stem + "_solution.py").is_file()
        assert ">>> EXERCISE" in p.read_text()
