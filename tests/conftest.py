"""Fixtures and hooks only; what tests share otherwise is in ``helpers.py`` (a test never
imports this file)."""

import os
import sys
from pathlib import Path

import matplotlib
import pytest

from helpers import SCENARIOS

matplotlib.use("Agg")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt = sys.modules.get("matplotlib.pyplot")      # a test that opened none does not import pyplot
    if plt is not None:
        plt.close("all")


@pytest.fixture
def exp1_path() -> Path:
    return SCENARIOS / "paper_exp1.toml"


@pytest.fixture
def exp1_text(exp1_path) -> str:
    return exp1_path.read_text()


def pytest_configure(config):
    os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_xdist_auto_num_workers(config):
    """``-n auto``: a worker per core and one more. Some tests wait without using their core
    (a grader's sandboxed child at its time limit, a cluster's start-up, a subprocess's
    import): the extra worker runs a test meanwhile (benchmarks/suite_time.py measures it)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return cores + 1

