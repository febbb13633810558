"""Every lesson runs headless, writes its figures, and shows what its text says: the
numbers a docstring states are checked here on the data behind the figures.

Each lesson runs once in the default suite (:func:`lesson_run`, shared by its tests, which
share one xdist worker): its ``--fast`` run, or for lesson 04 its default run (the one its
claims are about). Runs of a lesson with other options are marked ``slow``."""

import contextlib
import csv
import importlib.util
import io
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from helpers import ROOT

TUTORIALS = ROOT / "tutorials"
EXERCISES = TUTORIALS / "exercises"

LESSONS = {
    "01_cnn_cell": ["cell.png", "no_cycle.png"],
    "02_cpg_gaits": ["gaits.png", "compare_cpgs.png"],
    "03_planar_walking": ["walk-planar.png", "walk-planar.gif", "setpoints.png"],
    "04_motor_map": ["motor_map.png"],
    "05_learning_automaton": ["fig2_lrp.png", "automata.png"],
    "06_paper_experiment1": ["probabilities.png", "trajectories.png", "motor_map.png", "events.jsonl", "learning.gif",
                             "bearing_map.png"],
    "07_experiment2_and_faults": ["noise.png", "fault/probabilities.png", "fault/recovery.png", "fault/learning.gif"],
    "08_dart_backend": ["walk-dart.png", "walk-dart.gif", "run/trajectories.png", "run/motor_map.png"],
    "09_backend_comparison": ["compare.png", "compare.json"],
}


def load_lesson(name: str):
    path = TUTORIALS / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"lesson_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run_lesson(name, tmp_path, *args):
    return load_lesson(name).main(["--out", str(tmp_path / name), *args])


_RUNS: dict = {}
DEFAULT_RUN = ("04_motor_map",)         # its claims are about the default run: that run is the one made


def lesson_run(name, tmp_path_factory):
    """The lesson's one run in this test process (its smoke test and its claim tests share it):
    ``--fast``, or the default run for the lessons of :data:`DEFAULT_RUN`."""
    if name not in _RUNS:
        _RUNS[name] = run_lesson(name, tmp_path_factory.mktemp(name[:2]), *(() if name in DEFAULT_RUN else ("--fast",)))
    return _RUNS[name]


def test_every_lesson_is_listed_teaches_and_is_a_percent_notebook():
    assert sorted(p.stem for p in TUTORIALS.glob("[0-9][0-9]_*.py")) == sorted(LESSONS)
    for name in LESSONS:
        mod = load_lesson(name)
        assert mod.__doc__ and "Question" in mod.__doc__, name
        text = (TUTORIALS / f"{name}.py").read_text()
        assert text.count("\n# %%") >= 3, name                 # Jupytext percent cells
        assert text.rstrip().endswith('if __name__ == "__main__":\n    lesson_main(main)'), name   # script or notebook; bad input one line
        fast = text.split('add_argument("--fast"', 1)[1].splitlines()[0]
        assert "help=" in fast, name                         # --fast says what it shortens


def same_worker(lesson: str):
    """The xdist group of a lesson's tests: one worker runs them, so its --fast run is made once."""
    return pytest.mark.xdist_group(f"lesson{lesson[:2]}")


@pytest.mark.parametrize("lesson", [pytest.param(n, marks=same_worker(n)) for n in sorted(LESSONS)])
def test_lesson_runs_headless_and_writes_its_figures(lesson, tmp_path_factory):
    if lesson in ("08_dart_backend", "09_backend_comparison"):
        pytest.importorskip("dartpy")
    res = lesson_run(lesson, tmp_path_factory)
    for name in LESSONS[lesson]:
        f = Path(res["out"]) / name
        assert f.is_file() and f.stat().st_size > 0, name


def test_lessons_use_only_the_public_api():
    for path in TUTORIALS.glob("[0-9][0-9]_*.py"):
        text = path.read_text()
        assert "mmb_lite._" not in text and "import _" not in text, path.name


@same_worker("01")
def test_lesson01_lone_cell_swings_about_28_percent_and_mu_07_has_no_cycle(tmp_path_factory):
    res = lesson_run("01_cnn_cell", tmp_path_factory)
    assert 0.25 < res["swing_fraction"] < 0.31                 # docstring: "about 28%"
    assert res["limit_cycle"] == {0.5: True, 0.7: False}


@same_worker("02")
def test_lesson02_gaits_lock_and_swing_longer_than_the_lone_cell(tmp_path_factory):
    res = lesson_run("02_cpg_gaits", tmp_path_factory)["gaits"]
    assert res["tripod"]["lock_error"] < 1e-3                  # "locks exactly"
    assert res["ripple"]["lock_error"] < 0.05 and res["wave"]["lock_error"] < 0.05
    for gait in res.values():
        assert gait["swing_fraction"] > 0.31                   # longer than lesson 1's lone cell
    assert res["tripod"]["most_in_swing"] == 3
    assert res["wave"]["most_in_swing"] > 1                    # "more than one leg in the air"
    relock = lesson_run("02_cpg_gaits", tmp_path_factory)["relock_cycles"]
    assert set(relock) == {"wave", "ripple"} and max(relock.values()) <= 5   # "within a few cycles"


@pytest.mark.slow
@same_worker("02")
def test_lesson02_runs_on_the_students_cell_as_on_mmb_lites(tmp_path, tmp_path_factory):
    """--cell FILE: exercise 1's solution locks every gait as mmb-lite's cell does (a second
    run of the lesson; tests/test_cell_definition.py shows the two cells' templates are the
    same bits and that the solution walks the robot)."""
    default = lesson_run("02_cpg_gaits", tmp_path_factory)["gaits"]
    mine = run_lesson("02_cpg_gaits", tmp_path, "--fast", "--cell", str(EXERCISES / "solutions" / "ex1_cnn_cell.py"))
    for gait, numbers in default.items():
        assert mine["gaits"][gait]["lock_error"] == pytest.approx(numbers["lock_error"], abs=1e-6), gait
        assert mine["gaits"][gait]["swing_fraction"] == pytest.approx(numbers["swing_fraction"], abs=1e-6), gait


def test_lesson02_refuses_an_unwritten_cell_before_it_simulates(tmp_path, capsys):
    """The untouched exercise 1 (its gaps raise) stops lesson 02 with one error line, exit 2."""
    with pytest.raises(SystemExit) as stop:
        run_lesson("02_cpg_gaits", tmp_path / "gap", "--fast", "--cell", str(EXERCISES / "ex1_cnn_cell.py"))
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --cell") and "not written yet" in err[0], err


@same_worker("03")
def test_lesson03_the_robot_reaches_every_heading_set_point(tmp_path_factory):
    res = lesson_run("03_planar_walking", tmp_path_factory)
    for target, heading in res["reached"]:
        assert abs((heading - target + 180) % 360 - 180) < 10, (target, heading)
    t, p = res["trace"]
    assert np.hypot(*(p[-1, :2] - p[0, :2])) > 0.1           # it walked, not only turned
    assert 0.8 < res["speed_measured"] / res["speed_geometric"] < 1.0    # "below the geometric speed"
    stance = res["stance"]                                    # the footfall panel's data
    frac = stance.mean(axis=0)
    assert np.all((0.5 <= frac) & (frac <= 0.7)), frac        # "each foot in stance 50-70 %"
    for tripod in ((0, 2, 4), (1, 3, 5)):                     # L1 L3 R2, L2 R1 R3 move together...
        assert (stance[:, tripod] == stance[:, tripod[:1]]).all()
    assert (stance[:, 0] != stance[:, 1]).mean() > 0.6        # ...and take turns


@same_worker("04")
def test_lesson04_heading_error_to_each_bearing_ends_small_and_amplitude_stays_high(tmp_path_factory):
    res = lesson_run("04_motor_map", tmp_path_factory)
    for bearing, err in res["errors"].items():
        assert np.all((0 <= err) & (err <= 180))               # wrapped: never jumps across +-180
        assert np.median(err[-50:]) < 45, bearing             # ends within 45 deg of the bearing
        assert np.median(err[:20]) > np.median(err[-50:]), bearing
    for bearing, b in res["bearings"].items():
        assert b["final_amplitude"] > 0.3, bearing             # "still far from a = 0.01"
        assert 10 <= b["final_abs_error_deg"] <= 30, bearing   # "stays some 10-30 deg off"
        assert b["reached"] >= res["seeds"] // 2, bearing


@same_worker("05")
def test_lesson05_lrp_picks_a_good_instantiation_and_fig2_is_one_run(tmp_path_factory):
    res = lesson_run("05_learning_automaton", tmp_path_factory)
    won = res["L_R-P (0.5, 0.6)"]["winners"]
    assert won[[1, 4, 5]].sum() > 0.9                          # k = 2, 5, 6: success .78 .81 .79
    fig2 = res["fig2"]                                         # the one-panel Fig. 2: p before each cycle
    before, events = fig2["before"], fig2["events"]
    assert before.shape == (8, len(events))
    np.testing.assert_allclose(before.sum(axis=0), 1.0)
    np.testing.assert_allclose(before[:, 0], 1 / 8)            # uniform at cycle 1
    assert all(max(e["probabilities"]) <= 0.9 for e in events[:-1])     # "until some p_k > 0.9"
    last = events[-1]["probabilities"]
    assert max(last) > 0.9 and fig2["winner"] == int(np.argmax(last)) + 1


def test_lesson05_text_states_the_critic_and_the_four_successes():
    import re

    from mmb_lite.learning.automata import LinearRewardPenalty

    mod = load_lesson("05_learning_automaton")
    rates = re.search(r"showed in experiment 1.*?:\s*([0-9., ]+)\.", mod.__doc__, re.S).group(1)
    assert [float(v) for v in rates.replace(" ", "").split(",")] == list(np.round(mod.SUCCESS, 2))
    la = LinearRewardPenalty(8, np.random.default_rng(0), beta=0.5, gamma=0.6)
    for n in range(1, 5):                                      # "four successes in a row pass 0.9"
        la.update(3, True)
        assert (la.p[3] > 0.9) == (n == 4), (n, la.p[3])


def test_lesson05_pursuit_wins_a_zero_rate_instantiation_only_by_a_tie(monkeypatch):
    mod = load_lesson("05_learning_automaton")
    pursuit = mod.automata(8)["pursuit (0.3)"]
    _, _, zero = mod.tournament(pursuit, 300)                  # the lesson's default runs
    monkeypatch.setattr(mod, "SUCCESS", np.zeros(8))           # a critic that never says success
    winners, _, never = mod.tournament(pursuit, 20)
    assert winners == [1] * 20 and len(never) == 20           # every run pushed to k = 1 ...
    for w in zero + never:                                     # ... once every instantiation was tried and failed:
        assert np.all(w["trials"] > 0) and np.all(w["estimates"] == 0), w
        assert w["k"] == 1                                     # the tie goes to the first index
    assert "all 8 estimates tied at 0, the tie went to k = 1" == mod.tie(never[0])


def fault_run(seed, out):
    from mmb_lite import Experiment, load

    lesson = load_lesson("07_experiment2_and_faults")
    sc = load(lesson.FAULT_SCENARIO, overrides=lesson.PART_B)          # what the lesson runs
    Experiment(sc, seed=seed).run(out=str(out))
    from mmb_lite import read_run

    return lesson.before_and_after(read_run(out).cycles, lesson.fault_cycle(sc))


@pytest.mark.slow
def test_lesson07_fault_recovery_converges_before_and_after_in_4_of_5_seeds(tmp_path):
    ok = 0
    for seed in range(1, 6):
        before, after = fault_run(seed, tmp_path / f"s{seed}")
        ok += bool(before and before[1] == 1 and after and after[1] == 2)
    assert ok >= 4, ok


def lrp_moved_p_the_right_way(res):
    c = res["cycle"]
    assert c.k == 2 and res["p_before"] == 1 / 8                 # the draw is fixed to k = 2, p starts uniform
    assert c.success == (c.min_distance_m <= res["threshold_m"])
    assert (res["p_after"] > res["p_before"]) == c.success       # eq. (2) raises p_2 on success, eq. (3) lowers it


@same_worker("08")
def test_lesson08_fast_cycle_is_judged_and_updates_p(tmp_path_factory):
    pytest.importorskip("dartpy")
    res = lesson_run("08_dart_backend", tmp_path_factory)
    lrp_moved_p_the_right_way(res)
    assert 90 < res["agree"] < 100                              # "more than 90 % of the steps ... but not all"


@pytest.mark.slow
def test_lesson08_default_cycle_reaches_the_target_and_raises_p2(tmp_path):
    pytest.importorskip("dartpy")
    res = run_lesson("08_dart_backend", tmp_path)
    lrp_moved_p_the_right_way(res)
    assert res["cycle"].success


@same_worker("09")
def test_lesson09_reaches_every_set_point_and_says_how_long_it_took(tmp_path_factory):
    pytest.importorskip("dartpy")
    lesson = load_lesson("09_backend_comparison")
    res = lesson_run("09_backend_comparison", tmp_path_factory)
    assert res["setpoints"] == lesson.FAST_SETPOINTS == res["summary"]["decisions"]
    runs = res["summary"]["duration_s"]                         # each backend's own simulated time
    assert runs == [round(d, 2) for d in res["duration_s"]]
    assert abs(res["t_end_s"] - min(res["duration_s"])) <= 0.05   # "the figure covers the shorter"


@same_worker("06")
def test_lesson06_beyond_the_paper_counts_the_bearing_maps_neurons(tmp_path_factory):
    res = lesson_run("06_paper_experiment1", tmp_path_factory)
    c = res["bearing"]                                           # one cycle of scenarios/pursuit_bearing.toml
    assert c.k == 2 and c.input_weights.shape == (12, 2) and res["sides"] is None      # --fast: no four sides
    W, turn = c.input_weights, c.output_weights
    side = (W[:, 0] - W[:, 1]) / (W[:, 0] + W[:, 1])
    sided = (c.amplitudes < 1.0 - 1e-12) & (np.abs(side) > 0.03)
    assert res["toward"] == (int(np.sum(np.sign(turn[sided]) == np.sign(side[sided]))), int(sided.sum()))


@pytest.mark.slow
def test_lesson06_most_trained_bearing_neurons_turn_toward_the_side_that_reads_more():
    """"Over seeds, most of them do": one cycle of 40 epochs (the lesson's default) with k = 2,
    seeds 1-4, pooled; the Wilson interval's lower end above one half."""
    from mmb_lite.study.stats import wilson

    lesson = load_lesson("06_paper_experiment1")
    toward, sided = map(sum, zip(*(lesson.toward_stronger_side(lesson.bearing_cycle(40, seed)) for seed in range(1, 5))))
    assert wilson(toward, sided)[0] > 0.5, (toward, sided)


@pytest.mark.slow
def test_lesson07_part_a_k2_reaches_the_target_more_often_than_4_and_5():
    lesson = load_lesson("07_experiment2_and_faults")
    wins = lesson.success_rates(*lesson.PART_A)                # the lesson's default part A
    assert wins[2] > max(wins[4], wins[5]), wins


def test_lesson07_part_a_names_the_right_instantiations():
    from mmb_lite import load

    lesson = load_lesson("07_experiment2_and_faults")
    sc = load(lesson.EXP2_SCENARIO)
    units, inst = list(sc.reward.units), np.asarray(sc.reward.instantiations)
    used = {k: {units[j] for j in np.flatnonzero(inst[k - 1])} for k in (2, 4, 5)}
    assert used == {2: {"1/I1"}, 4: {"1/I2"}, 5: {"1/I1", "1/I2"}}     # "2 (I1 alone), 4 (I2 alone) and 5 (both)"
    assert [s.chemical for s in sc.sensors if s.noise_std > 0] == ["I2"]  # "detector 2 is noisy"


@same_worker("07")
def test_lesson07_fast_smoke_marks_the_fault(tmp_path_factory):
    res = lesson_run("07_experiment2_and_faults", tmp_path_factory)
    assert all(0 <= w <= res["trials"] for w in res["wins"].values())
    assert res["fault"] == 7 and len(res["cycles"]) == 8       # the short run reaches past the fault
    # the fault is what the run saw: the old winner, used in converged mode, fails from cycle 7 on
    old = res["before"][1]
    fault, cycles = res["fault"], res["cycles"]                  # cycles[fault - 1] is the fault's cycle
    assert all(c.success for c in cycles[fault - 3:fault - 1] if c.k == old and c.mode == "converged")
    assert not cycles[fault - 1].success and cycles[fault - 1].k == old


EXERCISE_FILES = sorted(EXERCISES.glob("ex[0-9]_*.py"))


def _grade(exercise: str, path: Path, *extra: str) -> types.SimpleNamespace:
    """``grade.py EXERCISE PATH EXTRA`` as its command line runs it (``grading.cli.main``), in
    this process (each submission still runs in a sandboxed child of its own; the script's
    own exit code: tests/test_grader.py and the teacher pack's test in tests/test_course.py)."""
    if str(EXERCISES) not in sys.path:
        sys.path.insert(0, str(EXERCISES))
    from grading import cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main([exercise, str(path), *extra])
    return types.SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


SLOW_TO_GRADE = ("ex4_motor_map",)          # its training check calls the student's rule 6400 times, one by one


WRONG_REWARD_DESIGN = ("ex5_wrong_design.py",                      # maximises L: away from the shade
                       'UNITS = ["L", "1/L"]\nCHOICE = (0, 1)\n')


@pytest.fixture(scope="module")
def graded(tmp_path_factory) -> dict:
    """The solutions (but those slow to grade), and the untouched exercises with a wrong
    reward design, each set graded as a class folder, one file a student, by one grade.py
    each: {"solutions" | "untouched": (the finished process, the grades.csv row of each
    file, the feedback folder)}."""
    sets = {"solutions": [EXERCISES / "solutions" / p.name for p in EXERCISE_FILES if p.stem not in SLOW_TO_GRADE],
            "untouched": EXERCISE_FILES + [WRONG_REWARD_DESIGN]}
    out = {}
    for name, files in sets.items():
        cls, feedback = tmp_path_factory.mktemp(name), tmp_path_factory.mktemp(f"{name}-feedback")
        for f in files:
            if isinstance(f, tuple):
                (cls / f[0]).write_text(f[1])
            else:
                (cls / f.name).write_bytes(f.read_bytes())
        files = [Path(f[0]) if isinstance(f, tuple) else f for f in files]
        res = _grade("auto", cls, "--feedback", str(feedback))
        with open(feedback / "grades.csv", newline="") as fh:
            rows = {r["student"]: r for r in csv.DictReader(fh)}
        assert sorted(rows) == sorted(f.stem for f in files), res.stdout + res.stderr
        out[name] = res, rows, feedback
    return out


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if p.stem in SLOW_TO_GRADE else p
                                  for p in EXERCISE_FILES], ids=[p.stem for p in EXERCISE_FILES])
@pytest.mark.xdist_group("grading")     # one worker grades at a time: the tests count sandbox processes
def test_grader_passes_the_solution(path, request):
    if path.stem in SLOW_TO_GRADE:      # graded alone, as a student's one file
        res = _grade("auto", EXERCISES / "solutions" / path.name)
        assert res.returncode == 0, res.stdout + res.stderr
        assert any(line.startswith(path.name[:3] + ":") and line.endswith(" passed, 0 failed")
                   for line in res.stdout.splitlines()), res.stdout
        return
    res, rows, _ = request.getfixturevalue("graded")["solutions"]
    assert res.returncode == 0, res.stdout + res.stderr        # every solution passed every check
    row = rows[path.stem]
    assert row["exercise"] == path.name[:3] and int(row["passed"]) > 0 and row["failed"] == "0", row
    assert f"{row['passed']} passed, 0 failed" in next(ln for ln in res.stdout.splitlines() if ln.startswith(path.stem))


@pytest.mark.xdist_group("grading")     # one worker grades at a time: the tests count sandbox processes
@pytest.mark.parametrize("path", EXERCISE_FILES, ids=[p.stem for p in EXERCISE_FILES])
def test_grader_fails_the_untouched_exercise(path, graded):
    res, rows, feedback = graded["untouched"]
    assert res.returncode == 1, res.stdout + res.stderr
    row = rows[path.stem]
    assert row["exercise"] == path.name[:3] and int(row["failed"]) > 0, row
    text = (feedback / f"{path.stem}-{path.name[:3]}.txt").read_text()
    assert "FAIL" in text and "passed, 0 failed" not in text


@pytest.mark.xdist_group("grading")     # one worker grades at a time: the tests count sandbox processes
def test_grader_rejects_a_wrong_reward_design(graded):
    res, rows, feedback = graded["untouched"]
    student = Path(WRONG_REWARD_DESIGN[0]).stem
    row = rows[student]
    assert res.returncode == 1 and row["exercise"] == "ex5" and row["failed"] == "1", row    # a valid set ...
    assert "did not learn to reach the target" in (feedback / f"{student}-ex5.txt").read_text()   # ... that fails


def test_at_least_four_exercises_with_solutions():
    assert len(EXERCISE_FILES) >= 4
    for p in EXERCISE_FILES:
        assert (EXERCISES / "solutions" / p.name).is_file()
        assert ">>> EXERCISE" in p.read_text()


def test_a_lessons_bad_input_is_one_line_and_exit_2_and_the_file_is_kept(tmp_path, capsys):
    """Every lesson ends in ``lesson_main(main)`` (the test above): whatever step of it meets
    a file it did not write (here lesson 05's figure, after its tournaments), one error line,
    exit 2, no traceback; the file as it was."""
    from mmb_lite.course import lesson_main, save_figure

    foreign = tmp_path / "automata.png"
    foreign.write_bytes(b"a student's own picture")

    def main(argv):
        import matplotlib.pyplot as plt

        save_figure(plt.figure(), foreign)

    with pytest.raises(SystemExit) as stop:
        lesson_main(main)
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "automata.png" in err[0], err
    assert foreign.read_bytes() == b"a student's own picture"


def test_lesson06_whose_out_holds_another_file_stops_with_one_line(tmp_path, capsys):
    """Lesson 06's run folder holds a file it did not write: one error line, exit 2, the file
    kept (it stops at once: its run is its first step; in this process, as lesson 02's refusal)."""
    foreign = tmp_path / "out" / "notes.txt"
    foreign.parent.mkdir(parents=True)
    foreign.write_text("mine")
    with pytest.raises(SystemExit) as stop:
        load_lesson("06_paper_experiment1").main(["--fast", "--out", str(tmp_path / "out")])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "notes.txt" in err[0], err
    assert foreign.read_text() == "mine"


@pytest.mark.slow       # these two run a part of the lesson before their run
@pytest.mark.parametrize("lesson, run", [("07_experiment2_and_faults", "fault"), ("08_dart_backend", "run")])
def test_a_lesson_whose_out_holds_another_file_stops_with_one_line(lesson, run, tmp_path):
    """The run folder a lesson writes holds a file it did not write: one error line, exit 2, the file kept
    (the lesson as a script: its second process is not left behind)."""
    if lesson.startswith("08"):
        pytest.importorskip("dartpy")
    foreign = tmp_path / "out" / run / "notes.txt"
    foreign.parent.mkdir(parents=True)
    foreign.write_text("mine")
    proc = subprocess.run([sys.executable, str(TUTORIALS / f"{lesson}.py"), "--fast", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=300, env=dict(os.environ, MPLBACKEND="Agg"))
    assert proc.returncode == 2, proc.stderr[-2000:]
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "notes.txt" in err[0], err
    assert foreign.read_text() == "mine"
