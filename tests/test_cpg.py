"""CNN cell and CPG networks: limit cycles, phase locking to gait templates, switching;
the orbit replay against plain integration."""

import functools
import numpy as np
import pytest

from mmb_lite.control import cnn_cell
from mmb_lite.control.cnn_cpg import CNNCPG
from mmb_lite.control.cpg import FixedStepCPG
from mmb_lite.control.integrate import expm, fixed_steps, rk4_step
from mmb_lite.control.gaits import GAITS, lag_error, measure_lags
from mmb_lite.control.phase_cpg import PhaseCPG
from mmb_lite.control.replay import OrbitReplay

pytestmark = pytest.mark.xdist_group("cpg")     # one test process integrates the replay tests' orbit once

CHECKED = dict(mu=0.5, eps=0.0, s=1.0, i1=-0.3, i2=0.3)


def test_output_is_piecewise_linear():
    x = np.array([-3.0, -1.0, -0.4, 0.0, 0.7, 1.0, 2.5])
    assert np.allclose(cnn_cell.output(x), [-1, -1, -0.4, 0, 0.7, 1, 1])


def test_derivative_matches_the_cell_equations():
    x = np.array([0.3, -1.7])
    y1, y2 = 0.3, -1.0
    mu, eps, s, i1, i2 = 0.5, 0.1, 1.2, -0.3, 0.3
    want = [-0.3 + (1 + mu + eps) * y1 - s * y2 + i1, 1.7 + s * y1 + (1 + mu - eps) * y2 + i2]
    assert np.allclose(cnn_cell.derivative(x, mu, eps, s, i1, i2), want)


STARTS = [(0.05, 0.0), (2.5, -2.0), (-3.0, 3.0), (0.0, -0.9)]


@functools.lru_cache
def _cycle_signatures():
    """Period, ranges of x1 and x2, and x1's time above 0 over the last 60 time units, for
    the reference start (0.1, 0.1) and each of STARTS (integrated together: simulate
    takes many starts at once, as tests/test_cell_definition.py checks)."""
    starts = [(0.1, 0.1), *STARTS]
    together = cnn_cell.simulate(starts, 150.0, h=0.02, **CHECKED)[-3000:]
    sigs = {}
    for m, x0 in enumerate(starts):
        xs = together[:, m]
        up = np.flatnonzero((xs[:-1, 0] < 0) & (xs[1:, 0] >= 0))
        period = np.mean(np.diff(up)) * 0.02
        sigs[x0] = (period, xs[:, 0].min(), xs[:, 0].max(), xs[:, 1].min(), xs[:, 1].max(),
                    np.mean(xs[up[-2]:up[-1], 0] > 0))
    return sigs


@pytest.mark.parametrize("x0", STARTS)
def test_lone_cell_reaches_the_same_limit_cycle_from_any_start(x0):
    ref = _cycle_signatures()[(0.1, 0.1)]
    sig = _cycle_signatures()[x0]
    assert np.allclose(sig, ref, rtol=0.01, atol=0.01)
    assert 0.25 < sig[-1] < 0.31           # x1 > 0 about 28% of the period


def test_a_parameter_set_without_limit_cycle_is_detected():
    assert cnn_cell.has_limit_cycle(**CHECKED)
    assert not cnn_cell.has_limit_cycle(0.7, 0.0, 1.0, -0.3, 0.3)
    with pytest.raises(ValueError, match="no limit cycle"):
        CNNCPG(mu=0.7)


@pytest.mark.parametrize("mu, eps, s, i1, i2", [(0.5, 0.0, 1.0, -0.3, 0.3), (0.66, 0.0, 1.0, -0.3, 0.3),
                                               (0.7, 0.0, 1.0, -0.3, 0.3), (0.6, 0.2, 2.0, -0.5, 0.1),
                                               (-0.2, 0.0, 1.0, -0.3, 0.3)])
def test_the_exact_lone_cell_check_agrees_with_rk4(mu, eps, s, i1, i2):
    """has_limit_cycle steps the cell exactly; simulate's RK4 (the reference) must agree."""
    rk4 = cnn_cell.oscillates(cnn_cell.simulate((0.05, 0.05), 200.0, 0.1, mu, eps, s, i1, i2)[1:, 0])
    assert cnn_cell.has_limit_cycle(mu, eps, s, i1, i2) == rk4


def _record(cpg, cycles, per_step=4):
    """Swing states sampled ``per_step`` times per integration step (lag resolution)."""
    h = cpg.dt / per_step
    n = int(round(cycles * cpg.cycle_s / h))
    ts, sw = np.empty(n), np.empty((n, 6), dtype=bool)
    for i in range(n):
        cpg.advance(h)
        ts[i], sw[i] = cpg.time, cpg.swing()
    return ts, sw


@pytest.mark.parametrize("cls", [CNNCPG, PhaseCPG])
@pytest.mark.parametrize("gait", list(GAITS))
@pytest.mark.parametrize("seed", [0, 1, *(pytest.param(s, marks=pytest.mark.slow) for s in (2, 3))])
def test_network_locks_to_the_gait_template_within_ten_cycles(cls, gait, seed):
    cpg = cls(gait=gait, cycle_s=0.5)
    cpg.reset(np.random.default_rng(seed))
    ts, sw = _record(cpg, 10)
    period, lags = measure_lags(ts, sw)
    assert period == pytest.approx(0.5, rel=0.02)           # time unit scaled to cycle_s
    assert lag_error(lags, gait).max() < 0.03


@pytest.mark.parametrize("cls", [CNNCPG, PhaseCPG])
def test_gait_switch_relocks_within_ten_cycles(cls):
    cpg = cls(gait="tripod", cycle_s=0.5)
    cpg.reset(np.random.default_rng(7))
    _record(cpg, 10)
    for new in ("wave", "ripple", "tripod"):
        cpg.set_gait(new)
        ts, sw = _record(cpg, 10)
        assert lag_error(measure_lags(ts, sw)[1], new).max() < 0.03, new


def test_phase_is_zero_at_swing_onset_and_advances_uniformly():
    cpg = CNNCPG(gait="tripod", cycle_s=1.0)
    cpg.reset(np.random.default_rng(0))
    _record(cpg, 10)
    phases, swings = [], []
    n = 10 * cpg.steps_per_cycle                            # one cycle, 10 samples per step
    for _ in range(n):
        cpg.advance(cpg.dt / 10)
        phases.append(cpg.phase()[0])
        swings.append(cpg.swing()[0])
    phases, swings = np.array(phases), np.array(swings)
    onset = np.flatnonzero(~swings[:-1] & swings[1:])[0] + 1
    assert min(phases[onset], 1 - phases[onset]) < 0.02
    steps = np.diff(np.unwrap(phases * 2 * np.pi)) / (2 * np.pi)
    assert np.allclose(steps, 1 / n, atol=0.6 / n)          # uniform in time within 60%
    # swing is the first part of the phase
    assert np.mean(swings) == pytest.approx(cpg.swing_fraction, abs=0.03)


def test_rk4_step_accuracy_against_a_fine_reference():
    def run(steps, integrator, at_once=False):
        cpg = CNNCPG(gait="ripple", cycle_s=1.0, steps_per_cycle=steps, integrator=integrator)
        cpg.reset(np.random.default_rng(0))
        if at_once:                     # the reference: its 10 * steps steps as one trajectory
            cpg.advance(10.0)
        else:
            for _ in range(10 * steps):
                cpg.advance(1.0 / steps)
        return cpg.phase()

    ref = run(512, "rk4", at_once=True)
    for integrator, steps, tol in (("exact", 16, 0.02), ("exact", 24, 0.01), ("exact", 32, 0.01),
                                   ("rk4", 16, 0.02), ("rk4", 24, 0.01)):
        err = np.abs((run(steps, integrator) - ref + 0.5) % 1 - 0.5)
        assert err.max() < tol, (integrator, steps, err.max())


def test_regression_state_after_ten_seconds():
    cpg = CNNCPG(gait="tripod", cycle_s=0.5, steps_per_cycle=16, integrator="exact")
    cpg.reset()
    for _ in range(int(round(10 / cpg.dt))):
        cpg.advance(cpg.dt)
    pinned = np.array([
        [-1.6900284361087634, 1.136434679349576],
        [0.6422276751711984, -1.3316550306971173],
        [-1.690028436108772, 1.1364346793495728],
        [0.642227675171181, -1.3316550306971267],
        [-1.6900284361087632, 1.1364346793495743],
        [0.642227675171199, -1.3316550306971173]
    ])
    assert np.allclose(cpg.state, pinned, atol=1e-9)


@pytest.fixture(scope="module")
def on_orbit():
    """A tripod state whose float orbit is periodic (integrated 400 cycles from rng 3),
    so that a replay starts within a few cycles."""
    cpg = CNNCPG(gait="tripod", cycle_s=0.6667)
    cpg.reset(np.random.default_rng(3))
    cpg.advance(400 * cpg.cycle_s)
    return cpg.x


def _pair(x):
    fast, plain = OrbitReplay(CNNCPG(gait="tripod", cycle_s=0.6667)), CNNCPG(gait="tripod", cycle_s=0.6667)
    fast.x = plain.x = x
    return fast, plain


def test_replayed_orbit_is_bit_identical_to_integration(on_orbit):
    fast, plain = _pair(on_orbit)
    replayed = 0
    for _ in range(32 * 40):
        fast.advance(fast.dt)
        plain.advance(plain.dt)
        replayed += fast.replaying
        assert fast.x.tobytes() == plain.x.tobytes()
        assert fast.phase().tobytes() == plain.phase().tobytes()
        assert fast.swing().tobytes() == plain.swing().tobytes()
    assert replayed > 32 * 30               # the orbit did repeat and was replayed
    assert not fast.phase().flags.writeable  # what is replayed cannot be changed by a caller
    assert fast.time == plain.time and fast.cpg.x is fast.x


def test_replay_stops_when_the_state_or_the_step_changes(on_orbit):
    cpg, _ = _pair(on_orbit)
    cpg.advance(10 * cpg.cycle_s)
    assert cpg.replaying
    cpg.advance(cpg.dt / 2)                 # another step size: integrated again
    assert not cpg.replaying
    cpg.x = on_orbit
    cpg.advance(10 * cpg.cycle_s)
    assert cpg.replaying
    cpg.x = cpg.x + 0.1                     # a perturbed state is integrated, not replayed
    assert not cpg.replaying
    cpg.advance(cpg.dt)
    assert not cpg.replaying
    cpg.x = on_orbit
    cpg.advance(10 * cpg.cycle_s)
    cpg.set_gait("wave")
    assert not cpg.replaying
    cpg.reset()
    assert not cpg.replaying and cpg.x.flags.writeable


def test_one_long_advance_equals_many_single_steps_across_the_replay_start(on_orbit):
    long, steps = _pair(on_orbit)
    replaying = []
    for chunk in (7, 32 * 5 + 13, 5):
        long.advance(chunk * long.dt)
        for _ in range(chunk):
            steps.advance(steps.dt)
        assert long.x.tobytes() == steps.x.tobytes(), chunk
        assert long.phase().tobytes() == steps.phase().tobytes()
        replaying.append(long.replaying)
    assert replaying == [False, True, True]                 # the repeat was found inside a chunk


class QuarterStep:
    """A fixed-step 'CPG' whose orbit is exactly periodic: phases advance by a quarter
    cycle per step (dyadic, so exact in floats)."""

    cycle_s, dt, gait, swing_fraction = 1.0, 0.25, "tripod", 0.5

    def __init__(self):
        self.x, self.time, self.steps = np.linspace(0.0, 0.75, 6), 0.0, 0

    def step(self, x, h):
        self.steps += 1
        return (x + h) % 1.0

    def readout(self, x):
        return x.copy(), x < 0.5

    def advance(self, duration):
        n, h = fixed_steps(duration, self.dt)
        for _ in range(n):
            self.x = self.step(self.x, h)
        self.time += duration

    def phase(self):
        return self.readout(self.x)[0]

    def swing(self):
        return self.readout(self.x)[1]


def test_replay_wraps_any_fixed_step_cpg():
    assert isinstance(QuarterStep(), FixedStepCPG) and isinstance(CNNCPG(), FixedStepCPG)
    fast, plain = OrbitReplay(QuarterStep()), QuarterStep()
    for _ in range(40):
        fast.advance(0.25)
        plain.advance(0.25)
        assert fast.phase().tobytes() == plain.phase().tobytes()
        assert fast.swing().tobytes() == plain.swing().tobytes()
    assert fast.replaying and fast.cpg.steps < plain.steps / 2        # it did stop stepping


def test_plain_float_simulation_is_rk4_on_the_cell_equations():
    params = dict(mu=0.6, eps=0.1, s=1.2, i1=-0.2, i2=0.4)
    xs = cnn_cell.simulate((0.3, -0.8), 20.0, h=0.05, **params)
    x = np.array([0.3, -0.8])
    for k in range(1, len(xs)):
        x = rk4_step(lambda z: cnn_cell.derivative(z, **params), x, 0.05)
        assert np.allclose(xs[k], x, rtol=0, atol=1e-12), k


def test_exact_step_is_the_closed_form_solution_in_the_linear_region():
    """Inside |x| <= 1 a cell is x' = (A - I) x + i with A - I = [[mu, -s], [s, mu]]:
    x(h) = e^{mu h} R(s h) (x0 + M^-1 i) - M^-1 i. The exact integrator must give it."""
    from mmb_lite.control.cell_template import output_pieces, read_template
    from mmb_lite.control.integrate import PiecewiseAffine

    mu, s = 0.5, 1.0
    A, i = read_template(cnn_cell, mu, 0.0, s, -0.3, 0.3)
    cell = PiecewiseAffine(A, i, 1.0, output_pieces(cnn_cell))
    M = np.array([[mu, -s], [s, mu]])
    x0, h = np.array([0.1, -0.2]), 0.05
    offset = np.linalg.solve(M, i)
    c, sn = np.cos(s * h), np.sin(s * h)
    want = np.exp(mu * h) * np.array([[c, -sn], [sn, c]]) @ (x0 + offset) - offset
    assert np.allclose(cell.step(x0, h), want, rtol=0, atol=1e-13)
    assert np.abs(want).max() < 1.0                         # still in the linear region


def test_networks_of_one_system_share_their_propagators_and_no_other_does():
    """A propagator is computed once per system, step and region in a process: a second
    network of the same W, b, tau gets the very arrays the first computed (so its steps are
    the same bits); a network with another tau computes its own."""
    from mmb_lite.control.cell_template import output_pieces
    from mmb_lite.control.integrate import PiecewiseAffine

    net = CNNCPG(gait="tripod", cycle_s=0.5)
    pieces = output_pieces(cnn_cell)
    first, same = (PiecewiseAffine(net.W.copy(), net.b.copy(), net.tau, pieces) for _ in range(2))
    other = PiecewiseAffine(net.W, net.b, 1.01 * net.tau, pieces)
    region = first.region(net.x)
    phi, gamma = first.propagator(region, net.dt)
    assert same.propagator(region, net.dt)[0] is phi and not phi.flags.writeable
    assert other.propagator(region, net.dt)[0] is not phi
    assert not np.array_equal(other.propagator(region, net.dt)[0], phi)
    J, c = first.field(region)
    n = len(c)
    fresh = expm(np.block([[J * net.dt, c[:, None] * net.dt], [np.zeros((1, n + 1))]]))
    assert np.array_equal(fresh[:n, :n], phi) and np.array_equal(fresh[:n, n], gamma)


@pytest.mark.parametrize("gait", list(GAITS))
def test_the_stored_settled_states_and_locked_cycles_are_what_measuring_gives(gait):
    """characterise reads the built-in cell's network at the default parameters from
    LOCKED_CYCLES instead of measuring it: SETTLED must be where settling from the start
    arrives, and the stored cycle what measuring from SETTLED gives (a changed cell or
    network makes this fail: rewrite with cnn_cpg.write_locked_cycles())."""
    from mmb_lite.control import cnn_cpg

    W, b = cnn_cpg.network_matrix(0.5, 0.0, 1.0, -0.3, 0.3, 0.5, gait)
    fresh = cnn_cpg.settle(lambda x: cnn_cpg.derivative(x, W, b))
    stored = np.array(cnn_cpg.SETTLED[gait])
    assert np.allclose(stored, fresh, rtol=0, atol=1e-12), \
        f"SETTLED[{gait!r}] is stale; now {tuple(float(v) for v in fresh)}"
    assert cnn_cpg._defaults() == (0.5, 0.0, 1.0, -0.3, 0.3, 0.5)
    measured = cnn_cpg.measure(*cnn_cpg._defaults(), gait, x0=stored)
    cycle = cnn_cpg.characterise(*cnn_cpg._defaults(), gait)
    assert cycle is not None and measured is not None
    assert abs(cycle.period - measured.period) <= 1e-12 and cycle.swing_fraction == measured.swing_fraction
    for name in ("centre", "angles", "phases"):
        got, want = getattr(cycle, name), getattr(measured, name)
        assert got.shape == want.shape and np.allclose(got, want, rtol=0, atol=1e-12), name
        assert not got.flags.writeable                     # cached and shared
    other = cnn_cpg.characterise(0.5, 0.0, 1.0, -0.3, 0.3, 0.45, gait)      # not stored: measured
    assert other is not None and other.period != cycle.period


# -- the fast paths of the exact integrator, the read-out and the replay, against plain ones --

def _halving_rule(exact, x, h, region, depth):
    """The exact step as integrate.py's docstring states it, written plainly: propagate
    ``x`` by ``h`` in ``region``; a step that ends in another region is redone as two half
    steps, at most ``max_halvings`` deep. The state and its region."""
    phi, gamma = exact.propagator(region, h)
    y = phi @ x + gamma
    end = exact.region(y)
    if end == region or depth >= exact.max_halvings:
        return y, end
    y, middle = _halving_rule(exact, x, 0.5 * h, region, depth + 1)
    return _halving_rule(exact, y, 0.5 * h, middle, depth + 1)


@pytest.mark.parametrize("max_halvings", [0, 1, 2, pytest.param(3, marks=pytest.mark.slow)])
def test_exact_step_and_trajectory_are_the_halving_rule_bit_for_bit(max_halvings):
    from mmb_lite.control.cell_template import output_pieces, read_template
    from mmb_lite.control.integrate import PiecewiseAffine

    net = CNNCPG(gait="wave", cycle_s=0.5)
    A, i = read_template(cnn_cell, **CHECKED)
    rng = np.random.default_rng(max_halvings)
    crossings = 0
    for W, b, tau in ((net.W, net.b, net.tau), (A, i, 1.0)):
        exact = PiecewiseAffine(W, b, tau, output_pieces(cnn_cell), max_halvings=max_halvings)
        for h in (net.dt, 0.05, 0.4):
            for x0 in rng.uniform(-2.5, 2.5, (4, len(b))):
                x = x0
                for y in exact.trajectory(x0, h, 60):
                    want = _halving_rule(exact, x, h, exact.region(x), 0)[0]
                    assert exact.step(x, h).tobytes() == want.tobytes() == y.tobytes()
                    crossings += exact.region(want) != exact.region(x)
                    x = want
    assert crossings > 100                      # many steps crossed into another region


def test_readout_of_one_state_and_of_a_stack_are_the_phase_table_look_up_bit_for_bit():
    cpg = CNNCPG(gait="ripple", cycle_s=0.6667)
    cpg.reset(np.random.default_rng(4))
    xs = np.array(cpg.trajectory(cpg.x, cpg.dt, 500))
    cycle = cpg.locked
    phases, swings = cpg.readouts(xs)
    assert phases.shape == swings.shape == (500, 6)
    for x, p, s in zip(xs, phases, swings):
        st = x.reshape(6, 2) - cycle.centre                 # the read-out written plainly
        angle = (np.arctan2(st[:, 1], st[:, 0]) - cycle.angles[0]) % (2 * np.pi)
        want = np.interp(angle, cycle.angles - cycle.angles[0], cycle.phases, right=0.0)
        one_p, one_s = cpg.readout(x)
        assert one_p.tobytes() == p.tobytes() == want.tobytes()
        assert one_s.tobytes() == s.tobytes() == (x[0::2] > 0.0).tobytes()


@pytest.mark.parametrize("make", [lambda: CNNCPG(cycle_s=2 / 3), lambda: CNNCPG(cycle_s=2 / 3, integrator="rk4"),
                                  lambda: PhaseCPG(cycle_s=2 / 3)], ids=["exact", "rk4", "phase-cpg"])
def test_integrating_ahead_serves_what_plain_integration_gives(make):
    """From a cold start: single steps, chunks, half steps, a new state, a reset, a gait
    switch, the state set behind the layer's back; the phases and swing asked for or not."""
    rng = np.random.default_rng(11)
    fast, plain = OrbitReplay(make()), make()
    fast.reset(np.random.default_rng(1))
    plain.reset(np.random.default_rng(1))
    dt = plain.dt
    for k in range(1500):
        r = rng.random()
        if r < 0.01:
            fast.x = plain.x = plain.x + 0.01
            continue
        if r < 0.015:
            fast.reset(np.random.default_rng(k))
            plain.reset(np.random.default_rng(k))
            continue
        if r < 0.02 and isinstance(plain, CNNCPG):
            gait = ("tripod", "ripple", "wave")[k % 3]
            fast.set_gait(gait)
            plain.set_gait(gait)
            continue
        if r < 0.025:
            fast.cpg.x = np.array(fast.x)           # the same state, another array
        d = dt * int(rng.integers(2, 50)) if r < 0.06 else dt / 2 if r < 0.07 else dt
        fast.advance(d)
        plain.advance(d)
        assert fast.x.tobytes() == plain.x.tobytes() and fast.time == plain.time, k
        if rng.random() < 0.7:
            for _ in range(1 + (rng.random() < 0.1)):
                assert fast.phase().tobytes() == plain.phase().tobytes(), k
                assert fast.swing().tobytes() == plain.swing().tobytes(), k
    assert not fast.replaying


def test_the_shared_propagators_are_bounded_and_steps_stay_the_same_beyond():
    """Past ``kept_regions`` a propagator is computed and not kept: the steps are the same
    bits as with every propagator kept (a system of its own: another tau)."""
    from mmb_lite.control.cell_template import output_pieces
    from mmb_lite.control.integrate import PiecewiseAffine

    net = CNNCPG(gait="wave", cycle_s=0.5)
    x0 = np.random.default_rng(4).uniform(-2.5, 2.5, 12)
    bounded = PiecewiseAffine(net.W, net.b, net.tau * 1.003, output_pieces(cnn_cell), kept_regions=3)
    got = bounded.trajectory(x0, net.dt, 400)
    assert bounded.kept(net.dt) == 3 and len({bounded.region(x) for x in got}) > 3     # it went through more
    free = PiecewiseAffine(net.W, net.b, net.tau * 1.003, output_pieces(cnn_cell))      # the same system
    assert all(a.tobytes() == b.tobytes() for a, b in zip(free.trajectory(x0, net.dt, 400), got))
    assert free.kept(net.dt) > 3
