"""Lesson 4 — a Motor Map learns the kinematic pursuit task (no physics).

The idea. A Motor Map is a Kohonen network whose neurons also carry an output. For an
input x the nearest neuron wins; it acts with its output plus exploration noise; if the
reward *increase* beats what that neuron usually gets, the winner moves its input
weight toward x and its output toward the action that worked, and its exploration
amplitude shrinks toward the floor a (the paper's learning threshold, 0.01) by a
fraction lambda = 0.02 of the distance per accepted move. Learning rate 0.5,
winner-take-all, 12 neurons, 100 epochs of 4 decisions: the paper's numbers.

Here the robot is a point that takes one 0.27 m stride per decision in a gaussian
chemical field, and the reward is R = -(1/I1)^2 (instantiation k = 2 of the paper).
Each target bearing is trained from several seeds (the figures say how many).

What to look at. ``motor_map.png``: left, the error of the greedy heading at the start
(the output of the neuron that wins the start input) to the target's bearing, wrapped
to +-180 deg, median over the seeds; middle, that neuron's exploration amplitude: it
shrinks, but after 400 decisions it is still far from a = 0.01 (the lesson prints where
it ends), because only accepted moves shrink it and a neuron that takes over the start
input starts again from 1; right, one greedy path after training per bearing.

Question. The learned heading stays some 10-30 deg off the true bearing. Why can a
one-stride reward not see smaller errors? (cos(10 deg) = 0.985.)

Run: python tutorials/04_motor_map.py --out DIR [--fast]
"""

# %%
import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mmb_lite import training  # noqa: E402
from mmb_lite.control.motor_map import MotorMap  # noqa: E402
from mmb_lite.world.kinematic import KinematicPursuit, inverse_intensity_reward  # noqa: E402
from mmb_lite.course import lesson_main, save_figure  # noqa: E402

BEARINGS = (0, 90, 180, 270)


def wrap_deg(a):
    """An angle in degrees wrapped to [-180, 180)."""
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


# %% [markdown]
# The paper's training loop is ``mmb_lite.training.train`` — the same function that trains
# the Motor Map on the robot: back at the start before each epoch, four decisions, learn
# from the reward increase of each. Its ``observe`` hook lets us log what the map does
# after every decision without writing the loop again.

# %%
def train_logged(mm, task, start, epochs=100, decisions=4):
    """Train ``mm`` on ``task``; log (greedy heading at the start, its neuron's amplitude)."""
    task.place(start)
    x0 = task.inputs(task.sense())
    log = []

    def observe(x, c, y, delta_reward, accepted):
        w = mm.winner(x0)
        log.append((mm.output_weights[w], mm.amplitudes[w]))

    training.train(mm, task, start, inverse_intensity_reward, epochs, decisions, observe=observe)
    return np.array(log)


# %%
def run_bearing(bearing, seeds, epochs):
    """Train one map per seed toward a target at ``bearing`` deg; errors, amplitudes, maps."""
    b = math.radians(bearing)
    target = (2.5 * math.cos(b), 2.5 * math.sin(b))
    errors, amps, runs = [], [], []
    for seed in range(seeds):
        task = KinematicPursuit(target=target, rng=np.random.default_rng(100 * bearing + seed))
        mm = MotorMap(n_inputs=1, rng=np.random.default_rng(seed))
        log = train_logged(mm, task, (0.0, 0.0), epochs=epochs)
        errors.append(wrap_deg(np.degrees(log[:, 0]) - bearing))
        amps.append(log[:, 1])
        runs.append((mm, task))
    return np.array(errors), np.array(amps), runs, target


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 4: the Motor Map")
    ap.add_argument("--out", default="mmb-lite-lessons/04_motor_map")
    ap.add_argument("--fast", action="store_true", help="3 seeds per bearing instead of 6")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds, epochs = (3, 100) if args.fast else (6, 100)

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(15, 4.6), layout="constrained")
    result = {"seeds": seeds, "bearings": {}, "errors": {}}
    for bearing in BEARINGS:
        errors, amps, runs, target = run_bearing(bearing, seeds, epochs)
        med = np.median(np.abs(errors), axis=0)
        result["errors"][bearing] = med
        line, = a1.plot(med, lw=1.0, label=f"target at {bearing} deg")
        a2.plot(np.median(amps, axis=0), color=line.get_color(), lw=1.0)
        closest = []
        for mm, task in runs:                   # the greedy run after training: 12 strides
            training.evaluate(mm, task, (0.0, 0.0), max_decisions=12)
            closest.append(task.distances().min())
        path = np.array(runs[0][1].path)
        a3.plot(path[:, 0], path[:, 1], "-o", ms=2, color=line.get_color())
        a3.plot(*target, "*", ms=12, color=line.get_color())
        final_err = float(np.median(np.abs(errors[:, -1])))
        final_amp = float(np.median(amps[:, -1]))
        result["bearings"][bearing] = {"final_abs_error_deg": final_err, "final_amplitude": final_amp,
                                       "reached": int(np.sum(np.array(closest) <= 1.0))}
        print(f"target at {bearing:3d} deg: |heading error| at the end {final_err:5.1f} deg (median of {seeds}), "
              f"amplitude {final_amp:.2f}, {result['bearings'][bearing]['reached']}/{seeds} greedy runs within 1 m")
    a1.axhline(90, color="grey", lw=0.6, ls=":")
    a1.set(xlabel="decision", ylabel="|heading error| (deg)", ylim=(0, 180), yticks=range(0, 181, 30))
    a1.set_title(f"heading error at the start (median, n = {seeds})", fontsize=10)
    a1.legend(fontsize=8, loc="upper right")
    a2.axhline(0.01, color="grey", lw=0.6, ls=":")
    a2.text(5, 0.03, "floor a = 0.01", fontsize=8, color="grey")
    a2.set(xlabel="decision", ylabel="exploration amplitude (1 = +-180 deg)", ylim=(0, 1.05))
    a2.set_title(f"exploration amplitude at the start (median, n = {seeds})", fontsize=10)
    a3.add_patch(plt.Circle((0, 0), 0.05, color="k"))
    a3.set_aspect("equal")
    a3.set(xlabel="x (m)", ylabel="y (m)")
    a3.set_title("one greedy path per bearing after training", fontsize=10)
    save_figure(fig, out / "motor_map.png", dpi=100)
    plt.close("all")
    print(f"lesson 4: figures in {out}")
    result["out"] = out
    return result


# %%
if __name__ == "__main__":
    lesson_main(main)
