"""Lesson 2 — six coupled cells: a Central Pattern Generator and its gaits.

The idea. One CNN cell per leg (L1 L2 L3 R1 R2 R3). Each cell is pulled toward a
*rotated* copy of its neighbours' outputs, the rotation being the phase difference the
gait wants between the two legs. The network then locks into the gait: tripod ({L1, R2,
L3} against {R1, L2, R3}), ripple, or wave (one leg at a time). Changing the phase
template at run time switches the gait; the network re-locks within a few cycles. The
cell's time unit is scaled so one oscillation lasts the scenario's ``cycle_s``.

What to look at. ``gaits.png``: one gait diagram per gait (black = swing), then a live
switch tripod -> wave -> ripple in one run. ``compare_cpgs.png``: the CNN CPG beside the
simpler phase-oscillator CPG (``cpg.plugin = "phase"``) — same interface, same gait.

Question. The tripod locks exactly to its template, ripple and wave within ~0.02 cycle.
Which symmetry of the network makes the tripod exact?

Run: python tutorials/02_cpg_gaits.py --out DIR
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mmb_lite.control.cnn_cpg import CNNCPG  # noqa: E402
from mmb_lite.control.gaits import lag_error, measure_lags  # noqa: E402
from mmb_lite.control.phase_cpg import PhaseCPG  # noqa: E402
from mmb_lite.robot import LEGS  # noqa: E402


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
        ax.fill_between(t, leg - 0.4, leg + 0.4, where=swing[:, leg], color="k", step="mid")
    ax.set_yticks(range(6), LEGS)
    ax.invert_yaxis()
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("time (s)")


def main(argv=None) -> Path:
    ap = argparse.ArgumentParser(description="Lesson 2: the CPG and its gaits")
    ap.add_argument("--out", default="mmb-lite-lessons/02_cpg_gaits")
    ap.add_argument("--fast", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    fig, axes = plt.subplots(2, 2, figsize=(12, 6.5), layout="constrained")
    for ax, gait in zip(axes.flat[:3], ("tripod", "ripple", "wave")):
        cpg = CNNCPG(gait=gait, cycle_s=1.0)
        cpg.reset(np.random.default_rng(0))
        t, sw = record(cpg, 12.0)
        err = lag_error(measure_lags(t, sw)[1], gait).max()
        keep = t > 9.0
        diagram(ax, t[keep], sw[keep], f"{gait}: locked within {err:.3f} cycle (black = swing)")
    cpg = CNNCPG(gait="tripod", cycle_s=1.0)
    cpg.reset(np.random.default_rng(1))
    t, sw = record(cpg, 30.0, switches={10.0: "wave", 20.0: "ripple"})
    diagram(axes.flat[3], t, sw, "live switch: tripod -> wave (t = 10 s) -> ripple (t = 20 s)")
    fig.savefig(out / "gaits.png", dpi=110)

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.2), layout="constrained")
    for ax, cls in zip(axes, (CNNCPG, PhaseCPG)):
        cpg = cls(gait="ripple", cycle_s=1.0)
        cpg.reset(np.random.default_rng(2))
        t, sw = record(cpg, 6.0)
        diagram(ax, t, sw, f"{cls.__name__}: ripple from a random start")
    fig.savefig(out / "compare_cpgs.png", dpi=110)
    plt.close("all")
    print(f"lesson 2: figures in {out}")
    return out


if __name__ == "__main__":
    main()
