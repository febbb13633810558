import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parent.parent


def run_cli(scenario, out, overrides, *extra) -> int:
    """``mmb-lite run SCENARIO --out OUT --quiet --set O ...`` plus ``extra``; the exit code."""
    from mmb_lite import cli

    args = ["run", str(scenario), "--out", str(out), "--quiet"]
    for ov in overrides:
        args += ["--set", ov]
    return cli.main(args + list(extra))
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
