"""Atomic saving of figures (a killed run never leaves half a PNG)."""

from __future__ import annotations

import io
from pathlib import Path

from .runlog import atomic_write


def save_figure(fig, path: Path, dpi: int = 120) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi)
    atomic_write(Path(path), buf.getvalue())
