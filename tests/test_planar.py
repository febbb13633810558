"""The planar backend's own mechanics, beyond the conformance suite every backend runs."""

import pymunk

from mmb_lite import assembly, load
from mmb_lite.backends.planar import PlanarBackend
from mmb_lite.rng import Streams


class FreshPins(PlanarBackend):
    """The obvious implementation: a new pymunk pivot at every touchdown."""

    def _pin(self, i):
        leg = self.legs[i]
        pin = pymunk.PivotJoint(self.space.static_body, leg, tuple(leg.local_to_world(self._foot_local)),
                                self._foot_local)
        pin.max_force = self.pin_force
        self.space.add(pin)
        self._fresh[i] = pin
        self._pinned[i] = True

    def _unpin(self, i):
        pins = self.__dict__.setdefault("_fresh", [None] * 6)
        if pins[i] is not None:
            self.space.remove(pins[i])
            pins[i] = None
        self._pinned[i] = False


def _walk(cls):
    sc = load("scenarios/paper_exp1.toml")
    cosim = assembly.cosimulation(sc, streams=Streams(4))
    cosim.backend = backend = cls(sc.robot)
    backend.set_dt(cosim.h / cosim.substeps)
    cosim.place((0.2, -0.1, 0.5))
    poses = []
    for steer in (0.0, 1.0, -0.4):
        for _ in range(60):
            cosim.tick(steer)
            poses.append(backend.pose())
    return poses, backend


def test_reused_stance_pins_behave_exactly_like_new_ones():
    reused, backend = _walk(PlanarBackend)
    fresh, _ = _walk(FreshPins)
    assert reused == fresh                                  # bit for bit
    assert 1 <= sum(backend._pinned) <= 5                   # some feet in stance, some in swing
    start, end = reused[0], reused[-1]
    assert abs(end[0] - start[0]) + abs(end[1] - start[1]) > 0.1   # and the robot moved
