"""Lesson 2 — six coupled cells: a Central Pattern Generator and its gaits.

The idea. One CNN cell per leg (L1 L2 L3 R1 R2 R3). Each cell is pulled toward a
*rotated* copy of its neighbours' outputs, the rotation being the phase difference the
gait wants between the two legs. The network then locks into the gait: tripod ({L1, R2,
L3} against {R1, L2, R3}), ripple, or wave (a metachronal wave: the legs of a side lift
one after the other, back to front, the two sides half a cycle apart). Changing the
phase template at run time switches the gait, and the network locks to the new template
within a few cycles: the lesson counts them (``mmb_lite.control.gaits.relock_cycles``) and
prints the count. The cell's time unit is scaled so one oscillation lasts the scenario's ``cycle_s``.

How many legs swing at once follows from the swing fraction: in the coupled network
each leg swings for a larger part of its cycle than the lone cell of lesson 1 does, so
even the wave gait has more than one leg in the air at a time. The lesson measures, for
every gait, the swing fraction, the most legs in swing at once and the lock error, and
prints them (they are in the diagrams' titles too).

What to look at. ``gaits.png``: one gait diagram per gait (black = swing), then a live
switch tripod -> wave -> ripple in one run (dashed lines: the switches; its title says
from which cycle after each switch the legs keep the new template).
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
from mmb_lite.control.gaits import (lag_error, lag_history, measure_lags, relative_lags,  # noqa: E402
                                    relock_cycles, template)
from mmb_lite.control.phase_cpg import PhaseCPG  # noqa: E402
from mmb_lite.robot import LEGS  # noqa: E402
from mmb_lite.course import lesson_main, save_figure  # noqa: E402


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


def lag_panel(ax, t, swing, windows):
    """Every cycle's lag of each leg behind L1 (dots), and each window's template (lines)."""
    starts, lags = lag_history(t, swing)
    for leg in range(1, 6):
        color = f"C{leg}"
        ax.plot(starts, lags[:, leg], "o", ms=3.5, color=color, label=LEGS[leg])
        for a, b, gait in windows:
            ax.hlines(relative_lags(template(gait))[leg],
                      a, b, color=color, lw=1, alpha=0.6)
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("lag behind L1 (cycles)")
    ax.set_xlabel("time (s)")
    ax.set_title("each cycle's measured lags (dots) and the template of the gait asked for (lines)", fontsize=9)
    ax.legend(ncol=5, fontsize=8, loc="upper right")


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
    seconds = 8.0 if args.fast else 10.0
    switch = (5.0, 11.0, 17.0) if args.fast else (6.0, 15.0, 24.0)   # wave at, ripple at, end

    fig, axes = plt.subplot_mosaic([["tripod", "ripple", "wave"], ["switch"] * 3, ["lags"] * 3],
                                   figsize=(13, 9), layout="constrained", height_ratios=[1, 0.9, 0.9])
    numbers = {}
    for gait in ("tripod", "ripple", "wave"):
        cpg = CNNCPG(gait=gait, cycle_s=1.0, cell=cell)
        cpg.reset(np.random.default_rng(0))
        t, sw = record(cpg, seconds)
        err = float(lag_error(measure_lags(t, sw)[1], gait).max())
        keep = t > seconds - 3.0                        # the last three cycles, locked
        fraction, most = gait_numbers(sw[keep])
        numbers[gait] = {"lock_error": err, "swing_fraction": fraction, "most_in_swing": most}
        print(f"{gait:6s}: locked within {err:.3f} cycle; swing fraction {fraction:.2f}; "
              f"up to {most} legs in swing at once")
        diagram(axes[gait], t[keep], sw[keep], f"{gait}: locked within {err:.3f} cycle\nswing "
                                               f"{100 * fraction:.0f}% of the cycle, up to {most} legs at once")
    cpg = CNNCPG(gait="tripod", cycle_s=1.0, cell=cell)
    cpg.reset(np.random.default_rng(1))
    wave_at, ripple_at, end = switch
    t, sw = record(cpg, end, switches={wave_at: "wave", ripple_at: "ripple"})
    relock = {"wave": relock_cycles(t, sw, "wave", wave_at, ripple_at),
              "ripple": relock_cycles(t, sw, "ripple", ripple_at, end)}
    said = "; ".join(f"{g} from its cycle {n:.0f}" for g, n in relock.items())
    print(f"live switch: the legs keep the new template (within 0.03 cycle) — {said} after the switch")
    ax = axes["switch"]
    diagram(ax, t, sw, f"live switch: tripod -> wave (t = {wave_at:g} s) -> ripple (t = {ripple_at:g} s); "
                       f"within 0.03 cycle of the new template: {said} after the switch")
    lag_panel(axes["lags"], t, sw, [(0.0, wave_at, "tripod"), (wave_at, ripple_at, "wave"), (ripple_at, end, "ripple")])
    for ax in (axes["switch"], axes["lags"]):
        for at in (wave_at, ripple_at):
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
    return {"out": out, "gaits": numbers, "relock_cycles": relock}


# %%
if __name__ == "__main__":
    lesson_main(main)
