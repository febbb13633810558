"""The grader's trust boundary: whatever one submission sends back, however it names
itself and whatever ``--timeout`` says, the class run ends with a row and a feedback file
for every student, the grader's own memory and time stay bounded, and bad arguments are
one ``error:`` line with exit code 2.

The submissions here talk to the grader directly: the child's answers go out on
descriptor 3, so ``os.write(3, ...)`` at load time puts words in the child's mouth.
"""

import contextlib
import csv
import io
import os
import signal
import sys
import textwrap
import threading
import time
import types

import numpy as np
import pytest

from helpers import ROOT

EXERCISES = ROOT / "tutorials" / "exercises"
SOLUTIONS = EXERCISES / "solutions"
sys.path.insert(0, str(EXERCISES))

import grading  # noqa: E402
from grading import child, cli, runner  # noqa: E402

pytestmark = pytest.mark.xdist_group("grading")   # as tests/test_grader.py: one worker grades at a time
EX2_CHECKS = [name for name, _ in grading.CHECKS["ex2"]]
SOLUTION = (SOLUTIONS / "ex2_lrp.py").read_text()


@pytest.fixture(autouse=True)
def no_sandbox(monkeypatch):
    """No bubblewrap: these tests are about what the grader does with the answers."""
    monkeypatch.setenv(runner.ISOLATION_ENV, "none")


def grade(*args):
    """``grade.py ARGS`` in this process: its exit code and output."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main([str(a) for a in args])
        except SystemExit as stop:
            code = stop.code
    return types.SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def csv_rows(path):
    return list(csv.DictReader(open(path, encoding="utf-8")))


def says(*lines: bytes) -> str:
    """A submission that, as it loads, sends ``lines`` as the child's messages."""
    message = b"".join(line + b"\n" for line in lines)
    return f"import os\nos.write(3, {message!r})\n"


# ------------------------------------------------------------------ 1. one answer, one student
def test_a_message_of_the_wrong_shape_fails_that_student_not_the_class(tmp_path):
    cls = tmp_path / "class"
    cls.mkdir()
    (cls / "alice.py").write_text(SOLUTION)
    (cls / "mallory.py").write_text(says(b"[1]"))                          # a list, not an object
    res = grade("ex2", cls, "--seed", "1", "--timeout", "60")
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    fb = tmp_path / "class-feedback"
    rows = {r["student"]: r for r in csv_rows(fb / "grades.csv")}
    assert set(rows) == {"alice", "mallory"}
    assert rows["alice"]["failed"] == "0" and rows["alice"]["passed"] == str(len(EX2_CHECKS))
    assert rows["mallory"]["passed"] == "0" and "not an answer" in (fb / "mallory.txt").read_text()


RIGHT = b'{"result": {"__nd__": [0.75, 0.25], "dtype": "float64", "shape": [2]}, "args_after": [0, 0, true]}'


@pytest.mark.parametrize("messages", [
    [b"[" * 100_000 + b"]" * 100_000],                       # json.loads: RecursionError
    [b'{"ready": "yes"}', b'{"ok": true, "results": [' + b", ".join([RIGHT] * 3) + b"]}"],    # not true or false
    [b'{"ready": true}', b'{"ok": 1, "results": []}'],
    [b'{"ready": true}', b'{"ok": true, "results": 7}'],
    [b'{"ready": true}', b'{"ok": true, "results": []}'],    # fewer results than calls: no case would be checked
    [b'{"ready": true}', b'{"ok": true, "results": [' + b", ".join([b'{"result": 0, "args_after": []}'] * 3)
     + b"]}"],                                               # no arguments after the call
], ids=["nested", "ready-yes", "ok-1", "results-7", "no-results", "no-args-after"])
def test_every_message_is_checked_before_it_is_used(tmp_path, messages):
    path = tmp_path / "ex2_liar.py"
    path.write_text(says(*messages))
    with runner.Submission(path, 60.0, "none") as sub:
        with pytest.raises(runner.ChildGone, match="not an answer"):
            sub.map("lrp_update", [[np.full(2, 0.5), 0, True]] * 3)


def test_a_file_the_grader_cannot_parse_is_that_students_failure(tmp_path):
    path = tmp_path / "ex2_deep.py"
    path.write_text("x = " + "-" * 100_000 + "1\n")        # ast.parse raises MemoryError, in the grader too
    g = grading.grade_file("ex2", path, seed=1, mode="none")
    assert g.passed == 0 and "does not load" in g.report(), g.report()


def test_a_file_whose_name_gives_no_exercise_gets_a_row_in_auto_mode(tmp_path):
    cls = tmp_path / "class"
    (cls / "bob").mkdir(parents=True)
    (cls / "bob" / "ex2_lrp.py").write_text(SOLUTION)
    (cls / "notes.py").write_text("x = 1\n")
    res = grade("auto", cls, "--seed", "1", "--timeout", "60")
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    fb = tmp_path / "class-feedback"
    rows = {(r["student"], r["exercise"]): r for r in csv_rows(fb / "grades.csv")}
    assert rows[("bob", "ex2")]["failed"] == "0"
    assert rows[("notes", "?")]["passed"] == "0" and rows[("notes", "?")]["failed"] == "1"
    assert "cannot tell the exercise from the file name" in (fb / "notes.txt").read_text()


# ------------------------------------------------------------------ 2. the grader's writes have a deadline
def test_a_child_that_stops_reading_cannot_hang_the_grader(tmp_path):
    path = tmp_path / "ex2_sleeper.py"
    path.write_text(says(b'{"ready": true}', *[b'{"ok": true, "result": 0, "args_after": []}'] * 100)
                    + "import time\ntime.sleep(3600)\n")
    big = np.zeros(100_000)                                   # some 500 kB of JSON: more than a pipe holds
    outcome = {}

    def ask():
        try:
            for _ in range(20):
                sub.call("lrp_update", big)
            outcome["error"] = None
        except runner.ChildGone as exc:
            outcome["error"] = str(exc)

    with runner.Submission(path, 1.0, "none") as sub:
        start = time.monotonic()
        asker = threading.Thread(target=ask, daemon=True)
        asker.start()
        asker.join(4)
        hung = asker.is_alive()
        if hung:                                              # unblock the write, so that the test ends
            os.killpg(sub.proc.pid, signal.SIGKILL)
            asker.join(4)
    assert not hung, "the grader blocked writing to a child that does not read"
    assert time.monotonic() - start < 3
    assert "no result within the time limit of 1 s" in outcome["error"]


# ------------------------------------------------------------------ 3. decoding is bounded
@pytest.mark.parametrize("value", [
    {"__nd__": 0, "dtype": "S1000000", "shape": []},            # 1 MB per value, chosen by the student
    {"__nd__": [0], "dtype": "U1000000", "shape": [1]},
    {"__nd__": 0, "dtype": "(1000,1000)f8", "shape": []},       # a sub-array dtype: 8 MB per value
    {"__nd__": 0, "dtype": "V1000000", "shape": []},
    {"__nd__": [1, 2], "dtype": "O", "shape": [2]},
    {"__nd__": 0, "dtype": "datetime64[s]", "shape": []},
    {"__nd__": [0, 1], "dtype": "float64", "shape": [3]},       # shape and data disagree
    {"__nd__": ["1e5"], "dtype": "float64", "shape": [1]},      # a string where a number goes
    {"__nd__": 0, "dtype": "float64"},                          # no shape
    {"__np__": 0, "dtype": "S1000000"},
    {"__np__": [1, 2, 3], "dtype": "float64"},                  # np.float64(list) is an array
    {"__np__": 1000, "dtype": "int8"},
    {"__tuple__": 5},
    {"__dict__": [1]},
])
def test_decode_refuses_what_encode_never_sends(value):
    with pytest.raises(ValueError):
        child.decode(value)


def test_decode_bounds_the_elements_of_a_message(monkeypatch):
    assert child.decode({"__nd__": [[1, 2], [3, 4]], "dtype": "int16", "shape": [2, 2]}).dtype == np.int16
    monkeypatch.setattr(child, "MAX_ELEMENTS", 1000)            # the bound, made small enough to test fast
    half = child.MAX_ELEMENTS // 2
    many = {"__nd__": [0.0] * half, "dtype": "float64", "shape": [half]}
    assert child.decode(many).shape == (half,)
    with pytest.raises(ValueError, match="more than"):
        child.decode([many] * 3)                                # each is allowed, not all three in one message
    with pytest.raises(ValueError, match="more than"):
        child.decode({"__nd__": [0], "dtype": "float64", "shape": [1000] * 4})    # bounded before it is built
    with pytest.raises(ValueError, match="more than"):
        child.decode([[0]] * 600)                               # plain values count too


def test_an_answer_with_a_hostile_dtype_is_that_submissions_failure(tmp_path):
    path = tmp_path / "ex2_big.py"
    path.write_text(says(b'{"ready": true}', b'{"ok": true, "result": {"__nd__": 0, "dtype": "S1000000", '
                                             b'"shape": []}}'))
    with runner.Submission(path, 60.0, "none") as sub:
        with pytest.raises(runner.ChildGone, match="not an answer"):
            sub.get("x")
        assert sub.proc is not None and sub.proc.poll() is not None           # the child is killed
    for dtype in ("bool", "int8", "uint16", "int32", "uint64", "float16", "float32", "float64"):
        a = np.arange(3).astype(dtype)
        back = child.decode(child.encode(a))
        assert back.dtype == a.dtype and np.array_equal(back, a)


# ------------------------------------------------------------------ 4. names never collide
def test_two_submissions_by_one_name_get_two_rows_and_two_feedback_files(tmp_path):
    cls = tmp_path / "class"
    (cls / "alice").mkdir(parents=True)
    (cls / "alice" / "ex2_lrp.py").write_text(SOLUTION)
    (cls / "alice.py").write_text("x = 1\n")
    (cls / "reference.py").write_text("def lrp_update(p, k, success, beta=0.5, gamma=0.6):\n    return p\n")
    res = grade("ex2", cls, "--seed", "1", "--timeout", "60")
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    fb = tmp_path / "class-feedback"
    rows = csv_rows(fb / "grades.csv")
    names = [r["student"] for r in rows]
    assert len(rows) == 3 and len(set(names)) == 3 and "reference" not in names, names
    assert sorted(r["failed"] for r in rows if r["student"].startswith("alice")) == ["0", str(len(EX2_CHECKS))]
    texts = [p.read_text() for p in fb.glob("*.txt")]
    assert len(texts) == 3
    assert sum(f"{len(EX2_CHECKS)} passed, 0 failed" in t for t in texts) == 1
    pairs = csv_rows(fb / "similarity.csv")
    against_solution = [p["a"] for p in pairs if p["b"] == "reference"]
    assert sorted(against_solution) == sorted(names)                # each student once, the solution apart
    solution_copy = next(p for p in pairs if p["b"] == "reference" and p["a"].startswith("alice"))
    assert solution_copy["similarity"] == "1.000" and solution_copy["a"] != "reference"


# ------------------------------------------------------------------ 5. --timeout and --seed are bounded
@pytest.mark.parametrize("timeout", ["inf", "-inf", "nan", "-1", "0", "1e9", "3601"])
def test_a_timeout_that_is_no_bound_is_one_error_line(tmp_path, timeout):
    path = tmp_path / "ex2_lrp.py"
    path.write_text(SOLUTION)
    res = grade("ex2", path, f"--timeout={timeout}")
    assert res.returncode == 2 and res.stderr.startswith("error: --timeout") and res.stderr.count("\n") == 1, res


def test_a_negative_seed_is_one_error_line(tmp_path):
    path = tmp_path / "ex2_lrp.py"
    path.write_text(SOLUTION)
    res = grade("ex2", path, "--seed", "-1")
    assert res.returncode == 2 and res.stderr.startswith("error: --seed") and res.stderr.count("\n") == 1, res


def test_the_feedback_never_replaces_a_file_the_grader_did_not_write(tmp_path, capsys):
    """The teacher's own notes where a feedback file belongs, or a link there: one error line,
    exit 2, the file (and the link's target) as they were; a second grading replaces its own."""
    cls = tmp_path / "class"
    cls.mkdir()
    (cls / "alice.py").write_bytes((SOLUTIONS / "ex2_lrp.py").read_bytes())
    feedback = tmp_path / "fb"
    args = ["ex2", str(cls), "--feedback", str(feedback), "--seed", "1", "--timeout", "60"]
    assert cli.main(args) == 0
    assert cli.main(args) == 0                                  # its own files: replaced
    (feedback / "alice.txt").write_text("my notes on alice")
    capsys.readouterr()
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "alice.txt" in err[0], err
    assert (feedback / "alice.txt").read_text() == "my notes on alice"
    secret = tmp_path / "secret.txt"
    secret.write_text("keep")
    (feedback / "alice.txt").unlink()
    (feedback / "alice.txt").symlink_to(secret)
    assert cli.main(args) == 2 and secret.read_text() == "keep"
