"""What the Motor Map learns (#23): the study behind docs/studies/what_the_map_learns.md.

The paper trains its "Pursuing target" Motor Map "in one input configuration": a start
about 2.5 m west of the target (bearing 180 deg seen from the target), the inputs (I1, I2)
read at the body's centre, the output a world heading. This script asks what such a map
does elsewhere, and whether a map with inputs that carry bearing (two I1 detectors across
the body) and a relative-yaw output does better, with the reward-structure learning on top:

1. **train** — experiment 1 (``scenarios/paper_exp1.toml``) and the bearing map
   (``scenarios/pursuit_bearing.toml``) on the planar robot, held-out seeds (21 onward), each
   until the automaton converges (``mmb-lite run``, one run directory per seed; finished runs
   are kept, interrupted ones resumed);
2. **evaluate** — every converged run's map as trained in its last cycle (the cycle that
   converged) and every baseline (oracle, fixed_heading toward the training bearing,
   random_heading, klinotaxis, tropotaxis) from one grid of starts around the target
   (``mmb-lite evaluate``: 3 distances x 8 bearings x 2 initial headings, seed 0), and a
   reduced grid on the 3-D robot (``--backend dart``) for a few of them;
3. **PPO against the Motor Map** (``--ppo``; the ``[rl]`` extra) — PPO (``examples/ppo_pursuit.py``)
   on experiment 1's environment with R_2 and with minus the distance, ``--ppo-seeds`` (default
   0-9), each in ``ppo/ppo-<reward>-<seed>/``, and each converged run of experiment 1 judged
   cycle by cycle on the same checks (``examples/motor_map_checks.py``, ``checks/<run>.json``):
   simulated time to 9 of 10 checks, and the grid of step 2; what is measured is kept;
4. **write** — the document: tables, figures and verdicts, every number computed here.

Usage (from the repository's root; everything already measured is reused, so a stopped
run continues where it stopped)::

    python studies/what_the_map_learns.py --jobs 2                   # train, evaluate, write
    python studies/what_the_map_learns.py --seeds 21-40 --jobs 2     # more seeds
    python studies/what_the_map_learns.py --backends planar          # measure nothing on the 3-D robot
    python studies/what_the_map_learns.py --no-train                 # evaluate the finished runs only
    python studies/what_the_map_learns.py --write-only               # the document from what is measured
    python studies/what_the_map_learns.py --ppo --no-train           # PPO and the maps' checks too

Run directories go under ``--runs`` (default ``runs/what-the-map-learns``); the document and
its figures to ``--doc`` (default ``docs/studies/what_the_map_learns.md``), which is replaced
only if this script wrote it (its first line says so).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
MARK = "<!-- written by studies/what_the_map_learns.py: edit the script, not this file -->"

FAMILIES = {
    "paper": ("scenarios/paper_exp1.toml", "the paper's map",
              "paper_exp1: inputs (I1, I2) at the body's centre, output a world heading"),
    "bearing": ("scenarios/pursuit_bearing.toml", "the bearing map",
                "pursuit_bearing: inputs I1 at y = +-0.15 m (I1L, I1R), output a turn from the body's heading"),
}
SUITABLE = (2, 5, 6)                  # experiment 1's: the instantiations that maximise I1
TRAINING_BEARING = 180.0              # the paper's start (0, 0), target (2.5, 0): b = 180 deg from the target
EVAL_SEED = 0
BOUND = 0.8                           # "reaches the target": at least 0.8 of the starts
MIN_MAPS = 5                          # a family of fewer maps has no interval over maps worth the name

# (label, scenario, plugin, --set overrides, what it stands for)
BASELINES = (
    ("oracle", "scenarios/paper_exp1.toml", "oracle", (), "steers to the true bearing of the target"),
    ("fixed_heading 0°", "scenarios/paper_exp1.toml", "fixed_heading", ("behavior.heading_deg=0",),
     "the compass course toward the target as seen from the training start (east)"),
    ("random_heading", "scenarios/paper_exp1.toml", "random_heading", (), "a random walk: chance"),
    ("klinotaxis", "scenarios/paper_exp1.toml", "klinotaxis", ('behavior.inputs=["I1"]',),
     "run and tumble on the change of I1 along its path"),
    ("tropotaxis", "scenarios/pursuit_bearing.toml", "tropotaxis", (),
     "turns toward the stronger of I1L, I1R (the bearing map's detectors)"),
)
DART_BASELINES = ("oracle", "fixed_heading 0°", "tropotaxis")
DART_MAPS = 2                         # the first this many converged maps of each family on the 3-D robot


def grids():
    from mmb_lite.evaluation import Grid, even_angles

    return {"planar": Grid((1.5, 2.5, 3.5), even_angles(8), (0.0, 180.0)),
            "dart": Grid((2.5,), (0.0, 90.0, 180.0, 270.0), (0.0,))}


def parse_seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


# --------------------------------------------------------------------------- 1. train

def run_dir(runs: Path, family: str, seed: int) -> Path:
    name = Path(FAMILIES[family][0]).stem
    return runs / "train" / f"{name}-planar-{seed}"


def status(d: Path) -> str | None:
    try:
        return json.loads((d / "summary.json").read_text()).get("status")
    except (OSError, ValueError):
        return None


def train(runs: Path, seeds: list[int], jobs: int) -> None:
    """Every (family, seed) run not finished yet: ``mmb-lite run`` (or ``--resume``)."""
    todo = []
    for family, (scenario, _, _) in FAMILIES.items():
        for s in seeds:
            d = run_dir(runs, family, s)
            st = status(d)
            if st == "finished":
                continue
            cmd = ([sys.executable, "-m", "mmb_lite", "run", "--resume", str(d), "--quiet"] if st else
                   [sys.executable, "-m", "mmb_lite", "run", str(ROOT / scenario), "--backend", "planar",
                    "--seed", str(s), "--out", str(d), "--quiet"])
            todo.append(cmd)
    if not todo:
        return
    print(f"training {len(todo)} runs on {jobs} processes", flush=True)

    def one(cmd):
        r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        print(("ok   " if r.returncode == 0 else f"FAIL ({r.returncode}) ") + " ".join(cmd[3:]), flush=True)
        if r.returncode:
            print(r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "", flush=True)

    with ThreadPoolExecutor(jobs) as pool:
        list(pool.map(one, todo))


@dataclass(frozen=True)
class Trained:
    family: str
    seed: int
    path: Path
    converged: bool
    winner: int | None
    cycles: int
    into_suitable: bool
    map_cycle: int | None      # the cycle whose map is evaluated: the converged one, else the last suitable success
    map_k: int | None          # the instantiation that map was trained with


def trained(runs: Path, seeds: list[int]) -> list[Trained]:
    """The finished runs, with their outcome."""
    from mmb_lite.runlog import read_run

    out = []
    for family in FAMILIES:
        for s in seeds:
            d = run_dir(runs, family, s)
            if status(d) != "finished":
                continue
            r = read_run(d, load_arrays=False)
            best = [c for c in r.cycles if c.success and c.k in SUITABLE]
            c = r.cycles[-1] if r.converged else best[-1] if best else None
            out.append(Trained(family, s, d, r.converged, r.winner, len(r.cycles),
                               bool(r.converged and r.winner in SUITABLE),
                               None if c is None else c.cycle, None if c is None else c.k))
    return out


# --------------------------------------------------------------------------- 2. evaluate

@dataclass(frozen=True)
class Evaluated:
    label: str                 # "paper 21", "oracle", ...
    family: str                # "paper", "bearing", or "baseline"
    backend: str
    rows: tuple[dict, ...]
    k: int | None = None
    seed: int | None = None
    converged: bool = True     # a map of a run that converged (else its last suitable success)


def _cached(d: Path, grid, backend: str, run: Path | None, cycle: int | None, seed: int = EVAL_SEED):
    from mmb_lite.evaluation import rows_from_csv

    try:
        s = json.loads((d / "evaluation.json").read_text())
        rows = rows_from_csv((d / "evaluation.csv").read_text())
    except (OSError, ValueError):
        return None
    same = (s["grid"] == {"distances_m": list(grid.distances_m), "bearings_deg": list(grid.bearings_deg),
                          "headings_deg": list(grid.headings_deg)}
            and s["seed"] == seed and s["backend"] == backend
            and (run is None or (s["run"] == str(run) and s["cycle"] == cycle)))
    return rows if same and len(rows) == grid.n else None


def evaluate_all(runs: Path, done: list[Trained], jobs: int, backends=("planar", "dart"),
                 measure: bool = True) -> list[Evaluated]:
    """Every converged map and every baseline on the planar grid; some of them on the 3-D
    robot's reduced grid. With ``measure`` False only what is already measured is read."""
    from mmb_lite.evaluation import evaluate

    g = grids()
    out: list[Evaluated] = []
    for backend in ("planar", "dart"):
        if backend not in backends:
            measure_here = False                 # read what is measured, measure nothing
        else:
            measure_here = measure
        grid = g[backend]
        maps = [t for t in done if t.map_cycle is not None]
        if backend == "dart":
            maps = [t for f in FAMILIES for t in [m for m in maps if m.family == f][:DART_MAPS]]
        for t in maps:
            d = runs / "eval" / backend / f"{t.family}-{t.seed}"
            rows = _cached(d, grid, backend, t.path, t.map_cycle)
            if rows is None and measure_here:
                print(f"evaluating {t.family} {t.seed}, cycle {t.map_cycle}, on {backend} ({grid.n} starts)", flush=True)
                rows = list(evaluate(t.path, cycle=t.map_cycle, grid=grid, backend=backend, seed=EVAL_SEED, jobs=jobs,
                                     out=d).rows)
            if rows is not None:
                out.append(Evaluated(f"{t.family} {t.seed}", t.family, backend, tuple(rows), t.map_k, t.seed,
                                     t.converged))
        for label, scenario, plugin, sets, _ in BASELINES:
            if backend == "dart" and label not in DART_BASELINES:
                continue
            d = runs / "eval" / backend / label.split()[0]
            rows = _cached(d, grid, backend, None, None)
            if rows is None and measure_here:
                print(f"evaluating {label} on {backend} ({grid.n} starts)", flush=True)
                rows = list(evaluate(ROOT / scenario, behavior=plugin, overrides=list(sets), grid=grid, backend=backend,
                                     seed=EVAL_SEED, jobs=jobs, out=d).rows)
            if rows is not None:
                out.append(Evaluated(label, "baseline", backend, tuple(rows)))
    return out


# --------------------------------------------------------------------------- 2b. PPO against the Motor Map

PPO_SEEDS = tuple(range(10))
PPO_REWARDS = ("2", "distance")       # R_2 of eq. (1), an instantiation the automaton converges to; minus the distance
PPO_STEPS = 6144                      # 4 environments x 128-step rollouts x 12
PPO_ENVS, PPO_N_STEPS, PPO_CHECK_EVERY = 4, 128, 2      # examples/ppo_pursuit.py's defaults, stated
CHECKS = 10                           # the learning curve's episodes (seeds 1,000,000 + i), for PPO and the maps alike
CHECK_RATE = 0.9                      # "reaches the checks": 9 of the 10
PPO_NAMES = {"2": "PPO, R_2 = -(1/I1)²", "distance": "PPO, minus the distance"}
MM_NAME = "Motor Map, the automaton choosing R"


def ppo_dir(runs: Path, reward: str, seed: int) -> Path:
    return runs / "ppo" / f"ppo-{'R' + reward if reward != 'distance' else reward}-{seed}"


def checks_path(runs: Path, t: Trained) -> Path:
    return runs / "checks" / f"{t.path.name}.json"


def _ppo_done(d: Path, reward: str, seed: int) -> dict | None:
    """The ``ppo.json`` of a finished PPO run of this study's settings (its grid evaluated), else None."""
    try:
        s = json.loads((d / "ppo.json").read_text())
        rows = _cached(d, grids()["planar"], "planar", None, None, seed)        # PPO's grid: seeded by its seed
    except (OSError, ValueError):
        return None
    same = (s.get("steps") == PPO_STEPS and s.get("checks") == CHECKS and s.get("seed") == seed
            and s.get("envs") == PPO_ENVS and s.get("n_steps") == PPO_N_STEPS
            and [c["steps"] for c in s.get("curve", [])][:2] == [0, PPO_CHECK_EVERY * PPO_ENVS * PPO_N_STEPS]
            and str(s.get("reward", "")).startswith("distance" if reward == "distance" else f"R{reward} ")
            and s.get("frame") == "world" and not s.get("observe_heading"))
    return {**s, "rows": rows} if same and rows is not None else None


def ppo_command(d: Path, reward: str, seed: int) -> list[str]:
    g = grids()["planar"]
    return [sys.executable, str(ROOT / "examples" / "ppo_pursuit.py"), "--scenario", str(ROOT / FAMILIES["paper"][0]),
            "--reward", reward, "--seed", str(seed), "--steps", str(PPO_STEPS), "--envs", str(PPO_ENVS),
            "--n-steps", str(PPO_N_STEPS), "--check-every", str(PPO_CHECK_EVERY), "--checks", str(CHECKS),
            "--rate", f"{CHECK_RATE:g}", "--distances", ",".join(f"{v:g}" for v in g.distances_m),
            "--bearings", str(len(g.bearings_deg)), "--headings", str(len(g.headings_deg)), "--out", str(d)]


def measure_ppo(runs: Path, seeds: list[int], done: list[Trained], jobs: int) -> None:
    """PPO (``examples/ppo_pursuit.py``) for each reward and seed not measured yet, and each
    finished run of the paper's map judged cycle by cycle on the same checks
    (``examples/motor_map_checks.py``). What is measured is kept; a stopped PPO run starts again."""
    todo: list[tuple[list[str], Path | None]] = []
    for reward in PPO_REWARDS:
        for s in seeds:
            d = ppo_dir(runs, reward, s)
            if _ppo_done(d, reward, s) is None:
                todo.append((ppo_command(d, reward, s), None))
    for t in (t for t in done if t.family == "paper"):
        if _checks_done(runs, t) is None:
            todo.append(([sys.executable, str(ROOT / "examples" / "motor_map_checks.py"), str(t.path),
                          "--checks", str(CHECKS), "--json"], checks_path(runs, t)))
    if not todo:
        return
    print(f"PPO and the maps' checks: {len(todo)} jobs on {jobs} processes", flush=True)

    def one(job):
        cmd, out = job
        if out is None and _ppo_done(Path(cmd[-1]), cmd[cmd.index("--reward") + 1], int(cmd[cmd.index("--seed") + 1])):
            return                         # measured meanwhile (by another run of this script)
        r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        print(("ok   " if r.returncode == 0 else f"FAIL ({r.returncode}) ") + " ".join(Path(c).name for c in cmd[1:3])
              + (f" {cmd[2]}" if out is not None else f" --reward {cmd[cmd.index('--reward') + 1]} --seed "
                 f"{cmd[cmd.index('--seed') + 1]}"), flush=True)
        if r.returncode:
            print(r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "", flush=True)
        elif out is not None:
            rows = json.loads(r.stdout)
            _write(out, (json.dumps({"run": cmd[2], "checks": CHECKS, "cycles": len(rows), "rows": rows}, indent=1)
                         + "\n").encode())

    with ThreadPoolExecutor(jobs) as pool:
        list(pool.map(one, todo))


def _checks_done(runs: Path, t: Trained) -> list[dict] | None:
    try:
        s = json.loads(checks_path(runs, t).read_text())
    except (OSError, ValueError):
        return None
    return s["rows"] if s.get("run") == str(t.path) and s.get("checks") == CHECKS and s.get("cycles") == t.cycles \
        else None


@dataclass(frozen=True)
class Learner:
    """One learner's run, judged on the checks: when it first reached :data:`CHECK_RATE`, from
    when on it kept it to the end of its training (simulated seconds; None: never), and how long
    it trained; and its final policy (or map) from the grid of starts."""
    name: str
    seed: int
    first: float | None
    first_at: str               # "1024 steps" or "cycle 3 (k = 2)"
    kept: float | None
    kept_at: str
    end: float                  # simulated time at the end of training (PPO's last step, the automaton's stop)
    end_at: str
    untrained: float | None     # PPO's success rate before any update
    rows: tuple[dict, ...]      # the grid (the final policy, or the map of the converged cycle)
    judged: tuple[float, ...]   # the simulated times at which it was judged
    cycle_rows: tuple[dict, ...] | None = None      # a Motor Map's checks, cycle by cycle (k, success rate)


def _staying(curve: list[dict]) -> dict | None:
    """The first point from which every later point reaches :data:`CHECK_RATE` (as ppo_pursuit.staying)."""
    for i, c in enumerate(curve):
        if all(d["success_rate"] >= CHECK_RATE - 1e-12 for d in curve[i:]):
            return c
    return None


def _first(curve: list[dict]) -> dict | None:
    return next((c for c in curve if c["success_rate"] >= CHECK_RATE - 1e-12), None)


def learners(runs: Path, seeds: list[int], done: list[Trained], evs: list[Evaluated]) -> list[Learner]:
    """The PPO runs and the paper's maps' runs measured so far, as :class:`Learner` s."""
    out = []
    for reward in PPO_REWARDS:
        for s in seeds:
            p = _ppo_done(ppo_dir(runs, reward, s), reward, s)
            if p is None:
                continue
            curve = p["curve"]
            hit, kept = _first(curve), _staying(curve)
            out.append(Learner(PPO_NAMES[reward], s, hit and hit["sim_time_s"], f"{hit['steps']} steps" if hit else "–",
                               kept and kept["sim_time_s"], f"{kept['steps']} steps" if kept else "–",
                               curve[-1]["sim_time_s"], f"{curve[-1]['steps']} steps", curve[0]["success_rate"],
                               tuple(p["rows"]), tuple(c["sim_time_s"] for c in curve)))
    grid = {e.seed: e for e in evs if e.family == "paper" and e.backend == "planar"}
    for t in (t for t in done if t.family == "paper" and t.converged and t.seed in grid):
        rows = _checks_done(runs, t)
        if rows is None:
            continue
        hit, kept = _first(rows), _staying(rows)
        at = lambda c: f"cycle {c['cycle']} (k = {c['k']})" if c else "–"          # noqa: E731
        out.append(Learner(MM_NAME, t.seed, hit and hit["sim_time_s"], at(hit), kept and kept["sim_time_s"], at(kept),
                           rows[-1]["sim_time_s"], f"cycle {rows[-1]['cycle']}, k = {rows[-1]['k']}", None,
                           grid[t.seed].rows, (0.0,) + tuple(c["sim_time_s"] for c in rows), tuple(rows)))
    return out


def _times(ls: list[Learner], which: str) -> tuple[list[float], list[bool]]:
    """Times to :data:`CHECK_RATE` (``which``: "first" or "kept"), censored at the end of training when never."""
    ts = [getattr(x, which) for x in ls]
    return [x.end if t is None else t for x, t in zip(ls, ts)], [t is not None for t in ts]


# --------------------------------------------------------------------------- statistics

def at_training_bearing(r: dict) -> bool:
    return abs(((r["bearing_deg"] - TRAINING_BEARING) + 180.0) % 360.0 - 180.0) < 1e-9


def count(rows, keep=lambda r: True) -> tuple[int, int]:
    rs = [r for r in rows if keep(r)]
    return sum(bool(r["success"]) for r in rs), len(rs)


def per_map_rates(evs: list[Evaluated], keep) -> list[float]:
    out = []
    for e in evs:
        s, n = count(e.rows, keep)
        if n:
            out.append(s / n)
    return out


def fmt_rate(s: int, n: int) -> str:
    from mmb_lite.study.wording import fmt_rate as f

    return f(s, n)


def fmt_maps(rates: list[float], what: str = "map") -> str:
    """The mean of the maps' rates with its bootstrap 95 % interval over maps (or runs: ``what``)."""
    from mmb_lite.study.stats import bootstrap_mean

    if not rates:
        return "–"
    m, lo, hi = bootstrap_mean(rates)
    return f"{m:.2f} [{lo:.2f}, {hi:.2f}] over {len(rates)} {what}{'s' if len(rates) != 1 else ''}"


def bound_verdict(text: str, evs: list[Evaluated], keep, bound: float = BOUND) -> dict:
    """"At least ``bound`` of the starts reach the target", three-valued. For several maps both
    intervals must agree: the Wilson interval of the pooled starts and the bootstrap interval
    of the mean over maps (one map's starts are not independent of each other)."""
    from mmb_lite.study.stats import bootstrap_mean, claim_side, wilson
    from mmb_lite.study.verdicts import FAILS, HOLDS, UNDECIDED

    s = sum(count(e.rows, keep)[0] for e in evs)
    n = sum(count(e.rows, keep)[1] for e in evs)
    if n == 0:
        return {"text": text, "state": "not measured", "measured": "–"}
    sides = [claim_side(*wilson(s, n), bound)]
    measured = f"starts: {fmt_rate(s, n)}"
    rates = per_map_rates(evs, keep)
    few = 1 < len(evs) < MIN_MAPS
    if len(evs) > 1:
        _, lo, hi = bootstrap_mean(rates)
        sides.append(0 if few else claim_side(lo, hi, bound))
        measured += f"; mean of the maps {fmt_maps(rates)}"
    state = HOLDS if all(x > 0 for x in sides) else FAILS if all(x < 0 for x in sides) else UNDECIDED
    label = state if state != UNDECIDED else f"not decided at n = {len(evs)} maps" if len(evs) > 1 else \
        f"not decided at n = {n}"
    if few:
        measured += f" (fewer than {MIN_MAPS} maps: too few for an interval over maps, so not decided)"
    return {"text": text, "state": state, "label": label, "measured": measured}


def runs_verdict(text: str, s: int, n: int, bound: float) -> dict:
    from mmb_lite.study.verdicts import fraction_verdict

    v = fraction_verdict({"at_least": bound}, s, n)
    if v is None:
        return {"text": text, "state": "not measured", "measured": "–"}
    return {"text": text, "state": v.state, "label": v.label, "measured": v.measured + (f" ({v.note})" if v.note else "")}


def comparisons(pairs: list[tuple[str, list[float], list[float]]]) -> list[dict]:
    """Per-map rates of one family against another's (difference of means, bootstrap 95 %
    interval, permutation test), Holm-adjusted together."""
    from mmb_lite.study.stats import holm
    from mmb_lite.study.verdicts import compare_means

    cmps = [(text, compare_means({"kind": "failures"}, a, b, what="success rate")) for text, a, b in pairs]
    adjusted = holm([c.p for _, c in cmps])
    tested = sum(not math.isnan(c.p) for _, c in cmps)
    out = []
    for (text, a, b), (_, c), p in zip(pairs, cmps, adjusted):
        v = c.verdict(p, tested)
        note = v.note
        if a and b and math.comb(len(a) + len(b), len(a)) <= 10_000:       # the test enumerates every split
            floor = 1 / math.comb(len(a) + len(b), len(a)) if len(a) != len(b) else 2 / math.comb(2 * len(a), len(a))
            note = (note + "; " if note else "") + (f"at {len(a)} vs {len(b)} maps the permutation test's smallest "
                                                    f"p-value is {floor:.2g}")
        out.append({"text": text, "state": v.state, "label": v.label, "measured": v.measured + (f" ({note})" if note else "")})
    return out


# --------------------------------------------------------------------------- the maps' headings

def map_headings(done: list[Trained], family: str):
    """For each converged map of ``family``: the heading its first greedy decision commands
    (world frame) from starts all around the target at 2.5 m facing it, next to the bearing
    of the target; and its neurons' input and output weights."""
    from mmb_lite.angles import wrap_angle
    from mmb_lite.evaluation import from_run
    from mmb_lite.experiment import Experiment
    from mmb_lite.rng import Streams

    out = []
    for t in (t for t in done if t.family == family and t.map_cycle is not None):
        subject = from_run(t.path, t.map_cycle)
        exp = Experiment(subject.scenario(), backend="planar", seed=EVAL_SEED, streams=Streams(EVAL_SEED, spawn_key=(10**6,)))
        exp.behavior.set_weights(**subject.weights)
        tx, ty = exp.target
        bearings = np.arange(0.0, 360.0, 5.0)
        commanded = []
        for b in bearings:
            rb = math.radians(b)
            pose = (tx + 2.5 * math.cos(rb), ty + 2.5 * math.sin(rb), float(wrap_angle(rb + math.pi)))
            exp.cosim.place(pose)
            y, _ = exp.behavior.act(exp.inputs(exp.read(1)), explore=False)
            h = float(wrap_angle(pose[2] + y)) if getattr(exp.behavior, "frame", "world") == "body" else y
            commanded.append(h)
        target_bearing = np.radians(bearings) + math.pi                  # from the start to the target
        err = np.degrees(wrap_angle(np.asarray(commanded) - target_bearing))
        # from the training bearing (2.5 m west of the target), the target phi off the heading: the turn commanded
        offsets = np.arange(-180.0, 180.0, 5.0)
        turns = []
        for phi in offsets:
            heading = float(wrap_angle(-math.radians(phi)))               # the target (due east) phi to the left
            exp.cosim.place((tx - 2.5, ty, heading))
            y, _ = exp.behavior.act(exp.inputs(exp.read(1)), explore=False)
            h = float(wrap_angle(heading + y)) if getattr(exp.behavior, "frame", "world") == "body" else y
            turns.append(math.degrees(float(wrap_angle(h - heading))))
        W, V, A = (subject.weights[k] for k in ("input_weights", "output_weights", "amplitudes"))
        initial = subject.scenario().behavior.params["initial_amplitude"]       # a neuron never accepted keeps it
        out.append({"seed": t.seed, "k": t.map_k, "bearings": bearings, "error_deg": err, "offsets": offsets,
                    "turn_deg": np.array(turns),
                    "W": W, "V": np.degrees(V), "trained": A < initial - 1e-12,
                    "scales": exp.senses.scales[exp._inputs]})
    return out


# --------------------------------------------------------------------------- figures

def figure_headings(paper, bearing, path: Path) -> None:
    from mmb_lite.viz.canvas import new_figure

    fig = new_figure(figsize=(11, 9), layout="constrained")
    (a, b), (c, dd) = fig.subplots(2, 2)
    # (a) the paper's maps: output heading along I1 (I2 is constant)
    d = np.linspace(0.0, 4.5, 200)
    from matplotlib import colormaps

    for i, m in enumerate(paper):                   # tab20: no two of up to 20 maps share a colour
        tr = m["trained"]
        a.scatter(m["W"][tr, 0], m["V"][tr], s=28, color=colormaps["tab20"](i % 20),
                  label=f"seed {m['seed']} (k = {m['k']})", zorder=3)
    a.scatter(np.concatenate([m["W"][~m["trained"], 0] for m in paper]) if paper else [],
              np.concatenate([m["V"][~m["trained"]] for m in paper]) if paper else [],
              s=10, color="0.7", marker="x", label="untrained neurons", zorder=2)
    from mmb_lite import load

    sc = load(ROOT / FAMILIES["paper"][0])        # I1 (gaussian, peak 1) over the square of training starts
    (tx, ty), (sx, sy, _), (jx, _) = sc.world.target, sc.protocol.start, sc.protocol.start_jitter
    sigma = sc.world.chemicals[0].params["sigma"]
    near, far = math.hypot(tx - sx, ty - sy) - jx, math.hypot(abs(tx - sx) + jx, abs(ty - sy) + jx)
    lo, hi = math.exp(-far ** 2 / (2 * sigma ** 2)), math.exp(-near ** 2 / (2 * sigma ** 2))
    a.axvspan(lo, hi, color="#ffd92f", alpha=0.35, label="I1 over the training starts")
    a.axhline(0.0, color="#d73027", lw=1.5, label="bearing of the target from the training start")
    a.set_xlabel("neuron's input weight w_I1 (I1 / peak)")
    a.set_ylabel("neuron's output: world heading (deg)")
    a.set_ylim(-180, 180)
    a.set_yticks(range(-180, 181, 90))
    a.set_title("(a) the paper's maps: every neuron (w_I1, heading)", fontsize=9)
    a.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)   # beside: no neuron under it
    # (b) the bearing maps: neurons over the (I1L, I1R) plane, coloured by their turn
    from matplotlib import colormaps
    from matplotlib.colors import Normalize

    norm, cmap = Normalize(-180, 180), colormaps["twilight_shifted"]
    for m in bearing:
        tr = m["trained"]
        sc = b.scatter(m["W"][tr, 0], m["W"][tr, 1], c=m["V"][tr], cmap=cmap, norm=norm, s=30, edgecolors="k",
                       linewidths=0.3)
    top = max([float(m["W"].max()) for m in bearing] + [0.4]) * 1.1
    b.plot([0, top], [0, top], color="#d73027", lw=1.2, label="I1L = I1R: the target ahead (turn 0)")
    b.set_xlim(0, top)
    b.set_ylim(0, top)
    b.set_aspect("equal")
    b.set_xlabel("input weight w_I1L (left detector)")
    b.set_ylabel("input weight w_I1R (right detector)")
    b.set_title("(b) the bearing maps' trained neurons, coloured by their turn", fontsize=9)
    b.legend(fontsize=6, loc="lower right")
    if bearing:
        fig.colorbar(sc, ax=b, label="turn (deg, + left)", shrink=0.8)
    # (c) both: the heading error of the first decision from every side
    for ms, colour in ((paper, "#1f78b4"), (bearing, "#33a02c")):
        for m in ms:
            e = np.array(m["error_deg"], dtype=float)
            e[1:][np.abs(np.diff(e)) > 180.0] = np.nan          # no line across the wrap at +-180 deg
            c.plot(m["bearings"], e, color=colour, lw=1, alpha=0.8)
    c.plot([], [], color="#1f78b4", label="the paper's maps")
    c.plot([], [], color="#33a02c", label="the bearing maps")
    c.axhline(0.0, color="#d73027", lw=1.5, label="heading at the target")
    c.axvline(TRAINING_BEARING, color="0.4", ls="--", lw=1, label="the training bearing")
    c.set_xlabel("bearing of the start from the target (deg); 2.5 m, facing it")
    c.set_ylabel("commanded heading - bearing to the target (deg)")
    c.set_xlim(0, 355)
    c.set_xticks(range(0, 361, 90))
    c.set_ylim(-180, 180)
    c.set_yticks(range(-180, 181, 90))
    c.set_title("(c) the first decision's heading error from every side, facing the target", fontsize=9)
    c.legend(fontsize=6, loc="lower left")
    # (d) from the training bearing: the turn commanded against the target's angle off the heading
    for ms, colour in ((paper, "#1f78b4"), (bearing, "#33a02c")):
        for m in ms:
            t = np.array(m["turn_deg"], dtype=float)
            t[1:][np.abs(np.diff(t)) > 180.0] = np.nan
            dd.plot(m["offsets"], t, color=colour, lw=1, alpha=0.8)
    dd.plot([-180, 180], [-180, 180], color="#d73027", lw=1.5, label="the turn that faces the target")
    dd.plot([], [], color="#1f78b4", label="the paper's maps")
    dd.plot([], [], color="#33a02c", label="the bearing maps")
    dd.set_xlabel("the target's angle off the heading (deg, + left); 2.5 m west of it")
    dd.set_ylabel("turn commanded by the first decision (deg, + left)")
    for ax in (dd,):
        ax.set_xlim(-180, 180)
        ax.set_ylim(-180, 180)
        ax.set_xticks(range(-180, 181, 90))
        ax.set_yticks(range(-180, 181, 90))
    dd.set_title("(d) at the training start: the first turn against where the target is", fontsize=9)
    dd.legend(fontsize=6, loc="upper left")
    _write(path, render_png(fig))


def figure_generalisation(evs: list[Evaluated], path: Path) -> None:
    from mmb_lite.study.stats import wilson
    from mmb_lite.viz.canvas import new_figure

    planar = [e for e in evs if e.backend == "planar"]
    g = grids()["planar"]
    groups = [(FAMILIES["paper"][1], [e for e in planar if e.family == "paper"], "#1f78b4"),
              (FAMILIES["bearing"][1], [e for e in planar if e.family == "bearing"], "#33a02c")]
    colours = {"oracle": "#d73027", "fixed_heading 0°": "#ff7f00", "random_heading": "0.5", "klinotaxis": "#6a3d9a",
               "tropotaxis": "#b15928"}
    groups += [(e.label, [e], colours.get(e.label, "k")) for e in planar if e.family == "baseline"]
    fig = new_figure(figsize=(12, 4.2), layout="constrained")
    a, b = fig.subplots(1, 2, gridspec_kw={"width_ratios": [2.2, 1]})
    for i, (label, es, colour) in enumerate(groups):
        if not es:
            continue
        shift = (i - (len(groups) - 1) / 2) * 3.0
        for ax, axis, values in ((a, "bearing_deg", g.bearings_deg), (b, "distance_m", g.distances_m)):
            xs, ys, lo, hi = [], [], [], []
            for v in values:
                s = sum(count(e.rows, lambda r: r[axis] == v)[0] for e in es)
                n = sum(count(e.rows, lambda r: r[axis] == v)[1] for e in es)
                w = wilson(s, n)
                xs.append(v + (shift if axis == "bearing_deg" else shift / 40))
                ys.append(s / n)
                lo.append(s / n - w[0])
                hi.append(w[1] - s / n)
            ax.errorbar(xs, ys, yerr=[lo, hi], color=colour, marker="o", ms=4, lw=1.2, capsize=2,
                        label=label + (f" ({len(es)})" if len(es) > 1 else ""))
    a.axvline(TRAINING_BEARING, color="0.4", ls="--", lw=1)
    a.text(TRAINING_BEARING + 3, 1.03, "training bearing", fontsize=7, color="0.3")
    a.set_xticks(g.bearings_deg)
    a.set_xlabel("bearing of the start seen from the target (deg)")
    a.set_ylabel("reached the target (fraction of starts, Wilson 95 %)")
    a.set_ylim(-0.03, 1.1)
    a.set_title(f"by bearing, over {len(g.distances_m)} distances x {len(g.headings_deg)} initial headings", fontsize=9)
    fig.legend(*a.get_legend_handles_labels(), fontsize=7, ncol=7, loc="outside lower center")
    b.axvline(2.5, color="0.4", ls="--", lw=1)
    b.set_xticks(g.distances_m)
    b.set_xlabel("distance of the start from the target (m)")
    b.set_ylim(-0.03, 1.1)
    b.set_title(f"by distance, over {len(g.bearings_deg)} bearings x {len(g.headings_deg)} headings", fontsize=9)
    _write(path, render_png(fig))


# --------------------------------------------------------------------------- 3. the document

def table(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def other(r: dict) -> bool:
    return not at_training_bearing(r)


def behaviour_rows(evs: list[Evaluated], backend: str) -> list[list[str]]:
    rows = []
    for family in FAMILIES:
        es = [e for e in evs if e.family == family and e.backend == backend]
        if not es:
            continue
        cells = [f"{FAMILIES[family][1]} ({len(es)} map{'s' if len(es) != 1 else ''})"]
        for keep in (lambda r: True, at_training_bearing, other):
            cells.append(f"{fmt_rate(*_pool(es, keep))}; maps {fmt_maps(per_map_rates(es, keep))}")
        rows.append(cells)
    for e in (e for e in evs if e.family == "baseline" and e.backend == backend):
        rows.append([e.label] + [fmt_rate(*count(e.rows, keep)) for keep in (lambda r: True, at_training_bearing, other)])
    return rows


def _pool(es, keep) -> tuple[int, int]:
    return sum(count(e.rows, keep)[0] for e in es), sum(count(e.rows, keep)[1] for e in es)


def by_axis_rows(evs: list[Evaluated], axis: str, values) -> list[list[str]]:
    rows = []
    labels = [(FAMILIES[f][1], [e for e in evs if e.family == f]) for f in FAMILIES] + \
             [(e.label, [e]) for e in evs if e.family == "baseline"]
    for label, es in labels:
        if es:
            rows.append([label] + [fmt_rate(*_pool(es, lambda r, v=v: r[axis] == v)) for v in values])
    return rows


def reading(planar: list[Evaluated], done: list[Trained], paper_h: list[dict]) -> list[str]:
    """The page's conclusions, each sentence from the numbers it states."""
    base = {e.label: e for e in planar if e.family == "baseline"}
    fam = {f: [e for e in planar if e.family == f] for f in FAMILIES}
    out = []

    def rates(es, keep):
        return fmt_rate(*_pool(es, keep))

    if fam["paper"]:
        fh = base.get("fixed_heading 0°")
        heads = [m["V"][m["trained"]] for m in paper_h if m["trained"].any()]
        inside = sum(int(np.sum(np.abs(v) <= 45.0)) for v in heads)
        total = sum(len(v) for v in heads)
        s = (f"* **The paper's map behaves like a compass course.** From the bearing it trained on it reached the target from "
             f"{rates(fam['paper'], at_training_bearing)} of the starts, from the other bearings {rates(fam['paper'], other)}")
        if fh is not None:
            s += (f"; the fixed heading toward the target as seen from the training start (east) did "
                  f"{fmt_rate(*count(fh.rows, at_training_bearing))} and {fmt_rate(*count(fh.rows, other))}")
        s += (f". {inside} of the {total} trained neurons of the {len(heads)} maps command a world heading within ±45° "
              "of east, whatever their input (figure, panel a): its inputs, I1 and I2 at the body's centre, say how far "
              "the target is, not where, and its output is a world heading, so what one start teaches it is the direction "
              "of the target from that start.")
        out.append(s)
    parts = [f"`{label}` {rates([base[label]], lambda r: True)}" for label in base]
    if parts:
        out.append("* **Baselines from the same starts:** " + ", ".join(parts) + " (all starts). A reading of one "
                   "chemical along the robot's own path (klinotaxis) or across its body (tropotaxis) carries the bearing "
                   "the paper's inputs lack.")
    tb = [t for t in done if t.family == "bearing"]
    if tb:
        judged = {f: critic_counts([t for t in done if t.family == f]) for f in FAMILIES}
        conv = sum(t.converged for t in tb)
        into = sum(t.into_suitable for t in tb)
        with_map = sum(t.map_cycle is not None for t in tb)
        s = (f"* **The bearing map and the automaton.** Of {len(tb)} finished runs of `pursuit_bearing`, {conv} converged "
             f"within {load_cap('bearing')} cycles ({into} into {{2, 5, 6}}) and {with_map} trained at least one map that "
             "passed the critic with a suitable instantiation. The critic passed the suitable instantiations in "
             f"{fmt_rate(*judged['bearing'][0])} of their learning cycles (the paper's map: {fmt_rate(*judged['paper'][0])}), "
             f"the others in {fmt_rate(*judged['bearing'][1])} ({fmt_rate(*judged['paper'][1])}); L_R-P (beta 0.5, "
             "gamma 0.6) needs a run of successes of one instantiation to pass p > 0.9, and a suitable instantiation "
             "whose maps pass the critic in few of its cycles rarely gets one."
             + (" Every success was a suitable instantiation's: the critic still tells them from the others, but the "
                "automaton does not settle on one." if judged["bearing"][1][0] == 0 else ""))
        if fam["bearing"]:
            s += (f" The maps evaluated here are each run's last one that passed the critic (a selected sample, not a "
                  f"typical cycle's map); they reached the target from the training bearing from "
                  f"{rates(fam['bearing'], at_training_bearing)}"
                  f" of the starts and from the other bearings {rates(fam['bearing'], other)}; mean over maps "
                  f"{fmt_maps(per_map_rates(fam['bearing'], other))} from the other bearings. By distance: "
                  + ", ".join(f"{d:g} m {rates(fam['bearing'], lambda r, d=d: r['distance_m'] == d)}"
                              for d in grids()["planar"].distances_m)
                  + " (every map was trained about 2.5 m from the target).")
        out.append(s)
    return out


def ppo_section(runs: Path, ppo_seeds: list[int], done: list[Trained], evs: list[Evaluated]) -> list[str]:
    """"PPO against the Motor Map": simulated time to :data:`CHECK_RATE` on the same checks, and
    the grid, every number from the run directories."""
    from mmb_lite.study.stats import holm
    from mmb_lite.study.survival import kaplan_meier
    from mmb_lite.study.verdicts import compare_means, compare_times
    from mmb_lite.study.wording import fmt_median_cell, fmt_num

    need = math.ceil(CHECK_RATE * CHECKS - 1e-9)
    L = ["## PPO against the Motor Map", ""]
    L += [f"Proximal Policy Optimization (Stable-Baselines3's defaults, `examples/ppo_pursuit.py`, docs/gym.md) learns "
          f"the task of the paper's map in the Gymnasium environment `'mmb_lite/PursuingTarget-v0'` on "
          f"`{FAMILIES['paper'][0]}` (planar robot): from the scenario's starts, one decision a step (a world heading), "
          f"rewarded for each decision's time by R_2 = -(1/I1)² of eq. (1) or by minus the distance, {PPO_STEPS} steps "
          f"({PPO_ENVS} environments × {PPO_N_STEPS}-step rollouts), PPO seeds {_span(ppo_seeds)}. Every "
          f"{PPO_CHECK_EVERY} rollouts ({PPO_CHECK_EVERY * PPO_ENVS * PPO_N_STEPS} steps) its greedy policy is "
          f"judged by the critic on {CHECKS} fixed episodes from the same start distribution (seeds 1,000,000 + i, never "
          "trained on); its clock is the simulated time the robot walked in training. The Motor Map with the automaton "
          "choosing its reward is each converged run of the paper's map above: the map each learning cycle trained is "
          f"judged on the same {CHECKS} episodes (`examples/motor_map_checks.py`, through the protocol's own "
          "evaluation), its clock the run's simulated time to the end of that cycle (training and the critic's "
          f"evaluations). *First*: the first check (or cycle) passing at least {need} of the {CHECKS}; *kept*: the first "
          "from which every later one does, to the end of training (PPO's last step, the automaton's stop). A learner "
          "that never gets there is censored at the end of its training. Then each final policy, and each run's map of "
          "its converged cycle, from the grid of starts above (PPO's episodes seeded by its seed plus the start's "
          "index).", ""]
    L += ["```bash", f"python studies/what_the_map_learns.py --ppo --ppo-seeds {_seed_arg(ppo_seeds)} --no-train   "
          "# PPO and the maps' checks (pip install -e \".[rl]\")", "```", ""]
    ls = learners(runs, ppo_seeds, done, evs)
    groups = [(name, [x for x in ls if x.name == name]) for name in [PPO_NAMES[r] for r in PPO_REWARDS] + [MM_NAME]]
    missing = [f"{PPO_NAMES[r]} seed {s}" for r in PPO_REWARDS for s in ppo_seeds
               if _ppo_done(ppo_dir(runs, r, s), r, s) is None]
    missing += [f"the checks of paper {t.seed}" for t in done if t.family == "paper" and t.converged
                and _checks_done(runs, t) is None]
    if not any(g for _, g in groups):
        return L + ["Not measured yet (`--ppo`).", ""]
    if missing:
        L += [f"Not measured yet (not counted): {', '.join(missing)}.", ""]
    # the row: per learner
    rows = []
    for name, g in groups:
        if not g:
            continue
        cells = [name, f"{len(g)} ({', '.join(str(x.seed) for x in g)})"]
        for which in ("first", "kept"):
            t, e = _times(g, which)
            cells.append(fmt_median_cell(kaplan_meier(t, e), [v for v, ok in zip(t, e) if ok]))
        ends = sorted(x.end for x in g)
        cells.append(f"{fmt_num(ends[len(ends) // 2])} ({fmt_num(ends[0])}–{fmt_num(ends[-1])})")
        for keep in (lambda r: True, at_training_bearing, other):
            cells.append(f"{fmt_rate(*_pool_rows([x.rows for x in g], keep))}; runs "
                         f"{fmt_maps([count(x.rows, keep)[0] / count(x.rows, keep)[1] for x in g], 'run')}")
        rows.append(cells)
    L += [f"Simulated seconds to {need} of {CHECKS} checks: the Kaplan-Meier median [95 % interval] (range of those that "
          "got there), and how many never did; the grid's starts pooled [Wilson 95 %] and the mean of the runs' rates "
          "[bootstrap 95 % over runs]:", ""]
    L += table(["learner", "runs (seeds)", "first: simulated s", "kept: simulated s", "end of training: median (range), s",
                "grid: all starts", f"grid: training bearing ({TRAINING_BEARING:g}°)", "grid: other bearings"], rows)
    L += ["", "Each run:", ""]
    prow = []
    for name, g in groups:
        for x in g:
            prow.append([name, str(x.seed), f"{x.first_at}, {fmt_num(x.first)} s" if x.first is not None else "never",
                         f"{x.kept_at}, {fmt_num(x.kept)} s" if x.kept is not None else "never",
                         f"{x.end_at}, {fmt_num(x.end)} s",
                         "–" if x.untrained is None else f"{round(x.untrained * CHECKS)} of {CHECKS}",
                         "{}/{}".format(*count(x.rows)), "{}/{}".format(*count(x.rows, at_training_bearing)),
                         "{}/{}".format(*count(x.rows, other))])
    L += table(["learner", "seed", "first", "kept", "end of training", "checks before any update",
                "grid: all", "training bearing", "other bearings"], prow)
    # how often each is judged: the resolution of its times
    gaps = {name: [b - a for x in g for a, b in zip(x.judged, x.judged[1:])] for name, g in groups if g}
    ppo_gap = [v for name in gaps if name != MM_NAME for v in gaps[name]]
    L += ["", f"PPO is judged every {PPO_CHECK_EVERY * PPO_ENVS * PPO_N_STEPS} steps, "
          + (f"about {fmt_num(float(np.median(ppo_gap)))} s of walking (median)" if ppo_gap else "–")
          + "; a Motor Map after every cycle, "
          + (f"about {fmt_num(float(np.median(gaps[MM_NAME])))} s" if gaps.get(MM_NAME) else "–")
          + ": each time is an upper bound at its learner's resolution.", ""]
    # verdicts: PPO's times and grid rates against the Motor Map's, Holm over the family
    mm = dict(groups)[MM_NAME]
    cmps = []
    for r in PPO_REWARDS:
        g = dict(groups)[PPO_NAMES[r]]
        if not g or not mm:
            continue
        for which in ("first", "kept"):
            cmps.append((f"{PPO_NAMES[r]} reaches {need} of {CHECKS} checks ({which}) in a different simulated time "
                         f"than the {MM_NAME} (log-rank; hazard ratio > 1: PPO sooner)",
                         compare_times({"kind": "cycles"}, *_times(g, which), *_times(mm, which))))
        cmps.append((f"from the other bearings, the final policies of {PPO_NAMES[r]} reach the target at a different "
                     f"rate than the maps of the {MM_NAME} (per-run rates, PPO minus the maps)",
                     compare_means({"kind": "failures"}, [count(x.rows, other)[0] / count(x.rows, other)[1] for x in g],
                                   [count(x.rows, other)[0] / count(x.rows, other)[1] for x in mm],
                                   what="success rate")))
    if cmps:
        adjusted = holm([c.p for _, c in cmps])
        tested = sum(not math.isnan(c.p) for _, c in cmps)
        vrows = []
        for (text, c), p in zip(cmps, adjusted):
            v = c.verdict(p, tested)
            vrows.append([text, v.measured + (f" ({v.note})" if v.note else ""), f"**{v.label}**"])
        L += [f"Verdicts (Holm over these {len(cmps)}): a difference holds when its Holm-adjusted p < 0.05; with "
              f"{_span_counts(groups)} runs a difference is detected only if it is large (each claim's note says how "
              "large) — a handful of seeds decides nothing unless the interval says so.", ""]
        L += table(["claim", "measured", "verdict"], vrows)
        L += [""]
    pg = grids()["planar"]
    fh = [e for e in evs if e.label == "fixed_heading 0°" and e.backend == "planar"]
    brows = [[name] + [fmt_rate(*_pool_rows([x.rows for x in g], lambda r, b=b: r["bearing_deg"] == b))
                       for b in pg.bearings_deg] for name, g in groups if g]
    brows += [[e.label] + [fmt_rate(*count(e.rows, lambda r, b=b: r["bearing_deg"] == b)) for b in pg.bearings_deg]
              for e in fh]
    L += ["From the grid, by bearing (the starts of every run pooled):", ""]
    L += table(["learner"] + [f"b = {b:g}°" for b in pg.bearings_deg], brows)
    L += [""]
    L += ppo_reading(groups, fh[0] if fh else None)
    return L


def ppo_reading(groups: list[tuple[str, list[Learner]]], fixed: Evaluated | None = None) -> list[str]:
    """What the PPO row says, each sentence from the numbers it states."""
    from mmb_lite.study.wording import fmt_num

    out = []
    for name, g in groups:
        if not g:
            continue
        never = [x.seed for x in g if x.kept is None]
        fell = [x.seed for x in g if x.first is not None and (x.kept is None or x.kept > x.first)]
        seeds = lambda v: f"seed{'s' if len(v) > 1 else ''} {', '.join(map(str, v))}"          # noqa: E731
        s = (f"* **{name}** ({len(g)} run{'s' if len(g) != 1 else ''}): first reached the checks in "
             + ", ".join(fmt_num(x.first) if x.first is not None else "never" for x in g) + " s of simulated walking"
             + (f"; fell below them again after the first time in {len(fell)} of {len(g)} ({seeds(fell)})"
                if fell else "; none fell below them again once there")
             + (f"; did not keep them to the end of training: {seeds(never)}" if never else "")
             + f". From the grid: the training bearing {'{}/{}'.format(*_pool_rows([x.rows for x in g], at_training_bearing))}, "
             f"the other bearings {'{}/{}'.format(*_pool_rows([x.rows for x in g], other))}.")
        out.append(s)
    ppo = [x for name, g in groups if name != MM_NAME for x in g]
    lucky = [x for x in ppo if x.untrained is not None and x.untrained >= CHECK_RATE - 1e-12]
    if lucky:
        out.append(f"* Before any update, {len(lucky)} of the {len(ppo)} PPO runs already passed the checks ("
                   + ", ".join(f"{x.name} seed {x.seed}: {round(x.untrained * CHECKS)} of {CHECKS}" for x in lucky)
                   + "): the untrained network (PPO's seed alone makes it, whatever the reward) already steered to "
                   "the target from those starts, so their time is 0 s.")
    mm = dict(groups).get(MM_NAME) or []
    fails = [r for x in mm for r in (x.cycle_rows or ()) if x.first is not None and r["sim_time_s"] > x.first
             and r["success_rate"] < CHECK_RATE - 1e-12]
    if fails:
        outside = sum(r["k"] not in SUITABLE for r in fails)
        out.append(f"* The Motor Map's policy in a cycle is the map trained with the instantiation the automaton drew "
                   f"for it, so *kept* waits for the automaton: of the {len(fails)} cycles after a run's first pass whose "
                   f"map fell below the checks, {outside} had drawn an instantiation outside "
                   f"{{{', '.join(map(str, SUITABLE))}}}. PPO was given its reward (R_2, one of the suitable ones, or the "
                   "distance); the Motor Map's runs had to find theirs.")
    if fixed is not None:
        out.append(f"* For comparison, `{fixed.label}`, the compass course toward the target as seen from the training "
                   f"start, reached it from the training bearing in {'{}/{}'.format(*count(fixed.rows, at_training_bearing))} "
                   f"of the starts and from the other bearings in {'{}/{}'.format(*count(fixed.rows, other))}.")
    out.append("")
    return out


def _pool_rows(rowss, keep) -> tuple[int, int]:
    return sum(count(r, keep)[0] for r in rowss), sum(count(r, keep)[1] for r in rowss)


def _seed_arg(seeds: list[int]) -> str:
    """``seeds`` as ``--seeds`` takes them: ``0-9`` or ``0,3``."""
    return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 and seeds == list(range(seeds[0], seeds[-1] + 1)) else \
        ",".join(map(str, seeds))


def _span(seeds: list[int]) -> str:
    return f"{seeds[0]}–{seeds[-1]}" if len(seeds) > 1 and seeds == list(range(seeds[0], seeds[-1] + 1)) else \
        ", ".join(map(str, seeds))


def _span_counts(groups) -> str:
    n = [str(len(g)) for _, g in groups if g]
    return ", ".join(n[:-1]) + " and " + n[-1] if len(n) > 1 else "".join(n)


def critic_counts(ts: list[Trained]) -> tuple[tuple[int, int], tuple[int, int]]:
    """(successes, cycles) of the suitable instantiations and of the others over the runs' learning cycles."""
    from mmb_lite.runlog import read_run

    good, bad = [0, 0], [0, 0]
    for t in ts:
        for c in read_run(t.path, load_arrays=False).cycles:
            tally = good if c.k in SUITABLE else bad
            tally[0] += bool(c.success)
            tally[1] += 1
    return (good[0], good[1]), (bad[0], bad[1])


def load_cap(family: str) -> int:
    from mmb_lite import load

    return load(ROOT / FAMILIES[family][0]).protocol.max_cycles


def _ours(path: Path) -> bool:
    """Whether this script wrote ``path``: the page starts with :data:`MARK`; a figure
    ``STEM-NAME.png`` is the page ``STEM.md``'s when that page is ours and names it."""
    if path.is_symlink() or not path.is_file():
        return False
    if path.suffix == ".md":
        return path.read_text(errors="replace").startswith(MARK)
    stem = path.name.rsplit("-", 1)[0]
    page = path.parent / f"{stem}.md"
    return _ours(page) and f"]({path.name})" in page.read_text(errors="replace")


def render_png(fig) -> bytes:
    from mmb_lite.viz.canvas import render

    return render(fig, dpi=120)


def _write(path: Path, data: bytes) -> None:
    """Write ``path`` atomically (a temporary file beside it, then renamed over it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


def write(runs: Path, doc: Path, seeds: list[int], done: list[Trained], evs: list[Evaluated],
          ppo_seeds: list[int] | None = None) -> str:
    from mmb_lite import load

    for path in (doc, doc.parent / f"{doc.stem}-headings.png", doc.parent / f"{doc.stem}-generalise.png"):
        if path.is_symlink() or (path.exists() and not _ours(path)):
            raise SystemExit(f"error: {path} exists and was not written by this script: it is left alone")
    g = grids()
    planar = [e for e in evs if e.backend == "planar"]
    dart = [e for e in evs if e.backend == "dart"]
    fam = {f: [e for e in planar if e.family == f] for f in FAMILIES}
    stem = doc.stem
    figs = {"headings": doc.parent / f"{stem}-headings.png", "generalise": doc.parent / f"{stem}-generalise.png"}
    paper_h, bearing_h = map_headings(done, "paper"), map_headings(done, "bearing")
    figure_headings(paper_h, bearing_h, figs["headings"])
    figure_generalisation(planar, figs["generalise"])

    L = [MARK, "", "# What the Motor Map learns", ""]
    L += ["The paper trains its \"Pursuing target\" Motor Map \"in one input configuration\": from a start about "
          "2.5 m west of the target (bearing 180° seen from the target, ±0.3 m, any initial heading), with the inputs "
          "(I1, I2) read at the body's centre and the output a world heading. This study asks what a map trained so does "
          "from every other side, against baselines that do not learn, and whether a map whose inputs carry bearing "
          "(two I1 detectors across the body) and whose output is a turn does better, with the paper's reward-structure "
          "learning on top. Written by `studies/what_the_map_learns.py`; every number here is computed by it from the "
          "run directories under `runs/what-the-map-learns/`.", ""]
    L += ["```bash", f"python studies/what_the_map_learns.py --seeds {_seed_arg(seeds)} --jobs 2     "
          "# trains, evaluates and writes this page (its PPO section: --ppo)",
          "```", ""]
    # what was trained
    L += ["## What was trained", ""]
    trows = []
    for family, (scenario, name, what) in FAMILIES.items():
        ts = [t for t in done if t.family == family]
        conv = [t for t in ts if t.converged]
        into = sum(t.into_suitable for t in ts)
        winners = ", ".join(f"{k}: {sum(t.winner == k for t in conv)}" for k in sorted({t.winner for t in conv}))
        cyc = sorted(t.cycles for t in conv)
        trows.append([f"{name} (`{scenario}`: {what})", f"{len(ts)} ({', '.join(str(t.seed) for t in ts)})",
                      fmt_rate(len(conv), len(ts)) if ts else "–", fmt_rate(into, len(ts)) if ts else "–",
                      winners or "–", f"{cyc[len(cyc) // 2]} ({cyc[0]}–{cyc[-1]})" if cyc else "–"])
    L += table(["map", "seeds finished", "converged", f"converged into {{{', '.join(map(str, SUITABLE))}}}",
                "winners (k: runs)", "cycles of the converged: median (range)"], trows)
    missing = [f"{f} {s}" for f in FAMILIES for s in seeds if status(run_dir(runs, f, s)) != "finished"]
    caps = ", ".join(f"{load(ROOT / sc).protocol.max_cycles} for {name}" for sc, name, _ in FAMILIES.values())
    L += ["", f"Seeds asked for: {seeds[0]}–{seeds[-1]} on the planar robot, each until the automaton converged (p_k > 0.9) "
          f"or its scenario's cap on cycles ({caps})." + (f" Not finished yet (not counted): {', '.join(missing)}." if missing else ""), ""]
    L += ["Each converged run's map is evaluated as trained in its last cycle, the cycle in which the automaton "
          "converged (its map was trained with the winner and passed the critic from that cycle's start). A run that "
          "did not converge within its cap contributes the map of its last cycle that passed the critic with a "
          "suitable instantiation, if it has one (marked *not converged* below): the best map it trained.", ""]

    # the grid
    pg = g["planar"]
    L += ["## The grid of starts", "",
          f"`mmb-lite evaluate` (docs/evaluate.md), seed {EVAL_SEED}: start (d, b, o) at target + d (cos b, sin b), "
          f"heading b + 180° + o, for d in {', '.join(f'{v:g}' for v in pg.distances_m)} m, b in "
          f"{', '.join(f'{v:g}' for v in pg.bearings_deg)}° and o in {', '.join(f'{v:g}' for v in pg.headings_deg)}° "
          f"({pg.n} starts); success is the scenario's critic: within 1 m of the target within 25 s. The training "
          f"bearing is b = {TRAINING_BEARING:g}° ({len(pg.distances_m) * len(pg.headings_deg)} of the {pg.n} starts; "
          "its d = 2.5 m starts are the training configuration itself, up to the ±0.3 m jitter).", ""]
    L += ["Baselines (docs/evaluate.md), none of which learns:", ""]
    L += [f"* `{label}` — {what}" for label, _, _, _, what in BASELINES]
    L += ["", "Rates are successes/starts [Wilson 95 %]. A map's starts are not independent draws (one map serves "
          "them all), so a family of maps also gets the mean of its maps' rates with a percentile-bootstrap 95 % "
          "interval over maps.", ""]

    # results: every behaviour
    L += ["## Every behaviour from the same starts (planar robot)", ""]
    L += table(["behaviour", "all starts", f"from the training bearing ({TRAINING_BEARING:g}°)", "from the other bearings"],
               behaviour_rows(planar, "planar"))
    L += ["", "### By bearing", ""]
    L += table(["behaviour"] + [f"b = {b:g}°" for b in pg.bearings_deg], by_axis_rows(planar, "bearing_deg", pg.bearings_deg))
    L += ["", "### By distance", ""]
    L += table(["behaviour"] + [f"d = {d:g} m" for d in pg.distances_m], by_axis_rows(planar, "distance_m", pg.distances_m))
    L += ["", f"![success by bearing and distance]({figs['generalise'].name})", ""]

    # per map
    L += ["### Each map", ""]
    mrows = []
    for e in [e for f in FAMILIES for e in fam[f]]:
        s_all, n_all = count(e.rows)
        mrows.append([FAMILIES[e.family][1] + ("" if e.converged else " (*not converged*)"), str(e.seed), str(e.k),
                      fmt_rate(s_all, n_all),
                      fmt_rate(*count(e.rows, at_training_bearing)), fmt_rate(*count(e.rows, other))])
    L += table(["map", "seed", "k", "all starts", "training bearing", "other bearings"], mrows)
    L += [""]

    # the headings
    L += ["## The trained map's heading against its inputs", ""]
    L += [f"![the maps' headings]({figs['headings'].name})", ""]
    lines = []
    for m in paper_h:
        tr = m["trained"]
        if tr.any():
            lines.append(f"seed {m['seed']} (k = {m['k']}): {int(tr.sum())} trained neurons, w_I1 "
                         f"{m['W'][tr, 0].min():.2f}–{m['W'][tr, 0].max():.2f}, headings "
                         f"{m['V'][tr].min():+.0f}° to {m['V'][tr].max():+.0f}°")
    L += ["(a) The paper's maps: every neuron's input weight w_I1 and its output, a world heading (trained neurons "
          "coloured, untrained grey). I2 is constant, so the map's input varies with the distance to the target only, "
          "never with the side the target is on: " + ("; ".join(lines) if lines else "–") + ".", ""]
    blines = []
    for m in bearing_h:
        tr = m["trained"]
        if tr.any():
            diff = (m["W"][tr, 0] - m["W"][tr, 1]) / (m["W"][tr, 0] + m["W"][tr, 1])
            blines.append(f"seed {m['seed']} (k = {m['k']}): {int(tr.sum())} trained neurons, (w_L − w_R)/(w_L + w_R) "
                          f"{diff.min():+.2f} to {diff.max():+.2f}, turns {m['V'][tr].min():+.0f}° to {m['V'][tr].max():+.0f}°")
    L += ["(b) The bearing maps' trained neurons over the (I1L, I1R) plane, coloured by their turn; on the diagonal "
          "the target is straight ahead: " + ("; ".join(blines) if blines else "–") + ".", ""]
    def err_at(ms, keep):
        vals = [abs(e) for m in ms for b, e in zip(m["bearings"], m["error_deg"]) if keep(b)]
        return f"{np.median(vals):.0f}°" if vals else "–"
    near = lambda b: abs(b - TRAINING_BEARING) <= 10          # noqa: E731
    far = lambda b: abs(b - TRAINING_BEARING) >= 90           # noqa: E731
    L += ["(c) The first greedy decision from 72 starts at 2.5 m around the target, facing it: the heading the map "
          "commands minus the bearing of the target. Median |error| within 10° of the training bearing: paper "
          f"{err_at(paper_h, near)}, bearing {err_at(bearing_h, near)}; 90° or more away from it: paper "
          f"{err_at(paper_h, far)}, bearing {err_at(bearing_h, far)}.", ""]

    # verdicts
    paper, bear = fam["paper"], fam["bearing"]
    tb = [t for t in done if t.family == "bearing"]
    verdicts = [
        bound_verdict(f"the paper's maps reach the target from the bearing they trained on (at least {BOUND:g} of the starts)",
                      paper, at_training_bearing),
        bound_verdict(f"the paper's maps reach the target from the other bearings (at least {BOUND:g})", paper, other),
        runs_verdict("with the bearing map, the automaton still converges into the suitable set {2, 5, 6} "
                     "(at least 0.5 of the runs)", sum(t.into_suitable for t in tb), len(tb), 0.5),
        bound_verdict(f"the bearing maps reach the target from the bearing they trained on (at least {BOUND:g})",
                      bear, at_training_bearing),
        bound_verdict(f"the bearing maps reach the target from the other bearings (at least {BOUND:g})", bear, other),
    ]
    verdicts += comparisons([
        ("from the other bearings, the bearing maps' rate differs from the paper's maps' (per-map rates, bearing minus "
         "paper; Holm over the two comparisons)", per_map_rates(bear, other), per_map_rates(paper, other)),
        ("from the training bearing, the bearing maps' rate differs from the paper's maps'",
         per_map_rates(bear, at_training_bearing), per_map_rates(paper, at_training_bearing)),
    ])
    L += ["## Verdicts", ""]
    L += ["Three-valued, as `mmb-lite report` judges a study's claims (mmb_lite/study/verdicts.py): a bound **holds** when "
          "its 95 % interval lies at or above it, **does not hold** when the interval lies below it, and is **not "
          "decided** otherwise; for a family of maps both the Wilson interval of the pooled starts and the bootstrap "
          "interval over maps must lie on one side. A difference of two families' per-map rates holds when the "
          "permutation test's Holm-adjusted p < 0.05 (bootstrap 95 % interval of the difference), and is otherwise not "
          "detected at this n.", ""]
    L += table(["claim", "measured", "verdict"], [[v["text"], v["measured"], f"**{v.get('label', v['state'])}**"]
                                                  for v in verdicts])
    L += [""]
    L += ["## What it says", ""] + reading(planar, done, paper_h) + [""]

    # dart
    dg = g["dart"]
    L += ["## On the 3-D robot (reduced grid)", ""]
    L += [f"The maps trained on the planar robot (of each family, the first {DART_MAPS} seeds with a map evaluated above) and "
          f"{', '.join(DART_BASELINES)} on the dartpy robot (`--backend dart`): d = {', '.join(f'{v:g}' for v in dg.distances_m)} m, "
          f"b in {', '.join(f'{v:g}' for v in dg.bearings_deg)}°, o in {', '.join(f'{v:g}' for v in dg.headings_deg)}° "
          f"({dg.n} starts each). Training on the 3-D robot was not run (a run there costs hours here); this measures "
          "whether a map learned on the planar robot steers the 3-D one the same way.", ""]
    if dart:
        L += table(["behaviour", "all starts", f"from the training bearing ({TRAINING_BEARING:g}°)",
                    "from the other bearings"], behaviour_rows(dart, "dart"))
        # planar rows of the same maps on the same reduced grid, for comparison
        same = []
        for e in dart:
            if e.family == "baseline":
                continue
            p = next((q for q in planar if q.label == e.label), None)
            if p is None:
                continue
            keep = lambda r: any(abs(r["distance_m"] - d) < 1e-9 for d in dg.distances_m) and \
                any(abs(r["bearing_deg"] - b) < 1e-9 for b in dg.bearings_deg) and \
                any(abs(r["heading_offset_deg"] - o) < 1e-9 for o in dg.headings_deg)          # noqa: E731
            same.append([e.label, f"{count(e.rows)[0]}/{count(e.rows)[1]}", "{}/{}".format(*count(p.rows, keep))])
        L += ["", "The same maps' starts, 3-D against planar (the planar grid's starts that are in the reduced grid):", ""]
        L += table(["map", "3-D", "planar"], same)
        dv = [bound_verdict(f"on the 3-D robot the paper's maps reach the target from the other bearings (at least {BOUND:g})",
                            [e for e in dart if e.family == "paper"], other),
              bound_verdict(f"on the 3-D robot the bearing maps reach the target from the other bearings (at least {BOUND:g})",
                            [e for e in dart if e.family == "bearing"], other)]
        L += ["", *table(["claim", "measured", "verdict"], [[v["text"], v["measured"], f"**{v.get('label', v['state'])}**"]
                                                            for v in dv]), ""]
    else:
        L += ["Not measured yet.", ""]
    L += ppo_section(runs, list(ppo_seeds if ppo_seeds is not None else PPO_SEEDS), done, evs)
    _write(doc, ("\n".join(L) + "\n").encode())
    summary = [f"{v['text']}: {v['measured']} -> {v.get('label', v['state'])}" for v in verdicts]
    return "\n".join(summary)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="21-32", help="training seeds (default 21-32)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--runs", default=str(ROOT / "runs" / "what-the-map-learns"))
    ap.add_argument("--doc", default=str(ROOT / "docs" / "studies" / "what_the_map_learns.md"))
    ap.add_argument("--backends", default="planar,dart", help="where to evaluate (default planar,dart; the 3-D robot's "
                    "grid is the reduced one)")
    ap.add_argument("--ppo", action="store_true", help="also train PPO (examples/ppo_pursuit.py, needs the [rl] extra) "
                    "for each reward and --ppo-seeds not measured yet, and judge each paper run's maps on its checks "
                    "(examples/motor_map_checks.py)")
    ap.add_argument("--ppo-seeds", default="0-9", help="PPO's seeds (default 0-9)")
    ap.add_argument("--no-train", action="store_true", help="train nothing: evaluate the runs already finished")
    ap.add_argument("--write-only", action="store_true", help="train and evaluate nothing: the document from what is measured")
    args = ap.parse_args()
    runs, seeds = Path(args.runs), parse_seeds(args.seeds)
    if not (args.write_only or args.no_train):
        train(runs, seeds, args.jobs)
    done = trained(runs, seeds)
    evs = evaluate_all(runs, done, args.jobs, backends=tuple(args.backends.split(",")), measure=not args.write_only)
    ppo_seeds = parse_seeds(args.ppo_seeds)
    if args.ppo and not args.write_only:
        measure_ppo(runs, ppo_seeds, done, args.jobs)
    print(write(runs, Path(args.doc), seeds, done, evs, ppo_seeds))
    print(f"wrote {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
