"""The Motor Map's learning curve on PPO's checks: what examples/ppo_pursuit.py measures, for a run.

A run of the paper's protocol trains a fresh Motor Map in every learning cycle with the
instantiation the automaton drew (eq. 1), the automaton updating its probabilities by the
critic (eqs. 2-3). Taken as the learner's policy after cycle c, the map trained in cycle c is
judged here exactly as ``ppo_pursuit.py`` judges its policy: greedy, from the same
``--checks`` starts (seeds 1,000,000 + i: the scenario's start distribution), by the
scenario's critic, through the protocol's own evaluation
(:meth:`Experiment.evaluate <mmb_lite.experiment.Experiment.evaluate>`, which a step of the
Gymnasium environment is, point for point: tests/test_gym_env.py). Its clock: the simulated
time of the run up to the end of cycle c (training and the critic's evaluations)::

    python examples/motor_map_checks.py runs/paper_exp1-planar-1 --rate 0.9

prints, per cycle, k, the automaton's max p, the run's simulated time and the success rate
on the checks, then the first cycle whose map reaches ``--rate`` and the first from which
every later map does. Exit 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys

from ppo_pursuit import CHECK_SEEDS, staying


def checks(run_dir: str, n: int):
    """Per cycle of the run: (cycle, k, max p, simulated time to its end, success rate on n checks)."""
    from mmb_lite.experiment import Experiment
    from mmb_lite.runlog import read_run

    run = read_run(run_dir)
    sc = run.scenario()
    out, sim = [], 0.0
    for c in run.cycles:
        sim += c.sim_time_s
        if c.amplitudes is None or c.input_weights is None:
            raise ValueError(f"{run_dir}: cycle {c.cycle} stored no Motor Map with its amplitudes (run it again)")
        ok = 0
        for i in range(n):
            exp = Experiment(sc, backend=run.backend, seed=CHECK_SEEDS + i)
            start = exp.draw_start()                     # the check's start, as the environment draws it
            exp.behavior.set_weights(c.input_weights, c.output_weights, c.amplitudes)
            times, poses = exp.evaluate(start, 1)
            dist = ((poses[:, 0] - exp.target[0]) ** 2 + (poses[:, 1] - exp.target[1]) ** 2) ** 0.5
            ok += bool(exp.critic(times, dist))
        out.append({"cycle": c.cycle, "k": c.k, "max_p": max(c.probabilities), "sim_time_s": sim,
                    "success_rate": ok / n})
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="motor_map_checks.py", description=__doc__.split("\n\n")[0])
    p.add_argument("run", help="a run directory of mmb-lite run")
    p.add_argument("--checks", type=int, default=20)
    p.add_argument("--rate", type=float, default=0.9)
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    a = p.parse_args(argv)
    from mmb_lite.errors import MMBError

    try:
        if a.checks < 1 or not 0.0 < a.rate <= 1.0:
            raise ValueError(f"--checks {a.checks} --rate {a.rate:g}: expected a positive count and a rate in (0, 1]")
        rows = checks(a.run, a.checks)
    except (MMBError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(rows))
        return 0
    for r in rows:
        print(f"cycle {r['cycle']:>3}  k {r['k']}  max p {r['max_p']:.2f}  simulated {r['sim_time_s']:>8.0f} s  "
              f"success {r['success_rate']:.2f}")
    hit = next((r for r in rows if r["success_rate"] >= a.rate), None)
    print(f"first cycle at success rate >= {a.rate:g}: "
          + (f"{hit['cycle']} (k = {hit['k']}), {hit['sim_time_s']:.0f} s simulated" if hit else "none"))
    kept = staying(rows, a.rate)
    if kept:
        print(f"and every cycle from {kept['cycle']} on ({kept['sim_time_s']:.0f} s simulated)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
