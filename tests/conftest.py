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
