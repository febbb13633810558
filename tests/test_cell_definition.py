"""The CNN cell's output and derivative are the one definition every CPG path is built
from: another cell changes what a run's CPG does, the exercise-1 solution walks the
planar robot, and the exact integrator's pieces are the derivative's, not a copy."""

from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from mmb_lite import assembly, load
from mmb_lite.control import cnn_cell
from mmb_lite.control.cell_template import load_cell, output_pieces, read_template
from mmb_lite.control.cnn_cpg import CNNCPG
from mmb_lite.control.gaits import EDGES, template
from mmb_lite.plugins import GROUPS, Registry
from mmb_lite.rng import Streams

ROOT = Path(__file__).resolve().parent.parent
SOLUTION = ROOT / "tutorials" / "exercises" / "solutions" / "ex1_cnn_cell.py"
SCENARIO = ROOT / "scenarios" / "paper_exp1.toml"
CHECKED = dict(mu=0.5, eps=0.0, s=1.0, i1=-0.3, i2=0.3)

pytestmark = pytest.mark.xdist_group("cell-definition")    # one worker: the cells' cycles are measured once


def _solution_with(output, kinks=None):
    """The exercise-1 solution with another output function (its derivative calls it)."""
    cell = load_cell(SOLUTION)
    cell.output = output
    if kinks is not None:
        cell.KINKS = kinks
    return cell


SOLUTION_CELL = load_cell(SOLUTION)
STEEP_CELL = _solution_with(lambda x: np.clip(1.2 * np.asarray(x, dtype=float), -1.0, 1.0), (-1 / 1.2, 1 / 1.2))
SolutionCPG = CNNCPG.with_cell(SOLUTION_CELL)     # plugin classes: what a Registry builds a run's CPG from
SteepCPG = CNNCPG.with_cell(STEEP_CELL)


def _run_cosimulation(plugin: str | None):
    """The co-simulation of paper_exp1 seed 1 as a run builds it (CPG reset from its stream
    and locked for ten cycles), with the ``cnn`` CPG plugin replaced by ``plugin``."""
    installed = [ep for g in GROUPS for ep in metadata.entry_points(group=f"mmb_lite.{g}")]
    mine = [metadata.EntryPoint("cnn", f"{__name__}:{plugin}", "mmb_lite.cpg")] if plugin else []
    reg = Registry([*mine, *installed])           # the first entry of a name wins
    sc = load(SCENARIO, reg=reg)
    return assembly.cosimulation(sc, reg=reg, streams=Streams(1))


def _walk(cosim, seconds=4.0):
    cosim.place((0.0, 0.0, 0.0))
    start = np.array(cosim.backend.pose())
    cosim.walk(0.0, seconds)
    return np.array(cosim.backend.pose()) - start


@pytest.fixture(scope="module")
def built_in_walk():
    cosim = _run_cosimulation(None)
    return cosim.cpg.x.copy(), cosim.cpg.phase().copy(), _walk(cosim)


def test_another_output_function_changes_a_runs_cpg(built_in_walk):
    x, phase, _ = built_in_walk
    steep = _run_cosimulation("SteepCPG")
    assert steep.cpg.cell is STEEP_CELL and steep.cpg.integrator == "exact"
    assert steep.cpg.locked.period == pytest.approx(11.25, abs=0.01)      # the built-in cell's: 10.48
    assert np.abs(steep.cpg.x - x).max() > 0.1                             # another orbit ...
    assert np.abs((steep.cpg.phase() - phase + 0.5) % 1 - 0.5).min() > 0.01    # ... other phases


def test_a_smooth_output_runs_with_rk4_only():
    tanh = _solution_with(np.tanh)
    assert output_pieces(tanh) is None                     # no affine pieces to step exactly
    with pytest.raises(ValueError, match="not piece-wise linear.*rk4"):
        CNNCPG(cell=tanh)
    smooth = CNNCPG(gait="tripod", cycle_s=0.6667, cell=tanh, integrator="rk4")
    assert smooth.locked.period == pytest.approx(9.75, abs=0.01)          # the built-in cell's: 10.48
    assert smooth.outputs().tobytes() == np.tanh(smooth.state).tobytes()


def test_the_exercise_1_solution_walks_the_planar_robot(built_in_walk):
    """Four seconds (six leg cycles) of straight walking. The solution's cell is the same
    function as the built-in one up to rounding, so its CPG runs the built-in's orbit and
    the robot walks as far, within 5 % (1.10 m on the hexapod preset); a CPG that does not
    oscillate or lock leaves the robot within centimetres of its start."""
    x, _, walked = built_in_walk
    built_in = np.hypot(*walked[:2])
    assert built_in > 0.8
    cosim = _run_cosimulation("SolutionCPG")
    assert cosim.cpg.cell is SOLUTION_CELL
    assert np.allclose(cosim.cpg.x, x, rtol=0, atol=1e-9)
    moved = _walk(cosim)
    assert np.hypot(*moved[:2]) > 0.95 * built_in
    assert abs(moved[1]) < 0.1 * moved[0]                                  # forward, not sideways


def _network_derivative(cell, x, params, coupling, gait):
    """x' of six coupled cells from the cell's own derivative and output (the coupling as
    cnn_cpg's docstring states it): per cell derivative(x_i) + (k / deg_i) sum_j (R_ij y_j - y_i)."""
    states = x.reshape(6, 2)
    y = np.asarray(cell.output(states), dtype=float)
    theta, deg = template(gait), np.zeros(6)
    for a, c in EDGES:
        deg[a] += 1
        deg[c] += 1
    out = np.array([cell.derivative(states[a], **params) for a in range(6)], dtype=float)
    for a, c in EDGES:
        for p, q in ((a, c), (c, a)):
            ang = -2 * np.pi * (theta[p] - theta[q])
            R = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
            out[p] += coupling / deg[p] * (R @ y[q] - y[p])
    return out.ravel()


@pytest.mark.parametrize("cell, gait", [(cnn_cell, "tripod"), (cnn_cell, "wave"), (STEEP_CELL, "tripod")],
                         ids=["built-in-tripod", "built-in-wave", "steep-tripod"])
def test_the_exact_integrators_pieces_are_the_cells_derivative(cell, gait):
    cpg = CNNCPG(gait=gait, cycle_s=0.5, cell=cell)
    exact = cpg.exact
    rng = np.random.default_rng(3)
    regions = set()
    for x in rng.uniform(-2.5, 2.5, (200, 12)):
        region = exact.region(x)
        regions.add(region)
        J, c = exact.field(region)
        want = cpg.tau * _network_derivative(cell, x, CHECKED, cpg.coupling, gait)
        assert np.allclose(J @ x + c, want, rtol=1e-12, atol=1e-12)
    assert len(regions) > 150                                      # many pieces were visited


def test_the_built_in_template_is_read_off_its_derivative_exactly():
    rng = np.random.default_rng(0)
    for mu, eps, s, i1, i2 in zip(rng.uniform(0, 2, 20), rng.uniform(-0.5, 0.5, 20), rng.uniform(0.1, 3, 20),
                                  rng.uniform(-1, 1, 20), rng.uniform(-1, 1, 20)):
        A, i = read_template(cnn_cell, mu, eps, s, i1, i2)
        assert A.tobytes() == cnn_cell.template_matrix(mu, eps, s).tobytes()
        assert i.tobytes() == np.array([i1, i2]).tobytes()
    assert read_template(SOLUTION_CELL, **CHECKED)[0].tobytes() == read_template(cnn_cell, **CHECKED)[0].tobytes()
    pieces = output_pieces(cnn_cell)
    assert pieces.slopes.tolist() == [0.0, 1.0, 0.0] and pieces.offsets.tolist() == [-1.0, 0.0, 1.0]


def test_a_cell_the_network_cannot_couple_is_refused():
    cubic = load_cell(SOLUTION)

    def not_linear_in_y(x, mu=0.5, eps=0.0, s=1.0, i1=-0.3, i2=0.3):
        return SOLUTION_CELL.derivative(x, mu, eps, s, i1, i2) - np.asarray(x) ** 3

    cubic.derivative = not_linear_in_y
    with pytest.raises(ValueError, match=r"not -x \+ A y\(x\) \+ i"):
        CNNCPG(cell=cubic)
    unmarked = _solution_with(STEEP_CELL.output)          # kinks at +-1/1.2, not declared
    with pytest.raises(ValueError, match="kinks at -1, 1"):
        CNNCPG(cell=unmarked)


def test_simulate_integrates_many_starts_at_once_as_each_alone():
    starts = np.array([(0.05, 0.0), (2.5, -2.0), (-3.0, 3.0), (0.0, -0.9)])
    together = cnn_cell.simulate(starts, 4.0, h=0.02, **CHECKED)
    assert together.shape == (201, 4, 2)
    for m, x0 in enumerate(starts):      # to round-off: numpy multiplies (4, 2) and (2,) arrays differently
        assert np.allclose(together[:, m], cnn_cell.simulate(x0, 4.0, h=0.02, **CHECKED), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="shape"):
        cnn_cell.simulate(np.zeros(3), 1.0)
