"""The CNN Central Pattern Generator: six coupled CNN cells, one per leg.

Cell dynamics are those of :mod:`mmb_lite.control.cnn_cell`. Cells are coupled
diffusively through a rotation of the neighbour's output by the desired phase
difference, on the edges of :data:`mmb_lite.control.gaits.EDGES`::

    x_i' = tau [ -x_i + A y_i + i  +  (k / deg_i) sum_j ( R(-2 pi (theta_i - theta_j)) y_j - y_i ) ]

with theta the gait's lags (:mod:`~mmb_lite.control.gaits`) and R a planar rotation.
Dividing by the degree ``deg_i`` gives every cell the same total coupling, so the cells of
a tripod are identical and lock exactly to its lags; ripple and wave lock within about
0.02 cycle. The whole network is linear in the outputs, ``x' = tau(-x + W y + b)`` with a
12 x 12 matrix W built once per gait — one matrix product per derivative.

The time unit is scaled so one oscillation lasts ``cycle_s``: ``tau = T_cell / cycle_s``,
where ``T_cell`` is the *coupled* network's period, measured (and cached) when a
parameter set is first used.

Integration (``integrator``), with ``steps_per_cycle`` steps per cycle:

* ``"exact"`` (default): the network is piece-wise *affine* — in a region where each
  state is either linear (|x| <= 1) or saturated, x' = tau (A_r x + c_r) — so a step
  inside one region is exact, ``x <- expm(tau A_r h) x + gamma_r(h)``, with the
  propagator computed once per region and cached. When a step ends in another region
  than it began, it is redone as two half steps. Against RK4 with 512 steps per cycle
  the phase error after 10 cycles is below 0.02 cycle at 16 steps per cycle (below
  0.01 at 24), at about 9 us per step.
* ``"rk4"``: classical Runge-Kutta, about 15 us per step; below 0.02 cycle at 16 and
  below 0.01 at 24 steps per cycle.

The default, 32 steps per cycle, is also the robot's communication step (the
co-simulation makes it an integer number of physics steps) and is chosen for the robot,
not for the CPG: on the planar robot, paper_exp1's suitable instantiations reached the
target in 0.80 of evaluations with 32 steps and 0.69 with 16 (2 seeds x 8-10 cycles).

``tests/test_cpg.py`` checks both against the fine reference.

The network has no inputs, so with the exact integrator its float orbit becomes periodic
after a few hundred cycles; from then on :mod:`~mmb_lite.control.orbit` replays the
recorded period instead of integrating it again — the same numbers, bit for bit, for
about a tenth of the cost (a step and the phase look-up: 0.9 us instead of 7 us).

Usage::

    cpg = CNNCPG(gait="tripod", cycle_s=0.5)
    cpg.reset(np.random.default_rng(1))
    cpg.advance(5.0)            # ten cycles
    cpg.phase(), cpg.swing()    # per leg, L1 L2 L3 R1 R2 R3
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..params import Param
from . import cnn_cell
from .gaits import EDGES, GAITS, template
from .orbit import MAX_PERIOD, Orbit


def _rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def network_matrix(mu: float, eps: float, s: float, i1: float, i2: float, coupling: float,
                   gait: str) -> tuple[np.ndarray, np.ndarray]:
    """W (12, 12) and b (12,) of the network x' = -x + W y(x) + b, states ordered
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


def _rk4_network(x: np.ndarray, W: np.ndarray, b: np.ndarray, h: float) -> np.ndarray:
    """One RK4 step of x' = W y(x) + b - x (time already scaled into ``h``).

    Written out with ufuncs (y = min(max(x, -1), 1) is the PWL output): this is the
    innermost loop of every run.
    """
    mn, mx = np.minimum, np.maximum
    k1 = W @ mn(mx(x, -1.0), 1.0) + b - x
    z = x + (0.5 * h) * k1
    k2 = W @ mn(mx(z, -1.0), 1.0) + b - z
    z = x + (0.5 * h) * k2
    k3 = W @ mn(mx(z, -1.0), 1.0) + b - z
    z = x + h * k3
    k4 = W @ mn(mx(z, -1.0), 1.0) + b - z
    return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


@lru_cache(maxsize=64)
def characterise(mu: float, eps: float, s: float, i1: float, i2: float, coupling: float,
                 gait: str) -> tuple[float, float, tuple[float, ...], tuple[float, ...]] | None:
    """Period (cell time units), swing fraction and phase table of the locked network.

    Returns None when the network has no limit cycle. The phase table maps the angle
    of leg L1's state around the cycle's centre to the time-phase since swing onset.
    """
    W, b = network_matrix(mu, eps, s, i1, i2, coupling, gait)
    h = 0.02
    x = np.tile([0.1, 0.0], 6) + 0.01 * np.arange(12)
    for _ in range(int(150 / h)):          # settle
        x = _rk4_network(x, W, b, h)
    n = int(60 / h)
    xs = np.empty((n, 12))
    for k in range(n):
        x = _rk4_network(x, W, b, h)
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
    swing_fraction = float(np.mean(seg[:, 0] > 0))
    centre = seg.mean(axis=0)
    ang = np.unwrap(np.arctan2(seg[:, 1] - centre[1], seg[:, 0] - centre[0]))
    return period, swing_fraction, tuple(ang), tuple(t) + (float(centre[0]), float(centre[1]))


def expm(A: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a degree-18 Taylor series
    (accurate to round-off for the small, well-scaled matrices of a CNN network)."""
    norm = np.abs(A).sum(axis=0).max()
    k = max(0, int(np.ceil(np.log2(norm / 0.25))) if norm > 0.25 else 0)
    B = A / (2.0 ** k)
    E = np.eye(len(A))
    term = np.eye(len(A))
    for n in range(1, 19):
        term = term @ B / n
        E = E + term
    for _ in range(k):
        E = E @ E
    return E


class _PiecewiseAffine:
    """Exact stepping of x' = tau (W clip(x, -1, 1) + b - x) between region changes."""

    def __init__(self, W: np.ndarray, b: np.ndarray, tau: float, max_halvings: int = 1):
        self.W, self.b, self.tau = W, b, tau
        self.max_halvings = max_halvings
        self._cache: dict[float, dict[bytes, tuple[np.ndarray, np.ndarray]]] = {}

    _EDGES = np.array([-1.0, 1.0])

    @classmethod
    def region(cls, x: np.ndarray) -> bytes:
        # 0 saturated at -1, 1 linear, 2 saturated at +1 (one searchsorted call)
        return cls._EDGES.searchsorted(x).tobytes()

    def propagator(self, code: bytes, h: float) -> tuple[np.ndarray, np.ndarray]:
        by_code = self._cache.get(h)
        if by_code is None:
            by_code = self._cache[h] = {}
        hit = by_code.get(code)
        if hit is None:
            r = np.frombuffer(code, dtype=np.intp)
            linear = (r == 1).astype(float)
            sat = np.where(r == 2, 1.0, np.where(r == 0, -1.0, 0.0))
            n = len(r)
            aug = np.zeros((n + 1, n + 1))
            aug[:n, :n] = self.tau * (self.W * linear[None, :] - np.eye(n))
            aug[:n, n] = self.tau * (self.W @ sat + self.b)
            E = expm(aug * h)
            hit = by_code[code] = (np.ascontiguousarray(E[:n, :n]), E[:n, n].copy())
        return hit

    def step(self, x: np.ndarray, h: float, code: bytes, depth: int = 0) -> tuple[np.ndarray, bytes]:
        phi, gamma = self.propagator(code, h)
        y = phi @ x + gamma
        end = self.region(y)
        if end == code or depth >= self.max_halvings:
            return y, end
        half = 0.5 * h
        y, mid = self.step(x, half, code, depth + 1)
        return self.step(y, half, mid, depth + 1)


class CNNCPG:
    """Six coupled CNN cells producing a hexapod gait (``mmb_lite.cpg`` plugin ``cnn``).

    The phase of a leg is read off its cell's state angle through a table measured on
    the locked cycle; swing is ``x1 > 0`` (the lift signal), and the locomotion mapping
    derives the coxa protraction from the phase. Switch gaits at run time with
    :meth:`set_gait`; the network re-locks in a few cycles.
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
        Param("replay", bool, True, "exact integrator: replay the float orbit once it repeats (the same numbers, ~8x cheaper)"),
    )

    STATE = ("x", "time")   #: carried across learning cycles (mmb_lite.checkpoint)

    def __init__(self, gait: str = "tripod", cycle_s: float = 2 / 3, mu: float = 0.5,
                 eps: float = 0.0, s: float = 1.0, i1: float = -0.3, i2: float = 0.3,
                 coupling: float = 0.5, steps_per_cycle: int = 32, integrator: str = "exact",
                 replay: bool = True):
        self.cell = dict(mu=mu, eps=eps, s=s, i1=i1, i2=i2)
        self.coupling = coupling
        self.cycle_s = float(cycle_s)
        self.steps_per_cycle = int(steps_per_cycle)
        self.integrator = integrator
        self.replay = bool(replay)
        self.dt = self.cycle_s / self.steps_per_cycle
        self.time = 0.0
        self.check_params({**self.cell, "coupling": coupling, "gait": gait})
        self.set_gait(gait)
        self.reset()

    @classmethod
    def check_params(cls, params: dict) -> None:
        """Raise ValueError when the parameters give no limit cycle (no rhythm, no walk)."""
        cell = {k: params[k] for k in ("mu", "eps", "s", "i1", "i2")}
        shown = ", ".join(f"{k} = {v:g}" for k, v in cell.items())
        if not cnn_cell.has_limit_cycle(**cell):
            raise ValueError(f"a lone cell with {shown} has no limit cycle: it settles to an "
                             "equilibrium and the robot would never walk")
        if characterise(**cell, coupling=params["coupling"], gait=params.get("gait", "tripod")) is None:
            raise ValueError(f"the coupled network ({shown}, coupling = {params['coupling']:g}) "
                             "does not oscillate: the robot would never walk")

    def set_gait(self, gait: str) -> None:
        if gait not in GAITS:
            raise ValueError(f"unknown gait {gait!r} (gaits: {', '.join(GAITS)})")
        info = characterise(**self.cell, coupling=self.coupling, gait=gait)
        if info is None:
            self.check_params({**self.cell, "coupling": self.coupling, "gait": gait})
            raise ValueError("the CPG network does not oscillate")
        period, self.swing_fraction, ang, table = info
        self.gait = gait
        self.period_cell = period
        self.tau = period / self.cycle_s
        self._W, self._b = network_matrix(**self.cell, coupling=self.coupling, gait=gait)
        self._pwa = _PiecewiseAffine(self._W, self._b, self.tau)
        self._ang = np.asarray(ang)
        self._ang_rel = self._ang - self._ang[0]
        self._tab = np.asarray(table[:-2])
        self._centre = np.asarray(table[-2:])
        self._orbit = Orbit(self.steps_per_cycle, max_period=MAX_PERIOD if self.replay else 0)

    def reset(self, rng: np.random.Generator | None = None) -> None:
        if rng is None:
            self.x = np.tile([0.1, 0.0], 6) + 0.01 * np.arange(12)
        else:
            self.x = rng.uniform(-1.5, 1.5, 12)
        self.time = 0.0

    @property
    def replaying(self) -> bool:
        """True while the periodic float orbit is replayed rather than integrated."""
        return self._orbit.replaying

    @property
    def x(self) -> np.ndarray:
        """The network state [x1_L1, x2_L1, x1_L2, ...], shape (12,)."""
        return self._x

    @x.setter
    def x(self, value) -> None:
        self._x = np.array(value, dtype=float).reshape(12)
        self._orbit.clear()

    @property
    def state(self) -> np.ndarray:
        """Cell states, shape (6, 2): column 0 is x1, column 1 is x2."""
        return self._x.reshape(6, 2)

    def outputs(self) -> np.ndarray:
        """Cell outputs y, shape (6, 2)."""
        return cnn_cell.output(self.state)

    def advance(self, duration: float) -> None:
        """Integrate for ``duration`` s in steps of about ``dt`` (or replay, once periodic)."""
        n = max(1, int(round(duration / self.dt)))
        if self.integrator != "exact":
            h = self.tau * duration / n
            x, W, b = self._x, self._W, self._b
            for _ in range(n):
                x = _rk4_network(x, W, b, h)
            self._x = x
            self.time += duration
            return
        h = round(duration / n, 12)          # a stable cache key
        orbit = self._orbit
        self.time += duration
        if orbit.period and h == orbit.h:    # replaying the periodic orbit
            orbit.index = i = (orbit.index + n) % orbit.period
            self._x = orbit.states[i]
            return
        if h != orbit.h:
            orbit.clear(h)
        pwa, x = self._pwa, self._x
        code = pwa.region(x)
        stride = orbit.stride
        for k in range(n):
            x, code = pwa.step(x, h, code)
            orbit.count += 1
            if orbit.count == stride:
                period = orbit.checkpoint(x)
                if period and orbit.record(x, period, lambda y: pwa.step(y, h, pwa.region(y))[0],
                                           self._phase_and_swing):
                    orbit.index = i = (n - 1 - k) % period
                    x = orbit.states[i]
                    break
        self._x = x

    def _phase_and_swing(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        st = x.reshape(6, 2) - self._centre
        a0 = self._ang[0]
        ang = (np.arctan2(st[:, 1], st[:, 0]) - a0) % (2 * np.pi)
        return np.interp(ang, self._ang_rel, self._tab, right=0.0), x[0::2] > 0.0

    def phase(self) -> np.ndarray:
        """Each leg's phase in [0, 1); read-only while the periodic orbit is replayed."""
        orbit = self._orbit
        if orbit.period:
            return orbit.views[orbit.index][0]
        return self._phase_and_swing(self._x)[0]

    def swing(self) -> np.ndarray:
        """True for legs in swing (x1 > 0); read-only while the orbit is replayed."""
        orbit = self._orbit
        if orbit.period:
            return orbit.views[orbit.index][1]
        return self._x[0::2] > 0.0
