"""Long runs, deselected by default (run with: python -m pytest -m slow)."""

import pytest

from conftest import SCENARIOS

pytestmark = pytest.mark.slow


def test_full_paper_exp1_on_the_3d_robot_converges_into_the_suitable_set():
    pytest.importorskip("dartpy")
    from mmb_lite import Experiment, load

    summary = Experiment(load(SCENARIOS / "paper_exp1.toml"), backend="dart", seed=1).run(quiet=True)
    assert summary["converged"] and summary["winner"] in (2, 5, 6)


@pytest.mark.parametrize("seed", [5, 6, 7, 8])
def test_more_exp1_seeds_on_the_planar_robot(seed):
    from mmb_lite import Experiment, load

    summary = Experiment(load(SCENARIOS / "paper_exp1.toml"), seed=seed).run(quiet=True)
    assert summary["converged"] and summary["winner"] in (2, 5, 6)
