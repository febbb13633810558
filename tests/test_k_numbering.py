"""k, the instantiation's number, is 1-based wherever a user meets it (the paper numbers
alpha_k from k = 1): the reward set's methods, the Experiment's steps, the cycles it
returns and the run directory it writes. Only a learner plugin's action is an index into p."""

import numpy as np
import pytest

from helpers import SCENARIOS
from mmb_lite import Experiment, load
from mmb_lite.learning.reward import RewardSet

PAPER_ORDER = [(1, 0, 0, 0), (0, 0, 1, 0), (0, 1, 0, 0), (0, 0, 0, 1),
               (0, 0, 1, 1), (0, 1, 1, 0), (1, 0, 0, 1), (1, 1, 0, 0)]
UNITS = ["I1", "I2", "1/I1", "1/I2"]


def test_reward_set_numbers_instantiations_from_1_as_the_paper_does():
    rs = RewardSet(UNITS, PAPER_ORDER)
    I = {"I1": 0.5, "I2": 2.0}
    r2 = {"I1": 0.25, "I2": 4.0, "1/I1": 4.0, "1/I2": 0.25}          # r_j^2 by hand
    for k, alpha in enumerate(PAPER_ORDER, start=1):
        assert rs.index(alpha) == k and tuple(rs.alpha(k)) == alpha
        assert rs.label(k) == "(" + ",".join(map(str, alpha)) + ")"
        active = [u for u, a in zip(UNITS, alpha) if a]
        assert rs.formula(k) == "-" + " - ".join(f"({u})^2" if "/" in u else f"{u}^2" for u in active)
        assert rs.reward(k, I) == pytest.approx(-sum(r2[u] for u in active))
    assert rs.formula(2) == "-(1/I1)^2"                # the paper's k = 2 is (0,0,1,0)


@pytest.mark.parametrize("bad", [0, 9, -1, True, 2.0, "2"])
def test_a_k_outside_1_to_M_is_refused_not_wrapped(bad):
    rs = RewardSet(UNITS, PAPER_ORDER)
    for method in (rs.alpha, rs.label, rs.formula):
        with pytest.raises(IndexError, match="expected 1..8"):
            method(bad)
    with pytest.raises(IndexError):
        rs.reward(bad, {"I1": 0.5, "I2": 2.0})


def test_the_experiments_steps_take_and_return_k_from_1():
    sc = load(SCENARIOS / "paper_exp1.toml", overrides=["protocol.epochs=1", "protocol.leg_cycles_per_epoch=1",
                                                         "protocol.t_max_s=1"])
    exp = Experiment(sc, seed=4)
    draws = [exp.select() for _ in range(200)]
    assert set(draws) == set(range(1, exp.rewards.M + 1))          # every k of 1..8 drawn, never 0
    exp.learner.p = np.eye(exp.rewards.M)[6]                       # only k = 7 (the learner's index 6) is possible
    assert exp.select() == 7
    z = np.array([0.5, 2.0])
    assert exp.reward(2, z) == pytest.approx(-4.0)                # R_2 = -(1/I1)^2 at I1 = 0.5
    exp.learner.p = np.full(exp.rewards.M, 1 / exp.rewards.M)
    exp.update(3, True)                                            # eq. (2) on k = 3
    assert int(np.argmax(exp.learner.p)) == 2 and exp.learner.p[2] == pytest.approx(1 / 8 + 0.5 * 7 / 8)
    c = exp.run_cycle(1, k=5)
    assert c.k == 5 and c.alpha == PAPER_ORDER[4]


TINY = ["protocol.epochs=1", "protocol.leg_cycles_per_epoch=2", "protocol.t_max_s=3", "protocol.max_cycles=4",
        "learner.stop_probability=0.99"]


def _forced_run(out, interrupt_at=None):
    """A run of Experiment(force_k=3), interrupted (as Ctrl-C does) when cycle ``interrupt_at`` begins."""
    sc = load(SCENARIOS / "paper_exp1.toml", overrides=TINY)
    exp = Experiment(sc, seed=4, force_k=3)
    if interrupt_at is not None:
        real = exp.run_cycle

        def run_cycle(cycle, k=None):
            if cycle == interrupt_at:
                raise KeyboardInterrupt
            return real(cycle, k)

        exp.run_cycle = run_cycle
        with pytest.raises(KeyboardInterrupt):
            exp.run(out=str(out))
    else:
        exp.run(out=str(out))


@pytest.fixture(scope="module")
def forced_reference(tmp_path_factory):
    """The uninterrupted forced run the resumed ones must reproduce (read only)."""
    out = tmp_path_factory.mktemp("forced") / "ref"
    _forced_run(out)
    return out


@pytest.mark.xdist_group("k-numbering-forced")     # one test process makes the reference once
@pytest.mark.parametrize("interrupt_at", [1, 3])
def test_a_resumed_forced_run_keeps_its_k(forced_reference, tmp_path, interrupt_at):
    from mmb_lite import read_run, resume
    from mmb_lite.runlog import strip_wall_times

    ref = read_run(forced_reference)
    assert [c.k for c in ref.cycles] == [3, 3, 3, 3]
    assert load(forced_reference / "scenario.toml").protocol.force_k == 3      # the run's file says so
    out = tmp_path / "run"
    _forced_run(out, interrupt_at)
    assert read_run(out).status == "interrupted" and len(read_run(out).cycles) == interrupt_at - 1
    resume(out)
    run = read_run(out)
    assert [c.k for c in run.cycles] == [3, 3, 3, 3]
    assert strip_wall_times(run.event_records()) == strip_wall_times(ref.event_records())


def test_an_unforced_run_writes_no_force_k_and_a_k_beyond_M_is_refused(tmp_path, capsys):
    from helpers import run_cli

    assert run_cli(SCENARIOS / "paper_exp1.toml", tmp_path / "run", TINY[:-1] + ["protocol.max_cycles=1"]) == 0
    assert "force_k" not in (tmp_path / "run" / "scenario.toml").read_text()
    capsys.readouterr()
    assert run_cli(SCENARIOS / "paper_exp1.toml", tmp_path / "bad", ["protocol.force_k=9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "protocol.force_k" in err[0] and "1..8" in err[0]
    assert not (tmp_path / "bad").exists()


@pytest.mark.parametrize("rows, says", [
    ([[1, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]], "reward.instantiations[2]: duplicate instantiation [1, 0, 0, 0]: k = 3 is k = 1"),
    ([[1, 0, 0, 0], [1, 0, 1, 0]], "reward.instantiations[1]: instantiation k = 2 violates the exclusivity rule"),
    ([[0, 0, 0, 0]], "the all-zero instantiation (k = 1)"),
    ([[1, 0, 0, 0], [1, 0]], "instantiation k = 2: expected a list of 4 zeros and ones"),
])
def test_a_bad_instantiation_is_named_by_its_k_too(rows, says):
    from mmb_lite import ScenarioError

    with pytest.raises(ScenarioError) as err:
        load(SCENARIOS / "paper_exp1.toml", overrides=[f"reward.instantiations={rows}"])
    assert says in str(err.value)        # the list index of the key path, and the paper's k (1-based)
