"""Gait phase templates shared by every CPG plugin.

A template gives, for each leg in :data:`mmb_lite.robot.LEGS` order
(L1 L2 L3 R1 R2 R3), the *lag* of its swing onset behind the cycle's reference, as a
fraction of the cycle. A leg with lag 0.25 lifts a quarter cycle after the reference.
"""

from __future__ import annotations

import numpy as np

GAITS: dict[str, tuple[float, ...]] = {
    # {L1, R2, L3} in antiphase with {R1, L2, R3}
    "tripod": (0.0, 0.5, 0.0, 0.5, 0.0, 0.5),
    # back-to-front waves on each side, contralateral legs half a cycle apart
    "ripple": (2 / 3, 1 / 3, 0.0, 1 / 6, 5 / 6, 1 / 2),
    # one leg at a time: L3 L2 L1 R3 R2 R1
    "wave": (2 / 6, 1 / 6, 0.0, 5 / 6, 4 / 6, 3 / 6),
}

EDGES = ((0, 1), (1, 2), (3, 4), (4, 5), (0, 3), (1, 4), (2, 5))
"""Coupled leg pairs: L1-L2, L2-L3, R1-R2, R2-R3 and the three left-right pairs."""


def template(gait: str) -> np.ndarray:
    """The lags of ``gait``, shape (6,)."""
    return np.array(GAITS[gait], dtype=float)


def relative_lags(lags: np.ndarray, reference: int = 0) -> np.ndarray:
    """Lags relative to leg ``reference``, wrapped to [0, 1)."""
    return (np.asarray(lags) - lags[reference]) % 1.0


def lag_error(measured: np.ndarray, gait: str) -> np.ndarray:
    """Per-leg distance (in cycles, in [0, 0.5]) between measured lags and the template."""
    d = relative_lags(measured) - relative_lags(template(gait))
    return np.abs((d + 0.5) % 1.0 - 0.5)


def measure_lags(times: np.ndarray, swing: np.ndarray) -> tuple[float, np.ndarray]:
    """Period and per-leg lags from a record of swing states.

    Parameters
    ----------
    times : (T,) array of sample times
    swing : (T, 6) bool array, True while a leg is in swing

    Returns the mean period between the reference leg's last swing onsets and the lag of
    every leg's next swing onset behind the reference's second-to-last one, in cycles.
    """
    onsets = []
    for leg in range(swing.shape[1]):
        idx = np.flatnonzero(~swing[:-1, leg] & swing[1:, leg]) + 1
        onsets.append(times[idx])
    ref = onsets[0]
    if len(ref) < 3:
        raise ValueError("fewer than three swing onsets of the reference leg: no rhythm")
    period = float(np.mean(np.diff(ref[-3:])))
    t0 = ref[-2]
    lags = np.empty(swing.shape[1])
    for leg, t in enumerate(onsets):
        later = t[t >= t0 - 1e-12]
        lags[leg] = ((later[0] - t0) / period) % 1.0 if len(later) else np.nan
    return period, lags


def lag_history(times: np.ndarray, swing: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every cycle's lags, from a record of swing states.

    A cycle runs from one swing onset of the reference leg (L1) to its next; its lags are each
    leg's first swing onset at or after the cycle's start, as a fraction of that cycle.

    Returns ``(starts, lags)``: the start time of every complete cycle, shape (n,), and its
    lags, shape (n, 6) (NaN for a leg with no onset left in the record).
    """
    onsets = [times[np.flatnonzero(~swing[:-1, leg] & swing[1:, leg]) + 1] for leg in range(swing.shape[1])]
    ref = onsets[0]
    lags = np.full((max(len(ref) - 1, 0), swing.shape[1]), np.nan)
    for i, (t0, t1) in enumerate(zip(ref[:-1], ref[1:])):
        for leg, t in enumerate(onsets):
            later = t[t >= t0 - 1e-12]
            if len(later):
                lags[i, leg] = ((later[0] - t0) / (t1 - t0)) % 1.0
    return ref[:-1], lags


def relock_cycles(times: np.ndarray, swing: np.ndarray, gait: str, since: float, until: float,
                  tol: float = 0.03) -> float:
    """Cycles from ``since`` (a switch to ``gait``) until every later cycle before ``until``
    matches the template within ``tol`` of a cycle (:func:`lag_error`); ``inf`` if none does.

    Only the record before ``until`` counts, and only complete cycles (:func:`lag_history`)
    started at or after ``since``: the count is the number of those up to and including the
    first of the run of matching cycles that lasts to ``until``.
    """
    before = times < until                              # the record up to the next switch
    starts, lags = lag_history(times[before], swing[before])
    keep = (starts >= since) & ~np.isnan(lags).any(axis=1)
    ok = np.array([lag_error(x, gait).max() < tol for x in lags[keep]], dtype=bool)
    if not ok.size or not ok[-1]:
        return float("inf")
    bad = np.flatnonzero(~ok)
    return float(bad[-1] + 2 if bad.size else 1)
