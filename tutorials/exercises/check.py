"""Check your own exercise file before you hand it in.

    python tutorials/exercises/check.py EXERCISE FILE      e.g.  check.py ex2 tutorials/exercises/ex2_lrp.py

EXERCISE is ex1 .. ex5 (or ``auto``: from the file's name, ``ex2_lrp.py`` -> ex2). Two
kinds of check run on your functions:

* **public test vectors** — inputs and the expected outputs, stored as data in
  ``public_vectors.json`` beside this file (no reference code);
* **property checks** — what any right answer does: p stays a probability vector, four
  successes pass 0.9, the input array is not changed, the cell oscillates, the trained
  robot reaches its target, ...

Every failure names the part that is wrong and shows one case where the expected and your
value differ. The teacher's grader runs these same checks and adds hidden random cases,
so passing here is necessary, not sufficient.

Floating point: values are compared within 1000 units in the last place of the
precision your function computes in (float64, or float32 if it returns float32 arrays),
relative to the size of the values, so any algebraically equal rewrite passes.

Exit code: 0 if every check passed, 1 otherwise, 2 for bad arguments.

(For the teacher: one file of some 500 lines on purpose. It is the student's self-check, one
script the student pack ships beside the exercises and a student runs by its path; the
grader imports its tolerances and property checks from here, so the two agree.)
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import re
import sys
import traceback
import types
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
VECTORS = HERE / "public_vectors.json"
EXERCISES = ("ex1", "ex2", "ex3", "ex4", "ex5")
TOL_ULPS = 1000
MAP_ARRAYS = ("input_weights", "output_weights", "amplitudes", "reward_averages")
MAP_PARAMS = ("learning_rate", "amplitude_decay", "learning_threshold", "reward_average_rate")


# ------------------------------------------------------------------ verdicts and tolerances
class CheckFailed(AssertionError):
    """A check's verdict: what is wrong, and one case where expected and actual differ."""

    def __init__(self, what: str, case: str | None = None, expected=None, got=None):
        lines = [what]
        if case is not None:
            lines.append(f"case: {case}")
        if expected is not None or got is not None:
            e, g = show_pair(expected, got)
            lines += [f"expected: {e}", f"got:      {g}"]
        super().__init__("\n".join(lines))


def show(v, digits: int = 6) -> str:
    """A short text of a value (floats to ``digits`` significant digits)."""
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.{digits}g}"
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        inner = ", ".join(show(x, digits) for x in v[:12]) + (", ..." if len(v) > 12 else "")
        return f"[{inner}]" if isinstance(v, list) else f"({inner}{',' if len(v) == 1 else ''})"
    s = v if isinstance(v, str) else repr(v)
    return s if len(s) < 300 else s[:300] + " ..."


def show_pair(expected, got) -> tuple[str, str]:
    """``expected`` and ``got`` as text, with enough digits that different values read differently."""
    for digits in (6, 9, 12, 17):
        e, g = show(expected, digits), show(got, digits)
        if e != g:
            break
    return e, g


def _floats(v):
    if isinstance(v, np.ndarray) and v.dtype.kind == "f":
        yield v.dtype
    elif isinstance(v, np.floating):
        yield v.dtype
    elif isinstance(v, float):
        yield np.dtype(float)
    elif isinstance(v, (list, tuple)):
        for x in v:
            yield from _floats(x)
    elif isinstance(v, types.SimpleNamespace):
        for x in vars(v).values():
            yield from _floats(x)


def eps_of(*values) -> float:
    """Machine epsilon of the least precise float among ``values`` (float32 at the least precise)."""
    eps = [float(np.finfo(d).eps) for v in values for d in _floats(v)]
    return min(max(eps, default=float(np.finfo(float).eps)), float(np.finfo(np.float32).eps))


def first_difference(want, got, *, scale: float = 1.0, angle: bool = False):
    """``None`` if ``got`` equals ``want`` within the tolerance, else ``(index, want_i, got_i)``.

    Tolerance: ``TOL_ULPS * eps * max(1, |want_i|, scale)`` with ``eps`` the precision of
    ``got`` (:func:`eps_of`); ``angle`` compares modulo 2 pi. A shape mismatch is index ``()``.
    """
    w = np.asarray(want, dtype=float)
    try:
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return (), want, got
    if g.shape != w.shape:
        return (), f"shape {w.shape}", f"shape {g.shape}" if g.ndim else show(got)
    d = np.abs((g - w + np.pi) % (2 * np.pi) - np.pi) if angle else np.abs(g - w)
    tol = TOL_ULPS * eps_of(got) * np.maximum(np.maximum(1.0, np.abs(w)), scale)
    bad = ~(d <= tol)                       # NaN counts as different
    if not bad.any():
        return None
    i = tuple(int(a) for a in np.argwhere(bad)[0]) if w.ndim else ()
    return i, w[i] if w.ndim else float(w), g[i] if w.ndim else float(g)


def where(i) -> str:
    return "" if i == () else f"[{', '.join(map(str, i))}]"


# ------------------------------------------------------------------ a student's file, here
class LocalStudent:
    """Your file, loaded in this process: ``call(name, *args) -> (result, args after the call)``."""

    def __init__(self, module):
        self.module = module

    def call(self, name: str, *args):
        args = [copy.deepcopy(a) for a in args]
        return getattr(self.module, name)(*args), args

    def map(self, name: str, calls):
        return [self.call(name, *args) for args in calls]

    def get(self, name: str):
        return getattr(self.module, name)


def as_map(mm) -> types.SimpleNamespace:
    """The arrays and parameters of a Motor Map, as the plain object ``learn`` receives."""
    return types.SimpleNamespace(**{k: np.array(getattr(mm, k), dtype=float) for k in MAP_ARRAYS},
                                 **{k: float(getattr(mm, k)) for k in MAP_PARAMS})


# ------------------------------------------------------------------ public test vectors
def vectors(exercise: str) -> dict:
    from_file = json.loads(VECTORS.read_text(encoding="utf-8"))[exercise]
    return {name: [_decode(case) for case in cases] for name, cases in from_file.items()}


def _decode(v):
    if isinstance(v, list):
        return [_decode(x) for x in v]
    if isinstance(v, dict):
        if "__nd__" in v:
            return np.array(v["__nd__"], dtype=v["dtype"]).reshape(v["shape"])
        if "__tuple__" in v:
            return tuple(_decode(x) for x in v["__tuple__"])
        if "__ns__" in v:
            return types.SimpleNamespace(**{k: _decode(x) for k, x in v["__ns__"].items()})
        return {k: _decode(x) for k, x in v.items()}
    return v


def _case_text(args) -> str:
    parts = []
    for a in args:
        if isinstance(a, types.SimpleNamespace):
            parts.append("mm(" + ", ".join(f"{k} = {show(v, 4)}" for k, v in vars(a).items()) + ")")
        else:
            parts.append(show(a, 6))
    return ", ".join(parts)


def compare_case(name: str, case: dict, result, after, scale: float = 1.0) -> None:
    """Raise :class:`CheckFailed` unless one call's result (and changed arguments) match ``case``."""
    args, want = case["args"], case["result"]
    text = f"{name}({_case_text(args)})"
    if name == "instantiations":
        compare_sets(args[0], want, result)
        return
    if name == "learn":
        if not isinstance(result, (bool, np.bool_)) or bool(result) != bool(want):
            raise CheckFailed("learn() must return True exactly when dR > b_c (a bool)", text, bool(want), result)
        for key in MAP_ARRAYS:
            diff = first_difference(getattr(case["mm_after"], key), getattr(after[0], key, None),
                                    angle=key == "output_weights", scale=math.pi if key == "output_weights" else 1)
            if diff:
                raise CheckFailed(f"mm.{key}{where(diff[0])} is wrong after learn()", text, diff[1], diff[2])
        return
    diff = first_difference(want, result, scale=scale)
    if diff:
        raise CheckFailed(f"{name}() returns a wrong value{' at ' + where(diff[0]) if diff[0] != () else ''}",
                          text, diff[1], diff[2])


def compare_sets(units, want, got_rows) -> None:
    try:
        got_list = [tuple(int(a) for a in r) for r in got_rows]
    except (TypeError, ValueError):
        raise CheckFailed("instantiations() must return a list of 0/1 tuples", f"units = {units}",
                          "a list of tuples", got_rows) from None
    got, want = set(got_list), {tuple(w) for w in want}
    if len(got_list) != len(got):
        twice = next(r for r in got_list if got_list.count(r) > 1)
        raise CheckFailed("an instantiation is listed twice", f"units = {units}", f"{twice} once",
                          f"{twice} {got_list.count(twice)} times")
    if got != want:
        missing, extra = sorted(want - got), sorted(got - want)
        raise CheckFailed(f"{len(missing)} missing and {len(extra)} not allowed",
                          f"units = {units}; missing {missing[:4]}; not allowed {extra[:4]}",
                          f"{len(want)} instantiations", f"{len(got)} instantiations")


def public_vectors(exercise: str):
    def check(student, rng=None):
        for name, cases in vectors(exercise).items():
            if name in ("UNITS", "CHOICE"):
                continue
            for case, (result, after) in zip(cases, student.map(name, [c["args"] for c in cases])):
                compare_case(name, case, result, after)
    return check


# ------------------------------------------------------------------ property checks
HEUN_STEP = 0.02                  # cell time units: ex1's oscillation check takes HEUN_STEPS steps
HEUN_STEPS = 2500                 # of HEUN_STEP from HEUN_START
HEUN_START = (0.1, 0.1)


def heun_probe(x, k1):
    """Heun's first stage: where the derivative is asked a second time."""
    return x + HEUN_STEP * k1


def heun_next(x, k1, k2):
    """One Heun step from ``x``, with the derivative ``k1`` at ``x`` and ``k2`` at the probe."""
    return x + HEUN_STEP / 2 * (k1 + k2)


def ex1_oscillates(student, rng=None, done=()):
    """Heun steps of 0.02 cell time units from (0.1, 0.1); the last 30 units must swing.
    ``done``: the states after the first steps, if the caller has taken (and checked) them."""
    xs = [s[0] for s in done]
    x = np.asarray(done[-1], dtype=float) if len(done) else np.array(HEUN_START)
    while len(xs) < HEUN_STEPS:
        k1 = np.asarray(student.call("derivative", x)[0], dtype=float)
        k2 = np.asarray(student.call("derivative", heun_probe(x, k1))[0], dtype=float)
        if k1.shape != (2,) or k2.shape != (2,):
            raise CheckFailed("derivative(x) must return shape (2,)", f"x = {show(x)}", "shape (2,)", f"shape {k2.shape}")
        x = heun_next(x, k1, k2)
        xs.append(x[0])
    tail = np.array(xs[1000:])
    ups = np.count_nonzero(np.diff(np.sign(tail - tail.mean())) > 0)
    if not (np.ptp(tail) > 1.0 and ups >= 2):
        raise CheckFailed("with the default parameters (mu = 0.5, i1 = -0.3, i2 = 0.3) the cell does not "
                          "oscillate", "x1 over the last 30 cell time units",
                          "a swing wider than 1.0, crossing its mean upwards at least twice",
                          f"a swing of {np.ptp(tail):.4g}, {ups} upward crossings")


def ex2_distribution(student, rng=None):
    p = np.full(8, 1 / 8)
    for i, ok in [(1, True), (1, False), (5, True), (3, False)] * 10:
        before = p
        p, _ = student.call("lrp_update", before, i, ok, 0.5, 0.6)
        arr = np.asarray(p, dtype=float)
        text = f"lrp_update({show(before)}, i = {i}, success = {ok}, beta = 0.5, gamma = 0.6)"
        if arr.shape != (8,):
            raise CheckFailed("lrp_update must return one probability per instantiation", text, "shape (8,)",
                              f"shape {arr.shape}")
        if np.any(arr < 0):
            low = int(np.argmin(arr))
            raise CheckFailed(f"p[{low}] became negative", text, "p[l] >= 0 for every l", float(arr[low]))
        tol = TOL_ULPS * eps_of(p) * len(arr)
        if not abs(arr.sum() - 1.0) <= tol:
            raise CheckFailed("p no longer sums to 1", text, f"sum 1 (within {tol:.1g})", f"sum {arr.sum():.12g}")


def ex2_four_successes(student, rng=None):
    p = np.full(8, 1 / 8)
    for _ in range(4):
        p, _ = student.call("lrp_update", p, 5, True, 0.5, 0.6)
    p5 = float(np.asarray(p, dtype=float).ravel()[5]) if np.size(p) > 5 else float("nan")
    if not p5 > 0.9:
        raise CheckFailed("four successes of i = 5 (instantiation k = 6) from uniform p (8 instantiations, "
                          "beta = 0.5) should take p[5] past 0.9", None, "p[5] > 0.9", p5)


def ex2_no_mutation(student, rng=None):
    p = np.full(4, 0.25)
    _, (after, *_) = student.call("lrp_update", p, 0, True, 0.5, 0.6)
    diff = first_difference(p, after)
    if diff:
        raise CheckFailed(f"the input array p was changed (p{where(diff[0])}); return a new array",
                          "lrp_update([0.25, 0.25, 0.25, 0.25], i = 0, success = True)", diff[1], diff[2])


def ex3_rules(units, count: int):
    def check(student, rng=None):
        rows, _ = student.call("instantiations", list(units))
        try:
            rows = [tuple(int(a) for a in r) for r in rows]
        except (TypeError, ValueError):
            raise CheckFailed("instantiations() must return a list of 0/1 tuples", f"units = {units}",
                              "a list of tuples", rows) from None
        chem = [u[2:] if u.startswith("1/") else u for u in units]
        for r in rows:
            if len(r) != len(units) or set(r) - {0, 1}:
                raise CheckFailed("every instantiation has one 0/1 per unit", f"units = {units}",
                                  f"{len(units)} values of 0/1", r)
            if not any(r):
                raise CheckFailed("the all-zero instantiation carries no reward", f"units = {units}", "not listed", r)
            used = [c for c, a in zip(chem, r) if a]
            if len(used) != len(set(used)):
                raise CheckFailed("a unit and its inverse are used together", f"units = {units}", "not listed", r)
        if len(set(rows)) != len(rows):
            twice = next(r for r in rows if rows.count(r) > 1)
            raise CheckFailed("an instantiation is listed twice", f"units = {units}", f"{twice} once",
                              f"{twice} {rows.count(twice)} times")
        if len(rows) != count:
            raise CheckFailed("wrong number of instantiations", f"units = {units}", count, len(rows))
    return check


def _reach_counts(student_map, reward, field, bearings=(0, 90, 180, 270), seeds=6) -> dict:
    """Per bearing, in how many of ``seeds`` runs the trained map reaches the target.

    Each run trains with the paper's protocol (:func:`mmb_lite.training.train`, 100 epochs
    x 4 decisions) on the kinematic task sensing ``field(task)``, with ``reward(reading)``
    of that reading; then :func:`mmb_lite.training.evaluate` takes 12 greedy strides and
    the run reaches the target if it came within 1 m of it.
    """
    from mmb_lite import training
    from mmb_lite.world.kinematic import KinematicPursuit

    class FieldPursuit(KinematicPursuit):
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
            mm = student_map(seed)
            training.train(mm, task, (0, 0), reward=reward)
            training.evaluate(mm, task, (0, 0), max_decisions=12)
            counts[bearing] += bool(task.distances().min() <= 1.0)
    return counts


def train_and_reach(student_map, reward, field, seeds: int, need=2, need_total=0.5) -> None:
    """The robot must reach the target in ``need`` of ``seeds`` runs per bearing and in
    ``need_total`` of all runs (a right reward reaches 60-90 %, a wrong one 0 %)."""
    counts = _reach_counts(student_map, reward, field, seeds=seeds)
    failures = [f"{bearing} deg: {n}/{seeds}" for bearing, n in counts.items() if n < need]
    total = sum(counts.values())
    if total < need_total * seeds * len(counts):
        failures.append(f"all bearings: {total}/{seeds * len(counts)}")
    if failures:
        raise CheckFailed("the robot did not learn to reach the target (runs within 1 m after 12 greedy strides)",
                          f"4 bearings x {seeds} seeds, the target 2.5 m away", f"at least {need}/{seeds} per bearing and "
                          f"{int(need_total * seeds * len(counts))} in all", ", ".join(failures))


def ex4_reaches(student, rng=None):
    from mmb_lite.control.motor_map import MotorMap
    from mmb_lite.world.kinematic import inverse_intensity_reward

    class StudentMap(MotorMap):
        def learn(self, x, c, y, delta_reward):
            accepted, (after, *_) = student.call("learn", as_map(self), np.asarray(x, dtype=float), int(c),
                                                 float(y), float(delta_reward))
            for key in MAP_ARRAYS:
                new = np.asarray(getattr(after, key), dtype=float)
                if new.shape != getattr(self, key).shape:
                    raise CheckFailed(f"learn() changed the shape of mm.{key}", None,
                                      getattr(self, key).shape, new.shape)
                setattr(self, key, new)
            return bool(accepted)

    train_and_reach(lambda s: StudentMap(1, np.random.default_rng(s)), inverse_intensity_reward,
                    lambda task: task.intensity(), seeds=4)


def light(task) -> float:
    """Exercise 5's light intensity, lowest at the target."""
    dx, dy = task.position - task.target           # (a numpy sum of two squares costs 10x more)
    return 1.0 - 0.8 * math.exp(-float(dx * dx + dy * dy) / (2 * 1.5 ** 2))


def ex5_design(student):
    """(UNITS, CHOICE) of the student's file, checked to be a valid reward set; the RewardSet and index."""
    from mmb_lite.learning.reward import RewardSet

    units, choice = student.get("UNITS"), student.get("CHOICE")
    if not isinstance(units, (list, tuple)) or not units or not all(isinstance(u, str) for u in units):
        raise CheckFailed("UNITS must be a non-empty list of strings", None, '["...", ...]', units)
    if not {u[2:] if u.startswith("1/") else u for u in units} <= {"L"}:
        raise CheckFailed("only the light sensor L is useful here", None, 'units of "L"', list(units))
    try:
        choice = tuple(int(a) for a in choice)
        rs = RewardSet(list(units), intensity_floor=1e-3)
        return rs, rs.index(choice)
    except (TypeError, ValueError, KeyError):
        raise CheckFailed("CHOICE is not a valid instantiation of UNITS (one 0/1 per unit, not all 0, not a unit "
                          "with its inverse)", f"UNITS = {list(units)}", "a valid instantiation", choice) from None


def ex5_valid(student, rng=None):
    ex5_design(student)


def ex5_reaches(student, rng=None):
    from mmb_lite.control.motor_map import MotorMap

    rs, k = ex5_design(student)
    train_and_reach(lambda s: MotorMap(1, np.random.default_rng(s)), lambda reading: rs.reward(k, {"L": reading}),
                    light, seeds=6)


PUBLIC = "public test vectors"
SELF_CHECKS = {
    "ex1": [(PUBLIC, public_vectors("ex1")), ("the checked parameter set oscillates", ex1_oscillates)],
    "ex2": [(PUBLIC, public_vectors("ex2")), ("p stays a distribution", ex2_distribution),
            ("four successes pass 0.9", ex2_four_successes), ("the input is not modified", ex2_no_mutation)],
    "ex3": [(PUBLIC, public_vectors("ex3")),
            ("the paper's 8 instantiations", ex3_rules(["I1", "I2", "1/I1", "1/I2"], 8)),
            ("three chemicals give 26", ex3_rules(["I1", "I2", "I3", "1/I1", "1/I2", "1/I3"], 26))],
    "ex4": [(PUBLIC, public_vectors("ex4")), ("the trained map reaches the target from four bearings", ex4_reaches)],
    "ex5": [("UNITS and CHOICE are a valid reward set", ex5_valid),
            ("your reward leads the robot to the shaded target", ex5_reaches)],
}
GRADED_NAMES = {"ex1": ("output", "derivative"), "ex2": ("lrp_update",), "ex3": ("instantiations",),
                "ex4": ("learn",), "ex5": ("UNITS", "CHOICE")}


# ------------------------------------------------------------------ running the checks
def exercise_of(path: Path) -> str | None:
    """``ex2_lrp.py`` -> ``ex2`` (None when the name does not tell)."""
    m = re.match(r"(ex\d+)", Path(path).name.lower())
    return m.group(1) if m and m.group(1) in EXERCISES else None


def _excerpt(exc: BaseException, path: Path, lines: int = 6) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    frames = [f for f in tb if Path(f.filename).name == path.name] or tb[-1:]
    out = [f"  {path.name}, line {f.lineno}, in {f.name}: {(f.line or '').strip()}" for f in frames[-(lines - 1):]]
    return "\n".join(out + [f"  {type(exc).__name__}: {exc}"])


def run(exercise: str, path: Path) -> list[tuple[str, bool, str]]:
    """Load ``path`` here and run the self-checks: ``(check, passed, message)`` for each."""
    import importlib.util

    path = Path(path).resolve()
    sys.path[:0] = [str(HERE), str(path.parent)]             # _gap and the file's own helpers
    try:
        spec = importlib.util.spec_from_file_location(f"student_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except BaseException as exc:  # noqa: BLE001 - whatever your file raises is a failed load
        msg = "the file does not load:\n" + _excerpt(exc, path)
        return [(name, False, msg) for name, _ in SELF_CHECKS[exercise]]
    student, out = LocalStudent(module), []
    for name, check in SELF_CHECKS[exercise]:
        try:
            check(student)
        except CheckFailed as exc:
            out.append((name, False, str(exc)))
        except Exception as exc:  # noqa: BLE001
            out.append((name, False, "your code raised an error:\n" + _excerpt(exc, path)))
        else:
            out.append((name, True, ""))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="check.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("exercise", help="ex1 .. ex5, or auto (from the file's name)")
    ap.add_argument("file", help="your exercise file")
    args = ap.parse_args(argv)
    path = Path(args.file)
    exercise = exercise_of(path) if args.exercise == "auto" else args.exercise
    if exercise not in EXERCISES:
        print(f"error: EXERCISE: expected one of {', '.join(EXERCISES)} or auto, got {args.exercise!r}",
              file=sys.stderr)
        return 2
    if not path.is_file():
        print(f"error: {path}: no such file", file=sys.stderr)
        return 2
    results = run(exercise, path)
    for name, ok, msg in results:
        print(f"PASS  {name}" if ok else f"FAIL  {name}: " + msg.replace("\n", "\n      "))
    failed = sum(not ok for _, ok, _ in results)
    print(f"{exercise}: {len(results) - failed} passed, {failed} failed"
          + ("" if failed else " (the teacher's grader adds hidden random cases)"))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
