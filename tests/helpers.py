"""What several test modules share: the repository's paths and running the CLI.

Tests import it as ``from helpers import ...`` (pytest puts ``tests/`` on the path);
``conftest.py`` holds only fixtures and hooks and is never imported by a test.
"""

import contextlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
"""The repository's root folder."""

SCENARIOS = ROOT / "scenarios"
"""The shipped scenario files."""


@contextlib.contextmanager
def no_raster():
    """Within the block figures are built (every value a command read goes into them) but
    not drawn: a PNG or any ``savefig`` is a stub file. For tests about what a command
    does with files and input, where drawing costs about half a second a figure; drawing
    real figures is what tests/test_viz_figures.py and the lessons' tests check."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    stub = b"\x89PNG\r\n\x1a\n(not drawn: tests/helpers.no_raster)"

    def write(self, fname, *args, **kwargs):
        fname.write(stub) if hasattr(fname, "write") else Path(fname).write_bytes(stub)

    real = Figure.savefig, FigureCanvasAgg.print_png
    Figure.savefig = FigureCanvasAgg.print_png = write
    try:
        yield
    finally:
        Figure.savefig, FigureCanvasAgg.print_png = real


def run_cli(scenario, out, overrides, *extra) -> int:
    """``mmb-lite run SCENARIO --out OUT --quiet --set O ...`` plus ``extra``; the exit code."""
    from mmb_lite import cli

    args = ["run", str(scenario), "--out", str(out), "--quiet"]
    for ov in overrides:
        args += ["--set", ov]
    return cli.main(args + list(extra))


def examples(default: int, more: int):
    """Parametrize a hypothesis test by ``examples``, its number of examples: ``default`` in
    the default suite and ``more`` under ``-m slow`` (the same derandomized search, taken
    further). The test applies it: ``@settings(max_examples=examples)`` on its inner
    ``@given`` function, which it calls."""
    return pytest.mark.parametrize("examples", [pytest.param(default, id=f"{default}-examples"),
                                                pytest.param(more, id=f"{more}-examples", marks=pytest.mark.slow)])
