"""Evaluating a behaviour from every side of the target: ``mmb-lite evaluate``.

The paper trains and evaluates a Motor Map "in one input configuration". This module asks
what the behaviour does elsewhere: it drives a behaviour — the Motor Map as trained in one
cycle of a run, or any behaviour plugin (the baselines of :mod:`mmb_lite.control.baselines`)
— exactly as the protocol's evaluation does (:meth:`Experiment.evaluate
<mmb_lite.experiment.Experiment.evaluate>`: greedy, no exploration, no learning, until the
critic sees the robot at the target or ``t_max_s``), from every start of a grid around the
target::

    start(d, b, o):  (x, y) = target + d (cos b, sin b),   heading = b + 180 deg + o

* ``d`` — distance to the target (m), each of ``distances_m``;
* ``b`` — the start's bearing seen from the target (deg, world frame, 0 = +x), each of
  ``bearings_deg``: the paper's start (0, 0) with its target at (2.5, 0) is d = 2.5, b = 180;
* ``o`` — the initial heading off facing the target (deg: 0 faces it, 180 faces away), each
  of ``headings_deg``.

Per start (one row of ``evaluation.csv``): ``success``, the scenario's critic on the run;
``time_to_target_s``, the first time within ``d_threshold_m`` (empty if never, i.e. censored
at ``t_max_s``); the smallest and the last distance. The summary gives the success rate with
its Wilson interval and the Kaplan-Meier median of the time to the target, the starts that
never reached it censored at ``t_max_s`` (:mod:`mmb_lite.study.survival`).

**The Motor Map of a run** is rebuilt from the cycle's input weights, output weights and
exploration amplitudes (the run's arrays; the amplitudes decide a tie between equally near
neurons) in a map made from the run's own scenario (:meth:`MotorMap.set_weights
<mmb_lite.control.motor_map.MotorMap.set_weights>`): its greedy decisions are those of the
map at the end of that cycle. Where neurons stay equal — the untrained ones share the
first input and the initial amplitude, so an input nearest to them is such a tie — the
winner is drawn, as in the run's own evaluation, here from the start's ``behavior`` stream.
A run written before the amplitudes were kept cannot be rebuilt exactly and is refused.

**Randomness.** Start i of the grid has its own streams, ``Streams(seed, spawn_key=(i,))``:
the CPG's phase, detector noise, a baseline's draws, a tie between neurons. A start's
result does not depend on which worker ran it, nor on the other starts.

**Sensors.** Faults scheduled by cycle or time act as in the cycle evaluated (``cycle``: the
run's cycle for a trained map, 1 for a plugin), the clock starting at 0 at every start;
faults placed relative to convergence are not applied (no learner runs here).

**Large grids** go to the sweep engines (:mod:`mmb_lite.study.engines`): ``jobs`` local
processes or a Dask cluster (``scheduler``), in chunks of starts.

>>> ev = evaluate("scenarios/paper_exp1.toml", behavior="oracle",            # doctest: +SKIP
...               grid=Grid(distances_m=(2.0,), bearings_deg=(0, 90, 180, 270)))
>>> ev.successes, ev.n                                                         # doctest: +SKIP
(16, 16)
>>> ev.write("runs/oracle-eval")          # evaluation.csv, evaluation.png, evaluation.json  # doctest: +SKIP
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from .errors import MMBError, ScenarioError, SimulationError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .plugins import Registry
    from .scenario import Scenario
    from .study.survival import KaplanMeier

OUTPUTS = {"evaluation.csv": "an evaluation table", "evaluation.png": "a figure", "evaluation.json": "an evaluation summary"}
"""What :meth:`Evaluation.write` writes into its folder, and as what kind of output."""

COLUMNS = ("behavior", "backend", "seed", "start", "distance_m", "bearing_deg", "heading_offset_deg", "x_m", "y_m",
           "heading_deg", "success", "time_to_target_s", "min_distance_m", "final_distance_m", "eval_time_s")
"""The columns of ``evaluation.csv``, one row per start."""

MAX_STARTS = 100_000        #: the largest grid (counted before any work)
MAX_VALUES = 1000           #: the most values of one axis of the grid


# --------------------------------------------------------------------------- the grid

@dataclass(frozen=True)
class Grid:
    """Distances (m) x bearings of the start from the target (deg) x initial headings off
    facing the target (deg); the starts in that order (distance slowest)."""

    distances_m: tuple[float, ...] = (1.5, 2.5, 3.5)
    bearings_deg: tuple[float, ...] = (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)
    headings_deg: tuple[float, ...] = (0.0, 90.0, 180.0, 270.0)

    @property
    def n(self) -> int:
        return len(self.distances_m) * len(self.bearings_deg) * len(self.headings_deg)

    def check(self, d_threshold_m: float, source: str = "evaluate") -> "Grid":
        """This grid, its values checked (:class:`ScenarioError` naming the first bad one):
        distances beyond the critic's ``d_threshold_m`` (a start within it succeeds before
        the robot moves), angles finite in [-360, 360], no value twice, at most
        :data:`MAX_STARTS` starts."""
        for key, values, low, high in (("distances_m", self.distances_m, d_threshold_m, 1e4),
                                       ("bearings_deg", self.bearings_deg, -360.0, 360.0),
                                       ("headings_deg", self.headings_deg, -360.0, 360.0)):
            flag = "--" + key.split("_")[0]
            if not values:
                raise ScenarioError(source, flag, "expected at least one value")
            if len(values) > MAX_VALUES:
                raise ScenarioError(source, flag, f"{len(values)} values: more than {MAX_VALUES}")
            for v in values:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ScenarioError(source, flag, f"expected finite numbers, got {v!r}")
                if key == "distances_m" and not low < v <= high:
                    raise ScenarioError(source, flag, f"expected distances in ({low:g}, {high:g}] m (beyond the critic's "
                                                      f"d_threshold_m = {low:g}: nearer, a start succeeds before the "
                                                      f"robot moves), got {v:g}")
                if key != "distances_m" and not low <= v <= high:
                    raise ScenarioError(source, flag, f"expected angles in [{low:g}, {high:g}] deg, got {v:g}")
            if len(set(values)) != len(values):
                raise ScenarioError(source, flag, "a value is listed twice")
        if self.n > MAX_STARTS:
            raise ScenarioError(source, "", f"{self.n} starts: more than {MAX_STARTS}")
        return Grid(*(tuple(float(v) for v in values) for values in (self.distances_m, self.bearings_deg, self.headings_deg)))

    def starts(self, target: Sequence[float]) -> list[dict[str, float]]:
        """Every start: its index, grid values and pose (x, y m; heading rad, world frame)."""
        out: list[dict[str, float]] = []
        tx, ty = float(target[0]), float(target[1])
        for d in self.distances_m:
            for b in self.bearings_deg:
                rb = math.radians(b)
                # to the picometre: a start at bearing 90 deg is at x = tx, not tx + 1.5e-16
                x, y = round(tx + d * math.cos(rb), 12), round(ty + d * math.sin(rb), 12)
                for o in self.headings_deg:
                    heading = math.radians((b + o) % 360.0 - 180.0)      # b + 180 + o, wrapped to [-180, 180)
                    out.append({"start": len(out), "distance_m": float(d), "bearing_deg": float(b),
                                "heading_offset_deg": float(o), "x_m": x, "y_m": y, "heading": heading})
        return out


def even_angles(n: int) -> tuple[float, ...]:
    """``n`` angles evenly around the circle from 0 deg (``--bearings 8``: 0, 45, ..., 315)."""
    return tuple(360.0 * i / n for i in range(n))


# --------------------------------------------------------------------------- what is evaluated

@dataclass(frozen=True)
class Subject:
    """What is evaluated: a scenario (its TOML, where it came from) whose ``[behavior]`` is
    the behaviour, and for a Motor Map trained in a run its weights from ``cycle``."""

    label: str                          #: e.g. "oracle", "motor_map of runs/x, cycle 5 (k = 2)"
    text: str                           #: the resolved scenario, TOML
    source: str                         #: where it came from (for messages)
    cycle: int = 1                      #: the learning cycle the detectors' faults are in
    weights: dict[str, np.ndarray] | None = field(default=None, repr=False)
    run: str | None = None              #: the run directory, for a trained map
    k: int | None = None                #: the instantiation the map was trained with
    trained_start: tuple[float, float, float] | None = None    #: the map's learning example (x, y, heading rad)

    def scenario(self, reg: Registry | None = None) -> Scenario:
        from .scenario import loads

        return loads(self.text, source=self.source, reg=reg)


def from_run(run_dir: str | Path, cycle: int | None = None, overrides: Sequence[str] = (),
             reg: Registry | None = None) -> Subject:
    """The Motor Map as trained in ``cycle`` (1-based; default the last) of the run in
    ``run_dir``, with the run's resolved scenario (``overrides`` applied: another field, a
    dead detector; not another map)."""
    from .runlog import read_run

    run = read_run(run_dir)
    where = str(run_dir)
    if not run.cycles:
        raise ScenarioError(where, "", "the run has no complete cycle: no trained Motor Map to evaluate")
    n = len(run.cycles)
    if cycle is None:
        cycle = n
    if isinstance(cycle, bool) or not isinstance(cycle, (int, np.integer)) or not 1 <= cycle <= n:
        raise ScenarioError(where, "--cycle", f"expected a cycle of the run, 1..{n}, got {cycle!r}")
    c = run.cycles[int(cycle) - 1]
    if c.input_weights is None:
        raise ScenarioError(where, "--cycle", f"cycle {cycle} stored no Motor Map (the run's behaviour has no weights)")
    if c.amplitudes is None:
        raise ScenarioError(where, "--cycle", f"cycle {cycle} stored no exploration amplitudes (a run made before "
                                              "mmb-lite kept them): its map's ties cannot be rebuilt exactly; run it again")
    sc = run.scenario(reg)
    if overrides:
        sc = sc.replace(overrides, reg)
    W = np.asarray(c.input_weights, dtype=float)
    if sc.behavior.plugin != "motor_map" or sc.behavior.params.get("neurons") != W.shape[0] \
            or len(sc.behavior.inputs) != W.shape[1]:
        raise ScenarioError(where, "behavior", f"the scenario's behaviour is no longer the run's Motor Map of {W.shape[0]} "
                                               f"neurons with {W.shape[1]} inputs: do not override [behavior]")
    weights = {"input_weights": W, "output_weights": np.asarray(c.output_weights, dtype=float),
               "amplitudes": np.asarray(c.amplitudes, dtype=float)}
    return Subject(f"motor_map of {where}, cycle {cycle} (k = {c.k})", sc.to_toml(), f"{where}/scenario.toml",
                   int(cycle), weights, where, c.k, (float(c.start[0]), float(c.start[1]), float(c.start[2])))


def from_scenario(scenario: str | Path | Scenario, behavior: str | None = None, overrides: Sequence[str] = (),
                  reg: Registry | None = None) -> Subject:
    """The behaviour of a scenario (a path or a :class:`~mmb_lite.scenario.Scenario`); with
    ``behavior`` (a plugin name) its ``[behavior]`` table is replaced by that plugin's, the
    ``inputs`` kept, before ``overrides`` apply (``behavior.heading_deg=90``)."""
    from .scenario import Scenario, from_dict, load

    sc = scenario if isinstance(scenario, Scenario) else load(scenario, reg=reg)
    raw = sc.to_dict()
    if behavior is not None:
        raw["behavior"] = {"plugin": behavior, "inputs": list(sc.behavior.inputs)}
    sc = from_dict(raw, source=sc.source if behavior is None else f"{sc.source} (--behavior {behavior})",
                   overrides=overrides, reg=reg)
    own = {k: v for k, v in sc.behavior.params.items()}
    label = sc.behavior.plugin
    if sc.behavior.plugin != "motor_map" and own:
        label += " (" + ", ".join(f"{k} = {v}" for k, v in own.items()) + ")"
    return Subject(label, sc.to_toml(), sc.source)


# --------------------------------------------------------------------------- one start

def run_start(sc: Scenario, start: dict, backend: str | None, seed: int, cycle: int = 1,
              weights: dict[str, np.ndarray] | None = None, reg: Registry | None = None) -> dict[str, Any]:
    """Evaluate the scenario's behaviour (with ``weights``, a trained Motor Map) from one
    start of a :meth:`Grid.starts` list; the CSV row (without the behaviour's label)."""
    from .experiment import Experiment
    from .rng import Streams

    exp = Experiment(sc, backend=backend, seed=seed, reg=reg, streams=Streams(seed, spawn_key=(int(start["start"]),)))
    if weights is not None:
        exp.behavior.set_weights(**weights)
    pose = (start["x_m"], start["y_m"], start["heading"])
    times, poses = exp.evaluate(pose, cycle)
    dist = np.hypot(poses[:, 0] - exp.target[0], poses[:, 1] - exp.target[1])
    success = bool(exp.critic(times, dist))
    t_max, d_thr = sc.protocol.t_max_s, sc.protocol.d_threshold_m
    reached = np.flatnonzero((dist <= d_thr) & (times <= t_max + 1e-9))
    return {"backend": exp.backend_name, "seed": int(seed), "start": int(start["start"]),
            "distance_m": start["distance_m"], "bearing_deg": start["bearing_deg"],
            "heading_offset_deg": start["heading_offset_deg"], "x_m": start["x_m"], "y_m": start["y_m"],
            "heading_deg": math.degrees(start["heading"]), "success": success,
            "time_to_target_s": float(times[reached[0]]) if len(reached) else None,
            "min_distance_m": float(dist.min()), "final_distance_m": float(dist[-1]), "eval_time_s": float(times[-1])}


def evaluate_starts(task: dict) -> dict:
    """A worker's share (the sweep engines call it in their processes): the rows of
    ``task["starts"]``, or the first error as an outcome (a lost start is not a lost worker)."""
    from .scenario import loads

    out: dict[str, Any] = {"id": task["id"], "status": "finished", "rows": []}
    try:
        sc = loads(task["text"], source=task["source"])
        for s in task["starts"]:
            out["rows"].append(run_start(sc, s, task["backend"], task["seed"], task["cycle"], task["weights"]))
    except MMBError as exc:
        out.update(status="failed", kind=type(exc).__name__, error=str(exc), sim_time=getattr(exc, "sim_time", None))
    except Exception as exc:        # noqa: BLE001 -- reported by the driver as an internal failure
        out.update(status="failed", kind="internal", error=f"{type(exc).__name__}: {exc}".splitlines()[0])
    return out


# --------------------------------------------------------------------------- the evaluation

@dataclass(frozen=True)
class Evaluation:
    """The result: ``rows`` (one dict per start, :data:`COLUMNS`) and what they were made from."""

    subject: Subject
    grid: Grid
    backend: str
    seed: int
    t_max_s: float
    d_threshold_m: float
    target: tuple[float, float]
    rows: tuple[dict[str, Any], ...] = field(repr=False)

    @property
    def n(self) -> int:
        return len(self.rows)

    @property
    def successes(self) -> int:
        return sum(bool(r["success"]) for r in self.rows)

    def time_to_target(self) -> KaplanMeier:
        """The Kaplan-Meier estimate of the time to the target, unreached starts censored at t_max_s."""
        from .study.survival import kaplan_meier

        reached = [r["time_to_target_s"] is not None for r in self.rows]
        times = [r["time_to_target_s"] if ok else self.t_max_s for r, ok in zip(self.rows, reached)]
        return kaplan_meier(times, reached)

    def summary(self) -> dict[str, Any]:
        """What ``evaluation.json`` holds: the subject, the grid, the rates and the median time."""
        from .study.stats import wilson

        lo, hi = wilson(self.successes, self.n)
        med, mlo, mhi = self.time_to_target().median
        by_d = {}
        for d in self.grid.distances_m:
            rs = [r for r in self.rows if r["distance_m"] == d]
            by_d[f"{d:g}"] = {"n": len(rs), "successes": sum(bool(r["success"]) for r in rs)}
        s = self.subject
        return {"behavior": s.label, "run": s.run, "cycle": s.cycle if s.run else None, "k": s.k,
                "scenario_source": s.source, "backend": self.backend, "seed": self.seed,
                "target": list(self.target), "t_max_s": self.t_max_s, "d_threshold_m": self.d_threshold_m,
                "grid": {"distances_m": list(self.grid.distances_m), "bearings_deg": list(self.grid.bearings_deg),
                         "headings_deg": list(self.grid.headings_deg)},
                "starts": self.n, "successes": self.successes, "success_rate": self.successes / self.n,
                "success_rate_95ci": [lo, hi],
                "median_time_to_target_s": None if math.isinf(med) else med,
                "median_time_to_target_95ci_s": [None if math.isinf(v) else v for v in (mlo, mhi)],
                "by_distance": by_d}

    def table(self) -> str:
        """The printed table: successes per distance (rows) and bearing (columns), over the
        initial headings; the overall rate and the median time to the target."""
        from .study.wording import fmt_median, fmt_rate

        g = self.grid
        width = max(5, len(str(len(g.headings_deg))) * 2 + 1)
        head = " d (m) | " + " ".join(f"{b:>{width}g}" for b in g.bearings_deg) + " | all"
        lines = [f"{self.subject.label} on {self.backend}, seed {self.seed}: {len(g.distances_m)} distances x "
                 f"{len(g.bearings_deg)} bearings x {len(g.headings_deg)} initial headings = {self.n} starts",
                 f"reached within {self.d_threshold_m:g} m of the target in {self.t_max_s:g} s, by distance (rows) and "
                 f"bearing of the start from the target (deg, columns), over the {len(g.headings_deg)} headings:",
                 head, "-" * len(head)]
        for d in g.distances_m:
            cells = []
            for b in g.bearings_deg:
                rs = [r for r in self.rows if r["distance_m"] == d and r["bearing_deg"] == b]
                cells.append(f"{sum(bool(r['success']) for r in rs)}/{len(rs)}".rjust(width))
            rs = [r for r in self.rows if r["distance_m"] == d]
            lines.append(f"{d:>6g} | " + " ".join(cells) + f" | {sum(bool(r['success']) for r in rs)}/{len(rs)}")
        lines.append(f"all starts: {fmt_rate(self.successes, self.n)} (Wilson 95 %)")
        lines.append(f"time to the target (s): {fmt_median(self.time_to_target())}")
        return "\n".join(lines)

    def csv(self) -> bytes:
        """``evaluation.csv``: one row per start, :data:`COLUMNS`; an unreached start's time is empty."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(COLUMNS)
        for r in self.rows:
            row = dict(r, behavior=self.subject.label)
            w.writerow(["" if row[c] is None else (repr(row[c]) if isinstance(row[c], float) else row[c]) for c in COLUMNS])
        return buf.getvalue().encode()

    def figure(self) -> Figure:
        """The success map (:func:`mmb_lite.viz.evaluation.success_map`)."""
        from .viz.evaluation import success_map

        return success_map(self)

    def write(self, out: str | Path) -> list[Path]:
        """Write :data:`OUTPUTS` into the folder ``out``, replacing only what mmb-lite wrote there."""
        from .files import check_outputs, write_output
        from .viz.canvas import render

        out = Path(out)
        check_outputs(out, OUTPUTS)
        fig = self.figure()
        return [write_output(out / "evaluation.csv", self.csv(), OUTPUTS["evaluation.csv"]),
                write_output(out / "evaluation.json", (json.dumps(self.summary(), indent=2) + "\n").encode(),
                             OUTPUTS["evaluation.json"]),
                write_output(out / "evaluation.png", render(fig, dpi=120), OUTPUTS["evaluation.png"])]


def evaluate(source: str | Path | Scenario | Subject, *, cycle: int | None = None, behavior: str | None = None, overrides: Sequence[str] = (),
             grid: Grid | None = None, backend: str | None = None, seed: int = 0, jobs: int = 1,
             scheduler: str | None = None, tls: tuple[str, str, str | None] | None = None,
             out: str | Path | None = None, progress: bool = False, reg: Registry | None = None) -> Evaluation:
    """Evaluate a behaviour from every start of ``grid`` (default :class:`Grid`) on ``backend``.

    ``source`` is a run directory (its Motor Map as trained in ``cycle``, default the last),
    a scenario file or a :class:`~mmb_lite.scenario.Scenario` (its behaviour, or the plugin
    ``behavior`` in its place), or a :class:`Subject`. ``overrides`` are ``--set`` strings.
    ``backend`` defaults to the scenario's (a run's: the one it ran on). ``seed`` seeds
    every start (:class:`Streams(seed, spawn_key=(i,)) <mmb_lite.rng.Streams>`). With
    ``jobs`` > 1 the starts run on that many local processes, with ``scheduler`` on Dask
    (:mod:`mmb_lite.study.engines`); the rows are the same either way. With ``out`` the
    outputs are written there (refused, before any work, if a file there is not one
    mmb-lite wrote). Bad input is :class:`~mmb_lite.errors.ScenarioError`.
    """
    from .files import check_outputs
    from .scenario import check_seed

    seed = check_seed(seed, "--seed")
    if isinstance(source, Subject):
        subject = source
    elif not isinstance(source, (str, Path)):
        subject = from_scenario(source, behavior, overrides, reg)
    else:
        from .files import kind

        k = kind(source)
        if k == "folder":
            if behavior is not None:
                raise ScenarioError("--behavior", "", "a run directory's behaviour is its trained Motor Map; "
                                                      "give a scenario file to evaluate a plugin")
            subject = from_run(source, cycle, overrides, reg)
        else:
            if cycle is not None:
                raise ScenarioError("--cycle", "", "is the cycle of a run directory's trained Motor Map; "
                                                   f"{source} is not a run directory")
            subject = from_scenario(source, behavior, overrides, reg)
    sc = subject.scenario(reg)
    backend = backend or sc.meta.backend
    from .plugins import registry

    (reg or registry()).load("backends", backend, "--backend", "")
    grid = (grid or Grid()).check(sc.protocol.d_threshold_m)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ScenarioError("--jobs", "", f"expected a positive integer, got {jobs!r}")
    if out is not None:
        check_outputs(out, OUTPUTS)
    starts = grid.starts(sc.world.target)
    rows = _run(subject, sc, starts, backend, seed, jobs, scheduler, tls, progress, reg)
    ev = Evaluation(subject, grid, backend, seed, sc.protocol.t_max_s, sc.protocol.d_threshold_m,
                    (float(sc.world.target[0]), float(sc.world.target[1])), tuple(rows))
    if out is not None:
        ev.write(out)
    return ev


def _run(subject: Subject, sc: Scenario, starts: list[dict], backend: str, seed: int, jobs: int, scheduler: str | None,
         tls: tuple[str, str, str | None] | None, progress: bool, reg: Registry | None) -> list[dict]:
    from tqdm import tqdm

    bar = tqdm(total=len(starts), disable=not progress, desc="evaluate", unit="start", leave=False)
    try:
        if jobs == 1 and scheduler is None:
            rows = []
            for s in starts:
                rows.append(run_start(sc, s, backend, seed, subject.cycle, subject.weights, reg))
                bar.update()
            return rows
        from .study.engines import DaskCluster, LocalPool

        engine = DaskCluster(scheduler, jobs, tls=tls) if scheduler else LocalPool(jobs)
        size = max(1, math.ceil(len(starts) / (4 * jobs)))
        tasks = [{"id": f"starts-{i}", "text": subject.text, "source": subject.source, "backend": backend, "seed": seed,
                  "cycle": subject.cycle, "weights": subject.weights, "starts": starts[i:i + size]}
                 for i in range(0, len(starts), size)]
        by_start: dict[int, dict] = {}
        with engine:
            for outcome in engine.run(tasks, work=evaluate_starts):
                if outcome.get("status") != "finished":
                    _raise(outcome)
                for r in outcome["rows"]:
                    by_start[r["start"]] = r
                bar.update(len(outcome["rows"]))
        return [by_start[s["start"]] for s in starts]
    finally:
        bar.close()


def _raise(outcome: dict) -> None:
    """The error of a worker's share, raised in the driver as what it was."""
    kind, msg = outcome.get("kind"), outcome.get("error", "")
    if kind == "SimulationError":
        exc = SimulationError("", outcome.get("sim_time") or 0.0)
        exc.args = (msg,)
        raise exc
    if kind in ("ScenarioError", "UnknownPluginError", "FileError", "RunDirError"):
        raise ScenarioError(f"evaluate ({outcome['id']})", "", msg)
    raise RuntimeError(f"evaluate: {outcome['id']} failed: {msg}")


def rows_from_csv(text: str) -> list[dict[str, Any]]:
    """The rows of an ``evaluation.csv`` (numbers as floats, ``success`` as bool, an empty time None)."""
    out = []
    for r in csv.DictReader(io.StringIO(text)):
        row: dict[str, Any] = dict(r)
        for k in COLUMNS:
            if k in ("behavior", "backend"):
                continue
            v = r[k]
            row[k] = (v == "True") if k == "success" else None if v == "" else int(v) if k in ("seed", "start") else float(v)
        out.append(row)
    return out


__all__ = ["COLUMNS", "Evaluation", "Grid", "OUTPUTS", "Subject", "even_angles", "evaluate", "from_run",
           "from_scenario", "rows_from_csv", "run_start"]
