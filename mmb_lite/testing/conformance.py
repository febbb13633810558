"""The backend conformance suite: what every physics backend must do.

Written once and run by every backend — the built-in ``planar`` and ``dart`` ones and
any third-party backend — in the way Nengo ships its test suite to its simulators.
Thresholds that legitimately differ between a 2-D and a 3-D model are not special-cased
here: each backend declares them in its ``CONFORMANCE`` dict (``speed_fraction``,
``heading_error_deg``, ``turn_rate_min_deg_s``, and ``max_tilt_deg`` if it has roll and
pitch).

Run it against your backend from your own test file::

    # tests/test_my_backend.py
    import pytest
    from mmb_lite.testing.conformance import *  # noqa: F401,F403  (the test functions)

    @pytest.fixture(params=["mybackend"])       # the entry-point name of your backend
    def backend_name(request):
        return request.param

A check needs only the backend's name: it builds the robot from the shared test
scenario (``paper_exp1``'s robot, CPG and locomotion), with the same CPG and
locomotion mapping every backend uses.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest

from .. import assembly
from ..angles import wrap_angle
from ..backends.base import LegCommands
from ..cosim import Trace
from ..scenario import Scenario, loads

__all__ = [
    "test_reset_places_the_robot_at_rest",
    "test_pose_is_consistent",
    "test_walks_straight_at_its_stride_speed",
    "test_turns_in_place_in_mirror_image",
    "test_reaches_heading_setpoints",
    "test_random_steering_stays_finite_and_upright",
]

_SCENARIO = """
[scenario]
name = "conformance"
[world]
target = [2.5, 0.0]
[[world.chemicals]]
name = "I1"
field = "gaussian"
center = [2.5, 0.0]
[behavior]
inputs = ["I1"]
[reward]
units = ["I1", "1/I1"]
"""


@lru_cache(maxsize=1)
def scenario() -> Scenario:
    """The shared test scenario (defaults for robot, CPG and locomotion)."""
    return loads(_SCENARIO, source="<conformance>")


def make(backend_name: str):
    """A co-simulation on ``backend_name`` with a locked tripod CPG."""
    return assembly.cosimulation(scenario(), backend_name)


def limits(cosim) -> dict:
    return dict(type(cosim.backend).CONFORMANCE)


def test_reset_places_the_robot_at_rest(backend_name):
    cs = make(backend_name)
    for pose in ((0.0, 0.0, 0.0), (1.5, -2.0, math.radians(135)), (-3.0, 0.5, math.radians(-60))):
        cs.place(pose)
        x, y, h = cs.backend.pose()
        assert math.hypot(x - pose[0], y - pose[1]) < 1e-3
        assert abs(wrap_angle(h - pose[2])) < math.radians(0.1)
        stand = LegCommands(np.zeros(6), np.ones(6, dtype=bool), cs.h)
        for _ in range(int(round(0.5 / cs.h))):
            cs.backend.apply(stand)
            cs.backend.step(cs.substeps)
        x2, y2, h2 = cs.backend.pose()
        assert math.hypot(x2 - pose[0], y2 - pose[1]) < 0.02, "standing still, the robot drifted"
        assert abs(wrap_angle(h2 - pose[2])) < math.radians(2)


def test_pose_is_consistent(backend_name):
    cs = make(backend_name)
    cs.place((0.3, 0.4, 0.5))
    cs.walk(0.0, 1.0)
    p1, p2 = cs.backend.pose(), cs.backend.pose()
    assert p1 == p2                                       # reading the pose changes nothing
    st = cs.backend.state()
    assert np.allclose(st["pose"], p1)
    assert len(p1) == 3 and all(math.isfinite(v) for v in p1)


def test_walks_straight_at_its_stride_speed(backend_name):
    cs = make(backend_name)
    lim = limits(cs)
    heading = math.radians(30)
    cs.place((0.0, 0.0, heading))
    cs.walk(0.0, 2 * cs.cpg.cycle_s)                      # get into the rhythm
    x0, y0, _ = cs.backend.pose()
    duration = 10 * cs.cpg.cycle_s
    cs.walk(0.0, duration)
    x1, y1, h1 = cs.backend.pose()
    speed = math.hypot(x1 - x0, y1 - y0) / duration
    geometric = cs.mapping.geometric_speed(scenario().robot.leg_reach_m)
    assert speed >= lim["speed_fraction"] * geometric, f"{speed:.3f} m/s < {lim['speed_fraction']} x {geometric:.3f}"
    assert speed <= 1.25 * geometric
    walked = math.atan2(y1 - y0, x1 - x0)
    assert abs(wrap_angle(walked - heading)) < math.radians(lim["heading_error_deg"])


def test_turns_in_place_in_mirror_image(backend_name):
    cs = make(backend_name)
    lim = limits(cs)
    rates, drifts = {}, {}
    for u in (+1.0, -1.0):
        cs.place((0.0, 0.0, 0.0))
        cs.walk(u, cs.cpg.cycle_s)
        _, _, h0 = cs.backend.pose()
        cs.walk(u, 4 * cs.cpg.cycle_s)
        x, y, h1 = cs.backend.pose()
        rates[u] = math.degrees(h1 - h0) / (4 * cs.cpg.cycle_s)
        drifts[u] = math.hypot(x, y)
    assert rates[1.0] > lim["turn_rate_min_deg_s"], "positive yaw must turn left (counter-clockwise)"
    assert rates[-1.0] < -lim["turn_rate_min_deg_s"]
    assert abs(rates[1.0] + rates[-1.0]) < 0.1 * abs(rates[1.0]), rates
    assert max(drifts.values()) < 0.15, "turning in place walked away"


@pytest.mark.parametrize("setpoint_deg", [90.0, -90.0, 180.0, 30.0])
def test_reaches_heading_setpoints(backend_name, setpoint_deg):
    cs = make(backend_name)
    lim = limits(cs)
    cs.place((0.0, 0.0, 0.0))
    tr = Trace()
    assert cs.reach(math.radians(setpoint_deg), record=tr)
    _, _, h = cs.backend.pose()
    assert abs(wrap_angle(h - math.radians(setpoint_deg))) < math.radians(lim["heading_error_deg"])
    # the turn took real simulated time: at least |angle| / (a generous turn rate)
    assert tr.duration >= abs(math.radians(setpoint_deg)) / math.radians(200.0) + cs.cpg.cycle_s - 2 * cs.h
    assert tr.duration <= scenario().locomotion.turn_timeout_s + cs.cpg.cycle_s + 2 * cs.h


def test_random_steering_stays_finite_and_upright(backend_name):
    cs = make(backend_name)
    lim = limits(cs)
    rng = np.random.default_rng(0)
    cs.place((0.0, 0.0, 0.0))
    worst = 0.0
    for _ in range(12):
        cs.reach(rng.uniform(-math.pi, math.pi))
        assert all(math.isfinite(v) for v in cs.backend.pose())
        st = cs.backend.state()
        if "roll" in st:
            worst = max(worst, abs(st["roll"]), abs(st["pitch"]))
    if "max_tilt_deg" in lim:
        assert math.degrees(worst) < lim["max_tilt_deg"]
