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


CHECKS = [(self_check.PUBLIC, self_check.public_vectors("ex1")),
          ("output is piece-wise linear", out_values),
          ("derivative matches the cell equations on random cases", derivative_random),
          ("the checked parameter set oscillates", self_check.ex1_oscillates)]
