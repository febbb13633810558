"""What writing the run directory costs per cycle, and that it does not grow with the
number of cycles. Prints JSON.

A synthetic run of ``--cycles`` cycles (default 1000) is committed through
:class:`mmb_lite.runlog.RunWriter` exactly as a run commits its cycles (cycle file with
the arrays and the checkpoint, appended event, atomic summary), with cycle records of the
size a paper_exp1 cycle has (an evaluation path of ~1000 points, a 12-neuron map, the
summary with 8 instantiations, a checkpoint of ~2 kB). Reported, over the first and the
last ``--window`` cycles: the kilobytes written per commit (deterministic), the CPU time and
the wall time per commit (medians) and their last/first ratios (about 1 when the cost per
cycle does not grow; the wall time is dominated by fsync and so by the disk's other
users), and the time of the final merge into arrays.npz.
For comparison, the same for the rewrite-everything-per-cycle scheme the run log used
before (events.jsonl rewritten whole every cycle).

Each figure is the median over ``--repeats`` repeats (default 3).

Usage: python benchmarks/logging_cost.py [--cycles 1000] [--window 100] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from mmb_lite.record import Cycle
from mmb_lite.files import Folder
from mmb_lite.runlog import RunWriter, cycle_arrays, dumps, event_record


def fake_cycle(i: int, rng: np.random.Generator) -> Cycle:
    return Cycle(cycle=i, k=int(rng.integers(1, 9)), alpha=(0, 0, 1, 0), mode="learning",
                 success=bool(rng.random() < 0.3), min_distance_m=1.2, final_distance_m=2.3, eval_time_s=25.0,
                 start=(0.1, 0.2, 0.3), accepted_moves=231, probabilities=tuple(np.full(8, 0.125)),
                 sim_time_s=880.0, wall_time_s=1.7, path=rng.normal(size=(1000, 2)),
                 input_weights=rng.normal(size=(12, 2)), output_weights=rng.normal(size=12))


def summary(i: int) -> dict:
    return {"scenario": "bench", "status": "running", "cycles": i, "instantiations": [[1, 0, 0, 0]] * 8,
            "probabilities": [0.125] * 8, "trials": [0] * 8, "successes": [0] * 8, "wall_time_s": 0.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--window", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    reps = [one_repeat(args) for _ in range(args.repeats)]
    out = {"machine": platform.node(), "cycles": args.cycles, "window": args.window, "repeats": args.repeats}
    for key in reps[0]:
        out[key] = round(statistics.median(r[key] for r in reps), 3)
    out["growth_each_repeat"] = [round(r["growth_last_over_first"], 3) for r in reps]
    out["cpu_growth_each_repeat"] = [round(r["cpu_growth_last_over_first"], 3) for r in reps]
    print(json.dumps(out, indent=2))


def one_repeat(args) -> dict:
    rng = np.random.default_rng(0)
    state = json.dumps({"streams": [["x", {"state": 2**127, "inc": 2**100}]] * 6, "p": [0.125] * 8,
                        "x": list(rng.normal(size=200))})
    with tempfile.TemporaryDirectory() as d:
        w = RunWriter.create(Path(d) / "run", "[scenario]\nname = 'bench'\n")
        times, cpu, written = [], [], []
        run = Path(d) / "run"
        for i in range(1, args.cycles + 1):
            r = fake_cycle(i, rng)
            ev = event_record(w.run_id, r)
            t, c = time.perf_counter(), time.process_time()
            w.commit_cycle(ev, cycle_arrays(r), state, summary(i))
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
            written.append((run / "cycles" / f"{i:06d}.npz").stat().st_size + len(dumps(ev)) + 1
                           + (run / "summary.json").stat().st_size)
        t = time.perf_counter()
        w.close(dict(summary(args.cycles), status="finished"))
        merge = time.perf_counter() - t

        # the old scheme: events.jsonl rewritten whole after every cycle
        old_dir = Path(d) / "old"
        old_dir.mkdir()
        old = Folder.open(old_dir)
        events, old_times, old_cpu, old_written = [], [], [], []
        for i in range(1, args.cycles + 1):
            e = event_record("x", fake_cycle(i, rng))
            t, c = time.perf_counter(), time.process_time()
            events.append(e)
            old.write_atomic("events.jsonl", "".join(dumps(x) + "\n" for x in events).encode())
            old.write_atomic("summary.json", (dumps(summary(i), indent=2) + "\n").encode())
            old_times.append(time.perf_counter() - t)
            old_cpu.append(time.process_time() - c)
            old_written.append((old_dir / "events.jsonl").stat().st_size + (old_dir / "summary.json").stat().st_size)
        old.close()

    n = args.window

    def med(xs):
        return statistics.median(xs) * 1e3

    return {
        "kB_per_commit_first": med(written[:n]) / 1e3, "kB_per_commit_last": med(written[-n:]) / 1e3,
        "cpu_ms_first": round(med(cpu[:n]), 3), "cpu_ms_last": round(med(cpu[-n:]), 3),
        "cpu_growth_last_over_first": round(med(cpu[-n:]) / med(cpu[:n]), 3),
        "old_kB_per_commit_first": med(old_written[:n]) / 1e3,
        "old_kB_per_commit_last": med(old_written[-n:]) / 1e3,
        "old_cpu_ms_first": round(med(old_cpu[:n]), 3), "old_cpu_ms_last": round(med(old_cpu[-n:]), 3),
        "commit_ms_first": round(med(times[:n]), 3), "commit_ms_last": round(med(times[-n:]), 3),
        "growth_last_over_first": round(med(times[-n:]) / med(times[:n]), 3),
        "final_merge_s": round(merge, 3),
        "old_rewrite_ms_first": round(med(old_times[:n]), 3), "old_rewrite_ms_last": round(med(old_times[-n:]), 3),
        "old_growth_last_over_first": round(med(old_times[-n:]) / med(old_times[:n]), 3),
    }


if __name__ == "__main__":
    main()
