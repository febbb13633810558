"""How a sweep scales: the same 8 short runs on 1 and 2 local processes and on a Dask cluster.

Eight runs of ``paper_exp1`` (seeds 1-8, ``protocol.max_cycles`` = ``--cycles``), each
configuration a fresh study directory, the configurations interleaved in every repeat:

* ``pool_1`` / ``pool_2``  ``sweep(..., jobs=1)`` / ``jobs=2`` (the local process pool);
* ``dask_2``  a 2-worker ``distributed.LocalCluster`` (processes, loopback), the cluster
  started before the clock runs (its start-up is reported apart as ``dask_startup_s``).

Reported: the median wall time of each (validation, runs and tables, as ``mmb-lite sweep``
spends it), the speed-up ``pool_1 / pool_2``, the ratio ``dask_2 / pool_2`` and the driver
overhead per run, ``(wall of pool_1 - sum of Experiment.run's wall times) / runs``: what the
sweep adds around the runs (pool start-up, shipping, reading the run directories, writing
the tables). The machine and its load average are printed with the numbers: on a shared
machine the ratios, not the seconds, are what to compare.

Usage::

    python benchmarks/sweep_scaling.py                 # 3 repeats, 3 cycles per run
    python benchmarks/sweep_scaling.py --repeats 5 --cycles 5
"""

from __future__ import annotations

import argparse
import json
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--cycles", type=int, default=3, help="protocol.max_cycles of each run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask configuration")
    args = ap.parse_args()

    from mmb_lite.study import study_from_scenario, sweep
    from mmb_lite.study.engines import DaskCluster
    from mmb_lite.study.sweep import machine

    study = study_from_scenario(ROOT / "scenarios/paper_exp1.toml", tuple(range(1, args.runs + 1)),
                                sets=[f"protocol.max_cycles={args.cycles}"], name="sweep_scaling")
    before = machine()
    walls: dict[str, list[float]] = {"pool_1": [], "pool_2": []}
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
    med = {k: statistics.median(v) for k, v in walls.items()}
    out = {
        "benchmark": "sweep_scaling",
        "runs": args.runs, "cycles_per_run": args.cycles, "repeats": args.repeats,
        "machine": before,
        "load_average_after": machine()["load_average"],
        "median_wall_s": {k: round(v, 3) for k, v in med.items()},
        "all_walls_s": {k: [round(x, 3) for x in v] for k, v in walls.items()},
        "speedup_pool_2_over_pool_1": round(med["pool_1"] / med["pool_2"], 3),
        "median_run_wall_s": round(statistics.median(run_walls), 3),
        "driver_overhead_per_run_ms": round(statistics.median(overhead_ms), 1),
    }
    if "dask_2" in med:
        out["dask_2_over_pool_2"] = round(med["dask_2"] / med["pool_2"], 3)
        out["dask_startup_s"] = round(startup, 2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
