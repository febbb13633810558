"""The run figures show every part of what they draw and say how much they pool."""

import numpy as np

from helpers import ROOT
from mmb_lite import load
from mmb_lite.viz import figures

EXP1 = ROOT / "scenarios" / "paper_exp1.toml"


def drawn(monkeypatch):
    """Capture the Figure a drawing function would save."""
    figs = []
    monkeypatch.setattr(figures, "save_figure", lambda fig, path, **kw: figs.append(fig) or path)
    return figs


def synthetic_arrays(rng, cycles=3, neurons=12):
    W = rng.uniform(0.2, 0.4, (cycles, neurons, 2))
    V = rng.uniform(-np.pi, np.pi, (cycles, neurons))
    # the outermost neurons point outward: their arrows are the first to be cut off
    for c in range(cycles):
        V[c, np.argmax(W[c, :, 0])], V[c, np.argmin(W[c, :, 0])] = 0.0, np.pi
        V[c, np.argmax(W[c, :, 1])], V[c, np.argmin(W[c, :, 1])] = np.pi / 2, -np.pi / 2
    lengths = np.array([40, 25, 60])[:cycles]
    paths = np.concatenate([np.cumsum(rng.normal(0.05, 0.02, (n, 2)), axis=0) for n in lengths])
    return {"k": np.array([2, 5, 2])[:cycles], "success": np.array([False, True, True])[:cycles],
            "start": np.zeros((cycles, 3)), "path_lengths": lengths, "paths": paths,
            "input_weights": W, "output_weights": V}


def test_motor_map_shows_every_neurons_whole_arrow_at_its_true_angle(monkeypatch, tmp_path):
    figs = drawn(monkeypatch)
    arrays = synthetic_arrays(np.random.default_rng(3))
    figures.motor_map(load(EXP1), arrays, tmp_path / "m.png")
    ax = figs[0].axes[0]
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(figs[0]).draw()                # apply the aspect: the limits drawn
    W, V = arrays["input_weights"][-1], arrays["output_weights"][-1]
    q = next(c for c in ax.collections if hasattr(c, "U"))
    L = 1 / q.scale
    tips = W + L * np.c_[np.cos(V), np.sin(V)]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    for px, py in np.concatenate([W, tips]):
        assert x0 < px < x1 and y0 < py < y1, ((px, py), (x0, x1), (y0, y1))
    # equal aspect: one unit is as long across as up, so an arrow's angle is its yaw
    bbox = ax.get_window_extent()
    assert np.isclose(bbox.width / (x1 - x0), bbox.height / (y1 - y0), rtol=0.02)


def test_trajectories_title_says_how_many_cycles_it_pools(monkeypatch, tmp_path):
    figs = drawn(monkeypatch)
    figures.trajectories(load(EXP1), synthetic_arrays(np.random.default_rng(4)), tmp_path / "t.png")
    assert "n = 3 cycles, 2 successful" in figs[0].axes[0].get_title()


def test_render_draws_once_and_writes_what_savefig_writes(monkeypatch):
    """The one-draw PNG path gives savefig's bytes, and leaves the figure as it was."""
    import io

    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    from mmb_lite.viz.canvas import render

    def figure():
        fig, (a, b) = plt.subplots(1, 2, figsize=(6, 3), layout="constrained")
        a.plot(np.sin(np.linspace(0, 6, 50)), label="sin")
        im = b.imshow(np.arange(12.0).reshape(3, 4))
        fig.colorbar(im, ax=b, label="value")
        fig.legend(loc="outside lower center")
        return fig

    buf = io.BytesIO()
    figure().savefig(buf, format="png", dpi=90)
    fig = figure()
    canvas, dpi = fig.canvas, fig.dpi
    draws = []
    real_draw = Figure.draw
    monkeypatch.setattr(Figure, "draw", lambda self, r: draws.append(1) or real_draw(self, r))
    assert render(fig, "png", 90) == buf.getvalue()
    assert len(draws) == 1                              # savefig draws a constrained figure twice
    assert fig.canvas is canvas and fig.dpi == dpi
    svg = render(fig, "svg", 90)
    assert svg.lstrip().startswith(b"<?xml")
    plt.close("all")


def test_the_probability_panel_shades_p_before_each_cycle_and_ticks_whole_cycles():
    """Fig. 2 as one panel: column c is p before cycle c (uniform before the first, then the
    vector the cycle before left), and the cycle axis has whole-number ticks only — also
    for a run of one cycle, where matplotlib's default ticks would be 0.6, 0.8, ..."""
    rng = np.random.default_rng(3)
    for cycles in (1, 8, 40):
        p = rng.dirichlet(np.ones(4), size=cycles)
        events = [{"cycle": c + 1, "k": int(rng.integers(1, 5)), "success": bool(c % 2), "probabilities": p[c].tolist()}
                  for c in range(cycles)]
        fig, before = figures.probability_panel(events, 4, None, "t")
        assert np.array_equal(before[:, 0], np.full(4, 0.25)) and np.array_equal(before[:, 1:], p[:-1].T)
        ax = fig.axes[0]
        lo, hi = ax.get_xlim()
        shown = [t for t in ax.get_xticks() if lo <= t <= hi]
        assert shown and all(float(t).is_integer() for t in shown), (cycles, shown)
