"""Long runs, deselected by default (run with: python -m pytest -m slow)."""

import pytest

from helpers import SCENARIOS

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


@pytest.mark.parametrize("after_change", ["continue", "restart"])
def test_memory_scenario_old_winner_fails_and_every_phase_reconverges(after_change, tmp_path):
    from mmb_lite import Experiment, load
    from mmb_lite.study.phases import run_phases

    for seed in (1, 2, 3):
        sc = load(SCENARIOS / "memory_sink.toml", [f'protocol.after_change="{after_change}"'])
        Experiment(sc, seed=seed).run(out=str(tmp_path / f"{seed}"), quiet=True)
        phases = run_phases(tmp_path / f"{seed}", [[2, 5, 6], [1, 7, 8], [2, 5, 6]]).phases
        assert [p.change for p in phases] == [None, ["I1 begin"], ["I1 end"]]
        assert all(p.suitable for p in phases), phases
        assert phases[1].previous_winner_successes == 0     # the old winner fails after the change
