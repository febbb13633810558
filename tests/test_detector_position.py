"""Detectors have a position in the body frame, honoured by both backends; the fields are
read where each detector sits (mmb_lite.world.sensors)."""

import dataclasses
import math

import numpy as np
import pytest

from helpers import SCENARIOS
from mmb_lite import cli, load
from mmb_lite.errors import ScenarioError
from mmb_lite.experiment import Experiment
from mmb_lite.scenario import Sensor, from_dict
from mmb_lite.testing.conformance import make
from mmb_lite.world.fields import Gaussian
from mmb_lite.world.sensors import Detector, Senses, body_point

BACKENDS = ["planar", pytest.param("dart", marks=pytest.mark.skipif(
    __import__("importlib").util.find_spec("dartpy") is None, reason="dartpy not installed"))]


def rigid(pose, p):
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return pose[0] + c * p[0] - s * p[1], pose[1] + s * p[0] + c * p[1]


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_body_point_moves_with_the_torso(backend):
    cs = make(backend)
    for pose in ((0.0, 0.0, 0.0), (1.5, -2.0, math.radians(135)), (-3.0, 0.5, math.radians(-60))):
        cs.place(pose)
        cs.walk(0.3, 1.5)                      # walk and turn a little: the torso has moved
        now = cs.backend.pose()
        assert body_point(cs.backend, (0.0, 0.0)) == (now[0], now[1])      # the centre is the pose, exactly
        for p in ((0.15, 0.0), (0.1, 0.08), (-0.1, -0.08)):
            x, y = cs.backend.body_point(*p)
            ex, ey = rigid(now, p)
            # planar: the rigid transform; 3-D: the torso's tilt moves the ground projection by < 1 cm
            assert math.hypot(x - ex, y - ey) < (1e-9 if backend == "planar" else 0.01), (backend, p)


def test_dart_body_point_is_the_torso_transform():
    pytest.importorskip("dartpy")
    cs = make("dart")
    cs.place((0.4, -0.2, math.radians(30)))
    cs.walk(0.2, 2.0)
    b = cs.backend
    M = b.skel.getBodyNode("torso").getWorldTransform().matrix()
    for p in ((0.12, 0.05), (-0.1, 0.0)):
        want = M[:3, :3] @ np.array([p[0], p[1], 0.0]) + M[:3, 3]
        assert np.allclose(b.body_point(*p), want[:2], atol=1e-12)


class PoseOnly:
    """A backend without body_point: the rigid transform of its pose is used."""

    def __init__(self, pose):
        self._pose = pose

    def pose(self):
        return self._pose


def test_each_detector_reads_the_field_where_it_sits():
    g = Gaussian(center=(2.0, 0.0), peak=1.0, sigma=1.0)
    spec_l = Sensor("I1", 0.0, 0.0, (), name="L", position=(0.1, 0.08))
    spec_r = Sensor("I1", 0.0, 0.0, (), name="R", position=(0.1, -0.08))
    senses = Senses([Detector("I1", g, Sensor("I1", 0.0, 0.0, ()), np.random.default_rng(0)),
                     Detector("I1", g, spec_l, np.random.default_rng(1)), Detector("I1", g, spec_r, np.random.default_rng(2))])
    assert senses.names == ("I1", "L", "R")
    pose = (0.5, 0.3, math.radians(70))
    z = senses.read_on(PoseOnly(pose))
    for zi, p in zip(z, ((0.0, 0.0), (0.1, 0.08), (0.1, -0.08))):
        assert zi == pytest.approx(float(g(*rigid(pose, p))), rel=1e-12)
    # facing +70 deg with the source to the right-front (-50 deg off the heading): the right detector reads more
    assert z[2] > z[1]


def _with_sensors(sensors, behavior=None):
    raw = load(SCENARIOS / "paper_exp1.toml").to_dict()
    raw["sensors"] = sensors
    if behavior:
        raw["behavior"] = behavior
    return from_dict(raw, source="t.toml")


def test_the_default_position_changes_nothing():
    """A detector declared at [0, 0] is the detector at the body's centre: the same cycle, bit for bit."""
    base = load(SCENARIOS / "paper_exp1.toml", overrides=["protocol.epochs=3"])
    same = base.replace(['sensors=[{chemical = "I1", position = [0.0, 0.0]}]'])
    a = Experiment(base, seed=4).run_cycle(1)
    b = Experiment(same, seed=4).run_cycle(1)
    assert dataclasses.replace(a, wall_time_s=0.0) == dataclasses.replace(b, wall_time_s=0.0)
    assert np.array_equal(a.path, b.path) and np.array_equal(a.input_weights, b.input_weights)


def test_a_detector_off_the_centre_reads_elsewhere():
    sc = _with_sensors([{"chemical": "I1", "position": [0.15, 0.0]}])
    exp = Experiment(sc, seed=1)
    exp.cosim.place((0.0, 0.0, 0.0))
    ahead = exp.read(1)[0]
    centre = float(exp.senses.detectors[0].field(0.0, 0.0))
    want = float(exp.senses.detectors[0].field(*exp.cosim.backend.body_point(0.15, 0.0)))
    assert ahead == pytest.approx(want, rel=1e-12) and ahead > centre      # 15 cm nearer the source


def test_an_extra_detector_keeps_the_others_noise():
    plain = _with_sensors([{"chemical": "I2", "noise_std": 0.05}])
    more = _with_sensors([{"chemical": "I2", "noise_std": 0.05}, {"chemical": "I1", "name": "I1L", "position": [0.1, 0.08],
                                                                  "noise_std": 0.05}])
    a, b = Experiment(plain, seed=3), Experiment(more, seed=3)
    for e in (a, b):
        e.cosim.place((0.0, 0.0, 0.0))
    za, zb = [a.read(1) for _ in range(5)], [b.read(1) for _ in range(5)]
    assert b.senses.names == ("I1", "I2", "I1L")
    assert all(np.array_equal(x, y[:2]) for x, y in zip(za, zb))          # I1, I2 unchanged


@pytest.mark.parametrize("sensors, key, why", [
    ([{"chemical": "I1", "position": [0.1]}], "sensors[0].position", "a list of 2"),
    ([{"chemical": "I1", "position": [0.1, "left"]}], "sensors[0].position", "a list of 2"),
    ([{"chemical": "I1", "position": [0.1, float("nan")]}], "sensors[0].position", "got"),
    ([{"chemical": "I1", "position": [11.0, 0.0]}], "sensors[0].position", "[-10, 10]"),
    ([{"chemical": "I1"}, {"chemical": "I1"}], "sensors[1].chemical", "a second detector for 'I1'"),
    ([{"chemical": "I1", "name": "L"}, {"chemical": "I2", "name": "L"}], "sensors[1].name", "a second detector named 'L'"),
    ([{"chemical": "I1", "name": "I2"}], "sensors[0].name", "another chemical's name"),
    ([{"chemical": "I1", "name": "-x"}], "sensors[0].name", "expected a name"),
])
def test_bad_placement_is_one_line(sensors, key, why):
    with pytest.raises(ScenarioError) as e:
        _with_sensors(sensors)
    assert e.value.key == key and why in str(e.value) and "\n" not in str(e.value)


def test_inputs_name_detectors():
    sc = _with_sensors([{"chemical": "I1", "name": "I1L", "position": [0.1, 0.08]}],
                       {"plugin": "motor_map", "inputs": ["I1L", "I2"]})
    assert sc.behavior.inputs == ("I1L", "I2")
    exp = Experiment(sc, seed=1)
    exp.cosim.place((0.0, 0.0, 0.0))
    z = exp.read(1)
    assert np.array_equal(exp.inputs(z), [z[2] / 1.0, z[1] / 0.5])          # I1L, I2 by their peaks
    with pytest.raises(ScenarioError, match=r"behavior\.inputs\[0\]: expected the name of a chemical or a detector \(I1, I2, I1L\)"):
        _with_sensors([{"chemical": "I1", "name": "I1L"}], {"plugin": "motor_map", "inputs": ["I1R"]})


def test_cli_refuses_a_bad_position_with_exit_2(tmp_path, capsys):
    text = (SCENARIOS / "paper_exp1.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text + '\n[[sensors]]\nchemical = "I1"\nposition = [0.1, 0.2, 0.3]\n')
    out = tmp_path / "run"
    assert cli.main(["run", str(bad), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sensors[0].position: expected a list of 2 numbers in [-10, 10]" in err[0]
    assert not out.exists()


def test_the_resolved_scenario_keeps_the_placement():
    sc = _with_sensors([{"chemical": "I1", "name": "I1L", "position": [0.1, 0.08]}])
    again = from_dict(__import__("tomllib").loads(sc.to_toml()))
    assert again.sensors == sc.sensors and again.sensors[0].position == (0.1, 0.08)
