"""The CNN Central Pattern Generator: six coupled CNN cells, one per leg.

Cell dynamics are those of :mod:`mmb_lite.control.cnn_cell`. Cells are coupled
diffusively through a rotation of the neighbour's output by the desired phase
difference, on the edges of :data:`mmb_lite.control.gaits.EDGES`::

    x_i' = tau [ -x_i + A y_i + i  +  (k / deg_i) sum_j ( R(-2 pi (theta_i - theta_j)) y_j - y_i ) ]

with theta the gait's lags (:mod:`~mmb_lite.control.gaits`), R a planar rotation and
``y = 0.5(|x+1| - |x-1|)`` the cells' output. Dividing by the degree ``deg_i`` gives
every cell the same total coupling, so the cells of a tripod are identical and lock
exactly to its lags. The network is linear in the outputs, ``x' = tau (W y(x) + b - x)``
(:func:`network_matrix`, :func:`derivative`).

The time unit is scaled so one oscillation lasts ``cycle_s``: ``tau = T_cell / cycle_s``,
where ``T_cell`` is the *coupled* network's period (:func:`characterise`, measured once
per parameter set).

A leg's phase is read off the angle of its cell's state around the centre of the locked
cycle, through a table of (angle, time since swing onset) measured on that cycle; a leg
swings while ``x1 > 0``.

Integration: fixed steps of ``dt = cycle_s / steps_per_cycle``, either exact
(``integrator = "exact"``, the default: the network is piece-wise affine, see
:class:`~mmb_lite.control.integrate.PiecewiseAffine`) or classical RK4
(``"rk4"``, :func:`~mmb_lite.control.integrate.rk4_step`). The network has no inputs, so
:class:`~mmb_lite.control.replay.OrbitReplay` can replay it once its float orbit repeats
(``[cpg] replay``). Accuracy and cost of each: docs/performance.md.

Usage::

    cpg = CNNCPG(gait="tripod", cycle_s=0.5)
    cpg.reset(np.random.default_rng(1))
    cpg.advance(5.0)            # ten cycles
    cpg.phase(), cpg.swing()    # per leg, L1 L2 L3 R1 R2 R3
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..params import Param, with_defaults
from . import cnn_cell
from .gaits import EDGES, GAITS, template
from .integrate import PiecewiseAffine, fixed_steps, rk4_step

CELL_PARAMS = ("mu", "eps", "s", "i1", "i2")


def _rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def network_matrix(mu: float, eps: float, s: float, i1: float, i2: float, coupling: float,
                   gait: str) -> tuple[np.ndarray, np.ndarray]:
    """W (12, 12) and b (12,) of the network x' = W y(x) + b - x, states ordered
    [x1_L1, x2_L1, x1_L2, ...]."""
    theta = template(gait)
    deg = np.zeros(6)
    for i, j in EDGES:
        deg[i] += 1
        deg[j] += 1
    W = np.zeros((12, 12))
    A = cnn_cell.template_matrix(mu, eps, s) - coupling * np.eye(2)
    for i in range(6):
        W[2 * i:2 * i + 2, 2 * i:2 * i + 2] = A
    for i, j in EDGES:
        for a, c in ((i, j), (j, i)):
            W[2 * a:2 * a + 2, 2 * c:2 * c + 2] += coupling / deg[a] * _rotation(-2 * np.pi * (theta[a] - theta[c]))
    return W, np.tile([i1, i2], 6)


def derivative(x: np.ndarray, W: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The network's x' in cell time units, ``W y(x) + b - x``; shape (12,).

    ``y(x) = clip(x, -1, 1)`` is the cells' output 0.5(|x+1| - |x-1|).
    """
    return W @ np.minimum(np.maximum(x, -1.0), 1.0) + b - x


@dataclass(frozen=True)
class LockedCycle:
    """The network's limit cycle, measured on leg L1's cell (:func:`characterise`)."""

    period: float               #: T_cell, in cell time units
    swing_fraction: float       #: fraction of the period with x1 > 0
    centre: np.ndarray          #: (2,) mean of L1's (x1, x2) over one period
    angles: np.ndarray          #: (m,) unwrapped angle of L1's state about the centre ...
    phases: np.ndarray          #: (m,) ... and the time since swing onset there / period


@lru_cache(maxsize=64)
def characterise(mu: float, eps: float, s: float, i1: float, i2: float, coupling: float,
                 gait: str) -> LockedCycle | None:
    """The locked cycle of the network (RK4, 50 steps per time unit), or None when the
    network has no limit cycle."""
    W, b = network_matrix(mu, eps, s, i1, i2, coupling, gait)

    def f(x: np.ndarray) -> np.ndarray:
        return derivative(x, W, b)

    h = 0.02
    x = np.tile([0.1, 0.0], 6) + 0.01 * np.arange(12)
    for _ in range(int(150 / h)):          # settle
        x = rk4_step(f, x, h)
    n = int(60 / h)
    xs = np.empty((n, 12))
    for k in range(n):
        x = rk4_step(f, x, h)
        xs[k] = x
    x1 = xs[:, 0]
    up = np.flatnonzero((x1[:-1] < 0) & (x1[1:] >= 0))
    if len(up) < 3 or np.ptp(x1) < 0.5:
        return None
    frac = -x1[up] / (x1[up + 1] - x1[up])
    t_up = (up + frac) * h
    periods = np.diff(t_up)
    if np.ptp(periods[-3:]) > 0.02 * periods[-1]:
        return None
    period = float(np.mean(periods[-3:]))
    seg = xs[up[-2] + 1: up[-1] + 1, :2]
    t = (np.arange(up[-2] + 1, up[-1] + 1) * h - t_up[-2]) / period
    centre = seg.mean(axis=0)
    angles = np.unwrap(np.arctan2(seg[:, 1] - centre[1], seg[:, 0] - centre[0]))
    for a in (centre, angles, t):
        a.flags.writeable = False           # cached and shared
    return LockedCycle(period, float(np.mean(seg[:, 0] > 0)), centre, angles, t)


class CNNCPG:
    """Six coupled CNN cells producing a hexapod gait (``mmb_lite.cpg`` plugin ``cnn``).

    Construct as ``CNNCPG(gait=..., cycle_s=..., **PARAMS)``. Switch gaits at run time
    with :meth:`set_gait`; the network re-locks in a few cycles. ``x`` is the network
    state (12,); assign a new array to move it (it is never changed in place).
    """

    PARAMS = (
        Param("mu", float, 0.5, "cell gain mu (mu > 0 for an oscillation)", low=-5.0, high=5.0),
        Param("eps", float, 0.0, "cell asymmetry eps", low=-5.0, high=5.0),
        Param("s", float, 1.0, "cell rotation s", low=0.0, high=10.0, low_open=True),
        Param("i1", float, -0.3, "bias of x1", low=-5.0, high=5.0),
        Param("i2", float, 0.3, "bias of x2", low=-5.0, high=5.0),
        Param("coupling", float, 0.5, "coupling strength k", low=0.0, high=5.0),
        Param("steps_per_cycle", int, 32, "integration steps per leg cycle", low=4, high=100000),
        Param("integrator", str, "exact", "exact piece-wise affine propagation, or rk4", choices=("exact", "rk4")),
    )

    STATE = ("x", "time")   #: carried across learning cycles (mmb_lite.checkpoint)

    def __init__(self, gait: str = "tripod", cycle_s: float = 2 / 3, **params):
        p = with_defaults(self.PARAMS, params, "CNNCPG")
        self.cell = {k: p[k] for k in CELL_PARAMS}
        self.coupling = p["coupling"]
        self.cycle_s = float(cycle_s)
        self.steps_per_cycle = int(p["steps_per_cycle"])
        self.integrator = p["integrator"]
        self.dt = self.cycle_s / self.steps_per_cycle
        self.check_params({**self.cell, "coupling": self.coupling, "gait": gait})
        self.set_gait(gait)
        self.reset()

    @classmethod
    def check_params(cls, params: dict) -> None:
        """Raise ValueError when the parameters give no limit cycle (no rhythm, no walk)."""
        cell = {k: params[k] for k in CELL_PARAMS}
        shown = ", ".join(f"{k} = {v:g}" for k, v in cell.items())
        if not cnn_cell.has_limit_cycle(**cell):
            raise ValueError(f"a lone cell with {shown} has no limit cycle: it settles to an "
                             "equilibrium and the robot would never walk")
        if characterise(**cell, coupling=params["coupling"], gait=params.get("gait", "tripod")) is None:
            raise ValueError(f"the coupled network ({shown}, coupling = {params['coupling']:g}) "
                             "does not oscillate: the robot would never walk")

    def set_gait(self, gait: str) -> None:
        """Use the phase template of ``gait`` from now on (the state is kept)."""
        if gait not in GAITS:
            raise ValueError(f"unknown gait {gait!r} (gaits: {', '.join(GAITS)})")
        cycle = characterise(**self.cell, coupling=self.coupling, gait=gait)
        if cycle is None:
            self.check_params({**self.cell, "coupling": self.coupling, "gait": gait})
            raise ValueError("the CPG network does not oscillate")
        self.gait = gait
        self.locked = cycle
        self.swing_fraction = cycle.swing_fraction
        self.tau = cycle.period / self.cycle_s
        self.W, self.b = network_matrix(**self.cell, coupling=self.coupling, gait=gait)
        self._exact = PiecewiseAffine(self.W, self.b, self.tau)
        self._angles_from_first = cycle.angles - cycle.angles[0]

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Start from a random state drawn from ``rng`` (a fixed one if None)."""
        if rng is None:
            self.x = np.tile([0.1, 0.0], 6) + 0.01 * np.arange(12)
        else:
            self.x = rng.uniform(-1.5, 1.5, 12)
        self.time = 0.0

    # -- dynamics ---------------------------------------------------------------------
    def step(self, x: np.ndarray, h: float) -> np.ndarray:
        """The state ``h`` seconds after ``x`` (one step of the chosen integrator)."""
        if self.integrator == "exact":
            return self._exact.step(x, h)
        return rk4_step(lambda z: derivative(z, self.W, self.b), x, self.tau * h)

    def advance(self, duration: float) -> None:
        """Integrate for ``duration`` seconds in equal steps of about ``dt``."""
        n, h = fixed_steps(duration, self.dt)
        x, step = self.x, self.step
        for _ in range(n):
            x = step(x, h)
        self.x = x
        self.time += duration

    # -- read-out ---------------------------------------------------------------------
    def readout(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each leg's phase in [0, 1) (0 at swing onset) and swing (x1 > 0) at state ``x``."""
        cycle = self.locked
        st = x.reshape(6, 2) - cycle.centre
        angle = (np.arctan2(st[:, 1], st[:, 0]) - cycle.angles[0]) % (2 * np.pi)
        return np.interp(angle, self._angles_from_first, cycle.phases, right=0.0), x[0::2] > 0.0

    def phase(self) -> np.ndarray:
        """Each leg's phase in [0, 1), 0 at swing onset; shape (6,)."""
        return self.readout(self.x)[0]

    def swing(self) -> np.ndarray:
        """True for legs in swing (x1 > 0); shape (6,)."""
        return self.x[0::2] > 0.0

    @property
    def state(self) -> np.ndarray:
        """Cell states, shape (6, 2): column 0 is x1, column 1 is x2."""
        return self.x.reshape(6, 2)

    def outputs(self) -> np.ndarray:
        """Cell outputs y, shape (6, 2)."""
        return cnn_cell.output(self.state)
