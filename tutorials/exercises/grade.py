"""Grade exercise files by their behaviour — one student's file or a whole class.

    python tutorials/exercises/grade.py EXERCISE PATH [--csv FILE] [--feedback DIR] [--timeout S]

EXERCISE is ex1 .. ex5, or ``auto`` (read from each file's name: ``ex2_lrp.py`` -> ex2).
PATH is one file, or a folder of submissions: one ``.py`` file per student (the student
is the file's name) or one sub-folder per student (the student is the folder's name; the
exercise file inside is found by its ``exN`` prefix, or is the folder's only ``.py``).

One file: a ``PASS``/``FAIL`` line per check and ``exN: P passed, F failed``.
A folder: one line per student, a feedback file per student (``DIR/<student>.txt``,
default ``PATH-feedback/``) and a CSV with one row per student and exercise — student,
exercise, passed, failed, one column per check (``--csv FILE``, default
``DIR/grades.csv``).

How a file is judged. Each file runs in its own Python process with a time limit
(``--timeout``, default 20 s per exercise): an endless loop is a FAIL, a crash is a FAIL
with the last lines of its traceback, and neither stops the other students. Each check
compares the student's function with the equations on random cases with tolerances
(``np.allclose``), so any algebraically equal rewrite passes; a failing check names the
part that is wrong and prints one case with the expected and the actual value. A file
that imports mmb_lite (whose implementation of every graded function would pass) fails
with a message saying so.

Exit code: 0 if every student passed every check, 1 otherwise, 2 for bad arguments
(one ``error:`` line).
"""

from __future__ import annotations

import argparse
import ast
import csv
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
EXERCISES = ("ex1", "ex2", "ex3", "ex4", "ex5")
GRADED = {"ex1": ("output", "derivative"), "ex2": ("lrp_update",), "ex3": ("instantiations",),
          "ex4": ("learn",), "ex5": ("UNITS", "CHOICE")}
DEFAULT_TIMEOUT_S = 20.0


class CheckFailed(AssertionError):
    """A check's verdict: what is wrong, and one case that shows it."""

    def __init__(self, what: str, case: str | None = None, expected=None, got=None):
        lines = [what]
        if case is not None:
            lines.append(f"case: {case}")
        if expected is not None or got is not None:
            lines.append(f"expected: {_short(expected)}")
            lines.append(f"got:      {_short(got)}")
        super().__init__("\n".join(lines))


def _short(v) -> str:
    if isinstance(v, np.ndarray):
        v = np.round(v, 6).tolist()
    elif isinstance(v, float):
        v = round(v, 9)
    s = repr(v)
    return s if len(s) < 300 else s[:300] + " ..."


def _wrap(a):
    return (np.asarray(a, dtype=float) + np.pi) % (2 * np.pi) - np.pi


# ------------------------------------------------------------------ ex1: the CNN cell
def _ref_output(x):
    x = np.asarray(x, dtype=float)
    return 0.5 * (np.abs(x + 1.0) - np.abs(x - 1.0))


def _ref_derivative(x, mu, eps, s, i1, i2):
    y = _ref_output(x)
    return np.array([-x[0] + (1 + mu + eps) * y[0] - s * y[1] + i1,
                     -x[1] + s * y[0] + (1 + mu - eps) * y[1] + i2])


def checks_ex1(m):
    def out_values():
        rng = np.random.default_rng(0)
        for x in [np.array([-3.0, -1.0, -0.2, 0.0, 0.4, 1.0, 7.0]), rng.uniform(-4, 4, 50)]:
            got = np.asarray(m.output(x), dtype=float)
            if got.shape != x.shape or not np.allclose(got, _ref_output(x)):
                raise CheckFailed("output() is not 0.5(|x+1| - |x-1|) elementwise", f"x = {_short(x)}",
                                  _ref_output(x), got)

    def derivative_random():
        rng = np.random.default_rng(1)
        for _ in range(200):
            x = rng.uniform(-3, 3, 2)
            p = dict(mu=rng.uniform(-1, 1), eps=rng.uniform(-0.5, 0.5), s=rng.uniform(0.1, 2),
                     i1=rng.uniform(-1, 1), i2=rng.uniform(-1, 1))
            want = _ref_derivative(x, **p)
            got = np.asarray(m.derivative(x, **p), dtype=float)
            if got.shape != (2,) or not np.allclose(got, want):
                part = "x1'" if got.shape == (2,) and not np.isclose(got[0], want[0]) else "x2'"
                raise CheckFailed(f"the derivative is wrong ({part})",
                                  f"x = {_short(x)}, " + ", ".join(f"{k} = {v:.3f}" for k, v in p.items()),
                                  want, got)

    def oscillates():
        x = np.array([0.1, 0.1])
        xs = []
        for _ in range(6000):          # Heun steps of 0.01 cell time units
            k1 = np.asarray(m.derivative(x), dtype=float)
            k2 = np.asarray(m.derivative(x + 0.01 * k1), dtype=float)
            x = x + 0.005 * (k1 + k2)
            xs.append(x[0])
        tail = np.array(xs[3000:])
        if not (np.ptp(tail) > 1.0 and np.count_nonzero(np.diff(np.sign(tail)) > 0) >= 2):
            raise CheckFailed("with the default parameters (mu = 0.5, i1 = -0.3, i2 = 0.3) the cell "
                              f"does not oscillate: x1 spans {np.ptp(tail):.3f} over the last 30 time units")

    return [("output is piece-wise linear", out_values),
            ("derivative matches the cell equations on random cases", derivative_random),
            ("the checked parameter set oscillates", oscillates)]


# ------------------------------------------------------------------ ex2: L_R-P
def _ref_lrp(p, k, success, beta, gamma):
    """The reference: mmb-lite's own eqs. (2)-(3) (the grader may import what a student may not)."""
    from mmb_lite.learning.automata import lrp_update

    return lrp_update(p, k, success, beta, gamma)


def checks_ex2(m):
    def random_cases(success: bool):
        def check():
            rng = np.random.default_rng(2 + success)
            for _ in range(300):
                M = int(rng.integers(2, 12))
                p = rng.dirichlet(np.ones(M))
                k = int(rng.integers(M))
                beta, gamma = rng.uniform(0.01, 0.99), rng.uniform(0.0, 0.99)
                got = np.asarray(m.lrp_update(p.copy(), k, success, beta, gamma), dtype=float)
                want = _ref_lrp(p, k, success, beta, gamma)
                if got.shape != want.shape or not np.allclose(got, want):
                    wrong = "p_k" if got.shape == want.shape and not np.isclose(got[k], want[k]) else "p_l (l != k)"
                    raise CheckFailed(f"eq. ({'2' if success else '3'}) is wrong for {wrong}",
                                      f"p = {_short(p)}, k = {k}, success = {success}, "
                                      f"beta = {beta:.3f}, gamma = {gamma:.3f}", want, got)
        return check

    def distribution():
        p = np.full(8, 1 / 8)
        for k, ok in [(1, True), (1, False), (5, True), (3, False)] * 10:
            p = np.asarray(m.lrp_update(p, k, ok, 0.5, 0.6), dtype=float)
            if not (np.all(p >= 0) and math.isclose(p.sum(), 1.0, abs_tol=1e-9)):
                raise CheckFailed("p is no longer a probability vector", f"after k = {k}, success = {ok}",
                                  "p >= 0, sum 1", p)

    def four_successes():
        p = np.full(8, 1 / 8)
        for _ in range(4):
            p = np.asarray(m.lrp_update(p, 5, True, 0.5, 0.6), dtype=float)
        if not p[5] > 0.9:
            raise CheckFailed("four successes of k = 5 from uniform p should pass 0.9", "beta = 0.5",
                              "p_5 > 0.9", float(p[5]))

    def no_mutation():
        p = np.full(4, 0.25)
        m.lrp_update(p, 0, True, 0.5, 0.6)
        if not np.allclose(p, 0.25):
            raise CheckFailed("the input array p was changed (return a new array)", None, [0.25] * 4, p)

    return [("eq. (2), success, on 300 random cases", random_cases(True)),
            ("eq. (3), failure, on 300 random cases", random_cases(False)),
            ("p stays a distribution", distribution),
            ("four successes pass 0.9", four_successes),
            ("the input is not modified", no_mutation)]


# ------------------------------------------------------------------ ex3: exclusivity
def _ref_instantiations(units):
    import itertools

    chem = [u[2:] if u.startswith("1/") else u for u in units]
    out = set()
    for a in itertools.product((0, 1), repeat=len(units)):
        used = [c for c, v in zip(chem, a) if v]
        if used and len(used) == len(set(used)):
            out.add(a)
    return out


def checks_ex3(m):
    def same_set(units):
        def check():
            got_list = [tuple(int(a) for a in r) for r in m.instantiations(list(units))]
            got, want = set(got_list), _ref_instantiations(units)
            if len(got_list) != len(got):
                raise CheckFailed("an instantiation is listed twice", f"units = {units}", sorted(want), got_list)
            if got != want:
                missing, extra = sorted(want - got), sorted(got - want)
                raise CheckFailed(f"{len(missing)} missing and {len(extra)} not allowed",
                                  f"units = {units}; missing {missing[:4]}; not allowed {extra[:4]}",
                                  len(want), len(got))
        return check

    return [("the paper's 8 instantiations", same_set(["I1", "I2", "1/I1", "1/I2"])),
            ("three chemicals give 26", same_set(["I1", "I2", "I3", "1/I1", "1/I2", "1/I3"])),
            ("a unit without inverse, any order of units", same_set(["T", "1/I1", "I1"]))]


# ------------------------------------------------------------------ ex4: the Motor Map rule
class BareMap:
    """What ``learn`` may touch: the map's arrays and its parameters, nothing else."""

    def __init__(self, rng, n=None, d=None):
        n = int(rng.integers(3, 15)) if n is None else n
        d = int(rng.integers(1, 4)) if d is None else d
        self.input_weights = rng.uniform(0, 1, (n, d))
        self.output_weights = rng.uniform(-np.pi, np.pi, n)
        self.amplitudes = rng.uniform(0.02, 1.0, n)
        self.reward_averages = rng.normal(0, 1, n)
        self.learning_rate = rng.uniform(0.05, 0.95)
        self.amplitude_decay = rng.uniform(0.01, 0.5)
        self.learning_threshold = rng.uniform(0.0, 0.05)
        self.reward_average_rate = rng.uniform(0.05, 0.9)

    def arrays(self):
        return {k: np.array(getattr(self, k), dtype=float, copy=True)
                for k in ("input_weights", "output_weights", "amplitudes", "reward_averages")}

    def params(self) -> str:
        return (f"eta = {self.learning_rate:.3f}, lambda = {self.amplitude_decay:.3f}, "
                f"a = {self.learning_threshold:.4f}, rho = {self.reward_average_rate:.3f}")


def _ref_learn(mm: BareMap, before: dict, x, c, y, dr):
    """The expected arrays after one step of the rule of ex4_motor_map.py."""
    want = {k: v.copy() for k, v in before.items()}
    accepted = dr > before["reward_averages"][c]
    if accepted:
        eta = mm.learning_rate
        want["input_weights"][c] += eta * (x - before["input_weights"][c])
        v = before["output_weights"][c]
        want["output_weights"][c] = v + eta * _wrap(y - v)
        want["amplitudes"][c] += mm.amplitude_decay * (mm.learning_threshold - before["amplitudes"][c])
    want["reward_averages"][c] += mm.reward_average_rate * (dr - before["reward_averages"][c])
    return bool(accepted), want


def _ex4_cases(seed: int, accepted: bool | None, n: int = 300):
    """Random (map, x, c, y, dR) cases; ``accepted`` forces dR above / below the average."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        mm = BareMap(rng)
        c = int(rng.integers(len(mm.output_weights)))
        x = rng.uniform(0, 1, mm.input_weights.shape[1])
        # headings across the +-pi seam half of the time, so the wrap matters
        y = float(_wrap(mm.output_weights[c] + rng.choice([-1, 1]) * rng.uniform(0, np.pi)))
        b = mm.reward_averages[c]
        if accepted is None:
            dr = float(b + rng.normal(0, 1))
        else:
            dr = float(b + (1 if accepted else -1) * rng.uniform(0.01, 3))
        yield mm, x, c, y, dr


def checks_ex4(m):
    def part(name: str, key: str, accepted: bool | None, seed: int, angle: bool = False):
        def check():
            for mm, x, c, y, dr in _ex4_cases(seed, accepted):
                before = mm.arrays()
                m.learn(mm, x.copy(), c, y, dr)
                got = mm.arrays()[key]
                _, want = _ref_learn(mm, before, x, c, y, dr)
                diff = _wrap(got - want[key]) if angle else got - want[key]
                if got.shape != want[key].shape or not np.allclose(diff, 0.0, atol=1e-9):
                    who = ("the winner" if got.shape == want[key].shape and not np.allclose(diff[c], 0, atol=1e-9)
                           else "a neuron that did not win")
                    raise CheckFailed(f"{name}: wrong for {who}",
                                      f"winner c = {c}, x = {_short(x)}, y = {y:.4f}, dR = {dr:.4f}, "
                                      f"b_c before = {before['reward_averages'][c]:.4f}, {mm.params()}; "
                                      f"{key}[{c}] before = {_short(before[key][c])}",
                                      want[key][c], got[c] if got.shape == want[key].shape else got)
        return check

    def acceptance():
        for mm, x, c, y, dr in _ex4_cases(9, None):
            b = mm.reward_averages[c]
            got = m.learn(mm, x.copy(), c, y, dr)
            if bool(got) != bool(dr > b) or not isinstance(got, (bool, np.bool_)):
                raise CheckFailed("learn() must return True exactly when dR > b_c (a bool)",
                                  f"dR = {dr:.4f}, b_c = {b:.4f}", bool(dr > b), got)

    def rejected_leaves_weights():
        for mm, x, c, y, dr in _ex4_cases(10, False, n=200):
            before = mm.arrays()
            m.learn(mm, x.copy(), c, y, dr)
            after = mm.arrays()
            for key in ("input_weights", "output_weights", "amplitudes"):
                if not np.allclose(after[key], before[key]):
                    raise CheckFailed(f"a rejected move (dR <= b_c) changed {key}",
                                      f"dR = {dr:.4f}, b_c = {before['reward_averages'][c]:.4f}",
                                      before[key], after[key])

    def reaches():
        from mmb_lite.control.motor_map import MotorMap
        from mmb_lite.world.kinematic import inverse_intensity_reward

        class StudentMap(MotorMap):
            def learn(self, x, c, y, delta_reward):
                return bool(m.learn(self, np.asarray(x, dtype=float), c, y, delta_reward))

        _train_and_reach(lambda s: StudentMap(1, np.random.default_rng(s)),
                         inverse_intensity_reward, lambda task: task.intensity())

    return [("winner's input weight w_c <- w_c + eta (x - w_c); others unchanged",
             part("input weight", "input_weights", True, 4)),
            ("winner's output weight v_c <- v_c + eta wrap(y - v_c)",
             part("output weight", "output_weights", True, 5, angle=True)),
            ("winner's amplitude sigma_c <- sigma_c + lambda (a - sigma_c)",
             part("amplitude", "amplitudes", True, 6)),
            ("running average b_c <- b_c + rho (dR - b_c), accepted or not",
             part("running average", "reward_averages", None, 7)),
            ("acceptance: True exactly when dR > b_c", acceptance),
            ("a rejected move leaves w, v, sigma unchanged", rejected_leaves_weights),
            ("the trained map reaches the target from four bearings", reaches)]


def _reach_counts(mm_factory, reward, field, bearings=(0, 90, 180, 270), seeds=6) -> dict:
    """Per bearing, in how many of ``seeds`` runs the trained map reaches the target.

    Each run trains with the paper's protocol (:func:`mmb_lite.training.train`, 100 epochs
    x 4 decisions) on the kinematic task sensing ``field(task)``, with ``reward(reading)``
    of that reading; then :func:`mmb_lite.training.evaluate` takes 12 greedy strides and
    the run reaches the target if it came within 1 m of it.
    """
    from mmb_lite import training
    from mmb_lite.world.kinematic import KinematicPursuit

    class FieldPursuit(KinematicPursuit):
        """The kinematic task sensing the exercise's field; the map's input is the reading."""

        def sense(self) -> float:
            return field(self)

        def inputs(self, reading: float) -> np.ndarray:
            return np.array([reading])

    counts = {}
    for bearing in bearings:
        b = math.radians(bearing)
        target = (2.5 * math.cos(b), 2.5 * math.sin(b))
        counts[bearing] = 0
        for seed in range(seeds):
            task = FieldPursuit(target=target, rng=np.random.default_rng(100 + seed))
            mm = mm_factory(seed)
            training.train(mm, task, (0, 0), reward=reward)
            training.evaluate(mm, task, (0, 0), max_decisions=12)
            counts[bearing] += bool(task.distances().min() <= 1.0)
    return counts


def _train_and_reach(mm_factory, reward, field, bearings=(0, 90, 180, 270), seeds=6, need=2, need_total=0.5):
    """The robot must reach the target (:func:`_reach_counts`) in at least ``need`` of
    ``seeds`` runs per bearing and in ``need_total`` of all runs (a right reward reaches
    60-90%, a wrong one 0%)."""
    counts = _reach_counts(mm_factory, reward, field, bearings, seeds)
    failures = [f"{bearing} deg: {n}/{seeds}" for bearing, n in counts.items() if n < need]
    total = sum(counts.values())
    if total < need_total * seeds * len(bearings):
        failures.append(f"all bearings: {total}/{seeds * len(bearings)}")
    if failures:
        raise CheckFailed("the robot did not learn to reach the target (runs within 1 m after 12 greedy "
                          "strides): " + ", ".join(failures))


# ------------------------------------------------------------------ ex5: reward design
def checks_ex5(m):
    def light(task):
        d2 = float(np.sum((task.position - task.target) ** 2))
        return 1.0 - 0.8 * math.exp(-d2 / (2 * 1.5 ** 2))

    def valid():
        units = list(m.UNITS)
        if not units or not all(isinstance(u, str) for u in units):
            raise CheckFailed("UNITS must be a non-empty list of strings", None, '["...", ...]', units)
        if not {u[2:] if u.startswith("1/") else u for u in units} <= {"L"}:
            raise CheckFailed("only the light sensor L is useful here", None, 'units of "L"', units)
        choice = tuple(int(a) for a in m.CHOICE)
        if choice not in _ref_instantiations(units):
            raise CheckFailed("CHOICE is not a valid instantiation of UNITS (one 0/1 per unit, not all 0, "
                              "not a unit with its inverse)", f"UNITS = {units}",
                              sorted(_ref_instantiations(units)), choice)

    def reaches():
        from mmb_lite.control.motor_map import MotorMap
        from mmb_lite.learning.reward import RewardSet

        rs = RewardSet(list(m.UNITS), intensity_floor=1e-3)
        k = rs.index(tuple(int(a) for a in m.CHOICE))
        _train_and_reach(lambda s: MotorMap(1, np.random.default_rng(s)),
                         lambda reading: rs.reward(k, {"L": reading}), light)

    return [("UNITS and CHOICE are a valid reward set", valid),
            ("your reward leads the robot to the shaded target", reaches)]


CHECKS = {"ex1": checks_ex1, "ex2": checks_ex2, "ex3": checks_ex3, "ex4": checks_ex4, "ex5": checks_ex5}


# ------------------------------------------------------------------ one file, in a child process
def uses_mmb_lite(source: str) -> str | None:
    """The first line of ``source`` that imports mmb_lite (or reaches it dynamically), or None."""
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return None                          # the load reports it
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            names = [node.value] if re.match(r"mmb_lite(\.|$)", node.value) else []
        if any(n == "mmb_lite" or n.startswith("mmb_lite.") for n in names):
            return f"line {node.lineno}: {ast.get_source_segment(source, node) or 'mmb_lite'}"
    return None


def _traceback_excerpt(exc: BaseException, path: Path, lines: int = 6) -> str:
    """The student's frames of a traceback and the error, at most ``lines`` lines."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if Path(f.filename) == path] or \
        traceback.extract_tb(exc.__traceback__)[-1:]
    out = [f"  {path.name}, line {f.lineno}, in {f.name}: {(f.line or '').strip()}" for f in frames[-(lines - 1):]]
    out.append(f"  {type(exc).__name__}: {exc}")
    return "\n".join(out)


def run_checks(exercise: str, path: Path) -> list[dict]:
    """Load the student's file and run every check in this process; a list of verdicts."""
    import importlib.util

    path = path.resolve()
    source = path.read_text(encoding="utf-8", errors="replace")
    names = [name for name, _ in CHECKS[exercise](None)]
    where = uses_mmb_lite(source)
    if where:
        msg = (f"the file imports mmb_lite ({where}): mmb_lite's own implementation would pass every "
               "check; write the graded code yourself")
        return [{"check": n, "passed": False, "message": msg} for n in names]
    sys.path[:0] = [str(HERE), str(path.parent)]          # for _gap and the student's own helpers
    try:
        spec = importlib.util.spec_from_file_location(f"student_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        for name in GRADED[exercise]:
            obj = getattr(module, name)
            if (getattr(obj, "__module__", "") or "").startswith("mmb_lite"):
                raise ImportError(f"{name} is mmb_lite's own implementation; write it yourself")
    except BaseException as exc:  # noqa: BLE001 - any error in the student's file is a failed grade
        msg = "the file does not load:\n" + _traceback_excerpt(exc, path)
        return [{"check": n, "passed": False, "message": msg} for n in names]
    verdicts = []
    for name, check in CHECKS[exercise](module):
        try:
            check()
        except CheckFailed as exc:
            verdicts.append({"check": name, "passed": False, "message": str(exc)})
        except BaseException as exc:  # noqa: BLE001
            verdicts.append({"check": name, "passed": False,
                             "message": "your code raised an error:\n" + _traceback_excerpt(exc, path)})
        else:
            verdicts.append({"check": name, "passed": True, "message": ""})
    return verdicts


# ------------------------------------------------------------------ the parent: files, folders, CSV
@dataclass
class Grade:
    student: str
    exercise: str
    path: Path | None
    verdicts: list[dict] = field(default_factory=list)
    note: str = ""                  # why the file could not be graded at all

    @property
    def passed(self) -> int:
        return sum(v["passed"] for v in self.verdicts)

    @property
    def failed(self) -> int:
        return len(self.verdicts) - self.passed if self.verdicts else 1

    def report(self) -> str:
        lines = []
        if self.note:
            lines.append(f"FAIL  {self.note}")
        for v in self.verdicts:
            if v["passed"]:
                lines.append(f"PASS  {v['check']}")
            else:
                msg = v["message"].replace("\n", "\n      ")
                lines.append(f"FAIL  {v['check']}: {msg}")
        lines.append(f"{self.exercise}: {self.passed} passed, {self.failed} failed")
        return "\n".join(lines)


def grade_file(exercise: str, path: Path, student: str | None = None,
               timeout: float = DEFAULT_TIMEOUT_S) -> Grade:
    """Grade one file in a child process with a time limit."""
    path = Path(path)
    g = Grade(student or path.stem, exercise, path)
    names = [name for name, _ in CHECKS[exercise](None)]
    with tempfile.TemporaryDirectory(prefix="grade-") as tmp:
        result = Path(tmp) / "verdicts.json"
        cmd = [sys.executable, str(Path(__file__).resolve()), "--child", exercise, str(path.resolve()), str(result)]
        env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", MPLBACKEND="Agg")
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=tmp, env=env,
                                  stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            g.verdicts = [{"check": n, "passed": False,
                           "message": f"no result within the time limit of {timeout:g} s (an endless loop?)"}
                          for n in names]
            return g
        if proc.returncode == 0 and result.is_file():
            g.verdicts = json.loads(result.read_text())
        else:
            tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-6:])
            g.verdicts = [{"check": n, "passed": False,
                           "message": f"the grading process ended with exit code {proc.returncode}:\n{tail}"}
                          for n in names]
    return g


def exercise_of(path: Path) -> str | None:
    """``ex2_lrp.py`` -> ``ex2`` (None when the name does not tell)."""
    m = re.match(r"(ex\d+)", path.name.lower())
    return m.group(1) if m and m.group(1) in CHECKS else None


def submissions(exercise: str, folder: Path) -> list[tuple[str, str | None, Path | None, str]]:
    """(student, exercise, file, note) for every submission in a class folder."""
    out = []
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith((".", "_")) or entry.name == "__pycache__":
            continue
        if entry.is_file() and entry.suffix == ".py":
            ex = exercise_of(entry) if exercise == "auto" else exercise
            out.append((entry.stem, ex, entry, "" if ex else "cannot tell the exercise from the file name"))
        elif entry.is_dir():
            files = sorted(p for p in entry.rglob("*.py") if not p.name.startswith("_") and "__pycache__" not in p.parts)
            if exercise == "auto":
                found = [(exercise_of(p), p) for p in files if exercise_of(p)]
                if not found:
                    out.append((entry.name, None, None, "no exN_*.py file in the folder"))
                for ex, p in found:
                    out.append((entry.name, ex, p, ""))
            else:
                named = [p for p in files if exercise_of(p) == exercise]
                pick = named[:1] or (files if len(files) == 1 else [])
                out.append((entry.name, exercise, pick[0] if pick else None,
                            "" if pick else f"no {exercise}_*.py file in the folder"))
    return out


def write_csv(grades: list[Grade], path: Path) -> None:
    checks: list[str] = []
    for g in grades:
        for v in g.verdicts:
            if v["check"] not in checks:
                checks.append(v["check"])
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["student", "exercise", "passed", "failed", *checks])
        for g in grades:
            res = {v["check"]: "PASS" if v["passed"] else "FAIL" for v in g.verdicts}
            w.writerow([g.student, g.exercise or "", g.passed, g.failed, *(res.get(c, "") for c in checks)])
    os.replace(tmp, path)


def grade_folder(exercise: str, folder: Path, feedback: Path, csv_path: Path,
                 timeout: float = DEFAULT_TIMEOUT_S) -> list[Grade]:
    grades = []
    feedback.mkdir(parents=True, exist_ok=True)
    for student, ex, path, note in submissions(exercise, folder):
        if ex is None or path is None:
            g = Grade(student, ex or "?", path, note=note)
        else:
            g = grade_file(ex, path, student, timeout)
        grades.append(g)
        name = student if exercise != "auto" or ex is None else f"{student}-{ex}"
        (feedback / f"{name}.txt").write_text(f"{student}: {ex or '?'} ({path.name if path else 'no file'})\n\n"
                                              + g.report() + "\n", encoding="utf-8")
        print(f"{student:<24} {ex or '?':<4} {g.passed} passed, {g.failed} failed", flush=True)
    write_csv(grades, csv_path)
    return grades


def _error(msg: str) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return 2


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["--child"]:                        # the child process of grade_file
        _, exercise, path, result = argv
        verdicts = run_checks(exercise, Path(path))
        Path(result).write_text(json.dumps(verdicts))
        return 0
    ap = argparse.ArgumentParser(prog="grade.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("exercise", help="ex1 .. ex5, or auto (from each file's name)")
    ap.add_argument("path", help="a student's file, or a folder of submissions")
    ap.add_argument("--csv", help="CSV of a folder's grades (default FEEDBACK/grades.csv)")
    ap.add_argument("--feedback", help="folder for one feedback file per student (default PATH-feedback)")
    ap.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S,
                    help=f"seconds per exercise and student (default {DEFAULT_TIMEOUT_S:g})")
    args = ap.parse_args(argv)
    if args.exercise not in CHECKS and args.exercise != "auto":
        return _error(f"EXERCISE: expected one of {', '.join(CHECKS)} or auto, got {args.exercise!r}")
    if not args.timeout > 0:
        return _error(f"--timeout: expected a positive number of seconds, got {args.timeout}")
    path = Path(args.path)
    if path.is_file():
        ex = exercise_of(path) if args.exercise == "auto" else args.exercise
        if ex is None:
            return _error(f"{path}: cannot tell the exercise from the file name (expected exN_...py); name it")
        g = grade_file(ex, path, timeout=args.timeout)
        print(g.report())
        if args.csv:
            write_csv([g], Path(args.csv))
        return 0 if g.failed == 0 else 1
    if not path.is_dir():
        return _error(f"{path}: no such file or folder")
    feedback = Path(args.feedback) if args.feedback else path.parent / f"{path.name}-feedback"
    csv_path = Path(args.csv) if args.csv else feedback / "grades.csv"
    grades = grade_folder(args.exercise, path, feedback, csv_path, args.timeout)
    if not grades:
        return _error(f"{path}: no submissions in the folder")
    perfect = sum(g.failed == 0 for g in grades)
    print(f"{perfect} of {len(grades)} submissions passed every check; feedback in {feedback}, grades in {csv_path}")
    return 0 if perfect == len(grades) else 1


if __name__ == "__main__":
    raise SystemExit(main())
