"""Fixtures and hooks only; what tests share otherwise is in ``helpers.py`` (a test never
imports this file)."""

import os
from pathlib import Path

import matplotlib
import pytest

from helpers import SCENARIOS

matplotlib.use("Agg")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture
def exp1_path() -> Path:
    return SCENARIOS / "paper_exp1.toml"


@pytest.fixture
def exp1_text(exp1_path) -> str:
    return exp1_path.read_text()


def pytest_configure(config):
    os.environ.setdefault("MPLBACKEND", "Agg")


# The modules whose tests take longest (lessons, grading, the reduced reproduction, the
# cross-checks against lifelines and scipy, runs killed and resumed, sweeps), run first:
# pytest-xdist hands out tests in collection order, so long ones collected last would
# leave one worker running them while the other has nothing left to do.
LONG_FIRST = ("test_tutorials.py", "test_grader.py", "test_reproduction.py", "test_stats.py", "test_resume.py",
              "test_sweep.py", "test_dask_security.py", "test_evaluate.py")


def pytest_collection_modifyitems(session, config, items):
    first = {name: i for i, name in enumerate(LONG_FIRST)}
    items.sort(key=lambda item: first.get(item.path.name, len(first)))      # stable: the rest keep their order
