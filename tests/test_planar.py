"""The planar backend's own mechanics, beyond the conformance suite every backend runs."""

from mmb_lite import assembly, load
from mmb_lite.backends.planar import PlanarBackend
from mmb_lite.rng import Streams


def _walk():
    sc = load("scenarios/paper_exp1.toml")
    cosim = assembly.cosimulation(sc, streams=Streams(4))
    backend = cosim.backend
    poses, stance_pins = [], []
    for start in ((0.2, -0.1, 0.5), (1.0, 0.3, -2.0)):     # and again after a reset
        cosim.place(start)
        for steer in (0.0, 1.0, -0.4):
            for _ in range(60):
                cosim.tick(steer)
                poses.append(backend.pose())
                stance_pins.append((list(backend.stance), [p is not None and p in backend.space.constraints
                                                           for p in backend.pins]))
    return poses, stance_pins, backend


def test_a_foot_is_pinned_in_the_space_exactly_while_in_stance():
    poses, stance_pins, backend = _walk()
    assert isinstance(backend, PlanarBackend)
    assert all(stance == pinned for stance, pinned in stance_pins)
    assert len(backend.space.constraints) == 12 + sum(backend.stance)     # hinges, motors, pins
    assert any(0 < sum(s) < 6 for s, _ in stance_pins)      # some feet in stance, some in swing
    start, end = poses[0], poses[-1]
    assert abs(end[0] - start[0]) + abs(end[1] - start[1]) > 0.1   # and the robot moved

