"""The report's figures: winners (stacked bars), success rates and rates against a grid key
(with Wilson 95 % intervals), cycles to convergence (every run a dot, censored runs open at
their cap, with Kaplan-Meier medians and curves)."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..viz.canvas import new_figure, save_figure
from .stats import wilson


def _figure(w: float, h: float):
    return new_figure(figsize=(w, h), layout="constrained")


def _short(g) -> str:
    g_txt = ", ".join(f"{k.rsplit('.', 1)[-1]}={v}" for k, v in g.grid)
    return f"{g.part}\n{g.backend}" + (f"\n{g_txt}" if g_txt else "")


def draw(gs: Sequence, folder: Path, prefix: str, suitable_of: Callable,
         with_cycles: bool = True) -> list[tuple[str, Path]]:
    """The report's figures; ``with_cycles``: also the cycles to convergence (not for runs
    whose learning phases are compared instead: their cycles are their length)."""
    if not gs:
        return []
    out = [("winners", winners(gs, folder / f"{prefix}-winners.png")),
           ("success rate per instantiation", success(gs, folder / f"{prefix}-success.png"))]
    if with_cycles:
        out.append(("cycles to convergence", cycles(gs, folder / f"{prefix}-cycles.png")))
    keys = {k for g in gs for k, _ in g.grid}
    if len(keys) == 1:
        key = next(iter(keys))
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for g in gs for _, v in g.grid):
            safe = key.replace("[", "_").replace("]", "").replace(".", "_")
            out.append((f"rates against {key}", against(gs, key, folder / f"{prefix}-vs-{safe}.png", suitable_of)))
    return out


def winners(gs: Sequence, path: Path) -> Path:
    """One stacked bar per group: the fraction of seeds won by each k (grey: not converged)."""
    import matplotlib

    m = max(g.m for g in gs) or 1
    cmap = matplotlib.colormaps["tab10"]
    fig = _figure(max(5.5, 0.9 * len(gs) + 3), 3.6)
    ax = fig.add_subplot()
    x = np.arange(len(gs))
    bottom = np.zeros(len(gs))
    for k in [*range(1, m + 1), None]:
        frac = np.array([g.winners().get(k, 0) / g.n for g in gs])
        if not frac.any():
            continue
        ax.bar(x, frac, bottom=bottom, color="0.8" if k is None else cmap((k - 1) % 10),
               label="not converged" if k is None else f"k = {k}", edgecolor="white")
        bottom += frac
    ax.set_xticks(x, [_short(g) for g in gs], fontsize=7)
    ax.set_ylabel("fraction of seeds")
    ax.set_ylim(0, 1)
    ax.set_title("Winners (the instantiation each seed converged to)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    save_figure(fig, path)
    return path


def success(gs: Sequence, path: Path) -> Path:
    """Per group, each instantiation's pooled success rate with its Wilson 95 % interval."""
    m = max(g.m for g in gs) or 1
    fig = _figure(max(5.0, 0.5 * m * len(gs) / 2 + 3), 3.6)
    ax = fig.add_subplot()
    width = 0.8 / len(gs)
    for i, g in enumerate(gs):
        rate, lo, hi = [], [], []
        for k in range(1, m + 1):
            s, n = g.pooled([k])
            r = s / n if n else np.nan
            a, b = wilson(s, n)
            rate.append(r)
            lo.append(max(0.0, r - a) if n else 0)
            hi.append(max(0.0, b - r) if n else 0)
        xs = np.arange(1, m + 1) - 0.4 + width * (i + 0.5)
        ax.bar(xs, rate, width, yerr=[lo, hi], capsize=2, label=_short(g).replace("\n", " / "))
    ax.set_xticks(range(1, m + 1))
    ax.set_xlabel("instantiation k")
    ax.set_ylabel("success rate (pooled evaluations)")
    ax.set_ylim(0, 1.05)
    ax.set_title("Success rate per instantiation, Wilson 95 % intervals")
    if len(gs) > 1:
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    save_figure(fig, path)
    return path


def cycles(gs: Sequence, path: Path) -> Path:
    """Cycles to convergence, a censored quantity. Left: a dot per run — filled where it
    converged, open at its last cycle where it stopped at the cap unconverged (censored) —
    and each group's Kaplan-Meier median (red bar) with its 95 % interval (red line).
    Right: each group's Kaplan-Meier curve, the fraction of runs not yet converged, with a
    tick at every censored run."""
    fig = _figure(max(9.0, 0.9 * len(gs) + 7), 3.8)
    ax, km_ax = fig.subplots(1, 2, width_ratios=[max(1.0, 0.25 * len(gs)), 1.0])
    rng = np.random.Generator(np.random.PCG64(0))       # horizontal jitter only, for visibility
    kms = [g.kaplan_meier() for g in gs]
    top = max([t for g in gs for t in g.times()[0]] or [1]) * 1.15     # head-room for the counts
    for i, (g, km) in enumerate(zip(gs, kms)):
        t, e = (np.array(v, dtype=float) for v in g.times())
        if t.size:
            x = i + rng.uniform(-0.15, 0.15, t.size)
            done = e.astype(bool)
            ax.plot(x[done], t[done], "o", ms=4, alpha=0.7, color="C0")
            ax.plot(x[~done], t[~done], "o", ms=5, mfc="none", color="C1")
            med, lo, hi = km.median
            if np.isfinite(med):
                ax.plot([i - 0.3, i + 0.3], [med] * 2, color="C3", lw=2)
            if np.isfinite(lo):                       # dashed up to the top: an upper bound not reached
                ax.plot([i + 0.33] * 2, [lo, min(hi, top)], color="C3", lw=1, ls="-" if np.isfinite(hi) else "--")
        n_conv = int(sum(g.times()[1]))
        label = (f"{n_conv}/{g.n} converged" + (f"\n{len(km.censored)} censored" if km.censored else "")
                 if n_conv else f"no run converged\n(0/{g.n})")
        ax.text(i, top * 0.99, label, ha="center", va="top", fontsize=7, color="0.3")
    ax.plot([], [], "o", ms=4, color="C0", label="converged")
    ax.plot([], [], "o", ms=5, mfc="none", color="C1", label="censored (stopped at the cap)")
    ax.plot([], [], color="C3", lw=2, label="Kaplan-Meier median, 95 %")
    ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, frameon=False)
    ax.set_ylim(0, top)
    ax.set_xticks(range(len(gs)), [_short(g) for g in gs], fontsize=7)
    ax.set_ylabel("learning cycles to convergence")
    ax.set_title("Cycles to convergence (open: censored at the cap)")
    for i, (g, km) in enumerate(zip(gs, kms)):
        if km.n == 0:
            continue
        color = f"C{i % 10}"
        xs = [0.0, *km.times]
        ys = [1.0, *km.survival]
        end = max([*km.times, *km.censored])
        km_ax.step([*xs, end], [*ys, ys[-1]], where="post", color=color, lw=1.2,
                   label=_short(g).replace("\n", " / "))
        if km.censored:
            km_ax.plot(km.censored, [km.at(c) for c in km.censored], "|", ms=8, color=color)
    km_ax.axhline(0.5, color="0.6", lw=0.8, ls=":")
    km_ax.set_ylim(-0.02, 1.02)
    km_ax.set_xlim(left=0)
    km_ax.set_xlabel("learning cycle")
    km_ax.set_ylabel("fraction not yet converged")
    km_ax.set_title("Kaplan-Meier (|: censored)")
    if 1 < len(gs) <= 12:
        km_ax.legend(fontsize=6, loc="upper right")
    save_figure(fig, path)
    return path


def against(gs: Sequence, key: str, path: Path, suitable_of: Callable) -> Path:
    """Against the one numeric grid key, per part and backend: the converged and into-suitable
    fractions (top), and each instantiation's pooled success rate (one panel per part and
    backend), all with Wilson 95 % intervals."""
    import matplotlib

    lines: dict[tuple[str, str], list] = {}
    for g in gs:
        lines.setdefault((g.part, g.backend), []).append(g)
    shown = list(lines.items())[:4]
    fig = _figure(6.5, 3.2 * (1 + len(shown)))
    axes = fig.subplots(1 + len(shown), 1, squeeze=False)[:, 0]
    ax = axes[0]
    span = np.ptp([float(dict(g.grid)[key]) for g in gs]) or 1.0
    dodge = 0.01 * span
    i = 0
    for (part, backend), mine in lines.items():
        mine = sorted(mine, key=lambda g: dict(g.grid)[key])
        xs = np.array([dict(g.grid)[key] for g in mine], dtype=float)
        suit = suitable_of(part)
        series: list[tuple[str, Callable, str]] = [("converged", lambda g: g.converged, "--")]
        if suit:
            series.append((f"into {{{', '.join(map(str, suit))}}}", lambda g, s=suit: g.into(s), "-"))
        for name, count, style in series:
            p = np.array([count(g) / g.n for g in mine])
            ci = np.array([wilson(count(g), g.n) for g in mine])
            err = np.clip([p - ci[:, 0], ci[:, 1] - p], 0, None)
            ax.errorbar(xs + dodge * (i - 0.5), p, yerr=err, marker="o", capsize=3, linestyle=style,
                        label=f"{part} / {backend}: {name}")
            i += 1
    ax.set_xlabel(key)
    ax.set_ylabel("fraction of seeds")
    ax.set_ylim(0, 1.05)
    ax.set_title(f"Against {key} (Wilson 95 % intervals)")
    ax.legend(fontsize=7)
    cmap = matplotlib.colormaps["tab10"]
    for ax, ((part, backend), mine) in zip(axes[1:], shown):
        mine = sorted(mine, key=lambda g: dict(g.grid)[key])
        xs = np.array([dict(g.grid)[key] for g in mine], dtype=float)
        m = max(g.m for g in mine)
        for k in range(1, m + 1):
            sn = [g.pooled([k]) for g in mine]
            ok = [n > 0 for _, n in sn]
            if not any(ok):
                continue
            p = np.array([s / n if n else np.nan for s, n in sn])
            ci = np.array([wilson(s, n) if n else (np.nan, np.nan) for s, n in sn])
            err = np.nan_to_num(np.clip([p - ci[:, 0], ci[:, 1] - p], 0, None))
            ax.errorbar(xs + dodge * (k - (m + 1) / 2), p, yerr=err, marker="o", ms=3, capsize=2,
                        color=cmap((k - 1) % 10), label=f"k = {k}")
        ax.set_xlabel(key)
        ax.set_ylabel("success rate (pooled)")
        ax.set_ylim(0, 1.05)
        ax.set_title(f"{part} / {backend}: success rate per instantiation", fontsize=9)
        ax.legend(fontsize=6, ncol=4)
    save_figure(fig, path)
    return path
