"""The exercise grader: it cannot be fooled either way, and it grades a whole class.

Wrong answers that used to pass (re-exporting mmb_lite, a rule without the amplitude
decay, a sign error in the heading update) must fail and name the part that is wrong;
right answers written differently (``b = (1 - rho) b + rho dR``) must pass; a hanging or
crashing file is a FAIL that does not stop the others.
"""

import csv
import subprocess
import sys

import pytest

from conftest import ROOT

EXERCISES = ROOT / "tutorials" / "exercises"
GRADE = EXERCISES / "grade.py"
SOLUTIONS = EXERCISES / "solutions"


def grade(*args, timeout=300):
    return subprocess.run([sys.executable, str(GRADE), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def ex4_variant(tmp_path, name, old, new):
    text = (SOLUTIONS / "ex4_motor_map.py").read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


def verdicts(stdout):
    return {line[6:].split(":")[0]: line[:4] for line in stdout.splitlines() if line[:4] in ("PASS", "FAIL")}


@pytest.mark.parametrize("exercise, source", [
    ("ex1", "from mmb_lite.control.cnn_cell import output, derivative\n"),
    ("ex2", "from mmb_lite.learning.automata import lrp_update\n"),
    ("ex3", "from mmb_lite.learning import reward\ninstantiations = reward.enumerate_instantiations\n"),
    ("ex4", "import importlib\nMM = importlib.import_module('mmb_lite.control.motor_map').MotorMap\n"
            "def learn(mm, x, c, y, dr):\n    return MM.learn(mm, x, c, y, dr)\n"),
])
def test_reexporting_mmb_lite_fails_with_a_message(tmp_path, exercise, source):
    path = tmp_path / f"{exercise}_cheat.py"
    path.write_text(source)
    res = grade(exercise, path)
    assert res.returncode == 1
    assert "PASS" not in res.stdout and "imports mmb_lite" in res.stdout, res.stdout


def test_ex4_without_amplitude_decay_fails_the_amplitude_check(tmp_path):
    path = ex4_variant(tmp_path, "ex4_noamp.py",
                       "        mm.amplitudes[c] += mm.amplitude_decay * (mm.learning_threshold - mm.amplitudes[c])\n", "")
    res = grade("ex4", path)
    v = verdicts(res.stdout)
    assert res.returncode == 1
    assert [k for k, s in v.items() if s == "FAIL"] == ["winner's amplitude sigma_c <- sigma_c + lambda (a - sigma_c)"]
    assert "expected:" in res.stdout and "got:" in res.stdout      # one case, expected vs actual


def test_ex4_sign_error_in_the_heading_fails_the_output_check(tmp_path):
    path = ex4_variant(tmp_path, "ex4_sign.py", "wrap(y - mm.output_weights[c])", "wrap(mm.output_weights[c] - y)")
    res = grade("ex4", path)
    v = verdicts(res.stdout)
    assert v["winner's output weight v_c <- v_c + eta wrap(y - v_c)"] == "FAIL"
    assert v["winner's input weight w_c <- w_c + eta (x - w_c); others unchanged"] == "PASS"
    assert "output weight: wrong for the winner" in res.stdout


def test_ex4_algebraically_equal_rewrites_pass(tmp_path):
    path = ex4_variant(tmp_path, "ex4_rewrite.py",
                       "    mm.reward_averages[c] += mm.reward_average_rate * (delta_reward - mm.reward_averages[c])\n",
                       "    rho = mm.reward_average_rate\n"
                       "    mm.reward_averages[c] = (1 - rho) * mm.reward_averages[c] + rho * delta_reward\n")
    path.write_text(path.read_text().replace(
        "mm.output_weights[c] = wrap(mm.output_weights[c] + eta * wrap(y - mm.output_weights[c]))",
        "mm.output_weights[c] = mm.output_weights[c] + eta * wrap(y - mm.output_weights[c])"))   # no outer wrap
    res = grade("ex4", path)
    assert res.returncode == 0, res.stdout


def test_a_hang_is_a_fail_within_the_time_limit(tmp_path):
    path = tmp_path / "ex2_hang.py"
    path.write_text("def lrp_update(p, k, success, beta=0.5, gamma=0.6):\n    while True:\n        pass\n")
    res = grade("ex2", path, "--timeout", "3", timeout=60)
    assert res.returncode == 1 and "time limit of 3 s" in res.stdout


def test_a_crash_prints_a_short_traceback(tmp_path):
    path = tmp_path / "ex3_crash.py"
    path.write_text("def instantiations(units):\n    return helper(units)\n")
    res = grade("ex3", path)
    assert res.returncode == 1
    assert "NameError" in res.stdout and "line 2, in instantiations" in res.stdout


def test_a_class_folder_gives_a_csv_row_and_feedback_per_student(tmp_path):
    cls = tmp_path / "class"
    (cls / "ana").mkdir(parents=True)
    (cls / "ana" / "ex2_lrp.py").write_text((SOLUTIONS / "ex2_lrp.py").read_text())
    (cls / "ben.py").write_text("def lrp_update(p, k, success, beta=0.5, gamma=0.6):\n    return p\n")
    (cls / "cleo.py").write_text("def lrp_update(p, k, success, beta=0.5, gamma=0.6):\n    while True: pass\n")
    (cls / "dan").mkdir()
    (cls / "dan" / "notes.txt").write_text("no code")
    res = grade("ex2", cls, "--csv", tmp_path / "grades.csv", "--timeout", "5", timeout=120)
    assert res.returncode == 1, res.stdout + res.stderr
    rows = {r["student"]: r for r in csv.DictReader(open(tmp_path / "grades.csv"))}
    assert set(rows) == {"ana", "ben", "cleo", "dan"}
    assert rows["ana"]["failed"] == "0" and rows["ana"]["passed"] == "5"
    assert rows["ben"]["eq. (2), success, on 300 random cases"] == "FAIL"
    assert rows["ben"]["the input is not modified"] == "PASS"
    assert rows["cleo"]["passed"] == "0" and int(rows["dan"]["failed"]) >= 1
    fb = tmp_path / "class-feedback"
    assert "time limit" in (fb / "cleo.txt").read_text()
    assert "5 passed, 0 failed" in (fb / "ana.txt").read_text()


def test_auto_infers_the_exercise_and_a_perfect_class_exits_0(tmp_path):
    cls = tmp_path / "class"
    for sol in sorted(SOLUTIONS.glob("ex[123]_*.py")):
        (cls / "zoe").mkdir(parents=True, exist_ok=True)
        (cls / "zoe" / sol.name).write_text(sol.read_text())
    res = grade("auto", cls, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    rows = list(csv.DictReader(open(tmp_path / "class-feedback" / "grades.csv")))
    assert sorted(r["exercise"] for r in rows) == ["ex1", "ex2", "ex3"]


def test_bad_arguments_exit_2_with_one_error_line(tmp_path):
    res = grade("ex9", tmp_path)
    assert res.returncode == 2 and res.stderr.startswith("error: EXERCISE")
    res = grade("ex1", tmp_path / "missing.py")
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "missing.py" in res.stderr
