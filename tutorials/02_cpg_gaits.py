"""Lesson 2 — six coupled cells: a Central Pattern Generator and its gaits.

The idea. One CNN cell per leg (L1 L2 L3 R1 R2 R3). Each cell is pulled toward a
*rotated* copy of its neighbours' outputs, the rotation being the phase difference the
gait wants between the two legs. The network then locks into the gait: tripod ({L1, R2,
L3} against {R1, L2, R3}), ripple, or wave (a metachronal wave: the legs of a side lift
one after the other, back to front, the two sides half a cycle apart). Changing the
phase template at run time switches the gait; the network re-locks within ten
cycles (tests/test_cpg.py checks it). The cell's time unit is scaled so one oscillation lasts the scenario's ``cycle_s``.

How many legs swing at once follows from the swing fraction: in the coupled network
each leg swings for a larger part of its cycle than the lone cell of lesson 1 does, so
even the wave gait has more than one leg in the air at a time. The lesson measures, for
every gait, the swing fraction, the most legs in swing at once and the lock error, and
prints them (they are in the diagrams' titles too).

What to look at. ``gaits.png``: one gait diagram per gait (black = swing), then a live
switch tripod -> wave -> ripple in one run (dashed lines: the switches).
``compare_cpgs.png``: the CNN CPG beside the simpler phase-oscillator CPG
(``cpg.plugin = "phase"``) — same interface, same gait.

Question. The tripod locks exactly to its template, ripple and wave to within a few
hundredths of a cycle (see the titles). Which symmetry of the network makes the tripod
exact?

Your own cell. ``--cell FILE`` builds every CNN CPG of the lesson from the cell in FILE
— your exercise 1 (``tutorials/exercises/ex1_cnn_cell.py``, once its gaps are filled): if
its output and derivative are right, the gaits lock as they do with mmb-lite's cell.

Run: python tutorials/02_cpg_gaits.py --out DIR [--cell FILE]
"""

# %%
import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mmb_lite.control.cell_template import load_cell  # noqa: E402
from mmb_lite.control.cnn_cpg import CNNCPG  # noqa: E402
from mmb_lite.control.gaits import lag_error, measure_lags  # noqa: E402
from mmb_lite.control.phase_cpg import PhaseCPG  # noqa: E402
from mmb_lite.robot import LEGS  # noqa: E402
from mmb_lite.course import save_figure  # noqa: E402


# %% [markdown]
# Record the swing state of every leg while the CPG runs; a gait switch is a new phase
# template at a given time.

# %%
def record(cpg, seconds, switches=()):
    """Swing states of every leg, sampled four times per CPG step."""
    h = cpg.dt / 4
    times, swing = [], []
    switches = dict(switches)
    t = 0.0
    while t < seconds:
        for at, gait in list(switches.items()):
            if t >= at:
                cpg.set_gait(gait)
                del switches[at]
        cpg.advance(h)
        t += h
        times.append(t)
        swing.append(cpg.swing())
    return np.array(times), np.array(swing)


def diagram(ax, t, swing, title):
    for leg in range(6):
        ax.fill_between(t, leg - 0.4, leg + 0.4, where=swing[:, leg], color="k", step="mid", lw=0)
    ax.set_yticks(range(6), LEGS)
    ax.invert_yaxis()
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("time (s)")


def gait_numbers(swing):
    """(swing fraction averaged over the legs, the most legs in swing at the same time)."""
    return float(swing.mean()), int(swing.sum(axis=1).max())


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 2: the CPG and its gaits")
    ap.add_argument("--out", default="mmb-lite-lessons/02_cpg_gaits")
    ap.add_argument("--fast", action="store_true", help="8 s per gait instead of 10, a shorter switch run")
    ap.add_argument("--cell", metavar="FILE", help="build every CNN CPG from the cell in FILE (your exercise 1: "
                                                    "tutorials/exercises/ex1_cnn_cell.py) instead of mmb-lite's")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cell = None
    if args.cell:
        try:
            cell = load_cell(args.cell)              # a module with output(x) and derivative(x, ...)
            CNNCPG(gait="tripod", cycle_s=1.0, cell=cell)      # can a CPG be built of it?
        except Exception as exc:                     # the student's code may raise anything
            print(f"error: --cell {args.cell}: {type(exc).__name__}: {exc}", file=sys.stderr)
            raise SystemExit(2) from None
        print(f"the CPG's cells: {args.cell}")
    seconds, phase = (8.0, 3.0) if args.fast else (10.0, 3.5)

    fig, axes = plt.subplots(2, 2, figsize=(12, 6.5), layout="constrained")
    numbers = {}
    for ax, gait in zip(axes.flat[:3], ("tripod", "ripple", "wave")):
        cpg = CNNCPG(gait=gait, cycle_s=1.0, cell=cell)
        cpg.reset(np.random.default_rng(0))
        t, sw = record(cpg, seconds)
        err = float(lag_error(measure_lags(t, sw)[1], gait).max())
        keep = t > seconds - 3.0                        # the last three cycles, locked
        fraction, most = gait_numbers(sw[keep])
        numbers[gait] = {"lock_error": err, "swing_fraction": fraction, "most_in_swing": most}
        print(f"{gait:6s}: locked within {err:.3f} cycle; swing fraction {fraction:.2f}; "
              f"up to {most} legs in swing at once")
        diagram(ax, t[keep], sw[keep], f"{gait}: locked within {err:.3f} cycle; swing {100 * fraction:.0f}% "
                                       f"of the cycle, up to {most} legs at once")
    cpg = CNNCPG(gait="tripod", cycle_s=1.0, cell=cell)
    cpg.reset(np.random.default_rng(1))
    t, sw = record(cpg, 3 * phase, switches={phase: "wave", 2 * phase: "ripple"})
    ax = axes.flat[3]
    diagram(ax, t, sw, f"live switch: tripod -> wave (t = {phase:g} s) -> ripple (t = {2 * phase:g} s)")
    for at in (phase, 2 * phase):
        ax.axvline(at, color="#d73027", ls="--", lw=1.2)
    fig.suptitle("gait diagrams (black = swing)", fontsize=10)
    save_figure(fig, out / "gaits.png", dpi=100)

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.2), layout="constrained")
    for ax, cls in zip(axes, (CNNCPG, PhaseCPG)):
        cpg = cls(gait="ripple", cycle_s=1.0, **({"cell": cell} if cls is CNNCPG else {}))
        cpg.reset(np.random.default_rng(2))
        t, sw = record(cpg, 6.0)
        diagram(ax, t, sw, f"{cls.__name__}: ripple from a random start")
    save_figure(fig, out / "compare_cpgs.png", dpi=100)
    plt.close("all")
    print(f"lesson 2: figures in {out}")
    return {"out": out, "gaits": numbers}


# %%
if __name__ == "__main__":
    main(None if "ipykernel" not in sys.modules else [])
