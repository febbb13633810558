"""Micro-benchmark of one control tick: CPG step + locomotion mapping + a Motor Map
decision, without physics. Prints JSON (median of repeats, µs per call).

The CNN CPG is timed four ways: integrating every step with the exact piece-wise affine
integrator (the default; what a run does with ``replay = false``), integrating with RK4
(``integrator = "rk4"``), wrapped in the orbit replay before its orbit repeats (a run's
first few hundred leg cycles: the layer integrates a cycle ahead and reads it out at once;
each repeat starts from a fresh random state, ``--cold-n`` ticks, too few for the orbit to
repeat), and wrapped in the orbit replay once its orbit repeats (the rest of a run).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

import numpy as np

from mmb_lite.control.cnn_cpg import CNNCPG
from mmb_lite.control.locomotion import HeadingSetpoint, LocomotionMapping
from mmb_lite.control.motor_map import MotorMap
from mmb_lite.control.replay import OrbitReplay


def bench(fn, n: int, repeats: int, before=None) -> float:
    out = []
    for _ in range(repeats):
        if before is not None:
            before()
        t = time.perf_counter()
        for _ in range(n):
            fn()
        out.append((time.perf_counter() - t) / n * 1e6)
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cold-n", type=int, default=4000, help="ticks per repeat before the orbit repeats")
    args = ap.parse_args()
    integrating = CNNCPG(cycle_s=2 / 3)
    rk4 = CNNCPG(cycle_s=2 / 3, integrator="rk4")
    cold = OrbitReplay(CNNCPG(cycle_s=2 / 3))
    replaying = OrbitReplay(CNNCPG(cycle_s=2 / 3))
    for cpg in (integrating, rk4, replaying):
        cpg.advance(1000 * cpg.cycle_s)           # long enough for the orbit to repeat
    assert replaying.replaying
    starts = np.random.default_rng(1)

    def fresh_start():
        cold.reset(starts)
    mm = MotorMap(2, np.random.default_rng(0))
    mm.reset(np.array([0.2, 1.0]))
    x = np.array([0.25, 1.0])
    h = replaying.dt

    def decision():
        y, c = mm.act(x)
        mm.learn(x, c, y, 0.01)

    res = {}
    cases = (("integrating", integrating, args.n, args.repeats, None),
             ("integrating_rk4", rk4, args.n, args.repeats, None),
             ("replay_layer_before_the_repeat", cold, args.cold_n,
              max(args.repeats, args.repeats * args.n // args.cold_n), fresh_start),
             ("replaying", replaying, args.n, args.repeats, None))
    for label, cpg, n, repeats, before in cases:
        mapping = LocomotionMapping(math.radians(25), cpg.swing_fraction, cpg.cycle_s)
        ctrl = HeadingSetpoint(math.radians(3), 4.0, 1.0, 0.5, cpg.cycle_s)

        def cpg_step():
            cpg.advance(h)

        def phase_and_mapping():
            mapping(cpg.phase(), cpg.swing(), 0.1, h)

        def tick():
            u = ctrl.steer(0.3, h) if not ctrl.done else (ctrl.start(1.0) or 0.0)
            cpg.advance(h)
            mapping(cpg.phase(), cpg.swing(), u, h)

        res[label] = {k: round(v, 2) for k, v in {
            "cpg_step_us": bench(cpg_step, n, repeats, before),
            "phase_and_mapping_us": bench(phase_and_mapping, n, repeats, before),
            "control_tick_us": bench(tick, n, repeats, before)}.items()}
        if before is not None:
            assert not cpg.replaying
    res["motor_map_decision_us"] = round(bench(decision, args.n // 10, args.repeats), 2)
    # one tick per communication step; one decision per ~2 s of simulated time
    res["decisions_per_tick"] = round(h / 2.0, 4)
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
