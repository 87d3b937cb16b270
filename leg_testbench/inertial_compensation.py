"""Compensation of the inertial pitch-moment artifact of an instrumented treadmill (seed 002 §2.2).

Accelerating a treadmill belt accelerates its rollers, motor and belt loop; their angular momentum
shows up in the force plates as a pitch moment (Fig. 2.3) that inverse dynamics would take for a
joint moment. The seed predicts it from the belt acceleration with a linear second-order
discrete-time model (eq. 2.1), calibrated on a trial without a person on the belt:

    M_i = θ1 M_{i-1} + θ2 M_{i-2} + θ3 a_i + θ4 a_{i-1} + θ5 a_{i-2}

Processing, as in the seed (and its published code, csu-hmc/pitch-moment-compensation):

* belt speed and pitch moment low-pass filtered, 2nd-order Butterworth, 6 Hz (:func:`preprocess`).
  The seed's code filters causally (MATLAB ``filter``); that is the default here
  (``zero_phase=False``), with the filter state started at the first sample and the first second
  dropped, as the seed's code drops its first 100 samples. The processing is offline, so
  ``zero_phase=True`` (``filtfilt``, 1 s dropped at both ends) is offered too: both signals pass the
  same linear filter, so the model's form holds either way;
* belt acceleration from the filtered speed by central differences (``numpy.gradient``) with the
  nominal sample interval: the data are treated as uniform 100 Hz samples, whatever the jitter of
  their timestamps (:func:`load_trial`);
* θ by least squares on the calibration trial (eq. 2.2). ``method="output_error"`` (default, the
  seed's: the error between the measured moment and the model *simulated* from the acceleration
  alone, minimised by ``scipy.optimize.least_squares``, started from the equation-error solution)
  or ``"equation_error"`` (linear least squares on the one-step-ahead prediction, which uses the
  measured past moments; exact for noise-free ARX data);
* compensation (eq. 2.3): the model simulated forward from the trial's acceleration (zero initial
  state, as the seed's ``simulate.m``), subtracted from the trial's filtered moment;
* statistics as the seed's ``calculate_statistics.m``: RMS of the moment before and after (not
  de-meaned), reduction in %, and R² = 1 − Σ(compensated²) / Σ(uncompensated − mean)².

The seed's own figures (Table 2.1, trial 2 compensated with trial 1's model): R² 72.08 % and
96.75 %, RMS 2.77 → 1.46 N·m (1.2 m/s) and 11.51 → 2.07 N·m (2.0 m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import optimize, signal

from .errors import BadInput
from .gait.io import is_number

__all__ = ["Trial", "load_trial", "preprocess", "ArxModel", "fit_arx", "Statistics", "statistics",
           "Compensation", "calibrate_and_apply", "SEED_RESULTS"]

RATE_HZ = 100.0
CUTOFF_HZ = 6.0
TRIM_S = 1.0
MAX_POLE = 0.995  # output-error fits keep their poles inside this radius (time constant >= 2 s at 100 Hz)
# seed Table 2.1 and §2.3: speed [m/s] -> (R² %, RMS before, RMS after [N·m], reduction %)
SEED_RESULTS = {1.2: (72.08, 2.77, 1.46, 47.37), 2.0: (96.75, 11.51, 2.07, 81.98)}


# ------------------------------------------------------------------------------------------------
# Data
# ------------------------------------------------------------------------------------------------

@dataclass
class Trial:
    """A treadmill trial as uniform samples: pitch moment [N·m] and belt speed [m/s] at ``rate_hz``."""

    moment: np.ndarray
    speed: np.ndarray
    rate_hz: float = RATE_HZ
    name: str = ""
    timestamps: np.ndarray | None = None  # as recorded, for reference only

    def __post_init__(self):
        self.moment = np.asarray(self.moment, dtype=float)
        self.speed = np.asarray(self.speed, dtype=float)
        if self.moment.ndim != 1 or self.moment.shape != self.speed.shape:
            raise BadInput(f"trial {self.name!r}: moment and speed must be 1-D and equally long, "
                           f"got {self.moment.shape} and {self.speed.shape}")
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise BadInput(f"trial {self.name!r}: rate_hz must be > 0, got {self.rate_hz}")
        if not (np.isfinite(self.moment).all() and np.isfinite(self.speed).all()):
            raise BadInput(f"trial {self.name!r}: moment and speed must be finite")

    @property
    def duration(self) -> float:
        return self.moment.size / self.rate_hz

    def part(self, start: float, stop: float) -> "Trial":
        """The samples in [start, stop) seconds (sample index / rate), e.g. a held-back part."""
        i, j = int(round(start * self.rate_hz)), int(round(stop * self.rate_hz))
        ts = self.timestamps[i:j] if self.timestamps is not None else None
        return Trial(self.moment[i:j], self.speed[i:j], self.rate_hz, f"{self.name}[{start:g}:{stop:g} s]", ts)


_TIME, _MOMENT, _SPEED = ("time", "timestamp"), ("pitch", "moment"), ("velocity", "speed")


MAX_MOMENT_NM = 1e5  # a belt's pitch moment under a person is ~1e3 N m
MAX_SPEED_MPS = 50.0  # instrumented treadmills run up to ~25 km/h (7 m/s)

PACKAGED_TRIALS = {  # the CSU unloaded trials shipped with the package (Apache-2.0, NOTICE.md beside them)
    name: Path(__file__).resolve().parent / "data" / "treadmill_unloaded" / f"Random{name}Speed1.txt.gz"
    for name in ("Slow", "Fast")
}


def _column(header: list[str], words: tuple[str, ...], what: str, path: Path) -> int:
    lowered = [h.lower() for h in header]
    for word in words:
        hits = [i for i, h in enumerate(lowered) if word in h]
        if len(hits) == 1:
            return hits[0]
    raise BadInput(f"{path}: no unique {what} column in the header {header} "
                   f"(expected a name containing one of {list(words)})")




def load_trial(path: str | Path, rate_hz: float = RATE_HZ, min_duration: float = 10.0) -> Trial:
    """Read an unloaded-treadmill file in the format of the seed's published data
    (csu-hmc/pitch-moment-compensation): one header line naming the columns ``Timestamp (s)``,
    ``Pitch Moment (Nm)``, ``Belt Velocity (m/s)`` (tab-, comma- or space-separated; columns found by
    name), then one sample per line.

    The recorded timestamps repeat and jitter (the D-Flow software's); like the seed, the samples
    are taken as uniform at ``rate_hz`` (100 Hz). The timestamps are checked only for being a
    ~``rate_hz`` record: non-decreasing, and a mean interval within 5 % of 1/rate_hz. Anything the
    loader cannot read is a BadInput naming the file, the line and what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise BadInput(f"treadmill trial file not found: {path}")
    try:
        if path.suffix == ".gz":  # the packaged trials are gzip-compressed
            import gzip

            with gzip.open(path, "rt") as f:
                text = f.read()
        else:
            text = path.read_text()
    except (UnicodeDecodeError, OSError, EOFError):
        raise BadInput(f"{path}: not a text (or gzip-compressed text) file") from None
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if len(lines) < 2:
        raise BadInput(f"{path}: needs a header line and samples, found {len(lines)} non-empty line(s)")
    sep = "\t" if "\t" in lines[0] else ("," if "," in lines[0] else None)
    header = [h.strip() for h in lines[0].split(sep)]
    if all(is_number(h) for h in header):
        raise BadInput(f"{path}: the first line must be a header naming the columns "
                       f"(Timestamp, Pitch Moment, Belt Velocity), got numbers {header}")
    it, im, iv = (_column(header, _TIME, "timestamp", path), _column(header, _MOMENT, "pitch moment", path),
                  _column(header, _SPEED, "belt velocity", path))
    rows = np.empty((len(lines) - 1, 3))
    for k, line in enumerate(lines[1:], start=2):
        cells = line.split(sep)
        if len(cells) != len(header):
            raise BadInput(f"{path}, line {k}: {len(cells)} columns, the header has {len(header)}")
        try:
            rows[k - 2] = float(cells[it]), float(cells[im]), float(cells[iv])
        except ValueError:
            raise BadInput(f"{path}, line {k}: not a number in {line.strip()!r}") from None
    bad = ~np.isfinite(rows).all(axis=1)
    if bad.any():
        raise BadInput(f"{path}, line {int(np.flatnonzero(bad)[0]) + 2}: NaN or infinite value")
    # beyond any treadmill: a corrupt value, which would only surface as a failed fit after the run
    absurd = (np.abs(rows[:, 1]) > MAX_MOMENT_NM) | (np.abs(rows[:, 2]) > MAX_SPEED_MPS)
    if absurd.any():
        k = int(np.flatnonzero(absurd)[0])
        raise BadInput(f"{path}, line {k + 2}: pitch moment {rows[k, 1]:g} N m or belt speed {rows[k, 2]:g} m/s "
                       f"is beyond any treadmill (|moment| <= {MAX_MOMENT_NM:g} N m, |speed| <= {MAX_SPEED_MPS:g} m/s)")
    t = rows[:, 0]
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        raise BadInput(f"{path}, line {int(back[0]) + 3}: timestamp goes back ({t[back[0]]} -> {t[back[0] + 1]} s)")
    if t.size / rate_hz < min_duration:
        raise BadInput(f"{path}: {t.size} samples = {t.size / rate_hz:.1f} s at {rate_hz:g} Hz; "
                       f"at least {min_duration:g} s are needed")
    mean_dt = (t[-1] - t[0]) / (t.size - 1)
    if abs(mean_dt * rate_hz - 1.0) > 0.05:
        raise BadInput(f"{path}: mean sample interval {mean_dt * 1e3:.3f} ms is not that of a {rate_hz:g} Hz "
                       f"record ({1e3 / rate_hz:.3f} ms ± 5 %)")
    return Trial(rows[:, 1], rows[:, 2], rate_hz, path.name.removesuffix(".gz"), t)


# ------------------------------------------------------------------------------------------------
# Processing
# ------------------------------------------------------------------------------------------------

def preprocess(trial: Trial, cutoff_hz: float = CUTOFF_HZ, zero_phase: bool = False,
               trim_s: float = TRIM_S) -> tuple[np.ndarray, np.ndarray]:
    """(filtered pitch moment [N·m], belt acceleration [m/s²]) of a trial: 2nd-order Butterworth
    low-pass at ``cutoff_hz`` on moment and speed, acceleration by central differences of the
    filtered speed, ``trim_s`` dropped at the start (and at the end when zero-phase)."""
    fs = trial.rate_hz
    if not 0 < cutoff_hz < 0.5 * fs:
        raise BadInput(f"low-pass cut-off must be in (0, {0.5 * fs:g}) Hz, got {cutoff_hz}")
    b, a = signal.butter(2, cutoff_hz, fs=fs)
    if zero_phase:
        m, v = signal.filtfilt(b, a, trial.moment), signal.filtfilt(b, a, trial.speed)
    else:
        zi = signal.lfilter_zi(b, a)
        m = signal.lfilter(b, a, trial.moment, zi=zi * trial.moment[0])[0]
        v = signal.lfilter(b, a, trial.speed, zi=zi * trial.speed[0])[0]
    acc = np.gradient(v, 1.0 / fs)
    k = int(round(trim_s * fs))
    stop = m.size - k if zero_phase else m.size
    if stop - k < 10:
        raise BadInput(f"trial {trial.name!r} is too short to filter ({m.size} samples)")
    return m[k:stop], acc[k:stop]


@dataclass(frozen=True)
class ArxModel:
    """Eq. 2.1 with θ = (θ1 … θ5): M_i = θ1 M_{i-1} + θ2 M_{i-2} + θ3 a_i + θ4 a_{i-1} + θ5 a_{i-2}."""

    theta: tuple[float, float, float, float, float]

    @property
    def b(self) -> np.ndarray:
        return np.array(self.theta[2:5])

    @property
    def a(self) -> np.ndarray:
        return np.array([1.0, -self.theta[0], -self.theta[1]])

    @property
    def max_pole(self) -> float:
        """Largest pole magnitude of the model (stable below 1)."""
        return float(np.max(np.abs(np.roots(self.a))))

    @property
    def stable(self) -> bool:
        return self.max_pole < 1.0

    @property
    def static_gain(self) -> float:
        """M / a in steady state [N·m per m/s² = kg·m]: minus the effective pitch inertia."""
        t = self.theta
        return (t[2] + t[3] + t[4]) / (1.0 - t[0] - t[1])

    def simulate(self, accel: np.ndarray) -> np.ndarray:
        """The model driven by the acceleration alone, from rest (the seed's simulate.m)."""
        return signal.lfilter(self.b, self.a, np.asarray(accel, dtype=float))

    def compensate(self, moment: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """Eq. 2.3: measured minus predicted pitch moment."""
        return np.asarray(moment, dtype=float) - self.simulate(accel)


def _equation_error(moment: np.ndarray, accel: np.ndarray) -> np.ndarray:
    m, a = moment, accel
    phi = np.column_stack([m[1:-1], m[:-2], a[2:], a[1:-1], a[:-2]])
    theta, *_ = np.linalg.lstsq(phi, m[2:], rcond=None)
    return theta


def fit_arx(moment: np.ndarray, accel: np.ndarray, method: str = "output_error") -> ArxModel:
    """θ of eq. 2.1 by least squares on a calibration trial (eq. 2.2); see the module docstring."""
    moment, accel = np.asarray(moment, dtype=float), np.asarray(accel, dtype=float)
    if moment.shape != accel.shape or moment.ndim != 1 or moment.size < 10:
        raise BadInput("fit_arx needs equally long 1-D moment and acceleration, at least 10 samples")
    if method not in ("output_error", "equation_error"):
        raise BadInput(f"fit method must be 'output_error' or 'equation_error', got {method!r}")
    theta = _equation_error(moment, accel)
    model = ArxModel(tuple(float(x) for x in theta))
    if method == "equation_error":
        return model

    big = 1e6 * (float(np.max(np.abs(moment))) + 1.0)

    def residual(th: np.ndarray) -> np.ndarray:  # an unstable trial point overflows: keep it finite
        with np.errstate(over="ignore", invalid="ignore"):
            r = signal.lfilter(th[2:], [1.0, -th[0], -th[1]], accel) - moment
        return np.nan_to_num(r, nan=big, posinf=big, neginf=-big)

    # The output-error surface has local minima with a pole pair at z ~ 1 nearly cancelled by a
    # zero (a slow integrator that fits the moment's offset and drift): start from several
    # denominators and keep the best fit whose poles stay inside |z| <= MAX_POLE.
    best, best_cost = None, math.inf
    starts = [theta] if model.max_pole < 1.0 else []
    starts += [[0.0, 0.0, *theta[2:]], [0.5, 0.0, *theta[2:]], [1.0, -0.3, *theta[2:]]]
    for start in starts:
        fit = optimize.least_squares(residual, np.asarray(start, dtype=float), method="lm", xtol=1e-12, ftol=1e-12)
        candidate = ArxModel(tuple(float(x) for x in fit.x))
        if candidate.max_pole <= MAX_POLE and fit.cost < best_cost:
            best, best_cost = candidate, fit.cost
    if best is None:
        raise BadInput("no stable output-error fit of eq. 2.1 on this calibration trial; the belt is not "
                       "excited enough (try method='equation_error')")
    return best


@dataclass(frozen=True)
class Statistics:
    rms_before: float
    rms_after: float
    reduction_pct: float
    r2_pct: float


def statistics(uncompensated: np.ndarray, compensated: np.ndarray) -> Statistics:
    """The seed's calculate_statistics.m: RMS before/after, % reduction, R² in %."""
    u, c = np.asarray(uncompensated, dtype=float), np.asarray(compensated, dtype=float)
    before, after = float(np.sqrt(np.mean(u * u))), float(np.sqrt(np.mean(c * c)))
    spread = float(np.sum((u - u.mean()) ** 2))
    r2 = 1.0 - float(np.sum(c * c)) / spread if spread > 0 else math.nan  # nothing to explain
    reduction = 100.0 * (before - after) / before if before > 0 else math.nan
    return Statistics(before, after, reduction, 100.0 * r2)


@dataclass
class Compensation:
    """The result of calibrating on one trial and compensating another."""

    model: ArxModel
    stats: Statistics
    calibration_stats: Statistics  # the model on its own calibration trial
    moment: np.ndarray             # trial: filtered measured pitch moment [N·m]
    predicted: np.ndarray          # trial: model prediction [N·m]
    rate_hz: float
    settings: dict = field(default_factory=dict)
    reference: np.ndarray | None = None  # trial: filtered true pitch moment, when known (simulation)

    @property
    def compensated(self) -> np.ndarray:
        return self.moment - self.predicted

    @property
    def error_before(self) -> np.ndarray:
        """What the statistics are of: the moment minus the truth (the truth is 0 on an unloaded trial)."""
        return self.moment if self.reference is None else self.moment - self.reference

    @property
    def error_after(self) -> np.ndarray:
        return self.error_before - self.predicted

    def metrics(self) -> dict[str, float]:
        s = self.stats
        return {"rms_before_nm": s.rms_before, "rms_after_nm": s.rms_after, "reduction_pct": s.reduction_pct,
                "r2_pct": s.r2_pct, "calibration_r2_pct": self.calibration_stats.r2_pct,
                **{f"theta{i}": v for i, v in enumerate(self.model.theta, 1)},
                "static_gain_kg_m": self.model.static_gain}


def calibrate_and_apply(calibration: Trial, trial: Trial, *, cutoff_hz: float = CUTOFF_HZ,
                        zero_phase: bool = False, method: str = "output_error",
                        reference: np.ndarray | None = None) -> Compensation:
    """Fit eq. 2.1 on ``calibration`` (unloaded) and compensate ``trial`` (eq. 2.3).

    ``reference``: the trial's true (artifact-free) pitch moment at its samples, when known (a
    simulated trial with a load on the belt); the statistics are then of the error, moment minus
    reference (filtered alike). Without it the trial is taken as unloaded: the truth is zero."""
    if calibration.rate_hz != trial.rate_hz:
        raise BadInput(f"calibration and trial sample rates differ ({calibration.rate_hz} vs {trial.rate_hz} Hz)")
    m_cal, a_cal = preprocess(calibration, cutoff_hz, zero_phase)
    model = fit_arx(m_cal, a_cal, method)
    m, acc = preprocess(trial, cutoff_hz, zero_phase)
    predicted = model.simulate(acc)
    ref = None
    if reference is not None:
        ref = preprocess(Trial(reference, trial.speed, trial.rate_hz, "reference"), cutoff_hz, zero_phase)[0]
    before = m if ref is None else m - ref
    return Compensation(model, statistics(before, before - predicted), statistics(m_cal, m_cal - model.simulate(a_cal)),
                        m, predicted, trial.rate_hz, dict(cutoff_hz=cutoff_hz, zero_phase=zero_phase, method=method),
                        ref)
