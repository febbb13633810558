"""Lesson 6 — the paper's experiment 1 on the planar robot.

The idea. Everything together: the CNN-CPG hexapod, the Motor Map Behavior "Pursuing
target" and the adaptive reward. Chemical 1 is a gaussian centred on the target,
chemical 2 is constant. Each learning cycle: the automaton picks an instantiation; the
Motor Map is reset and trained for 100 epochs of 4 decisions from the same start (the
"one learning example"); then a 25 s evaluation without learning; the critic says
success if the robot came within 1 m of the target. The suitable instantiations are
those that maximise I1: k = 2 (0,0,1,0), k = 5 (0,0,1,1), k = 6 (0,1,1,0).

The lesson trains 40 epochs per cycle (the paper: 100) so that it runs in seconds;
``--paper`` runs the paper's 100. The winner and the number of cycles it takes are
printed; both change with the seed (the default seed is one that converges quickly).

What to look at. In the run directory: ``probabilities.png`` (the paper's Fig. 2, in one
panel as in lesson 05),
``trajectories.png`` (every evaluation path over the field, green = success) and
``motor_map.png`` (the trained map: neurons in the input plane and the heading it
commands across the world), ``learning.gif`` (the run cycle by cycle: evaluation path and
probability vector). ``events.jsonl`` has one line per cycle.

Question. Which of 2, 5, 6 wins changes with the seed. Why is that not a failure of the
method? (Compare the three rewards: what does the constant I2 add to each?)

Beyond the paper: a map whose inputs carry bearing. The map above reads I1 and I2 at
the body's centre, and its output is a world heading: from one start it can learn the
compass course to the target, but its input is the same on every side of the target at
one distance. ``scenarios/pursuit_bearing.toml`` keeps this world, reward set and
automaton and changes the map: two I1 detectors 0.15 m left and right of the centre
(I1L, I1R) and a relative-yaw output (a turn from the body's heading). The lesson trains
one cycle of it with k = 2 (in a second process, while the figures above are drawn) and
draws ``bearing_map.png``: the paper's trained neurons (heading against w_I1) beside the
bearing map's (turn against (w_L - w_R) / (w_L + w_R), the side that reads more). It prints
how many of the bearing map's trained neurons turn toward the side that reads more (over
seeds, most of them do: tests/test_tutorials.py checks it on four) and, without ``--fast``,
how many of four starts around the target (2.5 m, facing it) each map reached it from.
docs/studies/what_the_map_learns.md measures how the two maps do from every side.

Question. With the detectors across the body, what does the bearing map read when the
target is straight behind it, and what will a map that turns toward the stronger side do
there?

Run: python tutorials/06_paper_experiment1.py --out DIR [--seed N] [--paper | --fast]
"""

# %%
import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

from mmb_lite import Experiment, evaluate, load, read_run  # noqa: E402
from mmb_lite.evaluation import Grid  # noqa: E402
from mmb_lite.errors import ScenarioError  # noqa: E402
from mmb_lite.viz import animate, figures  # noqa: E402
from mmb_lite.course import in_background, lesson_main, save_figure, scenario_path, show_file  # noqa: E402

SCENARIO = scenario_path("paper_exp1.toml", globals().get("__file__"))   # beside the lesson or the notebook
SEED = 2                # converges in few cycles (the lesson prints how many); try others with --seed
BEARING = scenario_path("pursuit_bearing.toml", globals().get("__file__"))
SIDES = Grid(distances_m=(2.5,), bearings_deg=(0.0, 90.0, 180.0, 270.0), headings_deg=(0.0,))


# %% [markdown]
# The paper's Fig. 2 in one panel (as in lesson 05): a column per cycle, the shade is p_k
# before that cycle's selection.

# %%
def fig2_panel(events, M, winner, path, title, mark=None):
    """The paper's Fig. 2 as one panel (:func:`mmb_lite.viz.figures.probability_panel`), saved."""
    fig, before = figures.probability_panel(events, M, winner, title, mark)
    save_figure(fig, path, dpi=100)
    return before


# %% [markdown]
# Beyond the paper: one cycle of a Motor Map whose inputs carry bearing
# (``scenarios/pursuit_bearing.toml``), and the two maps' neurons side by side.

# %%
def bearing_cycle(epochs: int, seed: int, k: int = 2):
    """One learning cycle of the bearing map with instantiation ``k``: its Cycle (the trained map)."""
    sc = load(BEARING, overrides=[f"protocol.epochs={epochs}"])
    return Experiment(sc, seed=seed).run_cycle(1, k=k)


def trained(cycle) -> np.ndarray:
    """The neurons that accepted a move: their exploration amplitude shrank from its start (1)."""
    return cycle.amplitudes < 1.0 - 1e-12


def toward_stronger_side(cycle) -> tuple[int, int]:
    """(how many, of how many) trained neurons of a bearing map turn toward the side whose
    detector their input weight says reads more (|(w_L - w_R) / (w_L + w_R)| > 0.03)."""
    W, turn = cycle.input_weights, cycle.output_weights
    side = (W[:, 0] - W[:, 1]) / (W[:, 0] + W[:, 1])
    sided = trained(cycle) & (np.abs(side) > 0.03)
    return int(np.sum(np.sign(turn[sided]) == np.sign(side[sided]))), int(sided.sum())


def neurons_figure(paper, bearing, path):
    """The paper's trained neurons (w_I1, world heading) and the bearing map's ((w_L - w_R) /
    (w_L + w_R), turn), saved."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.6), layout="constrained")
    a, b = fig.subplots(1, 2)
    m = trained(paper)
    a.scatter(paper.input_weights[m, 0], np.degrees(paper.output_weights[m]), color="#1f78b4")
    a.axhline(0.0, color="#d73027", label="the target's bearing from the training start")
    a.set(xlabel="w_I1 (I1 / peak)", ylabel="world heading (deg)", xlim=(0, 1), ylim=(-180, 180))
    a.set_title(f"the paper's map (k = {paper.k}): {int(m.sum())} trained neurons;\nits input is the same on every side",
                fontsize=8)
    a.legend(fontsize=7)
    m = trained(bearing)
    W = bearing.input_weights
    side = (W[:, 0] - W[:, 1]) / (W[:, 0] + W[:, 1])
    b.scatter(side[m], np.degrees(bearing.output_weights[m]), color="#33a02c")
    b.axhline(0.0, color="0.6", lw=0.8)
    b.axvline(0.0, color="0.6", lw=0.8)
    s, n = toward_stronger_side(bearing)
    edge = max(0.2, 1.2 * float(np.abs(side[m]).max())) if m.any() else 0.2
    b.set(xlabel="(w_L - w_R) / (w_L + w_R)  (> 0: the left one reads more)", ylabel="turn (deg, + left)",
          xlim=(-edge, edge), ylim=(-180, 180))
    b.set_title(f"the bearing map (k = {bearing.k}): {s} of the {n} trained neurons with a side\n"
                "turn toward the side that reads more", fontsize=8)
    fig.suptitle("what the Motor Map's neurons learned", fontsize=10)
    return save_figure(fig, path, dpi=100)


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 6: paper experiment 1")
    ap.add_argument("--out", default="mmb-lite-lessons/06_paper_experiment1")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--paper", action="store_true", help="the paper's 100 epochs per cycle")
    ap.add_argument("--fast", action="store_true", help="5 epochs, 1 cycle (a smoke run)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if args.fast:
        overrides = ["protocol.epochs=5", "protocol.max_cycles=1"]
    else:
        overrides = [] if args.paper else ["protocol.epochs=40"]
    sc = load(SCENARIO, overrides=overrides)
    exp = Experiment(sc, seed=args.seed)
    try:
        summary = exp.run(out=str(out), quiet=False)
    except ScenarioError as exc:             # e.g. --out names a folder holding other files
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    # the animation reads the run directory on its own: it is drawn in a second process
    # while this one draws the figures, and so is the bearing map's cycle after it
    epochs = sc.protocol.epochs

    def second_process():
        return animate.write(out, out / "learning.gif", 2), bearing_cycle(epochs, args.seed)

    background = in_background(second_process)
    run = read_run(out)                      # a Run: its cycles (k 1-based), outcome and arrays
    fig2_panel(run.event_records(), len(run.instantiations), run.winner, out / "probabilities.png",
               f"experiment 1, seed {exp.seed}: p_k before each cycle")
    print(f"wrote {out / 'probabilities.png'}")
    print(f"wrote {show_file(figures.trajectories(sc, run.arrays, out / 'trajectories.png'))}")
    print(f"wrote {show_file(figures.motor_map(sc, run.arrays, out / 'motor_map.png'))}")
    gif, bearing = background()
    print(f"wrote {show_file(gif)}")
    if summary["converged"]:
        k = summary["winner"]
        print(f"winner: k = {k} {exp.rewards.label(k)}, R = {exp.rewards.formula(k)}, "
              f"after {summary['cycles']} cycles")
    else:
        print(f"not converged after {summary['cycles']} cycles")
    # beyond the paper: the bearing map's one cycle next to the paper map's last
    print(f"wrote {neurons_figure(run.cycles[-1], bearing, out / 'bearing_map.png')}")
    s, n = toward_stronger_side(bearing)
    print(f"bearing map, one cycle of {epochs} epochs with k = {bearing.k}: {s} of its {n} trained neurons with a "
          f"side turn toward the side that reads more; the critic: {'success' if bearing.success else 'failure'}")
    sides = None
    if not args.fast:
        sides = {"paper": evaluate(out, grid=SIDES), "bearing": bearing_sides(bearing, args.seed)}
        for name, ev in sides.items():
            print(f"{name} map from four sides, 2.5 m from the target, facing it: reached it from "
                  f"{ev.successes} of {ev.n} (" + ", ".join(f"{r['bearing_deg']:g} deg: {'yes' if r['success'] else 'no'}"
                                                        for r in ev.rows) + ")")
    return {"out": out, "summary": summary, "bearing": bearing, "toward": (s, n), "sides": sides}


def bearing_sides(cycle, seed: int):
    """The bearing map of ``cycle`` evaluated from :data:`SIDES` (its weights put into a fresh
    map of the same scenario, as ``mmb-lite evaluate`` does with a run's)."""
    from mmb_lite.evaluation import Subject

    sc = load(BEARING)
    weights = {"input_weights": cycle.input_weights, "output_weights": cycle.output_weights,
               "amplitudes": cycle.amplitudes}
    subject = Subject(f"bearing map (k = {cycle.k})", sc.to_toml(), str(BEARING), 1, weights)
    return evaluate(subject, grid=SIDES, seed=seed)


# %%
if __name__ == "__main__":
    lesson_main(main)
