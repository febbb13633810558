"""Lesson 1 — one CNN cell: a limit cycle from a piece-wise linear output.

The idea. A Cellular Nonlinear Network cell has two states x1, x2 and the output
y = 0.5(|x + 1| - |x - 1|): linear between -1 and 1, saturated outside. With the paper's
CPG template the cell obeys

    x1' = -x1 + (1 + mu + eps) y1 - s y2 + i1
    x2' = -x2 + s y1 + (1 + mu - eps) y2 + i2

In the linear region the Jacobian is [[mu, -s], [s, mu]]: for mu > 0 trajectories spiral
outward; the saturation stops them, and what is left is a limit cycle — the rhythm a leg
needs. With mu = 0.5, eps = 0, s = 1, i1 = -0.3, i2 = 0.3 the cycle is lopsided: x1 > 0
for about 28% of the period (the lesson measures it on the limit cycle and prints it).
x1 > 0 becomes the *swing* phase of a leg; in the coupled network of lesson 2 the
neighbours' pull lengthens it (lesson 2 prints each gait's swing fraction).

What to look at. ``cell.png``: left, trajectories from four different starts all wind
onto the same closed curve; middle, the PWL output; right, x1(t) and x2(t).
``no_cycle.png``: with mu = 0.7 (same biases) the cell settles to an equilibrium.

Question. Why does a *larger* mu (more gain) kill the oscillation here? Hint: where do
the nullclines of the saturated regions sit when i1, i2 are non-zero?

Run: python tutorials/01_cnn_cell.py --out DIR
"""

# %%
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mmb_lite.control import cnn_cell  # noqa: E402
from mmb_lite.course import lesson_main, save_figure  # noqa: E402

CHECKED = dict(mu=0.5, eps=0.0, s=1.0, i1=-0.3, i2=0.3)


# %% [markdown]
# The swing fraction is measured, not assumed: the time x1 spends above 0 over whole
# periods, once the transient is gone.

# %%

def swing_fraction(xs, h=0.02, skip=40.0):
    """Fraction of time with x1 > 0 over whole periods of the limit cycle (after ``skip``)."""
    x1 = xs[int(skip / h):, 0]
    ups = np.flatnonzero((x1[:-1] <= 0) & (x1[1:] > 0))       # upward zero crossings
    one = x1[ups[0]:ups[-1]]
    return float(np.mean(one > 0)), float(np.mean(np.diff(ups)) * h)


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 1: one CNN cell")
    ap.add_argument("--out", default="mmb-lite-lessons/01_cnn_cell")
    ap.add_argument("--fast", action="store_true", help="shorter simulations (for tests)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    duration = 60.0 if args.fast else 80.0

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(13, 4), layout="constrained")
    starts = [(0.05, 0.0), (2.5, -2.0), (-3.0, 3.0), (0.0, -0.9)]
    # the portrait's starts and the long run's (0.1, 0.1), integrated together: shape (n + 1, 5, 2)
    together = cnn_cell.simulate(starts + [(0.1, 0.1)], max(duration, 40.0 + 6 * 13.0), h=0.02, **CHECKED)
    for j, x0 in enumerate(starts):
        xs = together[: int(round(duration / 0.02)) + 1, j]
        a1.plot(xs[:, 0], xs[:, 1], lw=0.8)
        a1.plot(*x0, "ko", ms=3)
    a1.axvline(-1, color="grey", lw=0.5, ls=":")
    a1.axvline(1, color="grey", lw=0.5, ls=":")
    a1.axhline(-1, color="grey", lw=0.5, ls=":")
    a1.axhline(1, color="grey", lw=0.5, ls=":")
    a1.set(xlabel="x1", ylabel="x2")
    a1.set_title("phase portrait: one cycle from every start", fontsize=11)
    x = np.linspace(-3, 3, 301)
    a2.plot(x, cnn_cell.output(x))
    a2.set(xlabel="x", ylabel="y")
    a2.set_title("PWL output y = 0.5(|x+1| - |x-1|)", fontsize=11)
    long = together[: int(round((40.0 + 6 * 13.0) / 0.02)) + 1, -1]
    fraction, period = swing_fraction(long)
    print(f"limit cycle: period {period:.2f} cell time units, x1 > 0 for {100 * fraction:.1f}% of it")
    xs = long[: int(40.0 / 0.02) + 1]
    t = np.arange(len(xs)) * 0.02
    a3.fill_between(t, -3.7, 2.6, where=xs[:, 0] > 0, color="0.88", lw=0, label="x1 > 0 (swing)")
    a3.plot(t, xs[:, 0], label="x1")
    a3.plot(t, xs[:, 1], label="x2")
    a3.axhline(0, color="k", lw=0.5)
    a3.set_ylim(-3.7, 2.6)
    a3.legend(fontsize=8, loc="lower right", ncols=3)
    a3.set(xlabel="cell time")
    a3.set_title(f"the rhythm: x1 > 0 for {100 * fraction:.0f}% of the period", fontsize=11)
    save_figure(fig, out / "cell.png", dpi=110)

    fig, ax = plt.subplots(figsize=(5, 4), layout="constrained")
    cycles = {}
    for mu in (0.5, 0.7):
        xs = cnn_cell.simulate((0.05, 0.05), 60.0, h=0.02, mu=mu, eps=0.0, s=1.0, i1=-0.3, i2=0.3)
        ok = cycles[mu] = cnn_cell.has_limit_cycle(mu, 0.0, 1.0, -0.3, 0.3)
        ax.plot(xs[:, 0], xs[:, 1], label=f"mu = {mu}: {'limit cycle' if ok else 'equilibrium'}")
    ax.legend(loc="upper right", fontsize=9)
    ax.set(xlabel="x1", ylabel="x2", title="not every parameter set oscillates")
    save_figure(fig, out / "no_cycle.png", dpi=110)
    plt.close("all")
    print(f"lesson 1: figures in {out}")
    return {"out": out, "swing_fraction": fraction, "period": period, "limit_cycle": cycles}


# %%
if __name__ == "__main__":
    lesson_main(main)
