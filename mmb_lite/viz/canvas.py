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


def save_figure(fig, path: Path, dpi: int = 120) -> Path:
    """Render ``fig`` and write it to ``path`` atomically, replacing only a figure mmb-lite
    wrote there (:func:`mmb_lite.files.write_output`); returns ``path``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi)
    return write_output(Path(path), buf.getvalue(), "a figure")
