"""The 3-D robot's physics step: what a longer step costs in behaviour and gains in speed.

For each physics step ``dt`` (``--dts``, ms; the co-simulation rounds it so that an integer
number of steps fits the CPG's communication step h = 20.8 ms: 1 -> 0.99, 2 -> 2.08,
3 -> 2.98, 4 -> 4.17, 5 -> 5.21, 7 -> 6.94, 10 -> 10.4 ms) this script builds paper_exp1's 3-D robot
(``--set backend.dart.dt_s=...``, plus any ``--set`` given here) and measures, in one process:

* the **backend conformance suite** (``mmb_lite.testing.conformance``), every check;
* **stride speed** (straight walk, 10 leg cycles after 2 to settle, as in the suite) and
  **turn rate** in place (mean of left and right, 4 leg cycles after 1);
* the **learning-relevant behaviour of a decision**, as the protocol uses it: ``--epochs``
  epochs of ``leg_cycles_per_epoch`` decisions from paper_exp1's jittered start, each
  decision a random heading set-point reached by turn-then-stride (the same set-points for
  every dt). Per decision: the time the turn took, the heading error when it ended, the
  stride's length and its **walked-direction error** (direction of the stride's
  displacement against the set-point);
* **wall time and CPU time per simulated second** of that decision workload, ``--repeats``
  times, configurations interleaved so that load drifts hit all alike; the medians are
  reported and the speed-ups are the medians against the ``--baseline`` step (2 ms, the
  default before this study) measured in the same run. On a loaded machine the CPU-time
  ratio is the steadier of the two.

Deviations are relative to the ``--reference`` step (1 ms). Prints JSON::

    {"machine": .., "h_ms": .., "configs": {"2": {"dt_ms": .., "conformance": {...},
     "stride_speed_m_s": .., "turn_rate_deg_s": .., "decisions": {...},
     "wall_per_sim_s": [...], "wall_per_sim_s_median": .., "speedup_vs_baseline": ..,
     "cpu_per_sim_s": [...], "cpu_per_sim_s_median": .., "cpu_speedup_vs_baseline": ..,
     "deviation_vs_reference": {...}}, ...}}

Usage: python benchmarks/dart_step.py [--dts 1 2 3 4 5 7 10] [--epochs 50] [--repeats 3]
       [--timing-epochs 8] [--set backend.dart.servo_gain=40 ...] > out.json
       python benchmarks/dart_step.py --table out.json      # the markdown table of docs/studies.md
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
from mmb_lite.cosim import Trace
from mmb_lite.scenario import loads
from mmb_lite.testing import conformance

SCENARIO = "scenarios/paper_exp1.toml"


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _sets(dt_ms: float, extra: list[str]) -> list[str]:
    return [f"backend.dart.dt_s={dt_ms / 1000.0!r}", *extra]


def make(dt_ms: float, extra: list[str]):
    sc = load(SCENARIO, _sets(dt_ms, extra))
    return sc, assembly.cosimulation(sc, "dart")


def run_conformance(dt_ms: float, extra: list[str]) -> dict:
    """Every conformance check on the suite's own scenario with this step; name -> 'pass' or the failure."""
    text = conformance._SCENARIO + "\n[backend.dart]\n" + "\n".join(
        f"{s.split('=', 1)[0].removeprefix('backend.dart.')} = {s.split('=', 1)[1]}" for s in _sets(dt_ms, extra))
    sc = loads(text, source="<conformance>")
    saved = conformance.scenario
    conformance.scenario = lambda: sc
    checks = [(name, getattr(conformance, name), {}) for name in conformance.__all__
              if name != "test_reaches_heading_setpoints"]
    checks += [(f"test_reaches_heading_setpoints[{a}]", conformance.test_reaches_heading_setpoints,
                {"setpoint_deg": a}) for a in (90.0, -90.0, 180.0, 30.0)]
    out = {}
    try:
        for name, fn, kw in checks:
            try:
                fn("dart", **kw)
                out[name] = "pass"
            except AssertionError as e:
                out[name] = f"FAIL: {str(e).splitlines()[0] if str(e) else 'assertion'}"
    finally:
        conformance.scenario = saved
    return out


def stride_speed(cs) -> float:
    cs.place((0.0, 0.0, math.radians(30)))
    cs.walk(0.0, 2 * cs.cpg.cycle_s)
    x0, y0, _ = cs.backend.pose()
    duration = 10 * cs.cpg.cycle_s
    cs.walk(0.0, duration)
    x1, y1, _ = cs.backend.pose()
    return math.hypot(x1 - x0, y1 - y0) / duration


def turn_rate(cs) -> float:
    rates = []
    for u in (1.0, -1.0):
        cs.place((0.0, 0.0, 0.0))
        cs.walk(u, cs.cpg.cycle_s)
        h0 = cs.backend.pose()[2]
        cs.walk(u, 4 * cs.cpg.cycle_s)
        rates.append(abs(math.degrees(cs.backend.pose()[2] - h0)) / (4 * cs.cpg.cycle_s))
    return statistics.mean(rates)


def decisions(sc, cs, epochs: int, seed: int = 0, with_state: bool = True) -> tuple[dict, float, float]:
    """Epochs of decisions as the protocol makes them. Returns (stats, sim s, (wall s, CPU s)).

    ``with_state``: also read the torso's tilt and height after each decision (not while timing)."""
    rng = np.random.default_rng(seed)
    x0, y0, h0 = sc.protocol.start
    jp, jh = sc.protocol.start_jitter
    per_epoch = sc.protocol.leg_cycles_per_epoch
    rows = []
    sim = 0.0
    t, cpu = time.perf_counter(), time.process_time()
    for _ in range(epochs):
        r, phi = jp * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi)
        start = (x0 + r * math.cos(phi), y0 + r * math.sin(phi), math.radians(h0 + rng.uniform(-jh, jh)))
        cs.place(start)
        for _ in range(per_epoch):
            target = rng.uniform(-math.pi, math.pi)
            before = cs.backend.pose()
            tr = Trace()
            cs.reach(target, record=tr)
            sim += tr.duration
            m = int(round(cs.heading.turn_time / cs.h))
            turned = before if m == 0 else tr.poses[m - 1]
            after = tr.poses[-1]
            dx, dy = after[0] - turned[0], after[1] - turned[1]
            st = cs.backend.state() if with_state else {}
            rows.append((abs(math.degrees(_wrap(target - before[2]))), cs.heading.turn_time,
                         abs(math.degrees(_wrap(target - turned[2]))), math.hypot(dx, dy),
                         abs(math.degrees(_wrap(math.atan2(dy, dx) - target))),
                         math.degrees(max(abs(st.get("roll", 0.0)), abs(st.get("pitch", 0.0)))),
                         st.get("height", math.nan)))
    wall = time.perf_counter() - t
    cpu = time.process_time() - cpu
    a = np.array(rows)
    big = a[:, 0] > 90.0
    stats = {
        "n": len(rows),
        "turn_time_s_median": float(np.median(a[:, 1])),
        "turn_rate_deg_s_median_over_90deg": float(np.median((a[big, 0] - a[big, 2]) / np.maximum(a[big, 1], 1e-9))),
        "turn_timeouts": int(np.sum(a[:, 1] >= sc.locomotion.turn_timeout_s - 1e-9)),
        "turn_end_error_deg_median": float(np.median(a[:, 2])),
        "stride_m_mean": float(a[:, 3].mean()),
        "stride_m_std": float(a[:, 3].std()),
        "direction_error_deg_median": float(np.median(a[:, 4])),
        "direction_error_deg_p90": float(np.percentile(a[:, 4], 90)),
        "direction_error_deg_max": float(a[:, 4].max()),
        "tilt_deg_max": float(a[:, 5].max()),
        "torso_height_m_mean": float(np.mean(a[:, 6])),
        "torso_height_m_std": float(np.std(a[:, 6])),
    }
    return stats, sim, (wall, cpu)


def table(out: dict) -> str:
    """The markdown table of docs/studies.md ("3-D physics step") from this script's JSON."""
    rows = ["| step asked (ms) | step run (ms) | steps per h | conformance | stride speed (m/s) | turn rate (deg/s) "
            "| decision stride (m), mean +- sd | walked-direction error (deg), median / p90 / max | turn rate > 90 deg (deg/s) "
            "| largest deviation from 1 ms | max tilt (deg) | wall / sim s, median | speed-up vs 2 ms, wall | CPU / sim s, median | speed-up vs 2 ms, CPU |",
            "|" + "---|" * 15]
    for key, c in out["configs"].items():
        d = c["decisions"]
        dev = max(c["deviation_vs_reference"].values(), key=abs)
        conf = "not run" if "conformance" not in c else "pass" if c["conformance_passes"] else "FAIL " + ", ".join(
            n for n, v in c.get("conformance", {}).items() if v != "pass")
        rows.append(f"| {key} | {c['dt_ms']:.2f} | {c['substeps']} | {conf} | {c['stride_speed_m_s']:.3f} "
                    f"| {c['turn_rate_deg_s']:.1f} | {d['stride_m_mean']:.3f} +- {d['stride_m_std']:.3f} "
                    f"| {d['direction_error_deg_median']:.1f} / {d['direction_error_deg_p90']:.1f} / {d['direction_error_deg_max']:.1f} "
                    f"| {d['turn_rate_deg_s_median_over_90deg']:.1f} | {100 * dev:+.1f} % | {d['tilt_deg_max']:.1f} "
                    f"| {c['wall_per_sim_s_median']:.3f} | {c['speedup_vs_baseline']:.2f} "
                    f"| {c['cpu_per_sim_s_median']:.3f} | {c['cpu_speedup_vs_baseline']:.2f} |")
    return "\n".join(rows) + "\n"


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dts", type=float, nargs="+", default=[1.0, 2.0, 3.0, 4.0, 5.0, 7.0, 10.0], help="physics steps (ms)")
    ap.add_argument("--reference", type=float, default=1.0, help="reference step (ms)")
    ap.add_argument("--baseline", type=float, default=2.0, help="step the speed-up is measured against (ms)")
    ap.add_argument("--epochs", type=int, default=50, help="epochs of decisions for the behaviour statistics")
    ap.add_argument("--timing-epochs", type=int, default=8, help="epochs per timing repeat")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--set", dest="sets", action="append", default=[], help="extra scenario override for every dt")
    ap.add_argument("--no-conformance", action="store_true")
    ap.add_argument("--timing-only", action="store_true", help="only the wall-time repeats (no suite, no behaviour)")
    ap.add_argument("--table", metavar="JSON", help="print the markdown table of a saved run's JSON and exit")
    args = ap.parse_args(argv)
    if args.table:
        with open(args.table, encoding="utf-8") as fh:
            print(table(json.load(fh)), end="")
        return {}
    dts = sorted(set(args.dts) | {args.reference, args.baseline})
    out = {"machine": f"{platform.node()} {platform.processor() or platform.machine()}",
           "sets": args.sets, "configs": {}}
    built = {}
    for d in dts:
        sc, cs = make(d, args.sets)
        built[d] = (sc, cs)
        cfg = {"dt_ms": cs.backend.dt * 1000.0, "substeps": cs.substeps}
        out["h_ms"] = cs.h * 1000.0
        cfg["wall_per_sim_s"], cfg["cpu_per_sim_s"] = [], []
        out["configs"][f"{d:g}"] = cfg
        if args.timing_only:
            continue
        if not args.no_conformance:
            cfg["conformance"] = run_conformance(d, args.sets)
            cfg["conformance_passes"] = all(v == "pass" for v in cfg["conformance"].values())
        cfg["stride_speed_m_s"] = stride_speed(cs)
        cfg["turn_rate_deg_s"] = turn_rate(cs)
        cfg["decisions"], _, _ = decisions(sc, cs, args.epochs)
    for _ in range(args.repeats):                       # interleaved: load drift hits every dt alike
        for d in dts:
            sc, cs = built[d]
            _, sim, (wall, cpu) = decisions(sc, cs, args.timing_epochs, seed=1, with_state=False)
            out["configs"][f"{d:g}"]["wall_per_sim_s"].append(wall / sim)
            out["configs"][f"{d:g}"]["cpu_per_sim_s"].append(cpu / sim)
    ref = out["configs"][f"{args.reference:g}"]
    base = out["configs"][f"{args.baseline:g}"]
    for key, cfg in out["configs"].items():
        cfg["wall_per_sim_s_median"] = statistics.median(cfg["wall_per_sim_s"])
        cfg["speedup_vs_baseline"] = statistics.median(base["wall_per_sim_s"]) / cfg["wall_per_sim_s_median"]
        cfg["cpu_per_sim_s_median"] = statistics.median(cfg["cpu_per_sim_s"])
        cfg["cpu_speedup_vs_baseline"] = statistics.median(base["cpu_per_sim_s"]) / cfg["cpu_per_sim_s_median"]
        if args.timing_only:
            continue

        def rel(a, b):
            return (a - b) / b

        cfg["deviation_vs_reference"] = {
            "stride_speed": rel(cfg["stride_speed_m_s"], ref["stride_speed_m_s"]),
            "turn_rate": rel(cfg["turn_rate_deg_s"], ref["turn_rate_deg_s"]),
            "decision_stride_mean": rel(cfg["decisions"]["stride_m_mean"], ref["decisions"]["stride_m_mean"]),
            "decision_turn_rate": rel(cfg["decisions"]["turn_rate_deg_s_median_over_90deg"],
                                      ref["decisions"]["turn_rate_deg_s_median_over_90deg"]),
        }
        cfg["within_5_percent"] = all(abs(v) <= 0.05 for v in cfg["deviation_vs_reference"].values())
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
