"""Lesson 3 — the planar robot walks and turns.

The idea. The CPG's phases become leg commands through the *locomotion mapping*: each
coxa swings forward in swing and sweeps back at a constant rate in stance (a triangle in
phase); steering u shortens the inner side's stride, and at u = +-1 reverses it, so the
robot turns in place. The planar backend (pymunk, seen from above) emulates ground
contact by pinning stance feet to the ground with force-limited pivots.

The Motor Map does not steer directly: its output is a *heading set-point* that the
robot actually reaches — turn in place until the measured heading is within 3 deg, then
one leg cycle of stride. The turn takes simulated time.

What to look at. ``walk-planar.png``: snapshots and the footfall pattern;
``walk-planar.gif``: the animation; ``setpoints.png``: the path for a sequence of heading
set-points, each decision a dot.

Question. The straight-walking speed is a few percent below 2 r sin(A) / ((1 - b) T).
Where is the rest lost? (Look at the feet during the double-stance phases.)

Run: python tutorials/03_planar_walking.py --out DIR
"""

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from mmb_lite import assembly, load  # noqa: E402
from mmb_lite.cosim import Trace  # noqa: E402
from mmb_lite.viz import walk  # noqa: E402

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "paper_exp1.toml"


def main(argv=None) -> Path:
    ap = argparse.ArgumentParser(description="Lesson 3: the planar robot")
    ap.add_argument("--out", default="mmb-lite-lessons/03_planar_walking")
    ap.add_argument("--fast", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sc = load(SCENARIO)

    rec = walk.record_walk(sc, "planar", seconds=3.0, steer=0.15)
    walk.walk_figure(rec, out / "walk-planar.png")
    walk.walk_gif(rec, out / "walk-planar.gif")

    cosim = assembly.cosimulation(sc, "planar")
    cosim.place((0.0, 0.0, 0.0))
    speed = cosim.mapping.geometric_speed(sc.robot.leg_reach_m)
    fig, ax = plt.subplots(figsize=(6, 5), layout="constrained")
    trace = Trace()
    for heading in (0, 90, 90, 180, -90, -45, 0, 0):
        cosim.reach(math.radians(heading), record=trace)
        x, y, h = cosim.backend.pose()
        ax.plot(x, y, "ro", ms=4)
        ax.annotate(f"{heading}°", (x, y), fontsize=7)
    t, p = trace.arrays()
    ax.plot(p[:, 0], p[:, 1], "k-", lw=1)
    ax.set_aspect("equal")
    ax.set(xlabel="x (m)", ylabel="y (m)",
           title=f"heading set-points: turn, then stride ({t[-1]:.1f} s; stride speed {speed:.2f} m/s)")
    fig.savefig(out / "setpoints.png", dpi=110)
    plt.close("all")
    print(f"lesson 3: figures in {out}")
    return out


if __name__ == "__main__":
    main()
