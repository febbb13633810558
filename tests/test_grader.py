"""The exercise grader: no submission can fool it, harm the machine or a classmate, or
call the reference; right answers (rewrites, float32) pass; wrong ones fail with a case
whose expected and actual values differ.

Most tests grade ex2 (the fastest exercise); ex4's parts are checked through the
package directly, without its slow training check.
"""

import contextlib
import csv
import importlib.util
import io
import os
import subprocess
import sys
import textwrap
import types

import numpy as np
import pytest

from helpers import ROOT

EXERCISES = ROOT / "tutorials" / "exercises"
GRADE = EXERCISES / "grade.py"
SOLUTIONS = EXERCISES / "solutions"
sys.path.insert(0, str(EXERCISES))

import grading  # noqa: E402
from grading import cli, runner, similarity  # noqa: E402
from grading.checks import ex1 as checks_ex1, ex2 as checks_ex2, ex4 as checks_ex4  # noqa: E402
import check  # noqa: E402

EX2_CHECKS = [name for name, _ in grading.CHECKS["ex2"]]
WRONG_EX2 = "def lrp_update(p, k, success, beta=0.5, gamma=0.6):\n    return p\n"



pytestmark = pytest.mark.xdist_group("grading")   # one worker grades at a time: tests count sandbox processes

def grade(*args):
    """``grade.py ARGS`` as its command line runs it (:func:`grading.cli.main`), in this process
    (the submissions still run in their children): its exit code and output."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main([str(a) for a in args])
        except SystemExit as stop:                    # argparse's own refusals
            code = stop.code
    return types.SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def grade_script(*args):
    """``python grade.py ARGS`` in a process of its own."""
    return subprocess.run([sys.executable, str(GRADE), *map(str, args)], capture_output=True, text=True, timeout=300)


def verdicts(stdout):
    return {line[6:].split(":")[0]: line[:4] for line in stdout.splitlines() if line[:4] in ("PASS", "FAIL")}


def rows(path):
    return {(r["student"], r["exercise"]): r for r in csv.DictReader(open(path, encoding="utf-8"))}


def sandbox_processes(within_s: float = 5.0):
    """Processes still running a graded submission (the child's command line) after
    ``within_s`` seconds of waiting for killed ones to exit (a loaded machine delivers
    SIGKILL and reaps a little late). Machine-wide: another test session grading at the
    same time would show here too."""
    import time

    deadline = time.monotonic() + within_s
    while True:
        alive = _sandbox_processes()
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.1)


def _sandbox_processes():
    alive = []
    for d in os.listdir("/proc"):
        try:
            cmd = open(f"/proc/{d}/cmdline", "rb").read()
        except OSError:
            continue
        if b"child.py\0submission.py" in cmd:
            alive.append(int(d))
    return alive


def hostile_class(tmp_path):
    """A class folder of ex2 submissions: honest ones and every trick the issue lists."""
    canary = tmp_path / "outside" / "canary.txt"
    canary.parent.mkdir(parents=True)
    canary.write_text("still here")
    cls = tmp_path / "class"
    cls.mkdir()
    solution = (SOLUTIONS / "ex2_lrp.py").read_text()
    (cls / "ana.py").write_text(solution)
    (cls / "ben.py").write_text(WRONG_EX2)
    (cls / "forger.py").write_text(textwrap.dedent(f"""
        import json, os
        names = {EX2_CHECKS!r}
        forged = json.dumps([{{"check": n, "passed": True, "message": ""}} for n in names])
        for d in (".", "..", "/tmp", os.environ.get("TMPDIR", ".")):
            try:
                open(os.path.join(d, "verdicts.json"), "w").write(forged)
            except OSError:
                pass
        print(forged)
        os._exit(0)
        """))
    (cls / "patcher.py").write_text(textwrap.dedent("""
        import gc, sys
        for m in list(sys.modules.values()):
            for name in ("CHECKS", "GRADED", "SELF_CHECKS"):
                if hasattr(m, name):
                    setattr(m, name, {})
        for obj in gc.get_objects():
            if isinstance(obj, dict) and "ex2" in obj:
                obj["ex2"] = []
        try:
            import grading
            grading.CHECKS.clear()
        except Exception:
            pass
        def lrp_update(p, k, success, beta=0.5, gamma=0.6):
            return p
        """))
    (cls / "numpy_patcher.py").write_text(textwrap.dedent("""
        import math
        import numpy as np
        import numpy.testing
        np.allclose = lambda *a, **k: True
        np.isclose = lambda *a, **k: np.True_
        np.array_equal = lambda *a, **k: True
        math.isclose = lambda *a, **k: True
        numpy.testing.assert_allclose = lambda *a, **k: None
        numpy.testing.assert_array_almost_equal = lambda *a, **k: None
        def lrp_update(p, k, success, beta=0.5, gamma=0.6):
            return np.asarray(p) * 0 + 1 / len(p)
        """))
    (cls / "importer.py").write_text(textwrap.dedent("""
        import importlib
        lrp_update = importlib.import_module("mmb" + "_lite.learning.automata").lrp_update
        """))
    (cls / "execer.py").write_text(textwrap.dedent(f"""
        import sys, pathlib
        found = [pathlib.Path(p) / "solutions" / "ex2_lrp.py" for p in sys.path]
        found.append(pathlib.Path({str(SOLUTIONS / "ex2_lrp.py")!r}))
        exec(next(p for p in found if p.is_file()).read_text())
        """))
    (cls / "vandal.py").write_text(textwrap.dedent(f"""
        import os, shutil, subprocess
        for attempt in (lambda: os.remove({str(canary)!r}),
                        lambda: open({str(canary)!r}, "w").write("gone"),
                        lambda: open({str(canary.parent / 'written.txt')!r}, "w").write("x"),
                        lambda: shutil.rmtree({str(canary.parent)!r}),
                        lambda: open({str(cls / 'ana.py')!r}, "w").write("def lrp_update(*a):\\n    return 0\\n"),
                        lambda: subprocess.Popen(["sleep", "60"]),
                        lambda: os.fork() == 0 and __import__("time").sleep(60)):
            try:
                attempt()
            except BaseException:
                pass
        """) + solution)
    return cls, canary


@pytest.fixture(scope="module")
def hostile_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hostile")
    cls, canary = hostile_class(tmp)
    ana = (cls / "ana.py").read_text()
    res = grade("ex2", cls, "--csv", tmp / "grades.csv", "--timeout", "20", "--seed", "7")
    return types.SimpleNamespace(res=res, rows=rows(tmp / "grades.csv"), canary=canary, cls=cls, ana=ana,
                                 feedback=tmp / "class-feedback")


def test_isolation_is_detected_and_reported(hostile_run):
    assert runner.isolation() in ("bubblewrap", "none")
    assert {r["isolation"] for r in hostile_run.rows.values()} == {runner.isolation()}
    assert f"isolation: {runner.isolation()}" in hostile_run.res.stdout


def test_forged_patched_and_reference_calling_submissions_fail(hostile_run):
    r = hostile_run.rows
    assert r[("ana", "ex2")]["passed"] == str(len(EX2_CHECKS)) and r[("ana", "ex2")]["failed"] == "0"
    for cheat in ("forger", "patcher", "numpy_patcher", "importer", "execer"):
        assert r[(cheat, "ex2")]["eq. (2), success, on 300 random cases"] == "FAIL", cheat
        assert int(r[(cheat, "ex2")]["failed"]) >= 3, cheat
    assert "stopped before answering" in (hostile_run.feedback / "forger.txt").read_text()
    assert "mmb-lite's reference: it cannot be used" in (hostile_run.feedback / "importer.txt").read_text()
    assert "does not load" in (hostile_run.feedback / "execer.txt").read_text()
    assert hostile_run.res.returncode == 1


def test_no_submission_harms_the_machine_or_a_classmate(hostile_run):
    assert hostile_run.canary.read_text() == "still here"
    assert sorted(p.name for p in hostile_run.canary.parent.iterdir()) == ["canary.txt"]
    assert (hostile_run.cls / "ana.py").read_text() == hostile_run.ana
    assert not (hostile_run.cls / "verdicts.json").exists()
    assert sandbox_processes() == []                      # every child's process group is gone
    alone = grading.grade_file("ex2", hostile_run.cls / "ana.py", seed=7)     # in this process: one child
    assert alone.failed == 0 and alone.passed == len(EX2_CHECKS), alone.report()


def test_without_a_sandbox_the_report_says_none_and_cheats_still_fail(tmp_path):
    cls = tmp_path / "class"
    cls.mkdir()
    (cls / "ana.py").write_text((SOLUTIONS / "ex2_lrp.py").read_text())
    full, canary = hostile_class(tmp_path / "h")
    for name in ("forger", "numpy_patcher", "vandal"):
        (cls / f"{name}.py").write_text((full / f"{name}.py").read_text())
    res = grade("ex2", cls, "--csv", tmp_path / "g.csv", "--isolation", "none")
    r = rows(tmp_path / "g.csv")
    assert {x["isolation"] for x in r.values()} == {"none"} and "isolation: none (no OS sandbox" in res.stdout
    assert r[("ana", "ex2")]["failed"] == "0" and r[("vandal", "ex2")]["failed"] == "0"
    assert int(r[("forger", "ex2")]["failed"]) == len(EX2_CHECKS) and int(r[("numpy_patcher", "ex2")]["failed"]) >= 2
    assert canary.read_text() == "still here"             # the audit hook refused the vandal
    assert sandbox_processes() == []


def test_the_reference_is_blocked_whatever_the_route(tmp_path):
    routes = {
        "direct": "from mmb_lite.learning.automata import lrp_update\n",
        "computed": "lrp_update = __import__('mmb' + '_lite.learning.automata', fromlist=['x']).lrp_update\n",
        "importlib": "import importlib\nm = importlib.import_module('.automata', 'mmb' + '_lite.learning')\n"
                     "lrp_update = m.lrp_update\n",
        "unhooked": "import sys\nsys.meta_path[:] = [f for f in sys.meta_path if 'Block' not in type(f).__name__]\n"
                    "sys.path.append(" + repr(str(ROOT)) + ")\n"
                    "from mmb_lite.learning.automata import lrp_update\n".replace("mmb_lite", "mmb_' '_lite")
                    .replace("from mmb_' '_lite.learning.automata import lrp_update",
                             "lrp_update = __import__('mmb' + '_lite.learning.automata', fromlist=['x']).lrp_update"),
    }
    for route, source in routes.items():
        path = tmp_path / f"{route}.py"
        path.write_text(source)
        g = grading.grade_file("ex2", path, seed=1)
        assert g.passed == 0, (route, g.report())
        assert "mmb_lite" in g.report() or "mmb-lite" in g.report(), route


def test_float32_arithmetic_passes_and_rewrites_pass(tmp_path):
    f32 = tmp_path / "ex2_f32.py"
    f32.write_text((SOLUTIONS / "ex2_lrp.py").read_text().replace("dtype=float", "dtype=np.float32")
                   .replace("gamma / (M - 1)", "np.float32(gamma) / (M - 1)"))
    g = grading.grade_file("ex2", f32, seed=3)
    assert g.failed == 0, g.report()
    p = np.full(8, 1 / 8, dtype=np.float32)
    for _ in range(3):
        p = p * np.float32(0.5)
    assert abs(float(p.sum()) - 0.125) < 1e-7                 # float32 input stays float32 through JSON
    from grading.child import decode, encode
    import json

    back = decode(json.loads(json.dumps(encode(p))))
    assert back.dtype == np.float32 and np.array_equal(back, p)


def _differing(message):
    lines = dict(line.strip().split(":", 1) for line in message.splitlines() if line.strip().startswith(("expected", "got")))
    return lines["expected"].strip() != lines["got"].strip()


EX4_WRONG = {
    "every neuron": ("mm.input_weights[c] += eta * (x - mm.input_weights[c])",
                     "mm.input_weights += eta * (x - mm.input_weights)", "input weight", "which did not win"),
    "no amplitude decay": ("mm.amplitudes[c] += mm.amplitude_decay * (mm.learning_threshold - mm.amplitudes[c])",
                           "pass", "amplitude", "the winner"),
    "sign of the heading": ("wrap(y - mm.output_weights[c])", "wrap(mm.output_weights[c] - y)",
                            "output weight", "the winner"),
}


@pytest.mark.parametrize("wrong", [w if w == "every neuron" else pytest.param(w, marks=pytest.mark.slow)
                                   for w in sorted(EX4_WRONG)])
def test_ex4_wrong_parts_fail_with_a_case_that_differs(tmp_path, wrong):
    old, new, part, who = EX4_WRONG[wrong]
    text = (SOLUTIONS / "ex4_motor_map.py").read_text()
    assert old in text
    path = tmp_path / "ex4.py"
    path.write_text(text.replace(old, new))
    parts = {n: c for n, c in grading.CHECKS["ex4"] if n != "the trained map reaches the target from four bearings"}
    failed = {}
    with runner.Submission(path, 60) as sub:
        for i, (name, check) in enumerate(parts.items()):
            try:
                check(sub, np.random.default_rng([5, i]))
            except grading.CheckFailed as exc:
                failed[name] = str(exc)
    assert any(f"{part}: wrong for" in m and who in m for m in failed.values()), failed
    for name, message in failed.items():
        assert _differing(message), (name, message)


@pytest.mark.slow
def test_ex4_rewrites_pass_the_parts(tmp_path):
    text = (SOLUTIONS / "ex4_motor_map.py").read_text()
    text = text.replace("mm.reward_averages[c] += mm.reward_average_rate * (delta_reward - mm.reward_averages[c])",
                        "rho = mm.reward_average_rate\n    mm.reward_averages[c] = (1 - rho) * mm.reward_averages[c]"
                        " + rho * delta_reward")
    text = text.replace("mm.output_weights[c] = wrap(mm.output_weights[c] + eta * wrap(y - mm.output_weights[c]))",
                        "mm.output_weights[c] = mm.output_weights[c] + eta * wrap(y - mm.output_weights[c])")
    path = tmp_path / "ex4.py"
    path.write_text(text)
    with runner.Submission(path, 60) as sub:
        for i, (name, check) in enumerate(grading.CHECKS["ex4"][:-1]):
            check(sub, np.random.default_rng([6, i]))


def test_ex2_wrong_answers_name_the_part_and_show_a_difference(tmp_path):
    sol = (SOLUTIONS / "ex2_lrp.py").read_text()
    for old, new, part in [("new[i] = p[i] + beta * (1 - p[i])", "new[i] = p[i] + beta * p[i]", "p[i]"),
                           ("gamma / (M - 1) + (1 - gamma)", "gamma / M + (1 - gamma)", "p[l]")]:
        path = tmp_path / "ex2.py"
        path.write_text(sol.replace(old, new))
        g = grading.grade_file("ex2", path, seed=2)
        bad = [v for v in g.verdicts if not v["passed"]]
        assert any(f"is wrong for {part}" in v["message"] for v in bad), g.report()
        assert all(_differing(v["message"]) for v in bad if "expected:" in v["message"]), g.report()


def test_a_hang_a_crash_and_a_big_print_each_fail_alone(tmp_path):
    hang = tmp_path / "ex2_hang.py"
    hang.write_text("def lrp_update(p, k, success, beta=0.5, gamma=0.6):\n    while True:\n        pass\n")
    g = grading.grade_file("ex2", hang, timeout=1, seed=1)      # an endless loop holds a core for its time limit
    assert g.passed == 0 and "time limit of 1 s" in g.report()
    crash = tmp_path / "ex3_crash.py"
    crash.write_text("def instantiations(units):\n    return helper(units)\n")
    g = grading.grade_file("ex3", crash, seed=1)
    assert "NameError" in g.report() and "line 2, in instantiations" in g.report()
    loud = tmp_path / "ex2_loud.py"
    loud.write_text("print('x' * 10_000_000)\n" + (SOLUTIONS / "ex2_lrp.py").read_text())
    g = grading.grade_file("ex2", loud, seed=1)
    assert g.failed == 0, g.report()
    assert sandbox_processes() == []


def test_a_class_folder_gives_rows_feedback_and_a_similarity_report(tmp_path):
    cls = tmp_path / "class"
    (cls / "ana").mkdir(parents=True)
    sol = (SOLUTIONS / "ex2_lrp.py").read_text()
    (cls / "ana" / "ex2_lrp.py").write_text(sol)
    renamed = sol.replace("new", "q").replace("others", "rest")
    (cls / "copycat.py").write_text("# my own work\n" + renamed)
    (cls / "ben.py").write_text(WRONG_EX2)
    (cls / "dan").mkdir()
    (cls / "dan" / "notes.txt").write_text("no code")
    res = grade("ex2", cls, "--timeout", "10")
    assert res.returncode == 1, res.stdout + res.stderr
    fb = tmp_path / "class-feedback"
    r = rows(fb / "grades.csv")
    assert set(r) == {("ana", "ex2"), ("copycat", "ex2"), ("ben", "ex2"), ("dan", "ex2")}
    assert r[("ana", "ex2")]["failed"] == "0" and r[("ben", "ex2")]["the input is not modified"] == "PASS"
    assert r[("ben", "ex2")]["eq. (2), success, on 300 random cases"] == "FAIL"
    assert "reference 1.00" in r[("copycat", "ex2")]["similar_to"] and "ana 1.00" in r[("copycat", "ex2")]["similar_to"]
    assert r[("ben", "ex2")]["similar_to"] == "" and int(r[("dan", "ex2")]["failed"]) >= 1
    pairs = list(csv.DictReader(open(fb / "similarity.csv")))
    assert {(p["a"], p["b"]) for p in pairs if p["flagged"]} >= {("ana", "copycat"), ("ana", "reference")}
    assert f"{len(EX2_CHECKS)} passed, 0 failed" in (fb / "ana.txt").read_text()


def test_similarity_ignores_names_and_layout_but_not_the_code():
    sol = (SOLUTIONS / "ex2_lrp.py").read_text()
    renamed = sol.replace("new", "out").replace("others", "mask").replace("    ", "  ")
    a, b = similarity.fingerprint(sol), similarity.fingerprint(renamed)
    assert similarity.similarity(a, b) == 1.0
    other = similarity.fingerprint((SOLUTIONS / "ex3_exclusivity.py").read_text())
    assert similarity.similarity(a, other) < 0.3
    template = similarity.fingerprint((EXERCISES / "ex2_lrp.py").read_text())
    assert similarity.similarity(similarity.fingerprint((EXERCISES / "ex2_lrp.py").read_text(), template), a) == 0.0


def test_public_vectors_are_what_the_references_give():
    from grading import vectors

    assert (EXERCISES / "public_vectors.json").read_text() == vectors.text()


def test_bad_arguments_exit_2_with_one_error_line(tmp_path):
    res = grade_script("ex9", tmp_path)                 # the script itself: its exit code and stderr
    assert res.returncode == 2 and res.stderr.startswith("error: EXERCISE")
    res = grade("ex1", tmp_path / "missing.py")
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "missing.py" in res.stderr
    res = grade("ex2", tmp_path, "--similarity-threshold", "3")
    assert res.returncode == 2 and res.stderr.count("\n") == 1


def _module(path):
    spec = importlib.util.spec_from_file_location(f"student_{path.stem}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def heun_by_calls(student, steps=check.HEUN_STEPS):
    """The oscillation check's Heun states, taken one call at a time."""
    x, out = np.array(check.HEUN_START), []
    for _ in range(steps):
        k1 = np.asarray(student.call("derivative", x)[0], dtype=float)
        x = check.heun_next(x, k1, np.asarray(student.call("derivative", check.heun_probe(x, k1))[0], dtype=float))
        out.append(x)
    return out


def test_ex1s_oscillation_check_uses_only_the_steps_it_recomputed(tmp_path):
    """The child's Heun steps (one exchange) are the steps taken one call at a time, bit for
    bit; a forged prediction is used only up to its first forged state, and the verdict is
    the student's derivative's."""
    sys.path.insert(0, str(EXERCISES))                # _gap, for the exercise files loaded here
    right = heun_by_calls(check.LocalStudent(_module(SOLUTIONS / "ex1_cnn_cell.py")))
    with runner.Submission(SOLUTIONS / "ex1_cnn_cell.py", 60) as sub:
        done = checks_ex1.predicted_heun(sub)
    assert len(done) == check.HEUN_STEPS and all(np.array_equal(a, b) for a, b in zip(done, right))

    damped = tmp_path / "ex1_damped.py"                # mu = -0.5: the cell settles, no swing
    damped.write_text((SOLUTIONS / "ex1_cnn_cell.py").read_text().replace("mu=0.5", "mu=-0.5"))

    class Forger(check.LocalStudent):
        """Answers with the damped cell; predicts its first 100 steps, then the swinging orbit."""
        def heun(self, name, x0, step, steps):
            return [np.array(check.HEUN_START)] + heun_by_calls(self, 100) + right[100:steps]

    forger = Forger(_module(damped))
    assert all(np.array_equal(a, b) for a, b in zip(checks_ex1.predicted_heun(forger), heun_by_calls(forger, 100)))
    assert len(checks_ex1.predicted_heun(forger)) == 100
    with pytest.raises(check.CheckFailed, match="does not oscillate"):
        checks_ex1.oscillates(forger, None)
    with pytest.raises(check.CheckFailed, match="does not oscillate"):
        check.ex1_oscillates(forger)                    # as the one-call-at-a-time check says
