"""Grade a student's exercise file by its behaviour.

    python tutorials/exercises/grade.py EXERCISE FILE

EXERCISE is ex1 .. ex5; FILE is the student's copy of the exercise. Prints one line
per check and a closing ``N passed, M failed`` line; exits 0 when every check passes,
1 otherwise (2 if the file cannot be read).
"""

from __future__ import annotations

import importlib.util
import math
import sys
import traceback
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def load_student(path: Path):
    sys.path.insert(0, str(HERE))          # for _gap
    spec = importlib.util.spec_from_file_location(f"student_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# ------------------------------------------------------------------ the checks
def checks_ex1(m):
    from mmb_lite.control import cnn_cell

    def out_values():
        x = np.array([-3.0, -1.0, -0.2, 0.0, 0.4, 1.0, 7.0])
        assert np.allclose(m.output(x), cnn_cell.output(x)), "output() is not 0.5(|x+1|-|x-1|)"

    def derivative_random():
        rng = np.random.default_rng(0)
        for _ in range(200):
            x = rng.uniform(-3, 3, 2)
            p = dict(mu=rng.uniform(-1, 1), eps=rng.uniform(-0.5, 0.5), s=rng.uniform(0.1, 2),
                     i1=rng.uniform(-1, 1), i2=rng.uniform(-1, 1))
            assert np.allclose(m.derivative(x, **p), cnn_cell.derivative(x, **p)), f"wrong at x={x}, {p}"

    def oscillates():
        x = np.array([0.1, 0.1])
        xs = []
        for _ in range(6000):
            k1 = m.derivative(x)
            k2 = m.derivative(x + 0.01 * k1)
            x = x + 0.005 * (k1 + k2)
            xs.append(x[0])
        tail = np.array(xs[3000:])
        assert np.ptp(tail) > 1.0 and np.count_nonzero(np.diff(np.sign(tail)) > 0) >= 2, "no limit cycle"

    return [("output is piece-wise linear", out_values),
            ("derivative matches the cell equations on random cases", derivative_random),
            ("the checked parameter set oscillates", oscillates)]


def checks_ex2(m):
    from mmb_lite.learning.automata import lrp_update

    def random_cases():
        rng = np.random.default_rng(1)
        for _ in range(300):
            M = int(rng.integers(2, 12))
            p = rng.dirichlet(np.ones(M))
            k, ok = int(rng.integers(M)), bool(rng.integers(2))
            beta, gamma = rng.uniform(0.01, 0.99), rng.uniform(0, 0.99)
            got = m.lrp_update(p.copy(), k, ok, beta, gamma)
            assert np.allclose(got, lrp_update(p, k, ok, beta, gamma)), f"wrong for M={M}, k={k}, success={ok}"

    def distribution():
        p = np.full(8, 1 / 8)
        for k, ok in [(1, True), (1, False), (5, True), (3, False)] * 10:
            p = m.lrp_update(p, k, ok, 0.5, 0.6)
            assert np.all(p >= 0) and abs(p.sum() - 1) < 1e-9, "p is no longer a probability vector"

    def four_successes():
        p = np.full(8, 1 / 8)
        for _ in range(4):
            p = m.lrp_update(p, 5, True, 0.5, 0.6)
        assert p[5] > 0.9, "four successes from uniform should pass 0.9"

    def no_mutation():
        p = np.full(4, 0.25)
        m.lrp_update(p, 0, True, 0.5, 0.6)
        assert np.allclose(p, 0.25), "the input array was changed"

    return [("eqs. (2)-(3) on 300 random cases", random_cases),
            ("p stays a distribution", distribution),
            ("four successes pass 0.9", four_successes),
            ("the input is not modified", no_mutation)]


def checks_ex3(m):
    from mmb_lite.learning.reward import enumerate_instantiations

    def paper():
        units = ["I1", "I2", "1/I1", "1/I2"]
        got = {tuple(int(a) for a in r) for r in m.instantiations(units)}
        assert got == set(enumerate_instantiations(units)), f"got {sorted(got)}"

    def three():
        units = ["I1", "I2", "I3", "1/I1", "1/I2", "1/I3"]
        got = [tuple(r) for r in m.instantiations(units)]
        assert len(got) == 26 and len(set(got)) == 26, f"expected 26 distinct, got {len(got)}"

    def mixed():
        units = ["T", "1/I1", "I1"]
        got = {tuple(int(a) for a in r) for r in m.instantiations(units)}
        assert got == set(enumerate_instantiations(units)), f"got {sorted(got)}"

    return [("the paper's 8 instantiations", paper), ("three chemicals give 26", three),
            ("a unit without inverse, any order of units", mixed)]


def _train_and_reach(mm_factory, reward, field, bearings=(0, 90, 180, 270), seeds=6, need=2, need_total=0.5):
    """Train with the paper's protocol on the kinematic task from every bearing; the
    robot must reach the target in at least ``need`` of ``seeds`` runs per bearing and
    in ``need_total`` of all runs (a right reward reaches 60-90%, a wrong one 0%)."""
    from mmb_lite.toy import PursuitTask

    failures, total = [], 0
    for bearing in bearings:
        b = math.radians(bearing)
        target = (2.5 * math.cos(b), 2.5 * math.sin(b))
        reached = 0
        for seed in range(seeds):
            task = PursuitTask(target=target, rng=np.random.default_rng(100 + seed))
            mm = mm_factory(seed)
            sense = lambda: np.array([field(task)])  # noqa: E731
            task.reset((0, 0))
            mm.reset(first_input=sense())
            for _ in range(100):
                task.reset((0, 0))
                r = reward(task)
                for _ in range(4):
                    x = sense()
                    y, c = mm.act(x)
                    task.step(y)
                    r_new = reward(task)
                    mm.learn(x, c, y, r_new - r)
                    r = r_new
            task.reset((0, 0))
            best = task.distance()
            for _ in range(12):
                y, _ = mm.act(sense(), explore=False)
                task.step(y)
                best = min(best, task.distance())
            reached += best <= 1.0
        total += reached
        if reached < need:
            failures.append(f"{bearing} deg: {reached}/{seeds}")
    if total < need_total * seeds * len(bearings):
        failures.append(f"all bearings: {total}/{seeds * len(bearings)}")
    assert not failures, "the robot did not learn to reach the target: " + ", ".join(failures)


def checks_ex4(m):
    from mmb_lite.control.motor_map import MotorMap

    class StudentMap(MotorMap):
        def learn(self, x, c, y, delta_reward):
            return m.learn(self, np.asarray(x, dtype=float), c, y, delta_reward)

    def winner_only():
        mm = StudentMap(2, np.random.default_rng(0), input_init="random")
        before = mm.input_weights.copy(), mm.output_weights.copy()
        assert m.learn(mm, np.array([0.3, 0.6]), 4, 1.0, 5.0), "a large reward increase must be accepted"
        others = np.arange(12) != 4
        assert np.array_equal(before[0][others], mm.input_weights[others]), "a loser's input weight moved"
        assert np.allclose(mm.input_weights[4], before[0][4] + 0.5 * (np.array([0.3, 0.6]) - before[0][4]))

    def rejected():
        mm = StudentMap(1, np.random.default_rng(0))
        mm.reward_averages[:] = 10.0
        w = mm.output_weights.copy()
        assert not m.learn(mm, np.array([0.5]), 0, 1.0, 1.0), "a move below the average was accepted"
        assert np.array_equal(w, mm.output_weights)
        assert mm.reward_averages[0] == 10.0 + mm.reward_average_rate * (1.0 - 10.0), "average not updated"

    def reaches():
        def intensity(task):
            return task.intensity()
        _train_and_reach(lambda s: StudentMap(1, np.random.default_rng(s)),
                         lambda task: -1.0 / max(task.intensity(), 1e-3) ** 2, intensity)

    return [("winner-take-all update", winner_only), ("rejected moves leave the weights", rejected),
            ("the trained map reaches the target from four bearings", reaches)]


def checks_ex5(m):
    from mmb_lite.control.motor_map import MotorMap
    from mmb_lite.learning.reward import RewardSet, enumerate_instantiations

    def light(task):
        d2 = float(np.sum((task.position - task.target) ** 2))
        return 1.0 - 0.8 * math.exp(-d2 / (2 * 1.5 ** 2))

    def valid():
        units = list(m.UNITS)
        assert units and all(isinstance(u, str) for u in units), "UNITS must be a list of strings"
        assert {u[2:] if u.startswith("1/") else u for u in units} <= {"L"}, "only the light sensor L is useful here"
        assert tuple(m.CHOICE) in set(enumerate_instantiations(units)), "CHOICE is not a valid instantiation of UNITS"

    def reaches():
        rs = RewardSet(list(m.UNITS), intensity_floor=1e-3)
        k = rs.index(tuple(m.CHOICE))
        _train_and_reach(lambda s: MotorMap(1, np.random.default_rng(s)),
                         lambda task: rs.reward(k, {"L": light(task)}), light)

    return [("UNITS and CHOICE are a valid reward set", valid),
            ("your reward leads the robot to the shaded target", reaches)]


CHECKS = {"ex1": checks_ex1, "ex2": checks_ex2, "ex3": checks_ex3, "ex4": checks_ex4, "ex5": checks_ex5}


def grade(exercise: str, path: Path) -> tuple[int, int]:
    """Run the checks; print a line each; return (passed, failed)."""
    try:
        module = load_student(path)
    except Exception as exc:  # noqa: BLE001 - any error in the student's file is a failed grade
        print(f"FAIL  the file does not load: {type(exc).__name__}: {exc}")
        return 0, 1
    passed = failed = 0
    for name, check in CHECKS[exercise](module):
        try:
            check()
        except Exception as exc:  # noqa: BLE001
            failed += 1
            msg = str(exc) or type(exc).__name__
            if not isinstance(exc, AssertionError):
                msg = f"{type(exc).__name__}: {msg}"
                if "--verbose" in sys.argv:
                    traceback.print_exc()
            print(f"FAIL  {name}: {msg}")
        else:
            passed += 1
            print(f"PASS  {name}")
    return passed, failed


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = [a for a in argv if not a.startswith("--")]
    if len(args) != 2 or args[0] not in CHECKS:
        print(f"usage: grade.py {{{','.join(CHECKS)}}} FILE", file=sys.stderr)
        return 2
    path = Path(args[1])
    if not path.is_file():
        print(f"error: {path}: no such file", file=sys.stderr)
        return 2
    passed, failed = grade(args[0], path)
    print(f"{args[0]}: {passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
