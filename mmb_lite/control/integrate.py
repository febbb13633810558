"""Fixed-step integrators for the CPGs: classical RK4, and exact stepping of a
piece-wise affine network.

Every CPG in mmb-lite is an ODE ``x' = f(x)`` integrated with a fixed step. Two ways to
take one step:

* :func:`rk4_step` — classical Runge-Kutta, for any ``f`` (the reference; the only RK4
  in mmb-lite)::

      k1 = f(x),  k2 = f(x + h/2 k1),  k3 = f(x + h/2 k2),  k4 = f(x + h k3)
      x <- x + h/6 (k1 + 2 (k2 + k3) + k4)

* :class:`PiecewiseAffine` — *exact* stepping of a network
  ``x' = tau (W clip(x, -1, 1) + b - x)`` (the CNN CPG's form). Within a region where
  each state is either linear (``|x| <= 1``) or saturated at -1 or +1 the system is
  affine, ``x' = tau (A_r x + c_r)``, so one step is ``x <- expm(tau A_r h) x + gamma_r(h)``
  with the propagator computed once per region and kept. A step that ends in another
  region than it began is redone as two half steps (``max_halvings`` times at most).

Both are pure maps ``x -> x_next`` for a given ``h``; neither changes its input.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

Derivative = Callable[[np.ndarray], np.ndarray]


def rk4_step(f: Derivative, x: np.ndarray, h: float) -> np.ndarray:
    """One classical Runge-Kutta step of ``x' = f(x)`` of size ``h``."""
    k1 = f(x)
    k2 = f(x + (0.5 * h) * k1)
    k3 = f(x + (0.5 * h) * k2)
    k4 = f(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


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


class PiecewiseAffine:
    """Exact steps of ``x' = tau (W clip(x, -1, 1) + b - x)`` (shapes: W (n, n), b (n,)).

    ``step(x, h)`` is the map; propagators are cached per (h, region), so a run that
    always steps by the same ``h`` computes each region's matrix exponential once.
    """

    _EDGES = np.array([-1.0, 1.0])

    def __init__(self, W: np.ndarray, b: np.ndarray, tau: float, max_halvings: int = 1):
        self.W, self.b, self.tau = W, b, tau
        self.max_halvings = max_halvings
        self._propagators: dict[float, dict[bytes, tuple[np.ndarray, np.ndarray]]] = {}

    @classmethod
    def region(cls, x: np.ndarray) -> bytes:
        """Per state 0 (saturated at -1), 1 (linear) or 2 (saturated at +1), as bytes."""
        return cls._EDGES.searchsorted(x).tobytes()

    def propagator(self, region: bytes, h: float) -> tuple[np.ndarray, np.ndarray]:
        """``(Phi, gamma)`` with ``x(t + h) = Phi x(t) + gamma`` inside ``region``."""
        by_region = self._propagators.get(h)
        if by_region is None:
            by_region = self._propagators[h] = {}
        hit = by_region.get(region)
        if hit is None:
            r = np.frombuffer(region, dtype=np.intp)
            linear = (r == 1).astype(float)
            saturated = np.where(r == 2, 1.0, np.where(r == 0, -1.0, 0.0))
            n = len(r)
            augmented = np.zeros((n + 1, n + 1))
            augmented[:n, :n] = self.tau * (self.W * linear[None, :] - np.eye(n))
            augmented[:n, n] = self.tau * (self.W @ saturated + self.b)
            E = expm(augmented * h)
            hit = by_region[region] = (np.ascontiguousarray(E[:n, :n]), E[:n, n].copy())
        return hit

    def step(self, x: np.ndarray, h: float) -> np.ndarray:
        """The state one exact step of ``h`` after ``x``."""
        return self._step(x, h, self.region(x), 0)[0]

    def _step(self, x: np.ndarray, h: float, region: bytes, depth: int) -> tuple[np.ndarray, bytes]:
        phi, gamma = self.propagator(region, h)
        y = phi @ x + gamma
        end = self.region(y)
        if end == region or depth >= self.max_halvings:
            return y, end
        half = 0.5 * h
        y, middle = self._step(x, half, region, depth + 1)
        return self._step(y, half, middle, depth + 1)
