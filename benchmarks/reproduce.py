"""Reproduce the paper's two experiments over many seeds and write docs/reproduction.md.

For each experiment: ``--seeds`` full runs of the protocol (each its own seed), then a
table of the converged fraction, the winners, every instantiation's success rate
(pooled over all evaluations of all seeds), the median cycles to convergence and the
wall time; for experiment 1 also the *learning switched off* control (Motor Map
learning rate 0), which says how often luck alone passes the critic.

Runs in parallel over ``--jobs`` processes (default: all cores). Also prints JSON.

Usage::

    python benchmarks/reproduce.py                      # 20 seeds, both experiments, planar
    python benchmarks/reproduce.py --backend dart --seeds 3 --experiments exp1
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
EXPERIMENTS = {
    "exp1": ("scenarios/paper_exp1.toml", {2, 5, 6}),
    "exp2": ("scenarios/paper_exp2.toml", {2}),
}


def one_run(args) -> dict:
    scenario, backend, seed, overrides = args
    from mmb_lite import Experiment, load

    sc = load(ROOT / scenario, overrides=overrides)
    t = time.perf_counter()
    exp = Experiment(sc, backend=backend, seed=seed)
    summary = exp.run(out=None, quiet=True)
    summary["wall_time_s"] = time.perf_counter() - t
    summary["per_cycle"] = [(r.k + 1, r.success) for r in exp.results]
    return summary


def table(name: str, runs: list[dict], suitable: set[int], M: int) -> tuple[str, dict]:
    conv = [r for r in runs if r["converged"]]
    winners = [r["winner"] for r in conv]
    good = [w for w in winners if w in suitable]
    trials = np.zeros(M)
    wins = np.zeros(M)
    for r in runs:
        for k, ok in r["per_cycle"]:
            trials[k - 1] += 1
            wins[k - 1] += ok
    rate = np.divide(wins, trials, out=np.full(M, np.nan), where=trials > 0)
    cycles = [r["cycles"] for r in conv]
    walls = [r["wall_time_s"] for r in runs]
    others = [k for k in range(1, M + 1) if k not in suitable]
    pooled_others = wins[[k - 1 for k in others]].sum() / max(1, trials[[k - 1 for k in others]].sum())
    stats = {
        "seeds": len(runs),
        "converged": len(conv),
        "into_suitable": len(good),
        "winners": {str(k): winners.count(k) for k in sorted(set(winners))},
        "success_rate": [None if np.isnan(v) else round(float(v), 3) for v in rate],
        "trials": trials.astype(int).tolist(),
        "unsuitable_success_pooled": round(float(pooled_others), 3),
        "median_cycles": statistics.median(cycles) if cycles else None,
        "cycles_range": [min(cycles), max(cycles)] if cycles else None,
        "median_wall_s": round(statistics.median(walls), 1),
        "median_sim_s": round(statistics.median(r["sim_time_s"] for r in runs), 0),
    }
    rates = " ".join("–" if v is None else f"{v:.2f}" for v in stats["success_rate"])
    md = (f"| {name} | {len(conv)}/{len(runs)} | {len(good)}/{len(runs)} into {sorted(suitable)} | "
          f"{', '.join(f'k{k}: {n}' for k, n in stats['winners'].items())} | {rates} | "
          f"{stats['unsuitable_success_pooled']:.2f} | {stats['median_cycles']} "
          f"({stats['cycles_range'][0] if cycles else '–'}–{stats['cycles_range'][1] if cycles else '–'}) | "
          f"{stats['median_wall_s']} |")
    return md, stats


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="planar")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--experiments", nargs="+", default=["exp1", "exp2"], choices=sorted(EXPERIMENTS))
    ap.add_argument("--control-cycles", type=int, default=10,
                    help="cycles per seed of the learning-switched-off control (exp1; 0 skips it)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count())
    ap.add_argument("--out", default=str(ROOT / "docs" / "reproduction.md"))
    args = ap.parse_args()
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    jobs = []
    for e in args.experiments:
        jobs += [(e, (EXPERIMENTS[e][0], args.backend, s, [])) for s in seeds]
    if "exp1" in args.experiments and args.control_cycles > 0:
        ov = ["behavior.learning_rate=0.0", f"protocol.max_cycles={args.control_cycles}"]
        jobs += [("exp1-off", (EXPERIMENTS["exp1"][0], args.backend, s, ov)) for s in seeds]
    from tqdm import tqdm

    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(tqdm(pool.map(one_run, [j[1] for j in jobs]), total=len(jobs), desc="runs", unit="run"))
    total = time.perf_counter() - t0
    by: dict[str, list[dict]] = {}
    for (name, _), res in zip(jobs, results):
        by.setdefault(name, []).append(res)
    M = len(results[0]["instantiations"])
    rows, out = [], {"backend": args.backend, "seeds": seeds, "total_wall_s": round(total, 1)}
    for name in args.experiments:
        md, stats = table(name, by[name], EXPERIMENTS[name][1], M)
        rows.append(md)
        out[name] = stats
    if "exp1-off" in by:
        off = by["exp1-off"]
        evals = sum(len(r["per_cycle"]) for r in off)
        succ = sum(ok for r in off for _, ok in r["per_cycle"])
        per_seed = [sum(ok for _, ok in r["per_cycle"]) / len(r["per_cycle"]) for r in off]
        out["exp1_learning_off"] = {"evaluations": evals, "success_rate": round(succ / evals, 3),
                                    "worst_seed": round(max(per_seed), 3), "cycles_per_seed": args.control_cycles}
    print(json.dumps(out, indent=2))
    write_markdown(Path(args.out), args, out, rows)


def write_markdown(path: Path, args, out: dict, rows: list[str]) -> None:
    from mmb_lite.runlog import atomic_write

    header = (f"## Backend `{args.backend}` — seeds {out['seeds'][0]}–{out['seeds'][-1]}\n\n"
              f"Command: `python benchmarks/reproduce.py --backend {args.backend} --seeds {args.seeds}"
              f" --experiments {' '.join(args.experiments)}` (total wall {out['total_wall_s']} s on "
              f"{os.cpu_count()} cores).\n\n"
              "| experiment | converged | winners in the suitable set | winners | success rate k = 1..8 "
              "(pooled evaluations) | unsuitable, pooled | median cycles (range) | median wall per run (s) |\n"
              "|---|---|---|---|---|---|---|---|\n")
    body = header + "\n".join(rows) + "\n"
    if "exp1_learning_off" in out:
        off = out["exp1_learning_off"]
        body += (f"\nLearning switched off (exp1, `behavior.learning_rate = 0`, {off['cycles_per_seed']} cycles per seed): "
                 f"the critic said success in {off['success_rate']:.2f} of {off['evaluations']} evaluations "
                 f"(worst seed {off['worst_seed']:.2f}).\n")
    for name in args.experiments:
        s = out[name]
        body += (f"\n{name}: trials per instantiation {s['trials']}; median simulated time per run "
                 f"{s['median_sim_s']:.0f} s.\n")
    old = path.read_text() if path.exists() else "# Reproduction of the paper's experiments\n\nWritten by `benchmarks/reproduce.py`; one section per backend.\n\n"
    # preamble, then one section per backend: this backend's is replaced where it stands
    parts = re.split(r"(?m)^(?=## Backend `)", old)
    preamble, sections = parts[0], parts[1:]
    mine = f"## Backend `{args.backend}`"
    if any(sec.startswith(mine) for sec in sections):
        sections = [body + "\n" if sec.startswith(mine) else sec for sec in sections]
    else:
        sections.append(body + "\n")
    text = (preamble.rstrip("\n") + "\n\n" + "".join(sec.rstrip("\n") + "\n\n" for sec in sections)).rstrip("\n") + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, text.encode("utf-8"))


if __name__ == "__main__":
    main()
