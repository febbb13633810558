"""Closed-loop cost per physics step against the bare physics engine, per backend.

For each backend the *closed loop* is the co-simulation of paper_exp1 walking and turning
(CPG + locomotion mapping + heading controller + sensors + Motor Map decisions + the
backend's servo and stance code + physics). The *bare* engine is the same robot under the
same joint commands, recorded from the closed loop and replayed open-loop straight into
the engine's public API, with nothing of mmb-lite in the loop:

* planar: per communication step the six hip motor rates are set, a ground pivot is made
  and added at each touchdown and removed at each lift-off, then ``space.step`` runs;
* dart: per communication step the skeleton's joint-velocity commands are set, then
  ``world.step`` runs.

So the ratio closed / bare is what mmb-lite adds to the engine's own work. Both are timed
in this process on this machine, interleaved, median of repeats. The closed loop is timed
in the state a run spends its time in: after ``--warmup`` simulated seconds (less than
one learning cycle of paper_exp1), by which the CNN CPG replays its periodic orbit
(``cpg_replaying``); ``cold_start_step_us`` is the first ``--seconds`` from a fresh start.
``mapping_memo`` (planar): the same closed loop with the locomotion mapping's memo of
replayed rhythm arrays switched off, and the memo's share of that step. Prints JSON::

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


from mmb_lite import assembly, load
from mmb_lite.rng import Streams

SCENARIO = "scenarios/paper_exp1.toml"
START = (0.0, 0.0, 0.0)


class ClosedLoop:
    """The co-simulation of paper_exp1 driven by Motor Map decisions, as in a run."""

    def __init__(self, name: str):
        sc = load(SCENARIO)
        streams = Streams(1)
        self.cosim = assembly.cosimulation(sc, name, streams=streams)
        self.senses = assembly.senses(sc, streams)
        self.mm = assembly.behavior(sc, streams)
        self.rewards = assembly.reward_set(sc)
        self.cosim.place(START)
        x0, y0, _ = self.cosim.backend.pose()
        self.z = self.senses.read(x0, y0)
        self.mm.reset(first_input=self.z / self.senses.scales)

    def run(self, sim_seconds: float) -> float:
        """µs per physics step over ``sim_seconds`` of simulated time."""
        cosim, senses, mm, rewards = self.cosim, self.senses, self.mm, self.rewards
        z = self.z
        steps0, t = cosim.time, time.perf_counter()
        r = rewards.reward(2, z)
        while cosim.time - steps0 < sim_seconds:
            x = z / senses.scales
            y, c = mm.act(x)
            cosim.reach(y)
            px, py, _ = cosim.backend.pose()
            if math.hypot(px, py) > 20.0:          # stay in the chemical field
                cosim.place((0.0, 0.0, float(y)))
                px, py, _ = cosim.backend.pose()
            z = senses.read(px, py)
            r_new = rewards.reward(2, z)
            mm.learn(x, c, y, r_new - r)
            r = r_new
        self.z = z
        elapsed = time.perf_counter() - t
        steps = (cosim.time - steps0) / cosim.backend.dt
        return elapsed / steps * 1e6

    def record(self, sim_seconds: float) -> list:
        """The joint commands the backend gives its engine over ``sim_seconds`` from START,
        one entry per communication step (not timed)."""
        backend, log = self.cosim.backend, []
        apply = backend.apply
        substeps = self.cosim.substeps

        def recording_apply(commands):
            apply(commands)
            if hasattr(backend, "motors"):             # planar: motor rates, stance
                log.append(([m.rate for m in backend.motors], list(backend.stance), substeps))
            else:                                      # dart: joint-velocity commands
                log.append((backend.skel.getCommands().copy(), None, substeps))

        backend.apply = recording_apply
        try:
            self.cosim.place(START)
            self.run(sim_seconds)
        finally:
            del backend.apply
        return log


def bare(name: str, log: list, dt: float) -> float:
    """µs per physics step of the engine alone, replaying ``log`` open-loop with step ``dt``."""
    sc = load(SCENARIO)
    backend = assembly.backend(sc, name)
    backend.set_dt(dt)
    backend.reset(START)
    dt = backend.dt
    steps = sum(n for _, _, n in log)
    if name == "planar":
        import pymunk

        set_rate = pymunk.SimpleMotor.rate.fset            # as the backend sets it
        space, motors, legs, static = backend.space, backend.motors, backend.legs, backend.space.static_body
        foot, force = backend.foot, backend.pin_force
        pins = list(backend.pins)
        stance = list(backend.stance)
        t = time.perf_counter()
        for rates, new_stance, n in log:
            for motor, rate in zip(motors, rates):
                set_rate(motor, rate)
            if new_stance != stance:
                for i in range(6):
                    if new_stance[i] and not stance[i]:
                        pin = pymunk.PivotJoint(static, legs[i], legs[i].local_to_world(foot), foot)
                        pin.max_force = force
                        space.add(pin)
                        pins[i] = pin
                    elif stance[i] and not new_stance[i]:
                        space.remove(pins[i])
                stance = new_stance
            for _ in range(n):
                space.step(dt)
        return (time.perf_counter() - t) / steps * 1e6
    skel, world = backend.skel, backend.world
    t = time.perf_counter()
    for commands, _, n in log:
        skel.setCommands(commands)
        for _ in range(n):
            world.step(False)
    return (time.perf_counter() - t) / steps * 1e6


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
            log = loop.record(args.seconds)
            b, c, m = [], [], []
            for _ in range(args.repeats):    # interleaved: a slow spell of the machine hits all
                b.append(bare(name, log, loop.cosim.backend.dt))
                c.append(loop.run(args.seconds))
                if name == "planar":
                    m.append(_without_mapping_memo(loop, args.seconds))
            replaying = getattr(loop.cosim.cpg, "replaying", None)
        except Exception as exc:  # noqa: BLE001 - report, do not hide, a backend that cannot run
            out[name] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        bm, cm = statistics.median(b), statistics.median(c)
        out[name] = {"bare_step_us": round(bm, 2), "closed_loop_step_us": round(cm, 2),
                     "ratio": round(cm / bm, 2), "repeats": args.repeats, "sim_seconds": args.seconds,
                     "warmup_sim_s": args.warmup, "cpg_replaying": replaying,
                     "cold_start_step_us": round(cold, 2),
                     "bare_all_us": [round(v, 2) for v in b], "closed_all_us": [round(v, 2) for v in c]}
        if m:
            mm = statistics.median(m)
            out[name]["mapping_memo"] = {"closed_loop_without_memo_step_us": round(mm, 2),
                                         "memo_share_of_closed_loop_step": round((mm - cm) / mm, 3)}
    out["machine"] = {"python": platform.python_version(), "processor": platform.machine()}
    print(json.dumps(out, indent=2))


class _NoMemo(dict):
    """A memo that never remembers."""

    def __setitem__(self, key, value) -> None:
        pass


def _without_mapping_memo(loop: ClosedLoop, seconds: float) -> float:
    """The closed loop with the locomotion mapping's memo switched off (every tick maps
    the rhythm afresh): what the memo saves."""
    mapping = loop.cosim.mapping
    memo, mapping._memo = mapping._memo, _NoMemo()    # the one private name a benchmark touches
    try:
        return loop.run(seconds)
    finally:
        mapping._memo = memo


if __name__ == "__main__":
    main()
