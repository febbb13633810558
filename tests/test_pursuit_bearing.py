"""scenarios/pursuit_bearing.toml: a Motor Map whose inputs carry bearing; and tropotaxis's
inputs checked at scenario load (two detectors of one chemical, left of right)."""

import dataclasses
import math

import numpy as np
import pytest

from helpers import SCENARIOS
from mmb_lite import cli, load
from mmb_lite.errors import ScenarioError
from mmb_lite.evaluation import from_scenario
from mmb_lite.experiment import Experiment
from mmb_lite.scenario import from_dict

BEARING = SCENARIOS / "pursuit_bearing.toml"
EXP1 = SCENARIOS / "paper_exp1.toml"


# ----------------------------------------------------------------------------- the scenario

def test_pursuit_bearing_is_experiment_1_with_two_detectors_and_a_relative_output():
    sc, paper = load(BEARING), load(EXP1)
    assert sc.behavior.inputs == ("I1L", "I1R") and sc.behavior.params["output"] == "relative"
    assert {d.name: (d.chemical, d.position) for d in sc.detectors()}["I1L"] == ("I1", (0.0, 0.15))
    # the rest is experiment 1's: the world, the reward set (read at the centre), learner, critic, protocol
    for part in ("world", "reward", "learner", "critic", "cpg", "locomotion", "robot"):
        assert getattr(sc, part) == getattr(paper, part), part
    assert dataclasses.replace(sc.protocol, max_cycles=paper.protocol.max_cycles) == paper.protocol
    assert sc.protocol.max_cycles == 40


def test_its_inputs_say_which_side_the_target_is_on_and_the_papers_do_not():
    """Around the target at 2.5 m, facing 60 deg off it to the left or to the right, the left
    detector reads more than the right one exactly when the target is on the left; the paper's
    (I1, I2), read at the centre, are the same on both sides."""
    exp = Experiment(load(BEARING), seed=1)
    names = exp.senses.names
    tx, ty = exp.target
    for b in (0.0, 100.0, 180.0, 260.0):
        x, y = tx + 2.5 * math.cos(math.radians(b)), ty + 2.5 * math.sin(math.radians(b))
        facing = math.radians(b) + math.pi
        seen = {}
        for side in (+1, -1):                        # +1: the target 60 deg to the left of the heading
            exp.cosim.place((x, y, facing - side * math.radians(60.0)))
            z = exp.read(1)
            left, right = exp.inputs(z)
            assert np.sign(left - right) == side, (b, side, left, right)
            assert abs(left - right) / (left + right) > 0.1          # about 0.3 sin(60 deg) / 2
            seen[side] = (z[names.index("I1")], z[names.index("I2")])
        assert seen[+1] == pytest.approx(seen[-1], rel=1e-3)         # the centre's readings carry no side


# ----------------------------------------------------------------------------- tropotaxis's inputs

PAIR = [{"chemical": "I1", "name": "I1L", "position": [0.1, 0.08]},
        {"chemical": "I1", "name": "I1R", "position": [0.1, -0.08]}]


def tropotaxis(inputs, sensors=PAIR):
    raw = load(EXP1).to_dict()
    raw["behavior"] = {"plugin": "tropotaxis", "inputs": list(inputs)}
    raw["sensors"] = list(sensors)
    return from_dict(raw, source="t.toml")


@pytest.mark.parametrize("inputs, why", [
    (("I1", "I2"), "compares two detectors of one chemical across the body, got I1 (of I1) and I2 (of I2)"),
    (("I1L", "I1L"), "reads [LEFT, RIGHT] across the body, got the same detector twice"),
    (("I1R", "I1L"), "got I1R at y = -0.08 m, not to the left of I1L at y = 0.08 m"),
    (("I1", "I1L"), "got I1 at y = 0 m, not to the left of I1L at y = 0.08 m"),
])
def test_tropotaxis_refuses_inputs_that_are_not_one_chemical_left_and_right(inputs, why):
    with pytest.raises(ScenarioError) as e:
        tropotaxis(inputs)
    msg = str(e.value)
    assert why in msg and msg.startswith("t.toml: behavior: inputs:") and "\n" not in msg


def test_tropotaxis_accepts_one_chemical_left_and_right():
    assert tropotaxis(("I1L", "I1R")).behavior.inputs == ("I1L", "I1R")
    assert tropotaxis(("I1", "I1R")).behavior.inputs == ("I1", "I1R")       # the centre is left of the right one
    moved = [{"chemical": "I1", "position": [0.0, 0.1]}, PAIR[1]]            # the chemical's own detector, moved left
    assert tropotaxis(("I1", "I1R"), moved).behavior.inputs == ("I1", "I1R")


def test_tropotaxis_with_the_papers_inputs_is_exit_2_and_writes_nothing(tmp_path, capsys):
    """The paper's [I1, I2] (two chemicals at the body's centre) were accepted and meant
    nothing; now `mmb-lite evaluate --behavior tropotaxis` on experiment 1 is one line, exit 2."""
    with pytest.raises(ScenarioError, match="I1 \\(of I1\\) and I2 \\(of I2\\)"):
        from_scenario(EXP1, "tropotaxis")
    out = tmp_path / "eval"
    code = cli.main(["evaluate", str(EXP1), "--behavior", "tropotaxis", "--distances", "2", "--bearings", "1",
                     "--headings", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert err.count("\n") == 1 and err.startswith("error: ") and "tropotaxis" in err
    run = tmp_path / "run"
    assert cli.main(["run", str(EXP1), "--out", str(run), "--quiet",
                     "--set", 'behavior={plugin="tropotaxis", inputs=["I1", "I2"]}']) == 2 and not run.exists()
