"""Chemical fields (``mmb_lite.fields`` plugins): intensity as a function of position.

Every field is called with positions ``field(x, y)`` (arrays or floats, metres) and
returns intensities of the same shape; ``field.scale`` is the intensity the behaviour's
inputs are divided by (the peak), so Motor Map inputs lie in about [0, 1] whatever the
units. Choose units that keep intensities away from 1 near the target if the reward set
has both r and 1/r (there r = 1/r and the two units cannot be told apart).
"""

from __future__ import annotations

import math

import numpy as np

from ..params import REQUIRED, Param, with_defaults

_CENTER = Param("center", float, REQUIRED, "source position (m)", low=-1e4, high=1e4, shape=2)
_PEAK = Param("peak", float, 1.0, "intensity at the source", low=0.0, high=1e6, low_open=True)


class Gaussian:
    """I = peak exp(-|p - center|^2 / (2 sigma^2)): the paper's gaussian distribution."""

    PARAMS = (_CENTER, _PEAK,
              Param("sigma", float, 1.5, "spread (m)", low=0.0, high=1e4, low_open=True))

    def __init__(self, **params):
        p = with_defaults(self.PARAMS, params, "Gaussian")
        self.center = np.asarray(p["center"], dtype=float)
        self.peak, self.sigma = float(p["peak"]), float(p["sigma"])
        self.scale = self.peak

    def __call__(self, x, y):
        d2 = (np.asarray(x) - self.center[0]) ** 2 + (np.asarray(y) - self.center[1]) ** 2
        return self.peak * np.exp(-d2 / (2.0 * self.sigma ** 2))


class Constant:
    """I = value everywhere: a chemical that carries no information."""

    PARAMS = (Param("value", float, 0.5, "intensity everywhere", low=0.0, high=1e6, low_open=True),)

    def __init__(self, **params):
        self.value = float(with_defaults(self.PARAMS, params, "Constant")["value"])
        self.scale = self.value

    def __call__(self, x, y):
        return np.full(np.broadcast(np.asarray(x), np.asarray(y)).shape, self.value)[()]


class InverseDistance:
    """I = peak / (1 + |p - center| / length): a slowly decaying source."""

    PARAMS = (_CENTER, _PEAK,
              Param("length_m", float, 1.0, "distance at which I falls to peak/2 (m)", low=0.0, high=1e4, low_open=True))

    def __init__(self, **params):
        p = with_defaults(self.PARAMS, params, "InverseDistance")
        self.center = np.asarray(p["center"], dtype=float)
        self.peak, self.length = float(p["peak"]), float(p["length_m"])
        self.scale = self.peak

    def __call__(self, x, y):
        d = np.hypot(np.asarray(x) - self.center[0], np.asarray(y) - self.center[1])
        return self.peak / (1.0 + d / self.length)


class Plume:
    """A steady plume from a continuous source in a uniform wind.

    Slender-plume solution of advection (speed U along the wind) with cross-wind
    diffusion D: at downwind distance s and cross-wind offset n from the source::

        I = peak sqrt(s0 / (s + s0)) exp(-U n^2 / (4 D (s + s0)))      for s >= 0
        I = peak exp(U s / (2 D)) exp(-U n^2 / (4 D s0))                 upwind (s < 0)

    ``s0`` is the source's size in diffusion length (finite intensity at the source).
    Downwind the plume is a narrow, slowly decaying ridge; upwind it vanishes within a
    few D/U: a robot must find the ridge and follow it up-wind.
    """

    PARAMS = (_CENTER, _PEAK,
              Param("wind_deg", float, 0.0, "direction the wind blows toward (deg)", low=-360.0, high=360.0),
              Param("wind_speed", float, 0.5, "U (m/s)", low=0.0, high=100.0, low_open=True),
              Param("diffusivity", float, 0.05, "cross-wind diffusivity D (m^2/s)", low=0.0, high=100.0, low_open=True),
              Param("source_size_m", float, 0.3, "s0 (m)", low=0.0, high=100.0, low_open=True))

    def __init__(self, **params):
        p = with_defaults(self.PARAMS, params, "Plume")
        self.center = np.asarray(p["center"], dtype=float)
        self.peak = float(p["peak"])
        a = math.radians(p["wind_deg"])
        self.wind = np.array([math.cos(a), math.sin(a)])
        self.U, self.D, self.s0 = float(p["wind_speed"]), float(p["diffusivity"]), float(p["source_size_m"])
        self.scale = self.peak

    def __call__(self, x, y):
        dx = np.asarray(x, dtype=float) - self.center[0]
        dy = np.asarray(y, dtype=float) - self.center[1]
        s = dx * self.wind[0] + dy * self.wind[1]
        n = -dx * self.wind[1] + dy * self.wind[0]
        down = np.maximum(s, 0.0) + self.s0
        lateral = np.exp(-self.U * n * n / (4.0 * self.D * down))
        along = np.where(s >= 0, np.sqrt(self.s0 / down), np.exp(self.U * np.minimum(s, 0.0) / (2.0 * self.D)))
        return self.peak * along * lateral
