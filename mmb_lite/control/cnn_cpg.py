"""The CNN Central Pattern Generator: six coupled CNN cells, one per leg.

The cells are those of :mod:`mmb_lite.control.cnn_cell` (or any other cell module, e.g. a
student's exercise 1: ``CNNCPG(..., cell=module)``). Each cell's own dynamics are its
``derivative``, ``x_i' = -x_i + A y(x_i) + i``; the template A and bias i are read off
that function by evaluating it (:func:`~mmb_lite.control.cell_template.read_template`),
and ``y`` is the cell's ``output``. Cells are coupled diffusively through a rotation of
the neighbour's output by the desired phase difference, on the edges of
:data:`mmb_lite.control.gaits.EDGES`::

    x_i' = tau [ -x_i + A y_i + i  +  (k / deg_i) sum_j ( R(-2 pi (theta_i - theta_j)) y_j - y_i ) ]

with theta the gait's lags (:mod:`~mmb_lite.control.gaits`), R a planar rotation and
``y_i = y(x_i)``. Dividing by the degree ``deg_i`` gives every cell the same total
coupling, so the cells of a tripod are identical and lock exactly to its lags. The
network is linear in the outputs, ``x' = tau (W y(x) + b - x)`` (:func:`network_matrix`,
:func:`derivative`, which calls the cell's ``output``).

The time unit is scaled so one oscillation lasts ``cycle_s``: ``tau = T_cell / cycle_s``,
where ``T_cell`` is the *coupled* network's period (:func:`characterise`: measured once
per parameter set, :func:`measure`; for the default parameters read from
:data:`LOCKED_CYCLES`, which a test measures again).

A leg's phase is read off the angle of its cell's state around the centre of the locked
cycle, through a table of (angle, time since swing onset) measured on that cycle; a leg
swings while ``x1 > 0``.

Integration: fixed steps of ``dt = cycle_s / steps_per_cycle``, either exact
(``integrator = "exact"``, the default: the network is piece-wise affine, see
:class:`~mmb_lite.control.integrate.PiecewiseAffine`, whose pieces are read off the
cell's output by :func:`~mmb_lite.control.cell_template.output_pieces`) or classical RK4
(``"rk4"``, :func:`~mmb_lite.control.integrate.rk4_step` on :func:`derivative`; the only
choice for a cell whose output is not piece-wise linear). The network has no inputs, so
:class:`~mmb_lite.control.replay.OrbitReplay` can replay it once its float orbit repeats
(``[cpg] replay``). Accuracy and cost of each: docs/performance.md.

One concept, the network of cells: its matrices, its locked cycle and the plugin that
integrates it. The cell is :mod:`~mmb_lite.control.cnn_cell`; how the network reads a
cell is :mod:`~mmb_lite.control.cell_template`.

Usage::

    cpg = CNNCPG(gait="tripod", cycle_s=0.5)
    cpg.reset(np.random.default_rng(1))
    cpg.advance(5.0)            # ten cycles
    cpg.phase(), cpg.swing()    # per leg, L1 L2 L3 R1 R2 R3

    mine = load_cell("tutorials/exercises/ex1_cnn_cell.py")   # mmb_lite.control.cell_template
    cpg = CNNCPG(gait="tripod", cycle_s=0.5, cell=mine)       # the same CPG on that cell
    Plugin = CNNCPG.with_cell(mine)     # a plugin class, for a Registry (mmb_lite.plugins)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from ..params import Param, with_defaults
from . import cnn_cell
from .cell_template import describe, lone_cell_oscillates, output_pieces, read_template
from .gaits import EDGES, GAITS, template
from .integrate import PiecewiseAffine, fixed_steps, rk4_step, rk4_trajectory

CELL_PARAMS = ("mu", "eps", "s", "i1", "i2")
_TWO_PI = 2 * np.pi


def _rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def network_matrix(mu: float, eps: float, s: float, i1: float, i2: float, coupling: float,
                   gait: str, cell=cnn_cell) -> tuple[np.ndarray, np.ndarray]:
    """W (12, 12) and b (12,) of the network x' = W y(x) + b - x, states ordered
    [x1_L1, x2_L1, x1_L2, ...]; the cells' template (A, i) is read off ``cell.derivative``."""
    A, bias = read_template(cell, mu, eps, s, i1, i2)
    theta = template(gait)
    deg = np.zeros(6)
    for a, c in EDGES:
        deg[a] += 1
        deg[c] += 1
    W = np.zeros((12, 12))
    own = A - coupling * np.eye(2)
    for a in range(6):
        W[2 * a:2 * a + 2, 2 * a:2 * a + 2] = own
    for a, c in EDGES:
        for p, q in ((a, c), (c, a)):
            W[2 * p:2 * p + 2, 2 * q:2 * q + 2] += coupling / deg[p] * _rotation(-2 * np.pi * (theta[p] - theta[q]))
    return W, np.tile(bias, 6)


def derivative(x: np.ndarray, W: np.ndarray, b: np.ndarray, output=cnn_cell.output) -> np.ndarray:
    """The network's x' in cell time units, ``W y(x) + b - x``; shape (12,).

    ``y = output`` is the cells' output function (that of :mod:`~mmb_lite.control.cnn_cell`
    unless another cell's is given).
    """
    return W @ output(x) + b - x


@dataclass(frozen=True)
class LockedCycle:
    """The network's limit cycle, measured on leg L1's cell (:func:`characterise`)."""

    period: float               #: T_cell, in cell time units
    swing_fraction: float       #: fraction of the period with x1 > 0
    centre: np.ndarray          #: (2,) mean of L1's (x1, x2) over one period
    angles: np.ndarray          #: (m,) unwrapped angle of L1's state about the centre ...
    phases: np.ndarray          #: (m,) ... and the time since swing onset there / period


SETTLE, RECORD, H = 150.0, 60.0, 0.02
""":func:`characterise`: cell time units settled, then recorded, in RK4 steps of ``H``."""

SETTLED = {
    "tripod": (-1.360533493047728, -1.2640803122702147, 0.2986957548882748, 1.7605436230434435,
               -1.3605334930448376, -1.2640803122734026, 0.29869575488999567, 1.7605436230431053,
               -1.3605334930462833, -1.2640803122718083, 0.2986957548865542, 1.7605436230437825),
    "ripple": (-0.6697078962826055, 1.5796698404597938, -2.065000735027176, -0.3059348832472883,
               1.0258942920976382, -1.0062163116677543, -0.6632563502078352, -1.7329645301172216,
               0.9791860542566612, 1.1439254456542378, -2.177525698403359, 0.9203532487810451),
    "wave": (0.08807525796994187, 1.7630720693073676, -1.5963333626358072, 1.2060470818408981,
             -2.3549848154802104, 0.3590540024450924, -1.575613748250636, -0.9396405391097972,
             -0.14423181945688676, -1.7303257401028855, 1.4357812501043192, -0.31357738638530236),
}
"""Where :func:`settle` takes the built-in cell's network at the default parameters, per
gait: :data:`LOCKED_CYCLES` is recorded from there. ``tests/test_cpg.py`` settles afresh
and compares."""


def start_state() -> np.ndarray:
    """The network state :func:`characterise` settles from (also :meth:`CNNCPG.reset`'s)."""
    return np.tile([0.1, 0.0], 6) + 0.01 * np.arange(12)


def settle(f, x0: np.ndarray | None = None) -> np.ndarray:
    """The state ``SETTLE`` time units of RK4 on ``f`` after ``x0`` (default :func:`start_state`)."""
    return rk4_trajectory(f, start_state() if x0 is None else x0, H, int(SETTLE / H))[-1]


def measure(mu: float, eps: float, s: float, i1: float, i2: float, coupling: float,
            gait: str, cell=cnn_cell, x0: np.ndarray | None = None) -> LockedCycle | None:
    """The locked cycle of the network of ``cell`` s, measured; None when it has no limit cycle.

    RK4 (50 steps per time unit) on :func:`derivative` with the cell's output: settle
    for ``SETTLE`` time units from :func:`start_state` (:func:`settle`; or start the record
    at ``x0``, a settled state), then record ``RECORD``; the cycle is locked when the
    record swings by more than 0.5 with at least three upward zero crossings of L1's x1 and
    its last three periods agree within 2 %.
    """
    W, b = network_matrix(mu, eps, s, i1, i2, coupling, gait, cell)
    output = cell.output

    def f(x: np.ndarray) -> np.ndarray:
        return derivative(x, W, b, output)

    x = settle(f) if x0 is None else np.array(x0, dtype=float)
    h = H
    xs = rk4_trajectory(f, x, h, int(RECORD / h))[1:]      # the states after each step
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
    return LockedCycle(period, float(np.mean(seg[:, 0] > 0)), centre, angles, t)


LOCKED_CYCLES = Path(__file__).with_name("locked_cycles.npz")
"""What :func:`measure` gives the built-in cell's network at the default parameters from
:data:`SETTLED`, per gait: :func:`characterise` reads it instead of measuring again (some
0.1-0.3 s per gait and process, paid by every run's first CPG). ``tests/test_cpg.py``
measures afresh and compares; :func:`write_locked_cycles` rewrites it."""


def write_locked_cycles(path: Path = LOCKED_CYCLES) -> Path:
    """Measure the default network's cycle of every gait from :data:`SETTLED` and store it in ``path``."""
    arrays: dict[str, Any] = {}
    mu, eps, s, i1, i2, coupling = _defaults()
    for gait in GAITS:
        cycle = measure(mu, eps, s, i1, i2, coupling, gait, x0=np.array(SETTLED[gait]))
        assert cycle is not None
        for name in ("period", "swing_fraction", "centre", "angles", "phases"):
            arrays[f"{gait}.{name}"] = np.asarray(getattr(cycle, name), dtype=float)
    np.savez(path, **arrays)
    return path


def _stored_cycle(gait: str) -> LockedCycle:
    with np.load(LOCKED_CYCLES, allow_pickle=False) as z:
        period, swing, centre, angles, phases = (z[f"{gait}.{n}"] for n in
                                                 ("period", "swing_fraction", "centre", "angles", "phases"))
    return LockedCycle(float(period), float(swing), centre, angles, phases)


@lru_cache(maxsize=64)
def characterise(mu: float, eps: float, s: float, i1: float, i2: float, coupling: float,
                 gait: str, cell=cnn_cell) -> LockedCycle | None:
    """The locked cycle of the network of ``cell`` s (:func:`measure`), or None when it has
    no limit cycle; for the built-in cell at the default parameters, the cycle stored in
    :data:`LOCKED_CYCLES` (what :func:`measure` gives from :data:`SETTLED`). Cached: the
    arrays are read-only and shared."""
    if cell is cnn_cell and (mu, eps, s, i1, i2, coupling) == _defaults():
        cycle: LockedCycle | None = _stored_cycle(gait)
    else:
        cycle = measure(mu, eps, s, i1, i2, coupling, gait, cell)
    if cycle is not None:
        for a in (cycle.centre, cycle.angles, cycle.phases):
            a.flags.writeable = False           # cached and shared
    return cycle


class CNNCPG:
    """Six coupled CNN cells producing a hexapod gait (``mmb_lite.cpg`` plugin ``cnn``).

    Construct as ``CNNCPG(gait=..., cycle_s=..., **PARAMS)``; ``cell=module`` builds it
    from another cell than :mod:`~mmb_lite.control.cnn_cell` (a module or object with
    ``output`` and ``derivative``, see :mod:`~mmb_lite.control.cell_template`), and
    :meth:`with_cell` makes a plugin class of such CPGs. Switch gaits at run time with
    :meth:`set_gait`; the network re-locks in a few cycles. ``x`` is the network state
    (12,); assign a new array to move it (it is never changed in place).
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
    CELL = cnn_cell         #: the cell this class builds its CPGs from (:meth:`with_cell`)

    def __init__(self, gait: str = "tripod", cycle_s: float = 2 / 3, cell=None, **params):
        p = with_defaults(self.PARAMS, params, "CNNCPG")
        self.cell = self.CELL if cell is None else cell
        self.cell_params = {k: p[k] for k in CELL_PARAMS}
        self.coupling = p["coupling"]
        self.cycle_s = float(cycle_s)
        self.steps_per_cycle = int(p["steps_per_cycle"])
        self.integrator = p["integrator"]
        self.dt = self.cycle_s / self.steps_per_cycle
        self.check_params({**self.cell_params, "coupling": self.coupling, "gait": gait,
                           "integrator": self.integrator}, self.cell)
        self.set_gait(gait)
        self.reset()

    @classmethod
    def with_cell(cls, cell) -> type[CNNCPG]:
        """A plugin class like this one whose CPGs are built from ``cell``.

        A registry builds a plugin from a scenario's parameters alone; register this class
        (e.g. as the entry point ``cnn`` of a :class:`~mmb_lite.plugins.Registry`) to run
        a scenario on ``cell`` without changing the scenario.
        """
        return type(f"{cls.__name__}_{getattr(cell, '__name__', type(cell).__name__)}", (cls,),
                    {"CELL": cell, "__module__": cls.__module__,
                     "__doc__": f"Six coupled cells of {describe(cell)} producing a hexapod gait."})

    @classmethod
    def check_params(cls, params: dict, cell=None) -> None:
        """Raise ValueError when the parameters give no limit cycle (no rhythm, no walk),
        or when ``cell`` (default :attr:`CELL`) cannot be used as the integrator asks."""
        cell = cls.CELL if cell is None else cell
        values = {k: params[k] for k in CELL_PARAMS}
        shown = ", ".join(f"{k} = {v:g}" for k, v in values.items())
        read_template(cell, *values.values())          # raises if the cell is not of the CNN form
        if params.get("integrator", "exact") == "exact" and output_pieces(cell) is None:
            kinks = ", ".join(f"{k:g}" for k in getattr(cell, "KINKS", cnn_cell.KINKS))
            raise ValueError(f"the output of cell {describe(cell)} is not piece-wise linear with kinks at "
                             f"{kinks}, so the exact integrator cannot step it: use integrator = \"rk4\" "
                             "(or give the cell its KINKS)")
        if not lone_cell_oscillates(cell, *values.values()):
            raise ValueError(f"a lone cell with {shown} has no limit cycle: it settles to an "
                             "equilibrium and the robot would never walk")
        if _locked_cycle(cell, values, params["coupling"], params.get("gait", "tripod")) is None:
            raise ValueError(f"the coupled network ({shown}, coupling = {params['coupling']:g}) "
                             "does not oscillate: the robot would never walk")

    def set_gait(self, gait: str) -> None:
        """Use the phase template of ``gait`` from now on (the state is kept)."""
        if gait not in GAITS:
            raise ValueError(f"unknown gait {gait!r} (gaits: {', '.join(GAITS)})")
        cycle = _locked_cycle(self.cell, self.cell_params, self.coupling, gait)
        if cycle is None:
            self.check_params({**self.cell_params, "coupling": self.coupling, "gait": gait,
                               "integrator": self.integrator}, self.cell)
            raise ValueError("the CPG network does not oscillate")
        self.gait = gait
        self.locked = cycle
        self.swing_fraction = cycle.swing_fraction
        self.tau = cycle.period / self.cycle_s
        p = self.cell_params
        self.W, self.b = network_matrix(p["mu"], p["eps"], p["s"], p["i1"], p["i2"], self.coupling, gait, self.cell)
        self.exact: PiecewiseAffine | None = None     #: the exact integrator (None with rk4)
        if self.integrator == "exact":
            pieces = output_pieces(self.cell)
            assert pieces is not None                 # refused when the CPG was made
            self.exact = PiecewiseAffine(self.W, self.b, self.tau, pieces)
        # _phase_at's table: the cycle's centre for every cell, its first angle, angles from the first, phases
        self._phase_table = (np.tile(cycle.centre, 6), cycle.angles[0], cycle.angles - cycle.angles[0], cycle.phases)

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Start from a random state drawn from ``rng`` (a fixed one if None)."""
        if rng is None:
            self.x = start_state()
        else:
            self.x = rng.uniform(-1.5, 1.5, 12)
        self.time = 0.0

    # -- dynamics ---------------------------------------------------------------------
    def step(self, x: np.ndarray, h: float) -> np.ndarray:
        """The state ``h`` seconds after ``x`` (one step of the chosen integrator)."""
        exact = self.exact
        if exact is not None:
            return exact.step(x, h)
        return rk4_step(lambda z: derivative(z, self.W, self.b, self.cell.output), x, self.tau * h)

    def trajectory(self, x: np.ndarray, h: float, n: int) -> list[np.ndarray]:
        """The ``n`` states after ``x``, each :meth:`step` ``h`` after the one before (the
        exact integrator takes them in one loop: :meth:`PiecewiseAffine.trajectory
        <mmb_lite.control.integrate.PiecewiseAffine.trajectory>`)."""
        exact = self.exact
        if exact is not None:
            return exact.trajectory(x, h, n)
        states = []
        for _ in range(n):
            x = self.step(x, h)
            states.append(x)
        return states

    def advance(self, duration: float) -> None:
        """Integrate for ``duration`` seconds in equal steps of about ``dt``."""
        n, h = fixed_steps(duration, self.dt)
        self.x = self.trajectory(self.x, h, n)[-1]        # n >= 1
        self.time += duration

    # -- read-out ---------------------------------------------------------------------
    def readout(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each leg's phase in [0, 1) (0 at swing onset) and swing (x1 > 0) at state ``x``;
        shapes (12,) in, (6,) and (6,) out."""
        return self._phase_at(x), x[0::2] > 0.0

    def readouts(self, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`readout` of each state of a stack ``xs`` (k, 12) at once: phases (k, 6),
        swings (k, 6), row for row the same numbers."""
        return self._phase_at(xs), xs[..., 0::2] > 0.0

    def _phase_at(self, x: np.ndarray) -> np.ndarray:
        """Each leg's phase at state(s) ``x`` (..., 12), shape (..., 6): the angle of its
        cell's state about the locked cycle's centre c, from the cycle's first angle a_0,
        looked up in the cycle's table of (angle - a_0, phase)::

            phase_i = interp((atan2(x2_i - c2, x1_i - c1) - a_0) mod 2 pi, angles - a_0, phases)
        """
        centres, first, angles, phases = self._phase_table
        st = x - centres                    # x.reshape(6, 2) - centre, as one flat subtraction
        angle = (np.arctan2(st[..., 1::2], st[..., 0::2]) - first) % _TWO_PI
        return np.interp(angle, angles, phases, right=0.0)

    def phase(self) -> np.ndarray:
        """Each leg's phase in [0, 1), 0 at swing onset; shape (6,)."""
        return self._phase_at(self.x)

    def swing(self) -> np.ndarray:
        """True for legs in swing (x1 > 0); shape (6,)."""
        return self.x[0::2] > 0.0

    @property
    def state(self) -> np.ndarray:
        """Cell states, shape (6, 2): column 0 is x1, column 1 is x2."""
        return self.x.reshape(6, 2)

    def outputs(self) -> np.ndarray:
        """Cell outputs y, shape (6, 2)."""
        return self.cell.output(self.state)


def _defaults() -> tuple:
    """(mu, eps, s, i1, i2, coupling) by default (:attr:`CNNCPG.PARAMS`): what :data:`SETTLED` is for."""
    default = {p.name: p.default for p in CNNCPG.PARAMS}
    return tuple(default[k] for k in (*CELL_PARAMS, "coupling"))


def _locked_cycle(cell, values: dict, coupling: float, gait: str) -> LockedCycle | None:
    """:func:`characterise` of these cell parameters (one call form, so one cache entry)."""
    return characterise(*(values[k] for k in CELL_PARAMS), coupling, gait, cell)
