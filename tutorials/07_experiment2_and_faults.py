"""Lesson 7 — a noisy detector, and a detector that dies.

The idea. Experiment 2 of the paper: both chemicals spread with the same gaussian, but
detector 2 is noisy. Every instantiation that uses I2 sees a noisy reward increase, so
its Motor Map learns worse, and in the paper the automaton settles on chemical 1 alone,
k = 2. This lesson does not run that automaton (``mmb-lite run scenarios/paper_exp2.toml``
does; the lesson prints how long a run it allows). Part A shows the reason it would: it
forces k = 2 (I1 alone), 4 (I2 alone) and 5 (both) in turn and trains and evaluates
each a few times, with fewer epochs and a faster amplitude decay than the paper (the
figure and the printout say how many); the lesson prints whether k = 2 reached the target
more often than both others (its slow test checks that it does). Part A does not depend
on part B, so it runs in a second process while part B runs (in a notebook, after it);
its results are printed after part B's.

Part B goes beyond the paper: the automaton's probability vector is its *memory* (whether
that memory speeds re-learning is measured in docs/studies.md, "Memory after a sensor
malfunction").
``scenarios/fault_recovery.toml`` offers two rewards, k = 1: -(1/I1)^2 and
k = 2: -I1^2 - (1/I2)^2. While both detectors work only k = 1 leads to the target (k = 2
is pushed down I1 and pulled up I2 at once), and the automaton converges to k = 1. With
``continue_after_convergence`` the winner keeps being used; at cycle 7 the I1 detector
dies (reads 0). k = 1 then has no signal and fails, eq. (3) lowers its probability, and
learning resumes from the current vector; with I1 = 0, k = 2 is just -(1/I2)^2, succeeds,
and its probability passes 0.9. The lesson prints the cycle at which some p_k passed 0.9
before and after the fault (its slow test checks both, k = 1 before and k = 2 after, in
at least 4 of 5 seeds, with the lesson's epochs and cycles, which it prints: fewer than
the scenario's, to keep it short). The run goes on to ``max_cycles``: any later failure
of the winner restarts learning, so the final vector need not be converged.

What to look at. ``noise.png``: how many evaluations of k = 2, 4, 5 reached the target
under the noisy detector.
``fault/recovery.png``: p_1 and p_2 over the cycles, the fault cycle marked, each cycle's
success or failure; ``fault/learning.gif``: the run as an animation (evaluation path and
probability vector per cycle); ``fault/probabilities.png``: the paper's Fig. 2 of it in one
panel (as in lesson 05).

Question. Why does a dead detector turn k = 2 from a wrong reward into a right one, while
a *noisy* detector (part A) makes every reward that uses it learn worse? Hint: what does each do to
the reward increase dR?

Run: python tutorials/07_experiment2_and_faults.py --out DIR [--seed N] [--fast]
"""

# %%
import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mmb_lite import Experiment, load, read_run  # noqa: E402
from mmb_lite.viz import animate, figures  # noqa: E402
from mmb_lite import assembly  # noqa: E402
from mmb_lite.errors import ScenarioError  # noqa: E402
from mmb_lite.course import in_background, lesson_main, save_figure, scenario_path, show_file  # noqa: E402

FAULT_SCENARIO = scenario_path("fault_recovery.toml", globals().get("__file__"))   # beside the lesson or the notebook
PART_B = ["protocol.epochs=20", "protocol.max_cycles=10"]     # shorter than the scenario's 40 epochs and 15 cycles
PART_B_FAST = ["protocol.epochs=6", "protocol.max_cycles=8"]
EXP2_SCENARIO = scenario_path("paper_exp2.toml", globals().get("__file__"))


# %% [markdown]
# Part A: the same learning cycle, forced to one instantiation at a time.

# %%
PART_A, PART_A_FAST = (3, 12), (1, 5)      # (trained maps per k, epochs each)
PART_A_DECAY = 0.05           # the Motor Map's amplitude decay in part A (faster than the paper's)


def part_a_scenario(epochs):
    return load(EXP2_SCENARIO, overrides=[f"protocol.epochs={epochs}", f"behavior.amplitude_decay={PART_A_DECAY}"])


def success_rates(trials, epochs, ks=(2, 4, 5)):
    """Train and evaluate each k of experiment 2 ``trials`` times; successes per k."""
    sc = part_a_scenario(epochs)
    wins = {}
    for k in ks:
        exp = Experiment(sc, seed=k)
        wins[k] = sum(exp.run_cycle(c, k=k).success for c in range(1, trials + 1))   # k forced
    return wins


# %% [markdown]
# Part B: the fault. ``fault_cycle`` is read from the scenario, so the analysis stays
# right if you move the fault.

# %%
def fault_cycle(scenario) -> int:
    return min(f.start_cycle for s in scenario.sensors for f in s.faults)


def before_and_after(cycles, fault, stop=0.9):
    """(cycle where some p_k first passed ``stop`` before the fault, its k;
    the same from the fault on) — None where it did not happen. After the fault only a
    new convergence counts: p must have dropped to ``stop`` or below first (a lucky
    success of the old winner at the fault cycle is not a re-convergence). ``cycles``: a
    run's :class:`~mmb_lite.record.Cycle` objects."""
    def first(numbers, dropped):
        for c in cycles:
            if c.cycle not in numbers:
                continue
            if max(c.probabilities) <= stop:
                dropped = True
            elif dropped:
                return c.cycle, int(np.argmax(c.probabilities)) + 1
        return None
    last = max(c.cycle for c in cycles)
    return first(range(1, fault), True), first(range(fault, last + 1), False)


def fig2_panel(events, M, winner, path, title, mark=None):
    """The paper's Fig. 2 as one panel (:func:`mmb_lite.viz.figures.probability_panel`), saved."""
    fig, before = figures.probability_panel(events, M, winner, title, mark)
    save_figure(fig, path, dpi=100)
    return before


def recovery_figure(run_cycles, fault, path, title):
    cycles = np.array([c.cycle for c in run_cycles])
    p = np.array([c.probabilities for c in run_cycles])
    fig, ax = plt.subplots(figsize=(10, 3.8), layout="constrained")
    if fault <= cycles.max():
        ax.axvspan(fault - 0.5, cycles.max() + 0.5, color="#fee0d2", label=f"I1 detector dead (from cycle {fault})")
        ax.axvline(fault - 0.5, color="#d73027", lw=1.2)
    else:
        title += f" (the run ended before the fault at cycle {fault})"
    for j, (color, name) in enumerate([("#2166ac", "k = 1: -(1/I1)^2"), ("#b2182b", "k = 2: -I1^2 - (1/I2)^2")]):
        ax.plot(cycles, p[:, j], "-", color=color, lw=1.5, label=f"p after the cycle, {name}")
        for c in run_cycles:
            if c.k == j + 1:
                ax.plot(c.cycle, 1.06 + 0.05 * j, "o" if c.success else "x", color=color, ms=5, mew=1.5)
    ax.axhline(0.9, color="k", lw=0.6, ls=":", label="stop probability 0.9")
    ax.set(xlabel="learning cycle", ylabel="probability", ylim=(0, 1.15), xlim=(0.5, cycles.max() + 0.5),
           xticks=range(1, cycles.max() + 1, 2 if cycles.max() > 12 else 1))
    ax.set_yticks([0, 0.2, 0.4, 0.6, 0.8, 1.0])
    ax.set_title(title + "\n(top markers: the cycle's selection, o = success, x = failure)", fontsize=9)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    save_figure(fig, path, dpi=100)
    plt.close(fig)
    return path


# %%
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description="Lesson 7: noise and faults")
    ap.add_argument("--out", default="mmb-lite-lessons/07_experiment2_and_faults")
    ap.add_argument("--seed", type=int, default=None, help="seed of part B (default: the scenario's)")
    ap.add_argument("--fast", action="store_true", help="1 trial per k of 5 epochs, "
                                                        "an 8-cycle part B of 6 epochs (a smoke run)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    trials, epochs = PART_A_FAST if args.fast else PART_A
    # part A does not depend on part B: it runs in a second process while part B runs here
    part_a = in_background(success_rates, trials, epochs)

    overrides = PART_B_FAST if args.fast else PART_B
    sc = load(FAULT_SCENARIO, overrides=overrides)
    print(f"part B: {FAULT_SCENARIO.name} with {sc.protocol.epochs} epochs per cycle, {sc.protocol.max_cycles} cycles")
    exp = Experiment(sc, seed=args.seed)
    rundir = out / "fault"
    try:
        summary = exp.run(out=str(rundir), quiet=True)
    except ScenarioError as exc:             # e.g. --out DIR/fault holds files of something else
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    gif = in_background(animate.write, rundir, rundir / "learning.gif", 2)     # drawn meanwhile
    run = read_run(rundir)                          # the run directory, as a reader sees it
    cycles = run.cycles                             # one Cycle per learning cycle (k 1-based)
    fault = fault_cycle(sc)
    fig2_panel(run.event_records(), len(run.instantiations), run.winner, rundir / "probabilities.png",
               f"fault recovery, seed {exp.seed}: p_k before each cycle", mark=(fault, f"I1 detector dead from cycle {fault}"))
    print(f"wrote {rundir / 'probabilities.png'}")
    before, after = before_and_after(cycles, fault, sc.learner.stop_probability)
    print("cycle: k, + success / - failure, (c) converged mode:")
    print("  " + "  ".join(f"{c.cycle}:{c.k}{'+' if c.success else '-'}{'c' if c.mode == 'converged' else ''}"
                         for c in cycles))
    print(f"before the fault (cycles 1-{fault - 1}): "
          + (f"p_{before[1]} passed 0.9 at cycle {before[0]}" if before else "no convergence"))
    if fault > len(cycles):
        print(f"the run ended at cycle {len(cycles)}, before the fault at cycle {fault}")
    else:
        print(f"from the fault on (cycles {fault}-{len(cycles)}): "
              + (f"p_{after[1]} passed 0.9 at cycle {after[0]}" if after else "no re-convergence"))
    print(f"wrote {recovery_figure(cycles, fault, rundir / 'recovery.png', f'fault recovery, seed {exp.seed}')}")
    print(f"wrote {show_file(gif())}")

    wins = part_a()
    rewards = assembly.reward_set(part_a_scenario(epochs))
    for k, w in wins.items():
        print(f"k = {k} {rewards.formula(k):>18s}: {w}/{trials} evaluations reached the target")
    exp2 = load(EXP2_SCENARIO)
    print(f"the paper's automaton on experiment 2: mmb-lite run scenarios/{EXP2_SCENARIO.name} "
          f"(up to {exp2.protocol.max_cycles} cycles of {exp2.protocol.epochs} epochs)")
    best = wins[2] > max(w for k, w in wins.items() if k != 2)
    print(f"part A: k = 2 (I1 alone) reached the target {'more' if best else 'not more'} often than k = 4 and 5 "
          f"({', '.join(f'k = {k}: {w}/{trials}' for k, w in wins.items())})")
    noisy = [(c, sn) for sn in exp2.sensors for c in exp2.world.chemicals if c.name == sn.chemical and sn.noise_std]
    fig, ax = plt.subplots(figsize=(5, 3.6), layout="constrained")
    bars = ax.bar([str(k) for k in wins], [w / trials for w in wins.values()], color=["#7b2fbe", "#b8b8b8", "#b8b8b8"])
    ax.bar_label(bars, labels=[f"{w}/{trials}" for w in wins.values()], fontsize=8)     # a 0 bar is still read
    ax.set(ylim=(0, 1.12), xlabel="instantiation k (2: I1 alone, 4: I2 alone, 5: both)", ylabel="success rate")
    ax.set_yticks([0, 0.25, 0.5, 0.75, 1.0])
    ax.set_title("experiment 2, " + ", ".join(f"detector {c.name} noisy (std {sn.noise_std / c.params['peak']:g} x peak)"
                                                for c, sn in noisy)
                 + f"\nn = {trials} trained maps per k, {epochs} epochs each, amplitude decay {PART_A_DECAY:g}", fontsize=9)
    save_figure(fig, out / "noise.png", dpi=100)
    plt.close(fig)

    return {"out": out, "wins": wins, "trials": trials, "epochs": epochs, "cycles": cycles, "fault": fault,
            "before": before, "after": after, "summary": summary}


# %%
if __name__ == "__main__":
    lesson_main(main)
