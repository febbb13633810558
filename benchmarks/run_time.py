"""Wall time of full paper_exp1 runs, one process, one seed after another. Prints JSON
(median over the seeds, and each run's cycles and wall time).

Usage: python benchmarks/run_time.py [--backend planar] [--seeds 1 2 3 4 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from mmb_lite import Experiment, load

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "paper_exp1.toml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="planar")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    args = ap.parse_args()
    runs = []
    for seed in args.seeds:
        t = time.perf_counter()
        s = Experiment(load(SCENARIO), backend=args.backend, seed=seed).run(quiet=True)
        wall = time.perf_counter() - t
        runs.append({"seed": seed, "cycles": s["cycles"], "winner": s["winner"], "wall_s": round(wall, 2),
                     "wall_per_cycle_s": round(wall / s["cycles"], 3), "sim_time_s": round(s["sim_time_s"], 0)})
    out = {"backend": args.backend, "median_wall_s": statistics.median(r["wall_s"] for r in runs),
           "median_wall_per_cycle_s": statistics.median(r["wall_per_cycle_s"] for r in runs), "runs": runs}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
