"""Locomotion mapping and heading set-points: symmetric, mirror-image, reach the set-point."""

import math

import numpy as np
import pytest

from mmb_lite.control.locomotion import HeadingSetpoint, LocomotionMapping, side_gains, triangle

MIRROR = [3, 4, 5, 0, 1, 2]   # L1 <-> R1, ...


def _commands(steer, phases, swing, ticks=40):
    m = LocomotionMapping(math.radians(25), 0.4, 0.6)
    for _ in range(ticks):
        cmd = m(phases, swing, steer, 0.02)
    return cmd


def test_zero_yaw_is_mirror_symmetric():
    ph = np.array([0.1, 0.6, 0.1, 0.6, 0.1, 0.6])
    ph_mirror = ph[MIRROR]
    sw = ph < 0.4
    a = _commands(0.0, ph, sw)
    b = _commands(0.0, ph_mirror, ph_mirror < 0.4)
    assert np.allclose(a.protraction, b.protraction[MIRROR])
    same = _commands(0.0, np.full(6, 0.7), np.zeros(6, bool))
    assert np.allclose(same.protraction[:3], same.protraction[3:])


@pytest.mark.parametrize("yaw", [0.1, 0.25, 1.0])
def test_opposite_yaws_give_mirror_image_asymmetries(yaw):
    ph = np.full(6, 0.7)
    sw = np.zeros(6, bool)
    left = _commands(+yaw, ph, sw)
    right = _commands(-yaw, ph, sw)
    assert np.allclose(left.protraction[:3], right.protraction[3:])
    assert np.allclose(left.protraction[3:], right.protraction[:3])
    # turning left: the left (inner) stride is the shorter
    assert np.all(np.abs(left.protraction[:3]) < np.abs(left.protraction[3:]) + 1e-12)


def test_turn_in_place_reverses_the_inner_side():
    assert side_gains(1.0) == (-1.0, 1.0) and side_gains(-1.0) == (1.0, -1.0)
    assert side_gains(0.0) == (1.0, 1.0) and side_gains(0.125) == (0.75, 1.0)


def test_triangle_sweeps_forward_in_swing_and_back_at_constant_rate_in_stance():
    p = np.linspace(0, 0.999, 1000)
    q, dq = triangle(p, 0.3)
    assert q.min() >= -1 - 1e-9 and q.max() <= 1 + 1e-9
    assert np.all(dq[p < 0.3] > 0) and np.all(dq[p >= 0.3] < 0)
    assert np.allclose(dq[p >= 0.3], -2 / 0.7)
    assert q[0] == pytest.approx(-1) and q[300] == pytest.approx(1, abs=0.01)


def test_mapping_is_amplitude_times_the_triangle_when_straight():
    ph = np.linspace(0.0, 0.99, 6)
    cmd = _commands(0.0, ph, ph < 0.4)
    assert np.allclose(cmd.protraction, math.radians(25) * triangle(ph, 0.4)[0])


def test_stance_is_the_cpg_lift_signal_negated():
    sw = np.array([True, False, True, False, True, False])
    cmd = _commands(0.0, np.full(6, 0.5), sw, ticks=1)
    assert np.array_equal(cmd.stance, ~sw)


def test_heading_setpoint_turns_then_strides_one_cycle():
    ctrl = HeadingSetpoint(math.radians(3), 4.0, 1.0, 0.5, 0.6)
    heading, t, h = 0.0, 0.0, 0.02
    ctrl.start(math.radians(90))
    us = []
    while not ctrl.done:
        u = ctrl.steer(heading, h)
        us.append(u)
        heading += u * math.radians(60) * h         # a robot that turns at 60 deg/s per unit u
        t += h
    assert us[0] == 1.0
    assert ctrl.turn_time == pytest.approx(1.5, abs=0.05)
    assert t == pytest.approx(ctrl.turn_time + 0.6, abs=0.05)
    assert all(abs(u) <= 0.25 for u in us[-25:])
    ctrl.start(math.radians(-90))
    assert ctrl.steer(0.0, h) == -1.0


def test_heading_setpoint_times_out():
    ctrl = HeadingSetpoint(math.radians(3), 1.0, 1.0, 0.5, 0.5)
    ctrl.start(math.radians(170))
    t = 0.0
    while not ctrl.done:
        ctrl.steer(0.0, 0.01)                        # a robot that cannot turn
        t += 0.01
    assert t == pytest.approx(1.5, abs=0.03)


def test_commands_for_replayed_read_only_rhythm_equal_those_for_fresh_arrays():
    rng = np.random.default_rng(5)
    rows = [(rng.uniform(0, 1, 6), rng.uniform(0, 1, 6) < 0.4) for _ in range(7)]
    for p, s in rows:
        p.flags.writeable = s.flags.writeable = False
    cached, fresh = LocomotionMapping(0.4, 0.4, 0.5), LocomotionMapping(0.4, 0.4, 0.5)
    for tick in range(60):
        steer = (0.0, 1.0, -0.3)[tick // 20]
        p, s = rows[tick % len(rows)]                       # the same objects come back
        a = cached(p, s, steer, 0.02)
        b = fresh(p.copy(), s.copy(), steer, 0.02)          # new arrays every tick
        assert a.protraction.tobytes() == b.protraction.tobytes()
        assert a.stance.tobytes() == b.stance.tobytes()
        assert not a.stance.flags.writeable                 # shared: nobody may change it
    p, s = rows[0]
    before = cached(p, s, -0.3, 0.02).protraction.copy()
    p.flags.writeable = True                                # made writeable again and changed:
    p[:] = 0.5 * p                                          # not served from the cache
    assert np.array_equal(cached(p, s, -0.3, 0.02).protraction, fresh(p.copy(), s.copy(), -0.3, 0.02).protraction)
    assert not np.array_equal(cached(p, s, -0.3, 0.02).protraction, before)
