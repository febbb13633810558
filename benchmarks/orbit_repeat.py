"""When the CNN CPG's float orbit repeats, and how long its period is (what the orbit
replay, ``mmb_lite.control.replay``, relies on). Prints JSON: per gait and seed, the leg
cycles integrated before the replay started and the period in steps.

The CPG starts as in a run (``assembly.cosimulation``: random state from the seed's
``cpg`` stream) and advances one communication step at a time.

Usage: python benchmarks/orbit_repeat.py [--gaits tripod ripple wave] [--seeds 1 2 3] [--max-cycles 8000]
"""

from __future__ import annotations

import argparse
import json

from mmb_lite.control.cnn_cpg import CNNCPG
from mmb_lite.control.replay import OrbitReplay
from mmb_lite.rng import Streams


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gaits", nargs="+", default=["tripod", "ripple", "wave"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument("--cycle-s", type=float, default=0.6667)
    ap.add_argument("--max-cycles", type=int, default=8000)
    args = ap.parse_args()
    out: dict = {}
    for gait in args.gaits:
        for seed in args.seeds:
            cpg = OrbitReplay(CNNCPG(gait=gait, cycle_s=args.cycle_s))
            cpg.reset(Streams(seed).generator("cpg"))
            steps = 0
            while not cpg.replaying and steps < args.max_cycles * cpg.steps_per_cycle:
                cpg.advance(cpg.dt)
                steps += 1
            out.setdefault(gait, {})[seed] = {
                "replaying": cpg.replaying,
                "cycles_before_replay": round(steps / cpg.steps_per_cycle, 1),
                "period_steps": cpg.period or None,
            }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
