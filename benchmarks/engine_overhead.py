"""Closed-loop cost per physics step against the bare physics engine, per backend.

For each backend: the *bare* engine steps the same robot with constant commands and no
Python controller; the *closed loop* is the co-simulation of paper_exp1 walking and
turning (CPG + locomotion mapping + heading controller + sensors + Motor Map decisions +
physics). Both are timed in this process on this machine, median of repeats; the ratio
is closed / bare. The closed loop is timed in the state a run spends its time in: after
``--warmup`` simulated seconds (less than one learning cycle of paper_exp1), by which the
CNN CPG replays its periodic orbit (``cpg_replaying``); ``cold_start_step_us`` is the
first ``--seconds`` from a fresh start, before that. For the planar backend the engine is
also timed through ``cpSpaceStep`` directly, as the backend calls it (``bare_raw_step_us``,
``ratio_vs_raw``): pymunk's ``Space.step`` wrapper costs about 0.5 us of the bare step.
Prints JSON::

    {"planar": {"bare_step_us": .., "closed_loop_step_us": .., "ratio": ..}, "dart": {...}}

Usage: python benchmarks/engine_overhead.py [--backends planar dart] [--repeats 5] [--seconds 20] [--warmup 600]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import time

import numpy as np

from mmb_lite import assembly, load
from mmb_lite.backends.base import LegCommands
from mmb_lite.rng import Streams

SCENARIO = "scenarios/paper_exp1.toml"


def bare(name: str, sim_seconds: float, raw: bool = False) -> float:
    """µs per physics step of the engine alone (constant commands, no controller).

    Through the engine's public Python API; ``raw`` (planar only) calls Chipmunk's
    ``cpSpaceStep`` directly, as the planar backend does, without pymunk's wrapper.
    """
    sc = load(SCENARIO)
    backend = assembly.backend(sc, name)
    backend.reset((0.0, 0.0, 0.0))
    backend.apply(LegCommands(np.zeros(6), np.ones(6, dtype=bool)))
    n = int(sim_seconds / backend.dt)
    if name == "planar" and raw:
        from pymunk._chipmunk import lib

        step, space, dt = lib.cpSpaceStep, backend.space._space, backend.dt
        t = time.perf_counter()
        for _ in range(n):
            step(space, dt)
    elif name == "planar":
        step, dt = backend.space.step, backend.dt
        t = time.perf_counter()
        for _ in range(n):
            step(dt)
    elif name == "dart":
        step = backend.world.step
        t = time.perf_counter()
        for _ in range(n):
            step(False)
    else:
        t = time.perf_counter()
        backend.step(n)
    return (time.perf_counter() - t) / n * 1e6


class ClosedLoop:
    """The co-simulation of paper_exp1 driven by Motor Map decisions, as in a run."""

    def __init__(self, name: str):
        sc = load(SCENARIO)
        streams = Streams(1)
        self.cosim = assembly.cosimulation(sc, name, streams=streams)
        self.senses = assembly.senses(sc, streams)
        self.mm = assembly.behavior(sc, streams)
        self.rewards = assembly.reward_set(sc)
        self.cosim.place((0.0, 0.0, 0.0))
        x0, y0, _ = self.cosim.backend.pose()
        self.z = self.senses.read(x0, y0)
        self.mm.reset(first_input=self.z / self.senses.scales)

    def run(self, sim_seconds: float) -> float:
        """µs per physics step over ``sim_seconds`` of simulated time."""
        cosim, senses, mm, rewards = self.cosim, self.senses, self.mm, self.rewards
        z = self.z
        steps0, t = cosim.time, time.perf_counter()
        r = rewards.reward(1, z)
        while cosim.time - steps0 < sim_seconds:
            x = z / senses.scales
            y, c = mm.act(x)
            cosim.reach(y)
            px, py, _ = cosim.backend.pose()
            if math.hypot(px, py) > 20.0:          # stay in the chemical field
                cosim.place((0.0, 0.0, float(y)))
                px, py, _ = cosim.backend.pose()
            z = senses.read(px, py)
            r_new = rewards.reward(1, z)
            mm.learn(x, c, y, r_new - r)
            r = r_new
        self.z = z
        elapsed = time.perf_counter() - t
        steps = (cosim.time - steps0) / cosim.backend.dt
        return elapsed / steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", nargs="+", default=["planar", "dart"])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per repeat")
    ap.add_argument("--warmup", type=float, default=600.0,
                    help="simulated seconds run before timing (a learning cycle of paper_exp1 is ~880 s)")
    args = ap.parse_args()
    out = {}
    for name in args.backends:
        try:
            loop = ClosedLoop(name)
            cold = loop.run(args.seconds)
            loop.run(args.warmup)
            b, c, r = [], [], []
            for _ in range(args.repeats):    # interleaved: a slow spell of the machine hits both
                b.append(bare(name, args.seconds))
                c.append(loop.run(args.seconds))
                if name == "planar":
                    r.append(bare(name, args.seconds, raw=True))
            replaying = getattr(loop.cosim.cpg, "replaying", None)
            raw = statistics.median(r) if r else None
        except Exception as exc:  # noqa: BLE001 - report, do not hide, a backend that cannot run
            out[name] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        bm, cm = statistics.median(b), statistics.median(c)
        out[name] = {"bare_step_us": round(bm, 2), "closed_loop_step_us": round(cm, 2),
                     "ratio": round(cm / bm, 2), "repeats": args.repeats, "sim_seconds": args.seconds,
                     "warmup_sim_s": args.warmup, "cpg_replaying": replaying,
                     "cold_start_step_us": round(cold, 2),
                     "bare_all_us": [round(v, 2) for v in b], "closed_all_us": [round(v, 2) for v in c]}
        if raw is not None:
            out[name].update(bare_raw_step_us=round(raw, 2), ratio_vs_raw=round(cm / raw, 2))
    out["machine"] = {"python": platform.python_version(), "processor": platform.machine()}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
