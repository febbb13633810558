"""The baseline behaviours (mmb_lite.control.baselines) do what they say, on the robot and in
the kinematic world; and the Motor Map's relative-yaw output."""

import math

import numpy as np
import pytest

from helpers import SCENARIOS
from mmb_lite import cli, load, training
from mmb_lite.angles import wrap_angle
from mmb_lite.control.baselines import FixedHeading, Klinotaxis, Oracle, RandomHeading, Tropotaxis
from mmb_lite.control.motor_map import MotorMap
from mmb_lite.errors import ScenarioError
from mmb_lite.evaluation import Grid, evaluate, even_angles
from mmb_lite.experiment import Experiment
from mmb_lite.scenario import from_dict
from mmb_lite.world.kinematic import KinematicPursuit, inverse_intensity_reward

EXP1 = SCENARIOS / "paper_exp1.toml"
PAIR = [{"chemical": "I1", "name": "I1L", "position": [0.1, 0.08]},
        {"chemical": "I1", "name": "I1R", "position": [0.1, -0.08]}]


def scenario(behavior, sensors=(), overrides=()):
    raw = load(EXP1).to_dict()
    raw["behavior"] = behavior
    if sensors:
        raw["sensors"] = list(sensors)
    return from_dict(raw, source="t.toml", overrides=overrides)


def decide_once(exp, pose):
    """Place the robot at ``pose``, take one decision (turn + stride); the heading after it."""
    world = training.RobotWorld(exp.cosim, lambda: exp.read(1), exp.inputs, target=exp.target)
    training.evaluate(exp.behavior, world, pose, max_decisions=1)
    return exp.cosim.backend.pose()[2]


# ----------------------------------------------------------------------------- oracle

def test_oracle_reaches_the_target_from_every_side_on_the_robot():
    """From 8 sides at 1.6 m, facing the target and facing away (a half turn first)."""
    ev = evaluate(EXP1, behavior="oracle", grid=Grid((1.6,), even_angles(8), (0.0, 180.0)), seed=0)
    assert ev.successes == ev.n == 16
    assert {r["bearing_deg"] for r in ev.rows} == set(even_angles(8))
    assert all(r["time_to_target_s"] < ev.t_max_s for r in ev.rows)


@pytest.mark.parametrize("seed", range(5))
def test_oracle_reaches_the_target_from_every_side_in_the_kinematic_world(seed):
    for b in even_angles(12):
        w = KinematicPursuit(target=(1.0, -2.0), rng=np.random.default_rng(seed))
        start = (1.0 + 4 * math.cos(math.radians(b)), -2.0 + 4 * math.sin(math.radians(b)), 0.0)
        training.evaluate(Oracle(1, np.random.default_rng(seed)), w, start, max_decisions=25)
        assert w.distances().min() < 0.3, b


def test_oracle_needs_a_world_that_knows_the_target():
    sc = scenario({"plugin": "oracle", "inputs": ["I1"]})
    exp = Experiment(sc, seed=1)
    blind = training.RobotWorld(exp.cosim, lambda: exp.read(1), exp.inputs)      # no target given
    with pytest.raises(RuntimeError, match="knows the target"):
        training.evaluate(exp.behavior, blind, (0.0, 0.0, 0.0), max_decisions=1)


# ----------------------------------------------------------------------------- tropotaxis

def test_tropotaxis_turns_toward_the_stronger_side():
    b = Tropotaxis(2, np.random.default_rng(0))
    assert b.act(np.array([0.6, 0.4]))[0] > 0 > b.act(np.array([0.4, 0.6]))[0]
    assert b.act(np.array([0.5, 0.5]))[0] == 0.0 and b.act(np.array([0.0, 0.0]))[0] == 0.0
    assert b.act(np.array([1.0, 0.0]))[0] == pytest.approx(math.pi / 2)        # saturated at max_turn_deg


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_tropotaxis_on_the_robot_turns_toward_the_target_side(seed):
    """The target (2.5, 0) abeam on the left, then on the right: the robot turns that way."""
    sc = scenario({"plugin": "tropotaxis", "inputs": ["I1L", "I1R"]}, PAIR)
    exp = Experiment(sc, seed=seed)
    left = decide_once(exp, (2.5, -2.5, 0.0))
    right = decide_once(exp, (2.5, 2.5, 0.0))
    assert math.radians(45) < left < math.radians(100)
    assert -math.radians(100) < right < -math.radians(45)


def test_tropotaxis_docstring_numbers():
    """Two detectors 0.16 m apart, 2.5 m from the paper's gaussian with the target abeam:
    (L - R) / (L + R) about 9 %, so gain 20 asks about 100 deg (saturated at 90)."""
    sc = scenario({"plugin": "tropotaxis", "inputs": ["I1L", "I1R"]}, PAIR)
    exp = Experiment(sc, seed=1)
    exp.cosim.place((2.5, -2.5, 0.0))
    x = exp.inputs(exp.read(1))
    rel = (x[0] - x[1]) / (x[0] + x[1])
    assert 0.085 < rel < 0.095
    assert 95 < math.degrees(20.0 * rel) < 110
    assert exp.behavior.act(x)[0] == pytest.approx(math.radians(90))


def test_tropotaxis_pursues_from_most_sides():
    sc = scenario({"plugin": "tropotaxis", "inputs": ["I1L", "I1R"]}, PAIR)
    ev = evaluate(sc, grid=Grid((2.5,), even_angles(4), (0.0, 90.0)), seed=0)
    assert ev.successes == ev.n          # facing the target or abeam of it, it gets there from every side


# ----------------------------------------------------------------------------- fixed and random headings

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fixed_heading_keeps_its_heading(seed):
    sc = scenario({"plugin": "fixed_heading", "inputs": ["I1"], "heading_deg": 60.0}, overrides=["protocol.t_max_s=8"])
    exp = Experiment(sc, seed=seed)
    for start in ((0.0, 0.0, 0.0), (4.0, 1.0, math.radians(-150)), (1.0, -3.0, math.radians(100))):
        times, poses = exp.evaluate(start, 1)
        after_turn = poses[times > 3.0]          # a turn of up to 150 deg takes under 3 s
        err = np.degrees(np.abs(wrap_angle(after_turn[:, 2] - math.radians(60))))
        assert err.max() < 10.0
        dx, dy = after_turn[-1, :2] - after_turn[0, :2]
        assert abs(math.degrees(math.atan2(dy, dx)) - 60.0) < 10.0 and math.hypot(dx, dy) > 0.5


def test_random_heading_is_uniform_and_seeded():
    a = [RandomHeading(1, np.random.default_rng(7)).act(np.zeros(1))[0] for _ in range(1)]
    b = RandomHeading(1, np.random.default_rng(7))
    c = RandomHeading(1, np.random.default_rng(8))
    ys = np.array([b.act(np.zeros(1))[0] for _ in range(4000)])
    assert a[0] == ys[0] and ys[0] != c.act(np.zeros(1))[0]
    assert ys.min() >= -math.pi and ys.max() <= math.pi
    counts, _ = np.histogram(ys, bins=8, range=(-math.pi, math.pi))
    assert counts.min() > 400 and counts.max() < 600          # 500 each expected


@pytest.mark.parametrize("plugin", ["random_heading", "klinotaxis"])
def test_seeds_reproduce_on_the_robot(plugin):
    grid, sets = Grid((2.5,), (90.0, 270.0), (0.0,)), ["protocol.t_max_s=6", 'behavior.inputs=["I1"]']
    a = evaluate(EXP1, behavior=plugin, grid=grid, seed=5, overrides=sets)
    b = evaluate(EXP1, behavior=plugin, grid=grid, seed=5, overrides=sets)
    c = evaluate(EXP1, behavior=plugin, grid=grid, seed=6, overrides=sets)
    assert a.csv() == b.csv()
    assert [r["min_distance_m"] for r in a.rows] != [r["min_distance_m"] for r in c.rows]


# ----------------------------------------------------------------------------- klinotaxis

def test_klinotaxis_runs_while_the_reading_rises_and_tumbles_when_it_falls():
    b = Klinotaxis(1, np.random.default_rng(0))
    b.begin(None)
    assert b.act(np.array([0.5]))[0] == 0.0           # the first decision: nothing to compare, run
    assert b.act(np.array([0.6]))[0] == 0.0           # rose: run
    turns = []
    for _ in range(200):
        b.last = 0.6
        turns.append(b.act(np.array([0.55]))[0])      # fell: tumble
    turns = np.array(turns)
    assert (turns != 0).all() and turns.min() >= -math.pi and turns.max() <= math.pi and turns.std() > 1.2
    b.begin(None)
    assert b.last is None                              # a new start forgets the path
    lenient = Klinotaxis(1, np.random.default_rng(0), threshold=0.2)
    lenient.begin(None)
    lenient.act(np.array([0.6]))
    assert lenient.act(np.array([0.55]))[0] == 0.0    # a fall of 8 % < 20 %: still a run


def test_klinotaxis_climbs_the_gradient_better_than_chance():
    reached = {}
    for cls in (Klinotaxis, RandomHeading):
        hits = 0
        for seed in range(40):
            w = KinematicPursuit(target=(0.0, 0.0), rng=np.random.default_rng(seed))
            training.evaluate(cls(1, np.random.default_rng(1000 + seed)), w, (4.0, 0.0, math.pi / 2), max_decisions=40)
            hits += w.distances().min() < 1.0
        reached[cls.NAME] = hits / 40
    assert reached["klinotaxis"] > reached["random_heading"] + 0.3, reached


# ----------------------------------------------------------------------------- in the protocol and the CLI

@pytest.mark.parametrize("behavior", [
    {"plugin": "oracle", "inputs": ["I1"]}, {"plugin": "fixed_heading", "inputs": ["I1"]},
    {"plugin": "random_heading", "inputs": ["I1"]}, {"plugin": "klinotaxis", "inputs": ["I1"]},
    {"plugin": "tropotaxis", "inputs": ["I1L", "I1R"]}])
def test_every_baseline_runs_the_protocol(behavior):
    sc = scenario(behavior, PAIR, overrides=["protocol.epochs=1", "protocol.leg_cycles_per_epoch=2", "protocol.t_max_s=6"])
    c = Experiment(sc, seed=1).run_cycle(1)
    assert c.accepted_moves == 0 and c.input_weights is None      # nothing learnt, no weights
    assert c.eval_time_s > 0


def test_a_baseline_in_a_scenario_via_set(tmp_path):
    out = tmp_path / "run"
    code = cli.main(["run", str(EXP1), "--out", str(out), "--quiet", "--set", 'behavior={plugin="oracle", inputs=["I1"]}',
                     "--set", "protocol.epochs=1", "--set", "protocol.leg_cycles_per_epoch=1", "--set", "protocol.max_cycles=1"])
    assert code == 0
    from mmb_lite import read_run

    run = read_run(out)
    assert run.cycles[0].success and run.scenario().behavior.plugin == "oracle"


@pytest.mark.parametrize("behavior, why", [
    ({"plugin": "tropotaxis", "inputs": ["I1"]}, "reads two detectors: [LEFT, RIGHT], got 1 (I1); set behavior.inputs"),
    ({"plugin": "klinotaxis", "inputs": ["I1", "I2"]}, "reads one detector, got 2 (I1, I2); set behavior.inputs"),
    ({"plugin": "fixed_heading", "inputs": ["I1"], "heading_deg": 400.0}, "behavior.heading_deg: expected a number in [-360, 360]"),
    ({"plugin": "klinotaxis", "inputs": ["I1"], "tumble_deg": 0.0}, "behavior.tumble_deg"),
])
def test_bad_baseline_tables_are_one_line(behavior, why):
    with pytest.raises(ScenarioError) as e:
        scenario(behavior)
    assert why in str(e.value) and "\n" not in str(e.value)


# ----------------------------------------------------------------------------- the Motor Map's relative yaw

class Recording(KinematicPursuit):
    """The kinematic world, recording the heading set-points it is asked for."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.asked = []

    def act(self, heading):
        self.asked.append((self.pose()[2], heading))
        super().act(heading)


def test_relative_output_is_a_turn_from_the_body_heading():
    assert MotorMap(1, np.random.default_rng(0)).frame == "world"
    mm = MotorMap(1, np.random.default_rng(0), output="relative")
    assert mm.frame == "body"
    w = Recording(rng=np.random.default_rng(1))
    seen = []
    training.train(mm, w, (0.0, 0.0, 0.7), inverse_intensity_reward, epochs=3, decisions=4,
                   observe=lambda x, c, y, dr, ok: seen.append(y))
    assert len(seen) == len(w.asked) == 12
    for (h, asked), y in zip(w.asked, seen):           # the world is asked for heading + turn; the map learns the turn
        assert asked == pytest.approx(float(wrap_angle(h + y)), abs=1e-12)
    assert any(abs(wrap_angle(asked - y)) > 1e-6 for (_, asked), y in zip(w.asked, seen))


def test_absolute_output_is_the_default_bit_for_bit():
    runs = []
    for kw in ({}, {"output": "absolute"}):
        mm = MotorMap(1, np.random.default_rng(3), **kw)
        w = Recording(rng=np.random.default_rng(4))
        training.train(mm, w, (0.0, 0.0), inverse_intensity_reward, epochs=5)
        runs.append((mm.output_weights.copy(), [a for _, a in w.asked]))
    assert np.array_equal(runs[0][0], runs[1][0]) and runs[0][1] == runs[1][1]
    mm = MotorMap(1, np.random.default_rng(3))
    w = Recording(rng=np.random.default_rng(4))
    seen = []
    training.train(mm, w, (0.0, 0.0), inverse_intensity_reward, epochs=2, observe=lambda x, c, y, dr, ok: seen.append(y))
    assert [a for _, a in w.asked] == seen             # absolute: the set-point is the map's output itself


def test_relative_output_on_the_robot():
    sc = load(EXP1, overrides=["behavior.output=relative", "protocol.epochs=2", "protocol.t_max_s=5"])
    exp = Experiment(sc, seed=2)
    c = exp.run_cycle(1)
    assert exp.behavior.frame == "body" and c.input_weights is not None
    assert exp.scenario.behavior.params["output"] == "relative"


def test_baselines_in_a_study(tmp_path, capsys):
    """A study's grid may swap the whole [behavior] table: every cell validates (a dry run runs nothing)."""
    code = cli.main(["sweep", str(EXP1), "--seeds", "1,2", "--out", str(tmp_path / "study"), "--dry-run",
                     "--grid", 'behavior={plugin="oracle", inputs=["I1"]},{plugin="klinotaxis", inputs=["I1"]}'])
    out = capsys.readouterr().out
    assert code == 0 and "4 runs of the study" in out and "oracle" in out and "klinotaxis" in out
