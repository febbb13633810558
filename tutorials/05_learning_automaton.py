"""Lesson 5 — learning the reward's structure with a learning automaton.

The idea. Which basic reward units should the Motor Map use? Each *instantiation*
alpha_k (a 0/1 vector over S = {I1, I2, 1/I1, 1/I2}, no unit with its inverse) is an
action of a learning automaton. It picks k with probability p_k; the Motor Map is
trained with R = sum_j -alpha_j r_j^2 (eq. 1); a critic says success or failure; p is
updated by the linear reward-penalty rule (eqs. 2-3, beta = 0.5, gamma = 0.6) until
some p_k > 0.9.

Here the critic is synthetic: instantiation k succeeds with the rate the planar robot
showed in experiment 1 (docs/reproduction.md, every evaluation of 20 seeds pooled):
0, .74, .04, 0, .75, .81, 0, 0. That isolates the automaton: L_R-P (the paper's), L_R-I (ignore failures) and a
pursuit automaton, each run 300 times.

What to look at. ``fig2_lrp.png``: one L_R-P run in the style of the paper's Fig. 2
(violet = selected; green edge = success). ``automata.png``: which instantiation wins,
and after how many cycles, for each automaton.

Question. With beta = 0.5, four successes in a row of any instantiation pass 0.9. Is the
paper's automaton choosing the *best* instantiation, or the first good one?

Run: python tutorials/05_learning_automaton.py --out DIR
"""

# %%
import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mmb_lite.learning.automata import LinearRewardInaction, LinearRewardPenalty, Pursuit  # noqa: E402
from mmb_lite.learning.reward import RewardSet  # noqa: E402
from mmb_lite.viz import figures  # noqa: E402
from mmb_lite.course import save_figure, scenario_path, show_file  # noqa: E402

# experiment 1's pooled success rates (docs/reproduction.md): 43/58, 1/28, 48/64, 58/72
SUCCESS = np.array([0.0, 43 / 58, 1 / 28, 0.0, 48 / 64, 58 / 72, 0.0, 0.0])
PAPER_ORDER = [(1, 0, 0, 0), (0, 0, 1, 0), (0, 1, 0, 0), (0, 0, 0, 1),
               (0, 0, 1, 1), (0, 1, 1, 0), (1, 0, 0, 1), (1, 1, 0, 0)]


# %% [markdown]
# One run of an automaton against the synthetic critic: select, ask the critic, update,
# until some p_k passes 0.9.

# %%
def run(automaton, critic_rng, max_cycles=150):
    events = []
    for cycle in range(1, max_cycles + 1):
        k = automaton.select()
        ok = bool(critic_rng.random() < SUCCESS[k])
        automaton.update(k, ok)
        events.append({"cycle": cycle, "k": k + 1, "success": ok, "probabilities": automaton.p.tolist()})
        if automaton.converged:
            break
    return events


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
    summary = {"scenario": "synthetic critic", "backend": "none", "seed": 3,
               "instantiations": rs.instantiations.tolist(), "probabilities": lrp.p.tolist(),
               "winner": None if lrp.winner is None else lrp.winner + 1}
    show_file(figures.probabilities(events, summary, out / "fig2_lrp.png"))

    runs = 100 if args.fast else 300
    makers = {
        "L_R-P (0.5, 0.6)": lambda s: LinearRewardPenalty(rs.M, np.random.default_rng(s), beta=0.5, gamma=0.6),
        "L_R-I (0.5)": lambda s: LinearRewardInaction(rs.M, np.random.default_rng(s), beta=0.5),
        "pursuit (0.3)": lambda s: Pursuit(rs.M, np.random.default_rng(s), beta=0.3),
    }
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4), layout="constrained")
    width = 0.27
    result = {"runs": runs}
    for i, (name, make) in enumerate(makers.items()):
        winners, cycles = [], []
        for s in range(runs):
            la = make(s)
            ev = run(la, np.random.default_rng(10_000 + s))
            winners.append(0 if la.winner is None else la.winner + 1)
            cycles.append(len(ev))
        counts = np.bincount(winners, minlength=rs.M + 1)[1:] / runs
        result[name] = {"winners": counts, "median_cycles": float(np.median(cycles))}
        a1.bar(np.arange(1, rs.M + 1) + (i - 1) * width, counts, width, label=name)
        a2.hist(cycles, bins=np.arange(0, 60, 2), histtype="step", label=f"{name}: median {np.median(cycles):.0f}")
        print(f"{name:18s} winners {np.round(counts, 2)}  median cycles {np.median(cycles):.0f}")
    a1.set(xlabel="instantiation k", ylabel="fraction of runs won")
    a1.set_title(f"who wins (n = {runs} runs each); true success rates:\n" + " ".join(f"{v:.2f}" for v in SUCCESS),
                 fontsize=10)
    a1.legend(fontsize=8)
    a2.set(xlabel="cycles to convergence", ylabel="runs")
    a2.set_title(f"how fast (n = {runs} runs each)", fontsize=10)
    a2.legend(fontsize=8)
    save_figure(fig, out / "automata.png", dpi=110)
    plt.close("all")
    print(f"lesson 5: figures in {out}")
    result["out"] = out
    return result


# %%
if __name__ == "__main__":
    main(None if "ipykernel" not in sys.modules else [])
