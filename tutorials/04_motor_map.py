"""Lesson 4 — a Motor Map learns a toy pursuit task (no physics).

The idea. A Motor Map is a Kohonen network whose neurons also carry an output. For an
input x the nearest neuron wins; it acts with its output plus exploration noise; if the
reward *increase* beats what that neuron usually gets, the winner moves its input
weight toward x and its output toward the action that worked, and its exploration
shrinks toward the floor a (the paper's learning threshold, 0.01). Learning rate 0.5,
winner-take-all, 12 neurons, 100 epochs of 4 decisions: the paper's numbers.

Here the robot is a point that takes one 0.27 m stride per decision in a gaussian
chemical field, and the reward is R = -(1/I1)^2 (instantiation k = 2 of the paper).

What to look at. ``motor_map.png``: the output (heading) of the winner at the start input
over the training decisions, converging to the bearing of the target; the amplitude
decaying; the greedy paths after training from four target bearings.

Question. The learned heading is typically 10-20 deg off the true bearing. Why can a
one-stride reward not see smaller errors? (cos(10 deg) = 0.985.)

Run: python tutorials/04_motor_map.py --out DIR
"""

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mmb_lite.control.motor_map import MotorMap  # noqa: E402
from mmb_lite.toy import PursuitTask, evaluate  # noqa: E402


def train_logged(mm, task, start, epochs=100, decisions=4):
    """The paper's training loop, written out, logging the start neuron's output."""
    task.reset(start)
    x0 = task.inputs()
    mm.reset(first_input=x0)
    log = []
    for _ in range(epochs):
        task.reset(start)
        r = -1.0 / max(task.intensity(), 1e-3) ** 2
        for _ in range(decisions):
            x = task.inputs()
            y, c = mm.act(x)
            task.step(y)
            r_new = -1.0 / max(task.intensity(), 1e-3) ** 2
            mm.learn(x, c, y, r_new - r)
            r = r_new
            w = mm.winner(x0)
            log.append((mm.output_weights[w], mm.amplitudes[w]))
    return np.array(log)


def main(argv=None) -> Path:
    ap = argparse.ArgumentParser(description="Lesson 4: the Motor Map")
    ap.add_argument("--out", default="mmb-lite-lessons/04_motor_map")
    ap.add_argument("--fast", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(14, 4.2), layout="constrained")
    for i, bearing in enumerate((0, 90, 180, 270)):
        b = math.radians(bearing)
        target = (2.5 * math.cos(b), 2.5 * math.sin(b))
        task = PursuitTask(target=target, rng=np.random.default_rng(10 + i))
        mm = MotorMap(n_inputs=1, rng=np.random.default_rng(i))
        log = train_logged(mm, task, (0.0, 0.0))
        line, = a1.plot(np.degrees(log[:, 0]), lw=0.8, label=f"target at {bearing}°")
        a1.axhline(math.degrees(math.atan2(math.sin(b), math.cos(b))), color=line.get_color(), ls=":", lw=0.8)
        a2.plot(log[:, 1], color=line.get_color(), lw=0.8)
        task.reset((0.0, 0.0))
        path = [task.position.copy()]
        for _ in range(12):
            y, _ = mm.act(task.inputs(), explore=False)
            task.step(y)
            path.append(task.position.copy())
        path = np.array(path)
        a3.plot(path[:, 0], path[:, 1], "-o", ms=2, color=line.get_color())
        a3.plot(*target, "*", ms=12, color=line.get_color())
        d = evaluate(mm, task, (0.0, 0.0)).min()
        print(f"target at {bearing:3d} deg: closest approach {d:.2f} m")
    a1.set(xlabel="decision", ylabel="start neuron's output (deg)", title="output weight converges to the bearing")
    a1.legend(fontsize=7)
    a2.set(xlabel="decision", ylabel="exploration amplitude", yscale="log", title="exploration shrinks toward a = 0.01")
    a3.add_patch(plt.Circle((0, 0), 0.05, color="k"))
    a3.set_aspect("equal")
    a3.set(title="greedy paths after training", xlabel="x (m)", ylabel="y (m)")
    fig.savefig(out / "motor_map.png", dpi=110)
    plt.close("all")
    print(f"lesson 4: figures in {out}")
    return out


if __name__ == "__main__":
    main()
