"""Exercise 1, the CNN cell: y = 0.5 (|x + 1| - |x - 1|) and the cell's derivative."""

import numpy as np

import check as self_check
from check import CheckFailed, first_difference, show, where


def output(x):
    x = np.asarray(x, dtype=float)
    return 0.5 * (np.abs(x + 1.0) - np.abs(x - 1.0))


def derivative(x, mu=0.5, eps=0.0, s=1.0, i1=-0.3, i2=0.3):
    y = output(x)
    return np.array([-x[0] + (1 + mu + eps) * y[0] - s * y[1] + i1,
                     -x[1] + s * y[0] + (1 + mu - eps) * y[1] + i2])


def _params(rng) -> list:
    return [float(rng.uniform(-1, 1)), float(rng.uniform(-0.5, 0.5)), float(rng.uniform(0.1, 2)),
            float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))]


def public_cases(rng) -> dict:
    xs = [np.array([-3.0, -1.0, -0.2, 0.0, 0.4, 1.0, 7.0]), rng.uniform(-4, 4, 6)]
    ds = [[rng.uniform(-3, 3, 2), *_params(rng)] for _ in range(6)] + [[np.array([0.1, 0.1])]]
    return {"output": [{"args": [x], "result": output(x)} for x in xs],
            "derivative": [{"args": a, "result": derivative(*a)} for a in ds]}


def out_values(student, rng):
    xs = [rng.uniform(-4, 4, int(rng.integers(5, 60))) for _ in range(20)] + [rng.uniform(-1, 1, (3, 4))]
    for x, (got, _) in zip(xs, student.map("output", [[x] for x in xs])):
        diff = first_difference(output(x), got)
        if diff:
            raise CheckFailed(f"output() is not 0.5(|x+1| - |x-1|) elementwise (at x{where(diff[0])})",
                              f"x = {show(x)}", diff[1], diff[2])


def derivative_random(student, rng):
    cases = [[rng.uniform(-3, 3, 2), *_params(rng)] for _ in range(200)]
    cases += [[rng.uniform(-3, 3, 2)] for _ in range(20)]            # the default parameters
    for args, (got, _) in zip(cases, student.map("derivative", cases)):
        want = derivative(*args)
        diff = first_difference(want, got, scale=float(np.abs(args[0]).max()) + 3)
        if diff:
            part = {(0,): "x1'", (1,): "x2'"}.get(diff[0], "the shape")
            names = ("mu", "eps", "s", "i1", "i2")
            params = ", ".join(f"{k} = {v:.4g}" for k, v in zip(names, args[1:])) or "the default parameters"
            raise CheckFailed(f"the derivative is wrong ({part})", f"x = {show(args[0])}, {params}", diff[1], diff[2])


def predicted_heun(student) -> list:
    """The states after each of the oscillation check's first Heun steps, in three exchanges
    with the child instead of two per step, as far as they are the student's own.

    The child integrates the student's ``derivative`` in its own process
    (:meth:`grading.runner.Submission.heun`, one exchange). That is a prediction, never used
    as it is: the student's answers at every predicted state and at its Heun probe are asked
    in two ``map`` exchanges, each step is computed here from them (``check.heun_next``), and
    only the prefix where that gives the predicted state bit for bit is returned. Where it
    stops (a raise, a wrong shape, NaN, an answer that changes), the check takes the
    remaining steps one call at a time, as it always did, and reports what it finds."""
    x0 = np.array(self_check.HEUN_START)
    out: list = []
    try:
        states = [np.asarray(s, dtype=float)
                  for s in student.heun("derivative", x0, self_check.HEUN_STEP, self_check.HEUN_STEPS)]
        states = states[:self_check.HEUN_STEPS + 1]
        if len(states) < 2 or not np.array_equal(states[0], x0):
            return out
        k1 = [np.asarray(r, dtype=float) for r, _ in student.map("derivative", [[s] for s in states[:-1]])]
        n = next((i for i, k in enumerate(k1) if k.shape != (2,)), len(k1))
        k2 = [np.asarray(r, dtype=float)
              for r, _ in student.map("derivative", [[self_check.heun_probe(s, k)] for s, k in zip(states[:n], k1[:n])])]
    except Exception:  # noqa: BLE001 - the calls one at a time then say what is wrong
        return out
    for s, a, b, predicted in zip(states, k1, k2, states[1:]):
        if b.shape != (2,):
            break
        x = self_check.heun_next(s, a, b)
        if not np.array_equal(x, predicted):
            break
        out.append(x)
    return out


def oscillates(student, rng):
    """check.py's oscillation check, its first steps from :func:`predicted_heun`."""
    self_check.ex1_oscillates(student, rng, done=predicted_heun(student))


CHECKS = [(self_check.PUBLIC, self_check.public_vectors("ex1")),
          ("output is piece-wise linear", out_values),
          ("derivative matches the cell equations on random cases", derivative_random),
          ("the checked parameter set oscillates", oscillates)]
