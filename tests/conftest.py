import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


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
