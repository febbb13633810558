"""Headless matplotlib figures, saved atomically (a killed run never leaves half a PNG) and
only over a figure mmb-lite wrote."""

from __future__ import annotations

import io
from pathlib import Path

from ..files import write_output


def new_figure(**kw):
    """A matplotlib Figure without pyplot (no GUI backend, no global figure list)."""
    from matplotlib.figure import Figure

    return Figure(**kw)


def render(fig, fmt: str = "png", dpi: float | None = None, **savefig_kwargs) -> bytes:
    """The bytes of ``fig`` as a ``fmt`` file at ``dpi`` (default: the figure's own).

    A PNG is drawn once, by the Agg canvas: ``Figure.savefig`` draws a figure with a layout
    engine twice (once to lay it out, once to render), which doubles the cost of every
    constrained-layout figure. The bytes are those ``savefig`` writes (a test compares
    them). Other formats, or other ``savefig`` options, go through ``savefig``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    buf = io.BytesIO()
    if fmt != "png" or savefig_kwargs:
        fig.savefig(buf, format=fmt, dpi=dpi if dpi is not None else "figure", **savefig_kwargs)
        return buf.getvalue()
    old_canvas, old_dpi = fig.canvas, fig.dpi
    canvas = old_canvas if type(old_canvas) is FigureCanvasAgg else FigureCanvasAgg(fig)
    try:
        if dpi is not None:
            fig.set_dpi(dpi)
        canvas.print_png(buf)
    finally:
        fig.set_dpi(old_dpi)
        if canvas is not old_canvas:
            fig.set_canvas(old_canvas)
    return buf.getvalue()


def save_figure(fig, path: Path, dpi: int = 120) -> Path:
    """Render ``fig`` (:func:`render`) and write it to ``path`` atomically, replacing only a
    figure mmb-lite wrote there (:func:`mmb_lite.files.write_output`); returns ``path``."""
    return write_output(Path(path), render(fig, Path(path).suffix.lstrip(".") or "png", dpi), "a figure")
