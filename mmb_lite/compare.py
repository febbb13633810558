"""Backend comparison: the same scenario and the same command stream on two backends.

Both robots start from the same pose with the same CPG state and receive the same
sequence of heading set-points (drawn from the scenario's seed, or given). Each
backend's heading controller closes its own loop on its own measured heading, so the
two paths drift apart exactly as far as their physics differ: this is how a student
sees what the 2-D abstraction keeps (the gait, the turn-then-stride primitive, the
heading it reaches) and what it loses (slip, body sway, a different stride).

>>> result = compare_backends(load("scenarios/paper_exp1.toml"), seconds=30)   # doctest: +SKIP
>>> result["divergence_m"][-1]                                                  # doctest: +SKIP
"""

from __future__ import annotations

from typing import Sequence, Union

import numpy as np

from . import assembly
from .angles import wrap_angle
from .cosim import Trace
from .rng import Streams
from .scenario import Scenario

Setpoints = Union[Sequence[float], np.ndarray]
"""Heading set-points (rad), one per decision."""


def command_stream(seed: int, n: int, spread_deg: float = 120.0) -> np.ndarray:
    """``n`` heading set-points (rad): a random walk of turns up to +-spread/2."""
    rng = Streams(seed).generator("compare")
    return np.cumsum(np.radians(rng.uniform(-spread_deg / 2, spread_deg / 2, n)))


def run_backend(sc: Scenario, backend: str, setpoints: Setpoints, seed: int,
                start=(0.0, 0.0, 0.0)) -> dict:
    cosim = assembly.cosimulation(sc, backend, streams=Streams(seed))
    cosim.place(start)
    trace = Trace()
    trace.times.append(0.0)
    trace.poses.append(cosim.backend.pose())
    decisions = [0.0]
    for y in setpoints:
        cosim.reach(float(y), record=trace)
        decisions.append(trace.duration)
    t, p = trace.arrays()
    return {"backend": backend, "t": t, "pose": p, "decision_times": np.array(decisions), "h": cosim.h}


def compare_backends(sc: Scenario, backends: tuple[str, str] = ("planar", "dart"), seconds: float = 30.0,
                     seed: int | None = None, setpoints: Setpoints | None = None) -> dict:
    """Run both backends; returns their traces and the divergence over time."""
    seed = sc.meta.seed if seed is None else seed
    if setpoints is None:
        per_decision = sc.cpg.cycle_s + 1.0
        setpoints = command_stream(seed, max(1, int(seconds / per_decision)))
    return compare_runs([run_backend(sc, b, setpoints, seed) for b in backends], setpoints)


def compare_runs(runs: Sequence[dict], setpoints: Setpoints) -> dict:
    """Two :func:`run_backend` results of the same set-points: their traces and the
    divergence over time (what :func:`compare_backends` returns)."""
    T = min(r["t"][-1] for r in runs)
    t = np.arange(0.0, T, 0.05)
    xy = [np.column_stack([np.interp(t, r["t"], r["pose"][:, 0]), np.interp(t, r["t"], r["pose"][:, 1])]) for r in runs]
    hd = [np.interp(t, r["t"], r["pose"][:, 2]) for r in runs]
    div = np.hypot(*(xy[0] - xy[1]).T)
    dh = np.degrees(wrap_angle(hd[0] - hd[1]))
    walked = [float(np.sum(np.hypot(*np.diff(r["pose"][:, :2], axis=0).T))) for r in runs]
    dur = [float(r["t"][-1]) for r in runs]
    return {"runs": runs, "t": t, "divergence_m": div, "heading_difference_deg": dh,
            "setpoints": np.asarray(setpoints), "walked_m": walked, "duration_s": dur}


def summary(result: dict) -> dict:
    """Plain numbers of a comparison (for JSON)."""
    runs = result["runs"]
    return {
        "backends": [r["backend"] for r in runs],
        "decisions": len(result["setpoints"]),
        "duration_s": [round(v, 2) for v in result["duration_s"]],
        "walked_m": [round(v, 3) for v in result["walked_m"]],
        "mean_speed_m_s": [round(w / d, 4) for w, d in zip(result["walked_m"], result["duration_s"])],
        "final_divergence_m": round(float(result["divergence_m"][-1]), 3),
        "max_divergence_m": round(float(result["divergence_m"].max()), 3),
        "median_heading_difference_deg": round(float(np.median(np.abs(result["heading_difference_deg"]))), 2),
    }
