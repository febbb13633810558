"""Lesson 3 — the planar robot walks and turns.

The idea. The CPG's phases become leg commands through the *locomotion mapping*: each
coxa swings forward in swing and sweeps back at a constant rate in stance (a triangle in
phase); steering u shortens the inner side's stride, and at u = +-1 reverses it, so the
robot turns in place. The planar backend (pymunk, seen from above) emulates ground
contact by pinning stance feet to the ground with force-limited pivots.

The Motor Map does not steer directly: its output is a *heading set-point* that the
robot actually reaches — turn in place until the measured heading is within 3 deg, then
one leg cycle of stride. The turn takes simulated time.

What to look at. ``walk-planar.png``: snapshots and the footfall pattern — the two
tripods (L1 L3 R2 and L2 R1 R3) take turns, each foot in stance 50-70 % of the time (the
lesson prints it; planar has no ground, so this is the commanded stance, carried out by
the pins); ``walk-planar.gif``: the animation; ``setpoints.png``: the path for a sequence of heading
set-points, a dot where each set-point was reached (labelled with it).

The GIF is drawn by ``mmb_lite.viz.animate.walk_gif``, which only updates the legs'
lines on a fixed background: the lesson prints how long the GIF took next to the whole
lesson.

Question. The straight-walking speed (the lesson measures it on the strides between two
equal set-points) is below the geometric 2 r sin(A) / ((1 - b) T) that it prints next to it.
Where is the rest lost? (Look at the feet during the double-stance phases.)

Run: python tutorials/03_planar_walking.py --out DIR
"""

# %%
import argparse
import math
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mmb_lite import assembly, load  # noqa: E402
from mmb_lite.cosim import Trace  # noqa: E402
from mmb_lite.robot import LEGS  # noqa: E402
from mmb_lite.viz import animate, walk  # noqa: E402
from mmb_lite.course import lesson_main, save_figure, scenario_path, show_file  # noqa: E402

SCENARIO = scenario_path("paper_exp1.toml", globals().get("__file__"))   # beside the lesson or the notebook


SETPOINTS = (0, 90, 90, 180, -90, -45, 0, 0)


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 3: the planar robot")
    ap.add_argument("--out", default="mmb-lite-lessons/03_planar_walking")
    ap.add_argument("--fast", action="store_true", help="a 1.5 s walk and four set-points")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t_lesson = time.process_time()
    sc = load(SCENARIO)
    setpoints = SETPOINTS[:4] if args.fast else SETPOINTS

    rec = walk.record_walk(sc, "planar", seconds=1.5 if args.fast else 3.0, steer=0.15)
    show_file(walk.walk_figure(rec, out / "walk-planar.png"))
    stance_pct = 100 * walk.contact_fractions(rec["stance"])
    print("in stance (% of the walk): " + ", ".join(f"{leg} {p:.0f}" for leg, p in zip(LEGS, stance_pct)))
    t_gif = time.process_time()
    animate.walk_gif(rec, out / "walk-planar.gif")
    t_gif = time.process_time() - t_gif

    cosim = assembly.cosimulation(sc, "planar")
    cosim.place((0.0, 0.0, 0.0))
    speed = cosim.mapping.geometric_speed(sc.robot.leg_reach_m)
    fig, ax = plt.subplots(figsize=(6.5, 5.5), layout="constrained")
    trace = Trace()
    reached, dots = [], []
    for i, heading in enumerate(setpoints):
        cosim.reach(math.radians(heading), record=trace)
        x, y, h = cosim.backend.pose()
        reached.append((heading, math.degrees(h)))
        dots.append((trace.times[-1], x, y))
        ax.plot(x, y, "o", color="#d73027", ms=5, zorder=3)
        ax.annotate(f"{i + 1}: {heading:+d}°", (x, y), xytext=(6, 6), textcoords="offset points", fontsize=8,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
    t, p = trace.arrays()
    # a set-point equal to the one before is one straight stride: its speed, measured
    straight = [math.hypot(b[1] - a[1], b[2] - a[2]) / (b[0] - a[0])
                for i, (a, b) in enumerate(zip(dots, dots[1:])) if setpoints[i] == setpoints[i + 1]]
    measured = float(np.mean(straight))
    print(f"straight strides: {measured:.3f} m/s measured, {speed:.3f} m/s geometric "
          f"({100 * (1 - measured / speed):.1f}% below)")
    ax.plot(p[:, 0], p[:, 1], "k-", lw=1)
    ax.set_aspect("equal")
    ax.margins(0.15)
    ax.set(xlabel="x (m)", ylabel="y (m)")
    ax.set_title(f"heading set-points: turn, then stride\n{len(setpoints)} set-points in {t[-1]:.1f} s; "
                 f"geometric stride speed {speed:.2f} m/s", fontsize=10)
    save_figure(fig, out / "setpoints.png", dpi=100)
    plt.close("all")
    t_lesson = time.process_time() - t_lesson
    print(f"GIF written in {t_gif:.2f} s CPU of the lesson's {t_lesson:.2f} s CPU")
    print(f"lesson 3: figures in {out}")
    return {"out": out, "gif_s": t_gif, "lesson_s": t_lesson, "reached": reached, "trace": (t, p),
            "speed_measured": measured, "speed_geometric": speed,
            "stance": rec["stance"]}


# %%
if __name__ == "__main__":
    lesson_main(main)
