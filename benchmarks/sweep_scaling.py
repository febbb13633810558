"""How a sweep scales: the same 8 short runs on 1 and 2 local processes and on a Dask cluster.

Eight runs of ``paper_exp1`` (seeds 1-8, ``protocol.max_cycles`` = ``--cycles``), each
configuration a fresh study directory, the configurations interleaved in every repeat:

* ``pool_1`` / ``pool_2``  ``sweep(..., jobs=1)`` / ``jobs=2`` (the local process pool);
* ``dask_2``  a 2-worker ``distributed.LocalCluster`` (processes, loopback), the cluster
  started before the clock runs (its start-up is reported apart as ``dask_startup_s``);
* ``bare_1`` / ``bare_2``  the machine's own ceiling: 8 tasks of the bare physics engine
  (a pymunk space of seven bodies, six pivots and six motors, stepped for about as long as
  one run) on a 1- and a 2-process ``ProcessPoolExecutor``. ``bare_1 / bare_2`` is the
  speed-up two processes get on this machine at all; ``sweep_efficiency`` is the sweep's
  speed-up divided by it.

Reported: the median wall time of each (validation, runs and tables, as ``mmb-lite sweep``
spends it), the speed-up ``pool_1 / pool_2``, the ratio ``dask_2 / pool_2`` and the driver
overhead per run, ``(wall of pool_1 - sum of Experiment.run's wall times) / runs``: what the
sweep adds around the runs (pool start-up, shipping, reading the run directories, writing
the tables). The machine is printed with the numbers, and the share of its CPU that other
processes took during the benchmark and the share the hypervisor of a virtual machine took
(``steal``; Linux ``/proc/stat``): near 0 on a quiet machine, and above a few per cent the
ratios are not to be trusted.

Usage::

    python benchmarks/sweep_scaling.py                 # 3 repeats, 3 cycles per run
    python benchmarks/sweep_scaling.py --repeats 5 --cycles 5
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


class _Started:
    """An engine already entered (so its start-up is outside the timed sweep)."""

    def __init__(self, engine):
        self.engine = engine

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass

    def describe(self):
        return self.engine.describe()

    def run(self, tasks):
        return self.engine.run(tasks)


def _space():
    import pymunk

    space = pymunk.Space()
    torso = pymunk.Body(1.0, 10.0)
    space.add(torso, pymunk.Poly.create_box(torso, (0.3, 0.15)))
    for i in range(6):
        leg = pymunk.Body(0.1, 0.01)
        leg.position = (0.1 * (i % 3 - 1), 0.1 if i < 3 else -0.1)
        space.add(leg, pymunk.Segment(leg, (0, 0), (0, 0.1), 0.01),
                  pymunk.PivotJoint(torso, leg, leg.position), pymunk.SimpleMotor(torso, leg, 0.5 * (-1) ** i))
    return space


def bare_engine_task(steps: int) -> float:
    """Step the bare engine ``steps`` times; returns its wall time (s)."""
    space = _space()
    t = time.perf_counter()
    for _ in range(steps):
        space.step(0.005)
    return time.perf_counter() - t


def bare_engine(workers: int, tasks: int, steps: int) -> float:
    """Wall time of ``tasks`` bare-engine tasks on ``workers`` fresh processes."""
    from concurrent.futures import ProcessPoolExecutor

    t = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers) as pool:
        list(pool.map(bare_engine_task, [steps] * tasks))
    return time.perf_counter() - t


def _own_cpu() -> float:
    """CPU seconds of this process and its finished children (the pool's and Dask's workers)."""
    return sum(getattr(r, f) for r in (resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN))
               for f in ("ru_utime", "ru_stime"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--cycles", type=int, default=3, help="protocol.max_cycles of each run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask configuration")
    ap.add_argument("--bare-task-s", type=float, default=3.0, help="length of one bare-engine task (s)")
    args = ap.parse_args()

    from mmb_lite.study import study_from_scenario, sweep
    from mmb_lite.study.engines import DaskCluster
    from mmb_lite.study.machine import busy_cpu_seconds, machine, stolen_cpu_seconds

    study = study_from_scenario(ROOT / "scenarios/paper_exp1.toml", tuple(range(1, args.runs + 1)),
                                sets=[f"protocol.max_cycles={args.cycles}"], name="sweep_scaling")
    before = machine()
    probe = 20_000
    steps = int(probe * args.bare_task_s / bare_engine_task(probe))
    busy0, wall0, own0, stolen0 = busy_cpu_seconds(), time.perf_counter(), _own_cpu(), stolen_cpu_seconds()
    walls: dict[str, list[float]] = {"pool_1": [], "pool_2": [], "bare_1": [], "bare_2": []}
    overhead_ms: list[float] = []
    run_walls: list[float] = []
    dask = None
    startup = None
    if not args.no_dask:
        try:
            t = time.perf_counter()
            dask = DaskCluster("local", jobs=2).__enter__()
            startup = time.perf_counter() - t
            walls["dask_2"] = []
        except Exception as exc:          # noqa: BLE001 -- no [cluster] extra: report the pool only
            print(f"# Dask skipped: {exc}", file=sys.stderr)
            dask = None
    try:
        with tempfile.TemporaryDirectory(prefix="sweep_scaling-") as tmp:
            for rep in range(args.repeats):
                for name in walls:
                    out = Path(tmp) / f"{name}-{rep}"
                    if name.startswith("bare"):
                        walls[name].append(bare_engine(int(name[-1]), args.runs, steps))
                        print(f"# repeat {rep + 1}: {name} {walls[name][-1]:.2f} s", file=sys.stderr)
                        continue
                    if name == "dask_2":
                        done = sweep(study, out, quiet=True, engine=_Started(dask))
                    else:
                        done = sweep(study, out, jobs=int(name[-1]), quiet=True)
                    assert done.ran == args.runs and not done.failed, done
                    walls[name].append(done.wall_s)
                    if name == "pool_1":
                        overhead_ms.append((done.wall_s - done.run_wall_s) / args.runs * 1000)
                        run_walls.append(done.run_wall_s / args.runs)
                    print(f"# repeat {rep + 1}: {name} {done.wall_s:.2f} s", file=sys.stderr)
    finally:
        if dask is not None:
            dask.__exit__(None, None, None)
    busy1, wall1, stolen1 = busy_cpu_seconds(), time.perf_counter(), stolen_cpu_seconds()
    own = _own_cpu() - own0
    span = (wall1 - wall0) * (os.cpu_count() or 1)
    stolen = None if stolen0 is None or stolen1 is None else stolen1 - stolen0
    other_share = None if busy0 is None or busy1 is None else round(max(0.0, busy1 - busy0 - own - (stolen or 0.0)) / span, 3)
    stolen_share = None if stolen is None else round(stolen / span, 3)
    med = {k: statistics.median(v) for k, v in walls.items()}
    out = {
        "benchmark": "sweep_scaling",
        "runs": args.runs, "cycles_per_run": args.cycles, "repeats": args.repeats,
        "machine": before,
        "other_processes_cpu_share": other_share,
        "stolen_by_hypervisor_cpu_share": stolen_share,
        "median_wall_s": {k: round(v, 3) for k, v in med.items()},
        "all_walls_s": {k: [round(x, 3) for x in v] for k, v in walls.items()},
        "speedup_pool_2_over_pool_1": round(med["pool_1"] / med["pool_2"], 3),
        "median_run_wall_s": round(statistics.median(run_walls), 3),
        "driver_overhead_per_run_ms": round(statistics.median(overhead_ms), 1),
        "bare_task_s": args.bare_task_s,
        "bare_speedup_2_over_1": round(med["bare_1"] / med["bare_2"], 3),
        "sweep_efficiency": round((med["pool_1"] / med["pool_2"]) / (med["bare_1"] / med["bare_2"]), 3),
    }
    if "dask_2" in med:
        out["dask_2_over_pool_2"] = round(med["dask_2"] / med["pool_2"], 3)
        out["dask_startup_s"] = round(startup, 2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
