"""Gait events from a vertical ground reaction force, and normalisation to the gait cycle.

Heel strike: the vertical GRF rises through ``threshold``; toe-off: it falls through it. Contacts
shorter than ``min_contact`` and gaps shorter than ``min_gap`` are merged away (force-plate noise,
a bouncing heel). A gait cycle runs from one heel strike to the next of the same foot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BadInput

__all__ = ["GaitEvents", "detect_events", "first_cycle", "normalise", "percent_grid"]


@dataclass(frozen=True)
class GaitEvents:
    heel_strikes: np.ndarray  # [s]
    toe_offs: np.ndarray  # [s]

    def stances(self) -> list[tuple[float, float]]:
        """Complete stance phases as (heel strike, its toe-off) [s]."""
        out = []
        for a in self.heel_strikes:
            after = self.toe_offs[self.toe_offs > a]
            if after.size:
                out.append((float(a), float(after[0])))
        return out

    def cycles(self) -> list[tuple[float, float, float]]:
        """Full cycles as (heel strike, toe-off inside it, next heel strike) [s]."""
        out = []
        for a, b in zip(self.heel_strikes[:-1], self.heel_strikes[1:]):
            inside = self.toe_offs[(self.toe_offs > a) & (self.toe_offs < b)]
            if inside.size:
                out.append((float(a), float(inside[0]), float(b)))
        return out


def _crossing_time(t: np.ndarray, f: np.ndarray, i: int, threshold: float) -> float:
    """Linear interpolation of the threshold crossing between samples i-1 and i."""
    f0, f1 = f[i - 1], f[i]
    if f1 == f0:
        return float(t[i])
    return float(t[i - 1] + (threshold - f0) / (f1 - f0) * (t[i] - t[i - 1]))


def detect_events(t: np.ndarray, fz: np.ndarray, threshold: float = 20.0, min_contact: float = 0.1,
                  min_gap: float = 0.05) -> GaitEvents:
    """Heel strikes and toe-offs [s] from vertical GRF ``fz`` [N] sampled at times ``t`` [s]."""
    t, fz = np.asarray(t, dtype=float), np.asarray(fz, dtype=float)
    if t.shape != fz.shape or t.size < 3:
        raise BadInput("detect_events needs matching time and force arrays of at least 3 samples")
    on = fz > threshold
    rise = np.flatnonzero(on[1:] & ~on[:-1]) + 1
    fall = np.flatnonzero(~on[1:] & on[:-1]) + 1
    starts = [_crossing_time(t, fz, i, threshold) for i in rise]
    ends = [_crossing_time(t, fz, i, threshold) for i in fall]
    # intervals of contact [start, end]; a recording that starts in contact has no heel strike there
    intervals: list[list[float]] = []
    ends_iter = iter(sorted(ends))
    end = next(ends_iter, None)
    for s in sorted(starts):
        while end is not None and end <= s:
            end = next(ends_iter, None)
        intervals.append([s, end if end is not None else np.inf])
    merged: list[list[float]] = []
    for iv in intervals:  # close short gaps (a bouncing heel)
        if merged and iv[0] - merged[-1][1] < min_gap:
            merged[-1][1] = iv[1]
        else:
            merged.append(iv)
    merged = [iv for iv in merged if iv[1] - iv[0] >= min_contact]
    hs = np.array([iv[0] for iv in merged])
    to = np.array([iv[1] for iv in merged if np.isfinite(iv[1])])
    return GaitEvents(hs, to)


def first_cycle(t: np.ndarray, fz: np.ndarray, threshold: float = 20.0, *, what: str = "GRF") -> tuple[float, float, float]:
    """(heel strike, toe-off, next heel strike) of the first full cycle; BadInput if there is none."""
    cycles = detect_events(t, fz, threshold).cycles()
    if not cycles:
        raise BadInput(f"{what}: no full gait cycle (two heel strikes of the same foot with a toe-off "
                       f"between, vertical force through {threshold} N)")
    return cycles[0]


def percent_grid(n: int = 101) -> np.ndarray:
    return np.linspace(0.0, 100.0, n)


def normalise(t: np.ndarray, x: np.ndarray, start: float, stop: float, n: int = 101) -> tuple[np.ndarray, np.ndarray]:
    """Resample ``x(t)`` over [start, stop] onto 0..100 % of the cycle (``n`` points, linear)."""
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    if not stop > start:
        raise BadInput(f"normalise: cycle end {stop} must be after its start {start}")
    if t[0] > start + 1e-9 or t[-1] < stop - 1e-9:
        raise BadInput(f"normalise: samples cover [{t[0]:.4f}, {t[-1]:.4f}] s, not the cycle [{start:.4f}, {stop:.4f}] s")
    pct = percent_grid(n)
    return pct, np.interp(start + pct / 100.0 * (stop - start), t, x)
