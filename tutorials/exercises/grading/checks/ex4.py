"""Exercise 4, the Motor Map's learning rule, part by part on random maps and moves."""

import math
import types

import numpy as np

import check as self_check
from check import MAP_ARRAYS, CheckFailed, first_difference, show, where


def _wrap(a):
    return (np.asarray(a, dtype=float) + np.pi) % (2 * np.pi) - np.pi


def bare_map(rng, n=None, d=None) -> types.SimpleNamespace:
    """What ``learn`` may touch: the map's arrays and its parameters, nothing else."""
    n = int(rng.integers(3, 15)) if n is None else n
    d = int(rng.integers(1, 4)) if d is None else d
    return types.SimpleNamespace(
        input_weights=rng.uniform(0, 1, (n, d)), output_weights=rng.uniform(-np.pi, np.pi, n),
        amplitudes=rng.uniform(0.02, 1.0, n), reward_averages=rng.normal(0, 1, n),
        learning_rate=float(rng.uniform(0.05, 0.95)), amplitude_decay=float(rng.uniform(0.01, 0.5)),
        learning_threshold=float(rng.uniform(0.0, 0.05)), reward_average_rate=float(rng.uniform(0.05, 0.9)))


def learn(mm, x, c, y, dr):
    """The reference: the map after one step of the rule of ex4_motor_map.py (a new object)."""
    new = types.SimpleNamespace(**{k: np.array(v, copy=True) if isinstance(v, np.ndarray) else v
                                   for k, v in vars(mm).items()})
    accepted = dr > mm.reward_averages[c]
    if accepted:
        eta = mm.learning_rate
        new.input_weights[c] += eta * (x - mm.input_weights[c])
        new.output_weights[c] = mm.output_weights[c] + eta * _wrap(y - mm.output_weights[c])
        new.amplitudes[c] += mm.amplitude_decay * (mm.learning_threshold - mm.amplitudes[c])
    new.reward_averages[c] += mm.reward_average_rate * (dr - mm.reward_averages[c])
    return bool(accepted), new


def cases(rng, accepted: bool | None, n: int = 300) -> list:
    """Random ``[map, x, c, y, dR]``; ``accepted`` forces dR above / below the winner's average."""
    out = []
    for _ in range(n):
        mm = bare_map(rng)
        c = int(rng.integers(len(mm.output_weights)))
        x = rng.uniform(0, 1, mm.input_weights.shape[1])
        # headings across the +-pi seam half of the time, so the wrap matters
        y = float(_wrap(mm.output_weights[c] + rng.choice([-1, 1]) * rng.uniform(0, np.pi)))
        b = mm.reward_averages[c]
        dr = float(b + rng.normal(0, 1)) if accepted is None else \
            float(b + (1 if accepted else -1) * rng.uniform(0.01, 3))
        out.append([mm, x, c, y, dr])
    return out


def public_cases(rng) -> dict:
    chosen = cases(rng, True, 3) + cases(rng, False, 2) + cases(rng, None, 3)
    out = []
    for args in chosen:
        args[0] = bare_map(rng, n=4, d=1) if len(out) < 4 else args[0]
        args[2] = min(args[2], len(args[0].output_weights) - 1)
        args[1] = rng.uniform(0, 1, args[0].input_weights.shape[1])
        accepted, after = learn(*args)
        out.append({"args": args, "result": accepted, "mm_after": after})
    return {"learn": out}


def _params(mm) -> str:
    return (f"eta = {mm.learning_rate:.4g}, lambda = {mm.amplitude_decay:.4g}, "
            f"a = {mm.learning_threshold:.4g}, rho = {mm.reward_average_rate:.4g}")


def part(name: str, key: str, accepted: bool | None, angle: bool = False):
    def check(student, rng):
        chosen = cases(rng, accepted)
        for (mm, x, c, y, dr), (_, after) in zip(chosen, student.map("learn", chosen)):
            _, want = learn(mm, x, c, y, dr)
            diff = first_difference(getattr(want, key), getattr(after[0], key, None), angle=angle,
                                    scale=math.pi if angle else 1.0)
            if diff:
                i = diff[0]
                who = ("the winner" if i[:1] == (c,) else "the shape of the array" if i == () else
                       f"neuron {i[0]}, which did not win")
                raise CheckFailed(f"{name}: wrong for {who}",
                                  f"winner c = {c}, x = {show(x)}, y = {y:.6g}, dR = {dr:.6g}, "
                                  f"b_c before = {mm.reward_averages[c]:.6g}, {_params(mm)}; "
                                  f"{key}{where(i)} before = {show(getattr(mm, key)[i]) if i != () else '-'}",
                                  diff[1], diff[2])
    return check


def acceptance(student, rng):
    chosen = cases(rng, None)
    for (mm, x, c, y, dr), (got, _) in zip(chosen, student.map("learn", chosen)):
        want = bool(dr > mm.reward_averages[c])
        if not isinstance(got, (bool, np.bool_)) or bool(got) != want:
            raise CheckFailed("learn() must return True exactly when dR > b_c (a bool)",
                              f"dR = {dr:.6g}, b_c = {mm.reward_averages[c]:.6g}", want, got)


def rejected_leaves_weights(student, rng):
    chosen = cases(rng, False, n=200)
    for (mm, x, c, y, dr), (_, after) in zip(chosen, student.map("learn", chosen)):
        for key in MAP_ARRAYS[:3]:
            diff = first_difference(getattr(mm, key), getattr(after[0], key, None))
            if diff:
                raise CheckFailed(f"a rejected move (dR <= b_c) changed {key}{where(diff[0])}",
                                  f"winner c = {c}, dR = {dr:.6g}, b_c = {mm.reward_averages[c]:.6g}",
                                  diff[1], diff[2])


CHECKS = [(self_check.PUBLIC, self_check.public_vectors("ex4")),
          ("winner's input weight w_c <- w_c + eta (x - w_c); others unchanged",
           part("input weight", "input_weights", True)),
          ("winner's output weight v_c <- v_c + eta wrap(y - v_c)",
           part("output weight", "output_weights", True, angle=True)),
          ("winner's amplitude sigma_c <- sigma_c + lambda (a - sigma_c)", part("amplitude", "amplitudes", True)),
          ("running average b_c <- b_c + rho (dR - b_c), accepted or not",
           part("running average", "reward_averages", None)),
          ("acceptance: True exactly when dR > b_c", acceptance),
          ("a rejected move leaves w, v, sigma unchanged", rejected_leaves_weights),
          ("the trained map reaches the target from four bearings", self_check.ex4_reaches)]
