"""Lesson 7 — a noisy detector, and a detector that dies.

The idea. Experiment 2 of the paper: both chemicals spread with the same gaussian, but
detector 2 is noisy. Every instantiation that uses I2 sees a noisy reward increase, so
its Motor Map learns worse; the automaton learns to rely on chemical 1 alone, k = 2.
Part A trains and evaluates k = 2, 4, 5 a few times each to show why.

Part B goes beyond the paper: the automaton's probability vector is its *memory*. With
``continue_after_convergence`` the winner keeps being used; at cycle 12 the I1 detector
dies (reads 0). If the winner used I1 alone it now fails, eq. (3) lowers its
probability and learning resumes from the current vector — toward an instantiation that
uses I2. (If the winner already used both, k = 5, it keeps succeeding.)

What to look at. ``noise.png``: success of k = 2, 4, 5 under the noisy detector.
``fault/probabilities.png``: the probability vector before and after the fault.

Question. Why is k = 5 (1/I1 and 1/I2) robust to the dead detector but not to the noisy
one? Hint: what does a dead detector do to dR, and what does noise do to it?

Run: python tutorials/07_experiment2_and_faults.py --out DIR
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from mmb_lite import Experiment, load  # noqa: E402
from mmb_lite.viz import figures  # noqa: E402

HERE = Path(__file__).resolve().parent.parent / "scenarios"


def main(argv=None) -> Path:
    ap = argparse.ArgumentParser(description="Lesson 7: noise and faults")
    ap.add_argument("--out", default="mmb-lite-lessons/07_experiment2_and_faults")
    ap.add_argument("--fast", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    # Part A: the same cycle, forced to one instantiation at a time
    trials = 1 if args.fast else 3
    epochs = ["protocol.epochs=10"] if args.fast else ["protocol.epochs=60"]
    sc = load(HERE / "paper_exp2.toml", overrides=epochs)
    rates = {}
    for k in (2, 4, 5):
        exp = Experiment(sc, seed=k)
        exp.learner.select = lambda k=k: k - 1          # force the instantiation
        wins = sum(exp.run_cycle(c).success for c in range(1, trials + 1))
        rates[k] = wins / trials
        print(f"k = {k} {exp.rewards.formula(k - 1):>18s}: {wins}/{trials} evaluations reached the target")
    fig, ax = plt.subplots(figsize=(5, 3.5), layout="constrained")
    ax.bar([str(k) for k in rates], list(rates.values()), color=["#7b2fbe", "#b8b8b8", "#b8b8b8"])
    ax.set(ylim=(0, 1), xlabel="instantiation k", ylabel="success rate",
           title="experiment 2: detector 2 noisy (std 0.1 x peak)")
    fig.savefig(out / "noise.png", dpi=110)
    plt.close("all")

    # Part B: recovery from a dead detector
    overrides = ["protocol.max_cycles=4", "protocol.epochs=10"] if args.fast else ["protocol.epochs=50"]
    fault = load(HERE / "fault_recovery.toml", overrides=overrides)
    exp = Experiment(fault)
    summary = exp.run(out=str(out / "fault"), quiet=False)
    for path in figures.draw_run(out / "fault"):
        print(f"wrote {path}")
    ks = [r.k + 1 for r in exp.results]
    modes = [r.mode[0] for r in exp.results]
    print("cycle: k (mode)  " + "  ".join(f"{i + 1}:{k}{m}" for i, (k, m) in enumerate(zip(ks, modes))))
    print(f"final winner: {summary['winner']}")
    return out


if __name__ == "__main__":
    main()
