"""The success map of an evaluation (``mmb-lite evaluate``): every start around the target.

One panel per initial heading of the grid (off facing the target). Each start sits where it
is, with a short line along its initial heading: a filled dot coloured by the time it took
to come within ``d_threshold_m`` of the target, a grey cross where it did not within
``t_max_s``. The target is the star, the critic's circle dashed; a trained Motor Map's
learning example (the start of its cycle) is the open triangle.
"""

from __future__ import annotations

import math

from .canvas import new_figure

FAIL = "#8c8c8c"


def _offset_title(o: float) -> str:
    o = (o + 180.0) % 360.0 - 180.0
    if o == 0:
        return "facing the target"
    if abs(o) == 180:
        return "facing away (180°)"
    return f"turned {abs(o):g}° {'left' if o > 0 else 'right'} of the target"


def success_map(ev, ncols: int = 4):
    """The figure (a matplotlib Figure) of :class:`~mmb_lite.evaluation.Evaluation` ``ev``."""
    from matplotlib import colormaps
    from matplotlib.colors import Normalize
    from matplotlib.cm import ScalarMappable

    headings = ev.grid.headings_deg
    n = len(headings)
    ncols = min(ncols, n)
    nrows = math.ceil(n / ncols)
    fig = new_figure(figsize=(max(3.1 * ncols + 0.9, 6.4), 3.1 * nrows + 1.2), layout="constrained")  # the title's width
    axes = fig.subplots(nrows, ncols, squeeze=False)
    cmap, norm = colormaps["viridis"], Normalize(0.0, ev.t_max_s)
    tx, ty = ev.target
    reach = max(ev.grid.distances_m) * 1.18
    tick = 0.11 * max(ev.grid.distances_m)
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.set_visible(False)
            continue
        o = headings[i]
        rows = [r for r in ev.rows if r["heading_offset_deg"] == o]
        ax.add_patch(_circle((tx, ty), ev.d_threshold_m))
        for r in rows:
            h = math.radians(r["heading_deg"])
            x, y = r["x_m"], r["y_m"]
            ax.plot([x, x + tick * math.cos(h)], [y, y + tick * math.sin(h)], color="0.35", lw=0.8, zorder=1)
        ok = [r for r in rows if r["success"] and r["time_to_target_s"] is not None]
        bad = [r for r in rows if not (r["success"] and r["time_to_target_s"] is not None)]
        if ok:
            ax.scatter([r["x_m"] for r in ok], [r["y_m"] for r in ok], c=[r["time_to_target_s"] for r in ok],
                       cmap=cmap, norm=norm, s=34, edgecolors="k", linewidths=0.4, zorder=3)
        if bad:
            ax.scatter([r["x_m"] for r in bad], [r["y_m"] for r in bad], marker="x", color=FAIL, s=30, lw=1.4, zorder=3)
        ax.plot([tx], [ty], marker="*", color="#d73027", ms=12, zorder=4)
        if ev.subject.trained_start is not None:
            sx, sy, _ = ev.subject.trained_start
            ax.plot([sx], [sy], marker="^", mfc="none", mec="#7b2fbe", ms=10, mew=1.5, zorder=4)
        s = sum(bool(r["success"]) for r in rows)
        ax.set_title(f"{_offset_title(o)}: {s}/{len(rows)} reached", fontsize=8)
        ax.set_xlim(tx - reach, tx + reach)
        ax.set_ylim(ty - reach, ty + reach)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (m)", fontsize=7)
        ax.set_ylabel("y (m)", fontsize=7)
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=axes, shrink=0.8, label="time to the target (s)")
    trained = "; triangle: its learning example" if ev.subject.trained_start is not None else ""
    fig.suptitle(f"{ev.subject.label} on {ev.backend}: {ev.successes}/{ev.n} starts reached the target (star)\n"
                 f"within {ev.d_threshold_m:g} m in {ev.t_max_s:g} s; dot: time to the target; x: not reached; line: initial "
                 f"heading{trained}", fontsize=9)
    return fig


def _circle(center, radius):
    from matplotlib.patches import Circle

    return Circle(center, radius, fill=False, ls="--", lw=0.8, color="#d73027", zorder=2)


__all__ = ["success_map"]
