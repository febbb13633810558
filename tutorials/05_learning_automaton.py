"""Lesson 5 — learning the reward's structure with a learning automaton.

The idea. Which basic reward units should the Motor Map use? Each *instantiation*
alpha_k (a 0/1 vector over S = {I1, I2, 1/I1, 1/I2}, no unit with its inverse) is an
action of a learning automaton. It picks k with probability p_k; the Motor Map is
trained with R = sum_j -alpha_j r_j^2 (eq. 1); a critic says success or failure; p is
updated by the linear reward-penalty rule (eqs. 2-3, beta = 0.5, gamma = 0.6) until
some p_k > 0.9.

Here the critic is synthetic: instantiation k succeeds with the rate the planar robot
showed in experiment 1 (docs/reproduction.md, every evaluation of its 60 held-out seeds
pooled): 0, .78, .01, .01, .81, .79, 0, 0. That isolates the automaton: L_R-P (the paper's), L_R-I (ignore failures) and a
pursuit automaton, each run 300 times.

What to look at. ``fig2_lrp.png``: one L_R-P run, the paper's Fig. 2 folded into one
panel: a column per cycle, the shade of each cell is p_k before that cycle's selection,
the selected k is marked (o = success, x = failure), the star is the final winner.
``automata.png``: which instantiation wins, and after how many cycles, for each automaton.

The pursuit automaton moves p toward the instantiation with the best estimated success
rate, argmax_k d_k, and a tie goes to the *first* index. Untried instantiations count as
1.0, so once every instantiation has been tried and every trial so far has failed, all
estimates tie at 0 and p is pushed toward k = 1 — whose success rate is 0 — until it
passes 0.9. The lesson prints how many pursuit runs won that way and what each had
tried — how many depends on the success rates, and may be none; every win of an
instantiation with success rate 0 is such a tie (the tests check it, and make such runs
with a critic that never says success).

Question. With beta = 0.5, four successes in a row of any instantiation pass 0.9. Is the
paper's automaton choosing the *best* instantiation, or the first good one?

Run: python tutorials/05_learning_automaton.py --out DIR
"""

# %%
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mmb_lite.learning.automata import LinearRewardInaction, LinearRewardPenalty, Pursuit  # noqa: E402
from mmb_lite.learning.reward import RewardSet  # noqa: E402
from mmb_lite.viz import figures  # noqa: E402
from mmb_lite.course import in_background, lesson_main, save_figure  # noqa: E402

# experiment 1's pooled success rates (docs/reproduction.md): 180/230, 1/67, 1/71, 141/175, 204/259
SUCCESS = np.array([0.0, 180 / 230, 1 / 67, 1 / 71, 141 / 175, 204 / 259, 0.0, 0.0])
PAPER_ORDER = [(1, 0, 0, 0), (0, 0, 1, 0), (0, 1, 0, 0), (0, 0, 0, 1),
               (0, 0, 1, 1), (0, 1, 1, 0), (1, 0, 0, 1), (1, 1, 0, 0)]


# %% [markdown]
# One run of an automaton against the synthetic critic: select, ask the critic, update,
# until some p_k passes 0.9.

# %%
def run(automaton, critic_rng, max_cycles=150):
    events = []
    for cycle in range(1, max_cycles + 1):
        i = automaton.select()                     # an index into p: instantiation k = i + 1
        ok = bool(critic_rng.random() < SUCCESS[i])
        automaton.update(i, ok)
        events.append({"cycle": cycle, "k": i + 1, "success": ok, "probabilities": automaton.p.tolist()})
        if automaton.converged:
            break
    return events


# %% [markdown]
# The paper's Fig. 2 draws one panel per cycle; here the whole run is one panel: a column
# per cycle, the shade is p_k before that cycle's selection.

# %%
def fig2_panel(events, M, winner, path, title, mark=None):
    """The paper's Fig. 2 as one panel (:func:`mmb_lite.viz.figures.probability_panel`), saved."""
    fig, before = figures.probability_panel(events, M, winner, title, mark)
    save_figure(fig, path, dpi=100)
    return before


# %% [markdown]
# Many runs of one automaton: who wins, after how many cycles, and the runs won by an
# instantiation that never succeeds (with what the automaton knew when it converged).

# %%
def automata(M):
    """Each automaton of the comparison, made from a seed."""
    return {
        "L_R-P (0.5, 0.6)": lambda s: LinearRewardPenalty(M, np.random.default_rng(s), beta=0.5, gamma=0.6),
        "L_R-I (0.5)": lambda s: LinearRewardInaction(M, np.random.default_rng(s), beta=0.5),
        "pursuit (0.3)": lambda s: Pursuit(M, np.random.default_rng(s), beta=0.3),
    }


def tournament(make, runs):
    winners, cycles, zero_rate_wins = [], [], []
    for s in range(runs):
        la = make(s)
        ev = run(la, np.random.default_rng(10_000 + s))
        winners.append(0 if la.winner is None else la.winner + 1)
        cycles.append(len(ev))
        if la.winner is not None and SUCCESS[la.winner] == 0:
            d = getattr(la, "estimates", None)          # pursuit's success estimates d_k
            zero_rate_wins.append({"run": s, "k": la.winner + 1, "cycles": len(ev),
                                   "trials": getattr(la, "trials", None),
                                   "estimates": None if d is None else d.copy()})
    return winners, cycles, zero_rate_wins


def tie(win) -> str:
    """What the estimates were when a zero-rate instantiation won."""
    d = win["estimates"]
    if d is None:
        return "no estimates"
    top = np.flatnonzero(d == d.max())
    if len(top) == len(d):
        return f"all {len(d)} estimates tied at {d.max():g}, the tie went to k = {top[0] + 1}"
    return f"estimates {d.max():g} at k = {(top + 1).tolist()}"


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 5: learning automata")
    ap.add_argument("--out", default="mmb-lite-lessons/05_learning_automaton")
    ap.add_argument("--fast", action="store_true", help="100 runs per automaton instead of 300")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rs = RewardSet(["I1", "I2", "1/I1", "1/I2"], PAPER_ORDER)

    lrp = LinearRewardPenalty(rs.M, np.random.default_rng(3), beta=0.5, gamma=0.6)
    events = run(lrp, np.random.default_rng(4))
    winner = None if lrp.winner is None else lrp.winner + 1
    fig2 = in_background(fig2_panel, events, rs.M, winner, out / "fig2_lrp.png",     # drawn meanwhile
                         f"one L_R-P run (beta 0.5, gamma 0.6): {len(events)} cycles until some p_k > 0.9")
    print(f"one L_R-P run: {len(events)} cycles, winner k = {winner}")

    runs = 100 if args.fast else 300
    makers = automata(rs.M)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4), layout="constrained")
    width = 0.27
    result = {"runs": runs, "fig2": {"events": events, "winner": winner}}
    for i, (name, make) in enumerate(makers.items()):
        winners, cycles, zero_rate_wins = tournament(make, runs)
        counts = np.bincount(winners, minlength=rs.M + 1)[1:] / runs
        result[name] = {"winners": counts, "median_cycles": float(np.median(cycles)),
                        "zero_rate_wins": zero_rate_wins}
        x = np.arange(1, rs.M + 1) + (i - 1) * width
        a1.bar(x, counts, width, label=name)
        for k in sorted({w["k"] for w in zero_rate_wins}):
            n = sum(w["k"] == k for w in zero_rate_wins)
            a1.annotate(f"{name.split()[0]}: {n} run{'s' if n > 1 else ''}\n"
                        + "\n".join(sorted({tie(w).replace(", ", ",\n") for w in zero_rate_wins if w["k"] == k})),
                        (x[k - 1], counts[k - 1]), (2.55, 0.12), fontsize=7,
                        arrowprops={"arrowstyle": "->", "lw": 0.6})
        a2.hist(cycles, bins=np.arange(0, max(cycles) + 3, 2), histtype="step", label=f"{name}: median {np.median(cycles):.0f}")
        print(f"{name:18s} winners {np.round(counts, 2)}  median cycles {np.median(cycles):.0f}")
        for w in zero_rate_wins:
            tried = "" if w["trials"] is None else f", trials per k {w['trials'].astype(int).tolist()}"
            est = "" if w["estimates"] is None else f", estimates {np.round(w['estimates'], 2).tolist()}"
            print(f"  run {w['run']} won k = {w['k']} (success rate 0) after {w['cycles']} cycles{tried}{est}: {tie(w)}")
    a1.set(xlabel="instantiation k", ylabel="fraction of runs won")
    a1.set_title(f"who wins (n = {runs} runs each); true success rates:\n" + " ".join(f"{v:.2f}" for v in SUCCESS),
                 fontsize=10)
    a1.legend(fontsize=8)
    a2.set(xlabel="cycles to convergence", ylabel="runs")
    a2.set_title(f"how fast (n = {runs} runs each)", fontsize=10)
    a2.legend(fontsize=8)
    save_figure(fig, out / "automata.png", dpi=110)
    plt.close("all")
    result["fig2"]["before"] = fig2()
    print(f"lesson 5: figures in {out}")
    result["out"] = out
    return result


# %%
if __name__ == "__main__":
    lesson_main(main)
