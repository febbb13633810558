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

Run: python tutorials/06_paper_experiment1.py --out DIR [--seed N] [--paper | --fast]
"""

# %%
import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from mmb_lite import Experiment, load, read_run  # noqa: E402
from mmb_lite.errors import ScenarioError  # noqa: E402
from mmb_lite.viz import animate, figures  # noqa: E402
from mmb_lite.course import in_background, save_figure, scenario_path, show_file  # noqa: E402

SCENARIO = scenario_path("paper_exp1.toml", globals().get("__file__"))   # beside the lesson or the notebook
SEED = 2                # converges in few cycles (the lesson prints how many); try others with --seed


# %% [markdown]
# The paper's Fig. 2 in one panel (as in lesson 05): a column per cycle, the shade is p_k
# before that cycle's selection.

# %%
def fig2_panel(events, M, winner, path, title, mark=None):
    """The paper's Fig. 2 as one panel (:func:`mmb_lite.viz.figures.probability_panel`), saved."""
    fig, before = figures.probability_panel(events, M, winner, title, mark)
    save_figure(fig, path, dpi=100)
    return before


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 6: paper experiment 1")
    ap.add_argument("--out", default="mmb-lite-lessons/06_paper_experiment1")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--paper", action="store_true", help="the paper's 100 epochs per cycle")
    ap.add_argument("--fast", action="store_true", help="10 epochs, at most 2 cycles (a smoke run)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if args.fast:
        overrides = ["protocol.epochs=10", "protocol.max_cycles=2"]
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
    # while this one draws the figures
    gif = in_background(animate.write, out, out / "learning.gif", 2)
    run = read_run(out)                      # a Run: its cycles (k 1-based), outcome and arrays
    fig2_panel(run.event_records(), len(run.instantiations), run.winner, out / "probabilities.png",
               f"experiment 1, seed {exp.seed}: p_k before each cycle")
    print(f"wrote {out / 'probabilities.png'}")
    print(f"wrote {show_file(figures.trajectories(sc, run.arrays, out / 'trajectories.png'))}")
    print(f"wrote {show_file(figures.motor_map(sc, run.arrays, out / 'motor_map.png'))}")
    print(f"wrote {show_file(gif())}")
    if summary["converged"]:
        k = summary["winner"]
        print(f"winner: k = {k} {exp.rewards.label(k)}, R = {exp.rewards.formula(k)}, "
              f"after {summary['cycles']} cycles")
    else:
        print(f"not converged after {summary['cycles']} cycles")
    return {"out": out, "summary": summary}


# %%
if __name__ == "__main__":
    main(None if "ipykernel" not in sys.modules else [])
