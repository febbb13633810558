"""Figures of a run directory: the paper's Fig. 2, evaluation paths, the learned map.

All functions draw with matplotlib's object API on the Agg canvas (no display needed)
and close their figures. :func:`draw_run` redraws everything of a run directory.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..runlog import split_paths
from .canvas import new_figure, save_figure

VIOLET = "#7b2fbe"
GREY = "#b8b8b8"
OK, FAIL = "#1a9850", "#d73027"


def probabilities(events: list[dict], summary: dict, path: Path, ncols: int = 10) -> Path:
    """Fig. 2: the probability vector at every cycle, the selected instantiation violet.

    Panel c shows p *before* cycle c's selection (uniform at cycle 1); the bar of the
    instantiation drawn is violet, edged green on success and red on failure. The
    last panel is the final vector, the winner marked with a star.
    """
    M = len(summary["instantiations"])
    before = [np.full(M, 1.0 / M)] + [np.asarray(e["probabilities"]) for e in events[:-1]]
    n = len(events) + 1
    ncols = min(ncols, n)
    nrows = math.ceil(n / ncols)
    fig = new_figure(figsize=(1.6 * ncols, 1.35 * nrows + 0.8), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, sharey=True)
    ks = np.arange(1, M + 1)
    for i, ax in enumerate(axes.flat):
        ax.set_ylim(0, 1)
        ax.set_xticks(ks if M <= 16 else [1, M])     # thousands of tick labels cost minutes
        ax.tick_params(labelsize=6, length=2)
        if i >= n:
            ax.set_visible(False)
            continue
        if i < len(events):
            e = events[i]
            if M <= 64:
                colors = [VIOLET if k == e["k"] else GREY for k in ks]
                edges = [(OK if e["success"] else FAIL) if k == e["k"] else "none" for k in ks]
                ax.bar(ks, before[i], color=colors, edgecolor=edges, linewidth=1.5)
            else:                   # thousands of bars: one line collection, the selected one a bar
                ax.vlines(ks, 0.0, before[i], color=GREY, lw=0.5)
                ax.bar([e["k"]], [before[i][e["k"] - 1]], width=M / 60, color=VIOLET,
                       edgecolor=OK if e["success"] else FAIL, linewidth=1.5)
            ax.set_title(f"cycle {e['cycle']}: k={e['k']}", fontsize=7)
        else:
            p = np.asarray(summary["probabilities"])
            if M <= 64:
                ax.bar(ks, p, color=GREY)
            else:
                ax.vlines(ks, 0.0, p, color=GREY, lw=0.5)
            if summary.get("winner"):
                w = summary["winner"]
                ax.bar([w], [p[w - 1]], color=VIOLET)
                ax.plot([w], [min(p[w - 1] + 0.06, 0.97)], marker="*", color="k", ms=7)
                ax.set_title(f"final: winner k={w}", fontsize=7, fontweight="bold")
            else:
                ax.set_title("final: not converged", fontsize=7)
        ax.axhline(0.9, color="k", lw=0.5, ls=":")
    fig.suptitle(f"{summary['scenario']} ({summary['backend']}, seed {summary['seed']}): "
                 "probability vector per cycle (violet: selected; edge green = success)", fontsize=9)
    return save_figure(fig, Path(path))


def probability_panel(events: list[dict], m: int, winner: int | None, title: str,
                      mark: tuple[int, str] | None = None):
    """The paper's Fig. 2 as one panel, for runs too long for a bar chart per cycle: a
    column per cycle shaded by p_k *before* that cycle's selection (eq. (2)-(3) then move
    it), the selected k marked o (success) or x (failure), a star at the winner; ``mark``
    = (cycle, label) draws a line before that cycle (a fault, say).

    Returns ``(figure, before)``: a matplotlib Figure (save it with
    :func:`~mmb_lite.viz.canvas.save_figure`, or :func:`mmb_lite.course.save_figure` in a
    lesson) and the (m, cycles) array of the shaded probabilities."""
    from matplotlib.ticker import MaxNLocator

    cycles = len(events)
    before = np.array([np.full(m, 1.0 / m)] + [e["probabilities"] for e in events[:-1]]).T.reshape(m, cycles)
    fig = new_figure(figsize=(max(6.0, 0.16 * cycles + 2.5), 3.4), layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(before, aspect="auto", origin="lower", cmap="Purples", vmin=0, vmax=1,
                   extent=(0.5, cycles + 0.5, 0.5, m + 0.5))
    fig.colorbar(im, ax=ax, label="p_k before the cycle", pad=0.01)
    for ok, marker, color in ((True, "o", OK), (False, "x", FAIL)):
        sel = [e for e in events if e["success"] == ok]
        ax.plot([e["cycle"] for e in sel], [e["k"] for e in sel], marker, ls="none", color=color, ms=5, mew=1.5,
                mfc="none", label="selected, " + ("success" if ok else "failure"))
    if winner is not None:
        ax.plot([cycles + 0.5], [winner], "*", color="k", ms=12, clip_on=False, label=f"winner k = {winner}")
    if mark is not None and mark[0] <= cycles:
        ax.axvline(mark[0] - 0.5, color="#d73027", lw=1.5, label=mark[1])
    ax.set(xlabel="learning cycle", ylabel="instantiation k", yticks=range(1, m + 1))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))   # whole cycles, also in a 1-cycle run
    ax.set_title(title, fontsize=9)
    fig.legend(fontsize=7, loc="outside lower center", ncols=3)
    return fig, before


def trajectories(scenario, arrays, path: Path) -> Path:
    """Evaluation paths over a heat map of the first input's field, by success."""
    from .. import assembly

    fields = assembly.fields(scenario)
    name = scenario.behavior.inputs[0]
    tx, ty = scenario.world.target
    paths = split_paths(arrays)
    pts = np.concatenate(paths + [np.array([[tx, ty]]), arrays["start"][:, :2]])
    lo, hi = pts.min(axis=0) - 0.6, pts.max(axis=0) + 0.6
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 160), np.linspace(lo[1], hi[1], 160))
    aspect = (hi[1] - lo[1]) / (hi[0] - lo[0])       # the figure fits the (equal-aspect) map
    fig = new_figure(figsize=(6.5, float(np.clip(5.0 * aspect + 1.3, 3.2, 7.5))), layout="constrained")
    ax = fig.subplots()
    im = ax.pcolormesh(gx, gy, fields[name](gx, gy), cmap="Blues", shading="auto")
    fig.colorbar(im, ax=ax, label=f"{name} intensity")
    for p, ok in zip(paths, arrays["success"]):
        ax.plot(p[:, 0], p[:, 1], color=OK if ok else FAIL, lw=0.9, alpha=0.8)
    ax.plot(arrays["start"][:, 0], arrays["start"][:, 1], "k.", ms=3, label="starts")
    circ = np.linspace(0, 2 * np.pi, 100)
    d = scenario.protocol.d_threshold_m
    ax.plot(tx + d * np.cos(circ), ty + d * np.sin(circ), "k--", lw=0.8, label="d_threshold")
    ax.plot([tx], [ty], marker="*", color="gold", mec="k", ms=14, label="target")
    ax.plot([], [], color=OK, label="success")
    ax.plot([], [], color=FAIL, label="failure")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="upper left")
    n = len(paths)
    ax.set_title(f"{scenario.name}: evaluation paths of every cycle (n = {n} cycle{'s' if n != 1 else ''}, "
                 f"{int(np.sum(arrays['success'][:n]))} successful)", fontsize=10)
    return save_figure(fig, Path(path))


def arrow_limits(x, y, yaw, length, pad: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """Square axis limits (lo, hi) holding every point (x, y) and the tip of its arrow
    of ``length`` at ``yaw`` (rad), with ``pad`` x ``length`` of margin all round."""
    px = np.concatenate([x, x + length * np.cos(yaw)])
    py = np.concatenate([y, y + length * np.sin(yaw)])
    lo = np.array([px.min(), py.min()]) - pad * length
    hi = np.array([px.max(), py.max()]) + pad * length
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2
    return mid - half, mid + half


def motor_map(scenario, arrays, path: Path, cycle: int | None = None) -> Path:
    """The trained Motor Map of one cycle (default: the last successful one, else the last).

    Left: neurons' input weights over the input plane, an arrow per neuron showing its
    output yaw (world frame). Right: the heading the map commands at every position of
    the world (greedy, exact readings), over the first input's field.
    """
    from .. import assembly

    if "input_weights" not in arrays:
        raise ValueError("the run's behaviour has no Motor Map weights")
    if cycle is None:
        ok = np.flatnonzero(arrays["success"])
        idx = int(ok[-1]) if len(ok) else len(arrays["k"]) - 1
    else:
        idx = cycle - 1
    W, V = arrays["input_weights"][idx], arrays["output_weights"][idx]
    k = int(arrays["k"][idx])
    fig = new_figure(figsize=(11, 4.8), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    sc = ax1.scatter(W[:, 0], W[:, 1] if W.shape[1] > 1 else np.zeros(len(W)), c=np.degrees(V),
                     cmap="twilight", vmin=-180, vmax=180, s=40, zorder=3)
    span = np.ptp(W, axis=0).max() if len(W) > 1 else 0.1
    L = 0.12 * max(span, 0.05)
    y = W[:, 1] if W.shape[1] > 1 else np.zeros(len(W))
    ax1.quiver(W[:, 0], y, np.cos(V), np.sin(V), angles="xy", scale_units="xy", scale=1 / L, width=0.004)
    ax1.update_datalim(np.array(arrow_limits(W[:, 0], y, V, L)))   # every arrow inside the axes
    ax1.margins(0)
    ax1.autoscale_view()
    ax1.set_aspect("equal", adjustable="datalim")    # an arrow's angle on the page is its yaw
    fig.colorbar(sc, ax=ax1, label="output yaw (deg, world frame)")
    names = scenario.behavior.inputs
    ax1.set_xlabel(f"{names[0]} / peak")
    ax1.set_ylabel(f"{names[1]} / peak" if len(names) > 1 else "")
    ax1.set_title(f"cycle {idx + 1} (k = {k}): neurons' input weights and yaw", fontsize=9)

    fields = assembly.fields(scenario)
    tx, ty = scenario.world.target
    sx, sy = arrays["start"][idx, :2]
    lo = np.minimum([tx, ty], [sx, sy]) - 1.5
    hi = np.maximum([tx, ty], [sx, sy]) + 1.5
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 15), np.linspace(lo[1], hi[1], 15))
    X = np.stack([fields[n](gx, gy) / fields[n].scale for n in names], axis=-1)
    d = np.sum((X[..., None, :] - W[None, None, :, :]) ** 2, axis=-1)
    yaw = V[np.argmin(d, axis=-1)]
    bg = np.meshgrid(np.linspace(lo[0], hi[0], 120), np.linspace(lo[1], hi[1], 120))
    ax2.pcolormesh(bg[0], bg[1], fields[names[0]](*bg), cmap="Blues", shading="auto")
    ax2.quiver(gx, gy, np.cos(yaw), np.sin(yaw), color="k", width=0.003)
    ax2.plot([tx], [ty], marker="*", color="gold", mec="k", ms=14)
    ax2.plot([sx], [sy], "ko", ms=5)
    ax2.set_aspect("equal")
    ax2.set_title("commanded heading over the world (greedy)", fontsize=9)
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("y (m)")
    return save_figure(fig, Path(path))


def draw_run(rundir, record=None) -> list[Path]:
    """Draw every figure of a run directory into it; returns the paths written.

    Reads the directory through :func:`mmb_lite.read_run` (or takes that :class:`~mmb_lite.record.Run`
    as ``record``): the complete cycles of an unfinished or killed run are drawn too."""
    from ..runlog import read_run

    rundir = Path(rundir)
    run = record if record is not None else read_run(rundir)
    if not run.instantiations:                              # killed before its first cycle
        from ..errors import ScenarioError

        raise ScenarioError(str(rundir), "", f"the run is {run.status} before its first cycle: nothing to draw yet")
    scenario = run.scenario()
    out = [probabilities(run.event_records(), run.summary_record(), rundir / "probabilities.png")]
    arrays = run.arrays
    if arrays and run.cycles:
        out.append(trajectories(scenario, arrays, rundir / "trajectories.png"))
        if "input_weights" in arrays:
            out.append(motor_map(scenario, arrays, rundir / "motor_map.png"))
    return out


def comparison(result: dict, path: Path) -> Path:
    """Both backends' paths for the same command stream, and their divergence in time."""
    fig = new_figure(figsize=(11, 4.6), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2, width_ratios=[1.1, 1])
    colors = ["#2166ac", "#b2182b"]
    for r, c in zip(result["runs"], colors):
        p = r["pose"]
        ax1.plot(p[:, 0], p[:, 1], color=c, lw=1.4, label=r["backend"])
        idx = np.searchsorted(r["t"], r["decision_times"][1:-1])
        idx = idx[idx < len(p)]
        ax1.plot(p[idx, 0], p[idx, 1], ".", color=c, ms=4)
    ax1.plot([0], [0], "ko", ms=5, label="start")
    ax1.set_aspect("equal")
    ax1.set_xlabel("x (m)")
    ax1.set_ylabel("y (m)")
    ax1.legend(fontsize=8)
    ax1.set_title("same heading set-points, two physics models (dots: decisions)", fontsize=9)
    ax2.plot(result["t"], result["divergence_m"], color="k", label="distance between the robots (m)")
    ax2.set_xlabel("simulated time (s)")
    ax2.set_ylabel("divergence (m)")
    ax3 = ax2.twinx()
    ax3.plot(result["t"], np.abs(result["heading_difference_deg"]), color="#7b2fbe", lw=0.8, alpha=0.7)
    ax3.set_ylabel("|heading difference| (deg)", color="#7b2fbe")
    ax2.set_title("how far the 2-D abstraction drifts from the 3-D robot", fontsize=9)
    return save_figure(fig, Path(path))
