"""Periodic, C2-continuous least-squares cubic splines for one-stride recordings (seed 004 §3.3).

A stride recorded once does not end where it starts; repeated as is, the reference jumps at every
wrap, its velocity more so (seed Fig. 8). The seed fits piecewise cubics (eq. 3.10-3.11) with
continuity of value, slope and curvature at every knot (3.12) and at the wrap (3.13), minimising
the squared error at the data points (3.14), with one extra knot closing the cycle.

That constrained problem is solved here in its reduced form: the periodic cubic B-splines on the
same knots span exactly the cubics satisfying (3.12)-(3.13), so the equality constraints are
built into the basis and (3.14) becomes an ordinary least-squares problem. With a knot at every
data point (the seed's choice, the default) it interpolates the data; with fewer knots it
smooths. The result repeats with continuous position, velocity and acceleration, all analytic.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BSpline

from ..errors import BadInput

__all__ = ["PeriodicSpline", "fit_periodic"]


class PeriodicSpline:
    """A periodic cubic spline of period ``period``: ``spline(t)`` and derivatives for any t."""

    def __init__(self, spline: BSpline, period: float, origin: float):
        self.period, self.origin = float(period), float(origin)
        self._f = spline
        self._d1 = spline.derivative(1)
        self._d2 = spline.derivative(2)

    def __call__(self, t, nu: int = 0):
        f = (self._f, self._d1, self._d2)[nu] if nu <= 2 else self._f.derivative(nu)
        return f(t)

    def position(self, t):
        return self._f(t)

    def velocity(self, t):
        return self._d1(t)

    def acceleration(self, t):
        return self._d2(t)

    def pva(self, t: float) -> tuple[float, float, float]:
        """Position, velocity, acceleration at one time, as floats (per control tick)."""
        return float(self._f(t)), float(self._d1(t)), float(self._d2(t))

    def sample(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``n`` evenly spaced samples over one period from the origin: (times, values)."""
        t = self.origin + np.arange(n) * self.period / n
        return t, self._f(t)


def fit_periodic(t, y, period: float | None = None, knots: int | np.ndarray | None = None) -> PeriodicSpline:
    """Fit a periodic C2 cubic spline to samples ``y(t)`` of one cycle.

    ``period``: the cycle length [s]; default ``t[-1] - t[0]`` plus one sample interval (the
    seed's additional knot: the sample after the last is the first of the next cycle).
    ``knots``: None puts a knot at every distinct sample phase (interpolation, the seed's fit);
    an int gives that many evenly spaced knots (least-squares smoothing); an array gives the knot
    phases in [t[0], t[0] + period).
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape or t.size < 4:
        raise BadInput("fit_periodic needs matching 1-D time and value arrays of at least 4 samples")
    if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(y)):
        raise BadInput("fit_periodic: times must increase strictly and values be finite")
    origin = float(t[0])
    if period is None:
        period = float(t[-1] - t[0] + np.median(np.diff(t)))
    period = float(period)
    if not period > 0 or t[-1] - origin > period + 1e-9:
        raise BadInput(f"fit_periodic: period {period} must be > 0 and cover the samples")
    if knots is None:
        tau = np.unique(np.round(origin + np.mod(t - origin, period), 12))
    elif np.isscalar(knots):
        tau = origin + np.arange(int(knots)) * period / int(knots)
    else:
        tau = np.sort(np.asarray(knots, dtype=float))
    m = tau.size
    if m < 4:
        raise BadInput("fit_periodic needs at least 4 knots per period")
    k = 3
    phase = tau[0] + np.mod(t - tau[0], period)  # every sample inside the base interval
    # Extended knot vector: the base interval [tau_0, tau_0 + T] plus k periodic knots on each side.
    ext = np.concatenate([tau[-k:] - period, tau, tau[: k + 1] + period])
    design = BSpline.design_matrix(phase, ext, k).toarray()  # (n, m + k)
    folded = design[:, :m].copy()
    folded[:, :k] += design[:, m:m + k]  # periodic: coefficient j+m is coefficient j
    coef, *_ = np.linalg.lstsq(folded, y, rcond=None)
    spline = BSpline(ext, np.concatenate([coef, coef[:k]]), k, extrapolate="periodic")
    return PeriodicSpline(spline, period, origin)
