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
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mmb_lite import Experiment, load  # noqa: E402
from mmb_lite.errors import ScenarioError  # noqa: E402
from mmb_lite.runlog import read_run  # noqa: E402
from mmb_lite.viz import animate, figures  # noqa: E402
from mmb_lite.course import save_figure, scenario_path, show_file  # noqa: E402

SCENARIO = scenario_path("paper_exp1.toml", globals().get("__file__"))   # beside the lesson or the notebook
SEED = 2                # converges in few cycles (the lesson prints how many); try others with --seed


# %% [markdown]
# The paper's Fig. 2 in one panel (as in lesson 05): a column per cycle, the shade is p_k
# before that cycle's selection.

# %%
def fig2_panel(events, M, winner, path, title, mark=None):
    """The paper's Fig. 2 as one panel; ``mark``: (cycle, label) of a line before that cycle (e.g. a fault)."""
    cycles = len(events)
    before = np.array([np.full(M, 1.0 / M)] + [e["probabilities"] for e in events[:-1]]).T     # (M, cycles)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.16 * cycles + 2.5), 3.4), layout="constrained")
    im = ax.imshow(before, aspect="auto", origin="lower", cmap="Purples", vmin=0, vmax=1,
                   extent=(0.5, cycles + 0.5, 0.5, M + 0.5))
    fig.colorbar(im, ax=ax, label="p_k before the cycle", pad=0.01)
    for ok, marker, color in ((True, "o", figures.OK), (False, "x", figures.FAIL)):
        sel = [e for e in events if e["success"] == ok]
        ax.plot([e["cycle"] for e in sel], [e["k"] for e in sel], marker, ls="none", color=color, ms=5, mew=1.5,
                mfc="none", label="selected, " + ("success" if ok else "failure"))
    if winner is not None:
        ax.plot([cycles + 0.5], [winner], "*", color="k", ms=12, clip_on=False, label=f"winner k = {winner}")
    if mark is not None and mark[0] <= cycles:
        ax.axvline(mark[0] - 0.5, color="#d73027", lw=1.5, label=mark[1])
    ax.set(xlabel="learning cycle", ylabel="instantiation k", yticks=range(1, M + 1))
    ax.set_title(title, fontsize=9)
    fig.legend(fontsize=7, loc="outside lower center", ncols=3)
    save_figure(fig, path, dpi=100)
    plt.close(fig)
    return before


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 6: paper experiment 1")
    ap.add_argument("--out", default="mmb-lite-lessons/06_paper_experiment1")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--paper", action="store_true", help="the paper's 100 epochs per cycle")
    ap.add_argument("--fast", action="store_true", help="20 epochs, at most 4 cycles (a smoke run)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if args.fast:
        overrides = ["protocol.epochs=20", "protocol.max_cycles=4"]
    else:
        overrides = [] if args.paper else ["protocol.epochs=40"]
    sc = load(SCENARIO, overrides=overrides)
    exp = Experiment(sc, seed=args.seed)
    try:
        summary = exp.run(out=str(out), quiet=False)
    except ScenarioError as exc:             # e.g. --out names a folder holding other files
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    rec = read_run(out)
    fig2_panel(rec.events, len(rec.summary["instantiations"]), rec.summary.get("winner"), out / "probabilities.png",
               f"experiment 1, seed {exp.seed}: p_k before each cycle")
    print(f"wrote {out / 'probabilities.png'}")
    print(f"wrote {show_file(figures.trajectories(sc, rec.arrays, out / 'trajectories.png'))}")
    print(f"wrote {show_file(figures.motor_map(sc, rec.arrays, out / 'motor_map.png'))}")
    print(f"wrote {animate.write(out, out / 'learning.gif', fps=2)}")
    if summary["converged"]:
        k = summary["winner"]
        print(f"winner: k = {k} {exp.rewards.label(k - 1)}, R = {exp.rewards.formula(k - 1)}, "
              f"after {summary['cycles']} cycles")
    else:
        print(f"not converged after {summary['cycles']} cycles")
    return {"out": out, "summary": summary}


# %%
if __name__ == "__main__":
    main(None if "ipykernel" not in sys.modules else [])
