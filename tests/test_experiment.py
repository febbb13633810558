"""The protocol end to end on a reduced scale: run directory, determinism, non-finite
physics, the converged mode (memory), sensors and fields."""

import json
import math

import numpy as np
import pytest

from mmb_lite import cli, plugins
from mmb_lite.experiment import Experiment
from mmb_lite.rng import Streams
from mmb_lite.runlog import read_events, read_summary, strip_wall_times
from mmb_lite.scenario import Sensor, Fault, load
from mmb_lite.world.fields import Constant, Gaussian, InverseDistance, Plume
from mmb_lite.world.sensors import Detector

from helpers import no_raster, run_cli

SMALL = ["protocol.epochs=3", "protocol.leg_cycles_per_epoch=2", "protocol.t_max_s=6",
         "protocol.max_cycles=3"]


def _run(exp1_path, out, *extra):
    return run_cli(exp1_path, out, SMALL, *extra)


def test_run_directory_contract(exp1_path, tmp_path, capsys):
    out = tmp_path / "run"
    with no_raster():                   # the figures' files, not their pixels (tests/test_viz_figures.py)
        assert _run(exp1_path, out, "--plots") == 0
    printed = capsys.readouterr().out
    assert "run directory:" in printed
    names = {p.name for p in out.iterdir()}
    assert {"scenario.toml", "events.jsonl", "summary.json", "arrays.npz",
            "probabilities.png", "trajectories.png", "motor_map.png"} <= names
    assert not any(n.endswith(".tmp") for n in names)
    summary = read_summary(out)
    for key in ("scenario", "backend", "seed", "converged", "winner", "winner_alpha", "cycles",
                "instantiations", "successful", "probabilities", "sim_time_s", "wall_time_s"):
        assert key in summary
    assert summary["finished"] and summary["cycles"] == 3 and summary["backend"] == "planar"
    assert len(summary["instantiations"]) == 8 and summary["instantiations"][5] == [0, 1, 1, 0]
    events = read_events(out)
    assert [e["cycle"] for e in events] == [1, 2, 3]
    for e in events:
        assert 1 <= e["k"] <= 8 and e["alpha"] == summary["instantiations"][e["k"] - 1]
        assert abs(sum(e["probabilities"]) - 1) < 1e-9
        assert e["min_distance_m"] <= e["final_distance_m"] + 1e-9
    # the resolved scenario runs again as it is
    assert load(out / "scenario.toml").protocol.epochs == 3
    with no_raster():                   # plot replaces the figures the run drew
        assert cli.main(["plot", str(out)]) == 0


def test_same_seed_same_events_and_other_seed_differs(exp1_path, tmp_path):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert _run(exp1_path, a, "--seed", "5") == 0
    assert _run(exp1_path, b, "--seed", "5") == 0
    assert _run(exp1_path, c, "--seed", "6") == 0
    ea, eb, ec = (strip_wall_times(read_events(p)) for p in (a, b, c))
    assert ea == eb
    assert ea != ec


def test_non_finite_physics_stops_the_run_with_complete_files(exp1_path, tmp_path, capsys):
    out = tmp_path / "nan"
    with plugins.registered("backends", "nanbot", "nan_backend:NaNBackend"):
        code = _run(exp1_path, out, "--backend", "nanbot", "--set", "protocol.max_cycles=20")
    err = capsys.readouterr().err
    assert code == 1
    assert "non-finite torso pose at sim time" in err
    events = read_events(out)                       # every line is complete JSON
    assert len(events) >= 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "SimulationError" in summary["error"]
    assert summary["cycles"] == len(events)
    assert not any(p.name.endswith(".tmp") for p in out.iterdir())


class _Scripted(Experiment):
    """The protocol with training and evaluation replaced by a script of outcomes."""

    def __init__(self, sc, outcomes):
        super().__init__(sc)
        self.outcomes = outcomes

    def train(self, k, start, cycle):
        self._k = k
        return 0

    def evaluate(self, start, cycle):
        ok = self.outcomes(len(self.results), self._k)
        d = 0.5 if ok else 3.0
        return np.array([0.0, 1.0]), np.array([[2.5 - d, 0.0, 0.0]] * 2)


def test_converged_winner_is_used_until_it_fails_then_learning_resumes(exp1_path):
    sc = load(exp1_path, overrides=["protocol.continue_after_convergence=true", "protocol.max_cycles=60"])
    broken_at = 40

    def outcomes(i, k):
        # only k = 5 succeeds (Experiment.train gets k 1-based), until its sensor "breaks" at cycle 41
        return k == 5 and i < broken_at

    exp = _Scripted(sc, outcomes)
    exp.run(quiet=True)
    rs = exp.results
    first = next(i for i, r in enumerate(rs) if r.mode == "converged")
    assert first < broken_at
    assert all(r.k == 5 and r.success for r in rs[first:broken_at])      # a Cycle's k is 1-based
    assert [r.mode for r in rs[first:broken_at + 1]] == ["converged"] * (broken_at + 1 - first)
    assert not rs[broken_at].success
    assert rs[broken_at + 1].mode == "learning"          # learning resumed after the failure
    # memory: p after the failure is eq. (3) applied to the converged vector, not uniform
    assert exp.learner.p[4] < 0.9 and len(rs) == 60


def test_streams_are_independent_by_name():
    a = Streams(3).generator("sensor:I2").random(5)
    b = Streams(3).generator("sensor:I2").random(5)
    c = Streams(3).generator("sensor:I1").random(5)
    d = Streams(4).generator("sensor:I2").random(5)
    assert np.array_equal(a, b) and not np.array_equal(a, c) and not np.array_equal(a, d)


def test_adding_a_sensor_does_not_change_another_sensors_noise(exp1_path):
    base = load(exp1_path, overrides=["sensors=[{chemical = 'I2', noise_std = 0.1}]"])
    more = load(exp1_path, overrides=["sensors=[{chemical = 'I1', noise_std = 0.3}, {chemical = 'I2', noise_std = 0.1}]"])
    from mmb_lite import assembly

    s1, s2 = assembly.senses(base, Streams(1)), assembly.senses(more, Streams(1))
    z1 = [s1.read(0.1 * i, 0.0)[1] for i in range(5)]
    z2 = [s2.read(0.1 * i, 0.0)[1] for i in range(5)]      # each read also draws I1's noise
    truth = [s1.detectors[1].true_value(0.1 * i, 0.0) for i in range(5)]
    assert z1 == z2
    assert all(z != t for z, t in zip(z1, truth))          # the I2 readings are noisy: the equality says something


def _detector(*faults, noise=0.0, rel=0.0):
    return Detector("I1", Constant(value=2.0), Sensor("I1", noise, rel, tuple(faults)), np.random.default_rng(0))


def test_sensor_faults():
    assert _detector(Fault("dead", 2, 0.0, 0.0)).read(0, 0, cycle=1) == 2.0
    assert _detector(Fault("dead", 2, 0.0, 0.0)).read(0, 0, cycle=2) == 0.0
    assert _detector(Fault("bias", 1, 0.0, -0.5)).read(0, 0) == 1.5
    drift = _detector(Fault("drift", 1, 10.0, 0.1))
    assert drift.read(0, 0, time=5.0) == 2.0
    assert drift.read(0, 0, time=10.0) == pytest.approx(2.0)
    assert drift.read(0, 0, time=30.0) == pytest.approx(4.0)
    g = Gaussian(center=(0.0, 0.0), peak=1.0, sigma=1.0)
    stuck = Detector("I1", g, Sensor("I1", 0.0, 0.0, (Fault("stuck", 3, 0.0, 0.0),)), np.random.default_rng(0))
    assert stuck.read(0.0, 0.0, cycle=2) == 1.0
    held = stuck.read(1.0, 0.0, cycle=3)
    assert held == pytest.approx(math.exp(-0.5))
    assert stuck.read(3.0, 0.0, cycle=4) == held          # stuck at its onset reading
    noisy = _detector(noise=0.5)
    z = np.array([noisy.read(0, 0) for _ in range(4000)])
    assert abs(z.mean() - 2.0) < 0.05 and abs(z.std() - 0.5) < 0.03
    rel = _detector(rel=0.3)
    z = np.array([rel.read(0, 0) for _ in range(4000)])
    assert abs(z.std() - 0.6) < 0.04


def test_fields():
    g = Gaussian(center=(1.0, 2.0), peak=4.0, sigma=1.5)
    assert g(1.0, 2.0) == pytest.approx(4.0)
    assert g(1.0 + 1.5, 2.0) == pytest.approx(4.0 * math.exp(-0.5))
    assert g.scale == 4.0
    xs = np.linspace(-3, 3, 7)
    assert g(xs, 0 * xs).shape == (7,)
    inv = InverseDistance(center=(0.0, 0.0), peak=2.0, length_m=1.0)
    assert inv(1.0, 0.0) == pytest.approx(1.0) and inv(0.0, 3.0) == pytest.approx(0.5)
    p = Plume(center=(0.0, 0.0), peak=1.0, wind_deg=0.0, wind_speed=0.5, diffusivity=0.05)
    assert p(0.0, 0.0) == pytest.approx(1.0)
    assert p(2.0, 0.0) > 0.3 > p(-2.0, 0.0)            # downwind ridge, nothing upwind
    assert p(2.0, 0.0) > p(2.0, 0.5) > p(2.0, 1.0)       # decays across the wind
    assert Constant(value=0.5)(np.zeros(3), np.zeros(3)).tolist() == [0.5] * 3


TINY_CYCLES = ["protocol.epochs=1", "protocol.leg_cycles_per_epoch=1", "protocol.t_max_s=2", "protocol.max_cycles=2"]


def test_a_cycle_is_one_type_in_memory_and_on_disk_with_k_1_based(exp1_path, tmp_path):
    from mmb_lite import Cycle, Run, read_run

    exp = Experiment(load(exp1_path, overrides=TINY_CYCLES), seed=1)
    exp.run(out=str(tmp_path / "run"))
    run = read_run(tmp_path / "run")
    assert isinstance(run, Run) and run.status == "finished" and len(run.cycles) == 2
    assert all(type(c) is Cycle for c in (*exp.results, *run.cycles))
    for mine, read in zip(exp.results, run.cycles):
        assert mine.as_event(run.run_id) == read.as_event(run.run_id)     # the same cycle, the same record
        assert mine.start == read.start and mine.sim_time_s == read.sim_time_s    # exact: from the arrays
        assert np.array_equal(mine.path, read.path) and np.array_equal(mine.input_weights, read.input_weights)
        assert 1 <= read.k <= 8 and read.alpha == run.instantiations[read.k - 1]
    assert run.trials == tuple(sum(c.k == k for c in run.cycles) for k in range(1, 9))


def test_an_instantiation_is_forced_by_its_1_based_k(exp1_path):
    sc = load(exp1_path, overrides=TINY_CYCLES)
    drawn = Experiment(sc, seed=1)
    drawn.learner.select = lambda: 2                      # the automaton's own index into p: k = 3
    forced = Experiment(sc, seed=1, force_k=3)
    a = strip_wall_times([drawn.run_cycle(c).as_event("r") for c in (1, 2)])
    b = strip_wall_times([forced.run_cycle(c).as_event("r") for c in (1, 2)])
    assert a == b and all(e["k"] == 3 for e in b)
    assert Experiment(sc, seed=1).run_cycle(1, k=8).k == 8
    for bad in (0, 9, True):
        with pytest.raises(ValueError, match="instantiation"):
            Experiment(sc, seed=1, force_k=bad)
