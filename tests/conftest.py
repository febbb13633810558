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


@pytest.fixture(scope="session")
def local_dask():
    """One ``--scheduler local`` cluster (2 single-threaded worker processes, TLS on
    loopback, credentials in memory) for the tests that need a running Dask cluster. They
    are in the xdist group "dask", so one test process starts it, once."""
    pytest.importorskip("distributed")
    from mmb_lite.study.engines import DaskCluster

    with DaskCluster("local", jobs=2) as cluster:
        yield cluster


@pytest.fixture
def exp1_path() -> Path:
    return SCENARIOS / "paper_exp1.toml"


@pytest.fixture
def exp1_text(exp1_path) -> str:
    return exp1_path.read_text()


def pytest_configure(config):
    os.environ.setdefault("MPLBACKEND", "Agg")
