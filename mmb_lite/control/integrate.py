"""Fixed-step integrators for the CPGs: classical RK4, and exact stepping of a
piece-wise affine network.

Every CPG in mmb-lite is an ODE ``x' = f(x)`` integrated with a fixed step. Two ways to
take one step:

* :func:`rk4_step` — classical Runge-Kutta, for any ``f`` (the reference; the only RK4
  in mmb-lite; :func:`rk4_trajectory` repeats it)::

      k1 = f(x),  k2 = f(x + h/2 k1),  k3 = f(x + h/2 k2),  k4 = f(x + h k3)
      x <- x + h/6 (k1 + 2 (k2 + k3) + k4)

* :class:`PiecewiseAffine` — *exact* stepping of a network ``x' = tau (W y(x) + b - x)``
  whose output ``y`` acts elementwise and is affine between kinks (the CNN CPG's form;
  the pieces are read off the output function by :func:`affine_pieces`). Within a region
  where every state sits on one piece of ``y`` the system is affine,
  ``x' = J_r x + c_r`` (:meth:`PiecewiseAffine.field`), so one step is
  ``x <- expm(J_r h) x + gamma_r(h)`` with the propagator computed once per region and
  kept. A step that ends in another region than it began is redone as two half steps
  (``max_halvings`` times at most).

Both are pure maps ``x -> x_next`` for a given ``h``; neither changes its input.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Callable, Literal, overload

import numpy as np

Derivative = Callable[[np.ndarray], np.ndarray]

_dot = np.dot      # of a matrix and a vector: the BLAS gemv ``@`` calls (the same sums), with less dispatch


def rk4_step(f: Derivative, x: np.ndarray, h: float) -> np.ndarray:
    """One classical Runge-Kutta step of ``x' = f(x)`` of size ``h``."""
    k1 = f(x)
    k2 = f(x + (0.5 * h) * k1)
    k3 = f(x + (0.5 * h) * k2)
    k4 = f(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


def rk4_trajectory(f: Derivative, x0: np.ndarray, h: float, n: int) -> np.ndarray:
    """``x0`` and the states after each of ``n`` :func:`rk4_step` s; shape ``(n + 1, *x0.shape)``.

    ``f`` sees the whole state, so a batch of starts (shape (m, d)) is integrated together
    when ``f`` is vectorised over the leading axis.
    """
    x = np.array(x0, dtype=float)
    out = np.empty((n + 1, *x.shape))
    out[0] = x
    for k in range(1, n + 1):
        out[k] = x = rk4_step(f, x, h)
    return out


def fixed_steps(duration: float, dt: float) -> tuple[int, float]:
    """Split ``duration`` into ``n`` equal steps of about ``dt``; ``(n, h)``.

    ``h`` is rounded to 12 decimals so that the same duration always gives the very same
    float (it is a cache key of :class:`PiecewiseAffine` and of the orbit replay).
    """
    n = max(1, int(round(duration / dt)))
    return n, round(duration / n, 12)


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


@dataclass(frozen=True)
class AffinePieces:
    """A continuous piece-wise affine function of one variable, as its pieces.

    ``f(x) = slopes[r] x + offsets[r]`` in region ``r = searchsorted(kinks, x)``: region 0
    is ``x <= kinks[0]``, region ``r`` is ``kinks[r-1] < x <= kinks[r]``, the last region
    ``x > kinks[-1]``. Shapes: kinks (m,), slopes and offsets (m + 1,).
    """

    kinks: np.ndarray
    slopes: np.ndarray
    offsets: np.ndarray


def affine_pieces(f: Callable[[np.ndarray], np.ndarray], kinks, rtol: float = 1e-12) -> AffinePieces | None:
    """The pieces of the elementwise function ``f`` between ``kinks``, read off its values.

    In each region the piece is the line through ``f`` at two points of the region
    (a quarter and three quarters of the way across an inner region; one and two
    widths beyond the outer kinks), so for the CNN output ``y = 0.5(|x+1| - |x-1|)`` the
    slopes 0, 1, 0 and offsets -1, 0, 1 come out exactly. ``f`` is then evaluated at
    17 more points of every region, out to 100 widths beyond the outer kinks: if it
    leaves its piece anywhere by more than ``rtol`` (relative), ``f`` is not affine
    between these kinks and the answer is None.
    """
    k = np.array(sorted(float(v) for v in kinks))
    width = max(1.0, float(k[-1] - k[0])) if len(k) else 1.0
    bounds = [-np.inf, *k, np.inf]
    slopes, offsets, checks = [], [], []
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        if np.isfinite(lo) and np.isfinite(hi):
            a, b = lo + 0.25 * (hi - lo), lo + 0.75 * (hi - lo)
            inside = lo + (hi - lo) * np.linspace(0.0, 1.0, 17)
        elif np.isfinite(hi):                      # left of every kink
            a, b = hi - 2.0 * width, hi - width
            inside = hi - width * np.geomspace(1e-3, 100.0, 17)
        elif np.isfinite(lo):                      # right of every kink
            a, b = lo + width, lo + 2.0 * width
            inside = lo + width * np.geomspace(1e-3, 100.0, 17)
        else:                                      # no kinks: one piece
            a, b = -0.5, 0.5
            inside = np.linspace(-100.0, 100.0, 17)
        fa, fb = np.asarray(f(np.array([a, b])), dtype=float)
        slope = (fb - fa) / (b - a)
        offset = fa - slope * a
        slopes.append(slope)
        offsets.append(offset)
        checks.append((inside, slope, offset))
    for inside, slope, offset in checks:
        got = np.asarray(f(inside), dtype=float)
        want = slope * inside + offset
        if got.shape != inside.shape or not np.all(np.abs(got - want) <= rtol * (1.0 + np.abs(want) + np.abs(inside))):
            return None
    return AffinePieces(k, np.array(slopes), np.array(offsets))


Propagators = dict[float, dict[bytes, tuple[np.ndarray, np.ndarray]]]
"""Per step ``h``, per region: ``(Phi, gamma)`` (:meth:`PiecewiseAffine.propagator`)."""

_SHARED: OrderedDict[bytes, Propagators] = OrderedDict()
_SHARED_SYSTEMS = 16


def _shared_propagators(W: np.ndarray, b: np.ndarray, tau: float, pieces: AffinePieces) -> Propagators:
    """The propagator cache of the system ``(W, b, tau, pieces)``, one per process.

    A propagator depends on nothing but the system, the step and the region, so every
    network of the same system (each run of a scenario builds its own CPG) shares the
    matrix exponentials the first one computed: the same arrays, so the same steps bit for
    bit. The last ``_SHARED_SYSTEMS`` systems used are kept (and per system and step at
    most the ``kept_regions`` of :class:`PiecewiseAffine`).
    """
    key = b"|".join(np.ascontiguousarray(a, dtype=float).tobytes()
                    for a in (W, b, np.array([tau]), pieces.kinks, pieces.slopes, pieces.offsets))
    key += str(np.shape(W)).encode()
    found = _SHARED.get(key)
    if found is None:
        found = _SHARED[key] = {}
        while len(_SHARED) > _SHARED_SYSTEMS:
            _SHARED.popitem(last=False)
    else:
        _SHARED.move_to_end(key)
    return found


class PiecewiseAffine:
    """Exact steps of ``x' = tau (W y(x) + b - x)`` with ``y`` given by its ``pieces``
    (:class:`AffinePieces`, applied to each state); shapes: W (n, n), b (n,).

    ``step(x, h)`` is the map and ``trajectory(x, h, n)`` the states of ``n`` such steps;
    propagators are cached per (h, region) and shared by every network of the same system
    in the process (:func:`_shared_propagators`), so runs that step by the same ``h``
    compute each region's matrix exponential once. A step is then one region look-up of
    ``x`` (in a trajectory: where the step before ended), one matrix-vector product and
    one region look-up of the result; a step that crosses into another region adds two
    half steps. That is :meth:`region`, :meth:`propagator` and the halving rule of the
    module docstring with the look-ups hoisted out of the recursion
    (``tests/test_cpg.py`` checks both against the rule written plainly, bit for bit).
    """

    def __init__(self, W: np.ndarray, b: np.ndarray, tau: float, pieces: AffinePieces,
                 max_halvings: int = 1, kept_regions: int = 20_000):
        self.W, self.b, self.tau = W, b, tau
        self.pieces = pieces
        self.max_halvings = max_halvings
        self.kept_regions = kept_regions       # per step, some 1.6 kB each: a study's worker runs hundreds of runs
        self._propagators = _shared_propagators(W, b, tau, pieces)
        self._levels: dict[float, tuple[tuple[float, dict], ...]] = {}   # h -> (h / 2^d, its propagators) per depth d

    def region(self, x: np.ndarray) -> bytes:
        """Per state the index of its piece of ``y`` (:class:`AffinePieces`), as bytes."""
        return self.pieces.kinks.searchsorted(x).tobytes()

    def field(self, region: bytes) -> tuple[np.ndarray, np.ndarray]:
        """``(J, c)`` with ``x' = J x + c`` inside ``region``: ``y(x) = S x + o`` there
        (S, o the pieces' slopes and offsets), so ``J = tau (W S - I)``, ``c = tau (W o + b)``."""
        r = np.frombuffer(region, dtype=np.intp)
        slope, offset = self.pieces.slopes[r], self.pieces.offsets[r]
        n = len(r)
        return self.tau * (self.W * slope[None, :] - np.eye(n)), self.tau * (self.W @ offset + self.b)

    def propagator(self, region: bytes, h: float) -> tuple[np.ndarray, np.ndarray]:
        """``(Phi, gamma)`` with ``x(t + h) = Phi x(t) + gamma`` inside ``region``."""
        by_region = self._propagators.get(h)
        if by_region is None:
            by_region = self._propagators[h] = {}
        hit = by_region.get(region)
        if hit is None:
            J, c = self.field(region)
            n = len(c)
            augmented = np.zeros((n + 1, n + 1))
            augmented[:n, :n] = J
            augmented[:n, n] = c
            E = expm(augmented * h)
            phi, gamma = np.ascontiguousarray(E[:n, :n]), E[:n, n].copy()
            phi.flags.writeable = gamma.flags.writeable = False      # shared by every network like this one
            hit = (phi, gamma)
            if len(by_region) < self.kept_regions:        # beyond: computed, not kept (the same bits)
                by_region[region] = hit
        return hit

    def kept(self, h: float) -> int:
        """How many regions' propagators for step ``h`` this system keeps (in this process)."""
        return len(self._propagators.get(h, {}))

    def step(self, x: np.ndarray, h: float) -> np.ndarray:
        """The state one exact step of ``h`` after ``x``."""
        return self.trajectory(x, h, 1)[0]

    def trajectory(self, x: np.ndarray, h: float, n: int) -> list[np.ndarray]:
        """The ``n`` states after ``x``, each :meth:`step` ``h`` after the one before (each
        step starts in the region where the one before ended, so it is looked up once)."""
        levels = self._levels.get(h)
        if levels is None:
            levels = self._levels_of(h)
        search = self.pieces.kinks.searchsorted
        region = search(x).tobytes()
        h0, by_region = levels[0]
        halving = self.max_halvings > 0
        states: list[np.ndarray] = []
        append = states.append
        for _ in range(n):
            hit = by_region.get(region)
            phi, gamma = self.propagator(region, h0) if hit is None else hit
            y = _dot(phi, x)
            y += gamma                      # phi @ x + gamma, into the product's array
            end = search(y).tobytes()
            if halving and end != region:
                y, end = self._halves(x, region, levels, 1, True)
            append(y)
            x, region = y, end
        return states

    def _levels_of(self, h: float) -> tuple[tuple[float, dict], ...]:
        """Per halving depth d its step ``h / 2^d`` (each the half of the one before) and
        that step's propagators (the dictionaries :meth:`propagator` fills)."""
        levels: list[tuple[float, dict]] = []
        hd = h
        for _ in range(self.max_halvings + 1):
            levels.append((hd, self._propagators.setdefault(hd, {})))
            hd = 0.5 * hd
        self._levels[h] = frozen = tuple(levels)
        return frozen

    @overload
    def _halves(self, x: np.ndarray, region: bytes, levels: tuple, depth: int,
                end_wanted: Literal[True]) -> tuple[np.ndarray, bytes]: ...

    @overload
    def _halves(self, x: np.ndarray, region: bytes, levels: tuple, depth: int,
                end_wanted: bool) -> tuple[np.ndarray, bytes | None]: ...

    def _halves(self, x: np.ndarray, region: bytes, levels: tuple, depth: int,
                end_wanted: bool) -> tuple[np.ndarray, bytes | None]:
        """The two half steps that redo a step at ``depth - 1`` which left ``region``: from
        ``x``, then from where the first ends, with the step and propagators of ``levels`` at
        ``depth``; either is halved again while ``depth < max_halvings`` and it leaves its
        region. The end state and its region (None unless ``end_wanted``: it is looked up
        only to decide on halving, or for the caller)."""
        search = self.pieces.kinks.searchsorted
        hd, by_region = levels[depth]
        deeper = depth < self.max_halvings
        end: bytes | None
        for half in (0, 1):
            hit = by_region.get(region)
            phi, gamma = self.propagator(region, hd) if hit is None else hit
            y = _dot(phi, x)
            y += gamma
            if deeper:
                end = search(y).tobytes()
                if end != region:
                    y, end = self._halves(x, region, levels, depth + 1, half == 0 or end_wanted)
            else:
                end = search(y).tobytes() if half == 0 or end_wanted else None
            x, region = y, end          # type: ignore[assignment]  # bytes before the second half: the first's end is always looked up
        return x, region
