"""Random belt-speed perturbations for an instrumented treadmill (seed 002 §2.1, Fig. 2.1).

The seed's Simulink generator, step by step, at ``rate`` = 100 Hz:

1. discrete Gaussian white-noise belt acceleration ``a_k ~ N(0, variance)``;
2. saturated at ±``max_accel`` = 15 m/s² (the treadmill's maximum belt acceleration);
3. integrated to a speed deviation (discrete forward-Euler integrator, ``u_k = u_{k-1} + a_{k-1} dt``);
4. high-pass filtered by a 2nd-order Butterworth filter (``scipy.signal.butter``, causal, as the
   Simulink block) with cut-off ``cutoff_hz`` to remove the integrator's drift;
5. the mean speed added, and the result limited to [``v_min``, ``v_max``] = [0, 3.6] m/s.

The seed adjusted the variance and the cut-off "manually until acceptable standard deviations were
obtained": 0.06, 0.12 and 0.21 m/s at 0.8, 1.2 and 1.6 m/s (:data:`SEED_TARGETS`). One standard
deviation cannot fix two knobs, so :func:`calibrate` keeps the cut-off fixed and finds the
variance. The default cut-off is :data:`SEED_CUTOFF_HZ` = 0.2069 Hz, the only cut-off the seed
states (§2.2: the calibration trials were made "using the same MATLAB Simulink method").

Calibration is exact, not a seeded search: steps 1–4 are a linear filter of i.i.d. noise, so the
stationary variance of the speed is ``Var(sat(a)) · dt² · Σ h_k²`` with ``h`` the impulse response
of integrator + high-pass, and the variance of a Gaussian clipped at ±c is known in closed form.
:func:`calibrate` root-finds (``scipy.optimize.brentq``) the variance whose expected speed standard
deviation is the target. The 0–3.6 m/s limit is ignored there (it is > 10 σ away at the seed's
speeds). A realisation of finite length scatters around the target (about 3 % for 8 minutes); the
tests check seeded realisations against the seed's ±10 %.

:class:`RandomSpeed` is a treadmill speed profile (``v(t)`` and ``.sample(t)``, linear between the
100 Hz samples, held after the last one) for :class:`leg_testbench.treadmill.Treadmill`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, signal, special

from .errors import BadInput

__all__ = ["SEED_TARGETS", "SEED_CUTOFF_HZ", "PerturbationSettings", "generate", "expected_std",
           "calibrate", "RandomSpeed", "random_speed"]

RATE_HZ = 100.0          # seed §2.1: signals sampled at 100 Hz
MAX_ACCEL = 15.0         # m/s², seed §2.1 saturation block
V_MIN, V_MAX = 0.0, 3.6  # m/s, seed §2.1 limits
SEED_CUTOFF_HZ = 0.2069  # Hz, seed §2.2 ("0.2069 Hz passband edge frequency")
SEED_TARGETS = {0.8: 0.06, 1.2: 0.12, 1.6: 0.21}  # mean speed [m/s] -> speed SD [m/s], seed §2.1


@dataclass(frozen=True)
class PerturbationSettings:
    """Knobs of the generator (SI units)."""

    mean_speed: float
    variance: float                   # of the white-noise acceleration [m²/s⁴]
    cutoff_hz: float = SEED_CUTOFF_HZ
    rate_hz: float = RATE_HZ
    max_accel: float = MAX_ACCEL
    v_min: float = V_MIN
    v_max: float = V_MAX

    def __post_init__(self):
        for name in ("mean_speed", "variance", "cutoff_hz", "rate_hz", "max_accel", "v_min", "v_max"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise BadInput(f"perturbation {name} must be finite, got {value}")
        if self.variance < 0 or self.rate_hz <= 0 or self.max_accel <= 0:
            raise BadInput("perturbation variance must be >= 0, rate_hz and max_accel > 0")
        if not 0 < self.cutoff_hz < 0.5 * self.rate_hz:
            raise BadInput(f"perturbation cutoff_hz must be in (0, {0.5 * self.rate_hz}) Hz, got {self.cutoff_hz}")
        if not self.v_min <= self.mean_speed <= self.v_max:
            raise BadInput(f"perturbation mean_speed {self.mean_speed} m/s outside [{self.v_min}, {self.v_max}]")


def _highpass(s: PerturbationSettings) -> tuple[np.ndarray, np.ndarray]:
    return signal.butter(2, s.cutoff_hz, btype="highpass", fs=s.rate_hz)


def generate(s: PerturbationSettings, duration: float, seed: int | np.random.Generator = 0) -> np.ndarray:
    """Belt speed samples [m/s] at ``s.rate_hz``, ``round(duration * rate) + 1`` of them, from t = 0
    (where the speed equals the mean: integrator and filter start at rest)."""
    if not (math.isfinite(duration) and duration > 0):
        raise BadInput(f"perturbation duration must be > 0 s, got {duration}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    n = int(round(duration * s.rate_hz)) + 1
    dt = 1.0 / s.rate_hz
    accel = np.clip(rng.normal(0.0, math.sqrt(s.variance), n), -s.max_accel, s.max_accel)
    deviation = np.concatenate(([0.0], np.cumsum(accel[:-1]) * dt))  # forward-Euler integrator
    b, a = _highpass(s)
    return np.clip(s.mean_speed + signal.lfilter(b, a, deviation), s.v_min, s.v_max)


def _clipped_variance(variance: float, c: float) -> float:
    """Var(clip(X, -c, c)) for X ~ N(0, variance)."""
    if variance <= 0:
        return 0.0
    sd = math.sqrt(variance)
    z = c / sd
    inside = special.erf(z / math.sqrt(2.0))
    tail = special.erfc(z / math.sqrt(2.0))  # P(|X| > c)
    pdf = math.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)
    return variance * (inside - 2.0 * z * pdf) + c * c * tail


def _gain(s: PerturbationSettings) -> float:
    """dt² Σ h_k² for integrator (a -> u) followed by the high-pass filter."""
    b, a = _highpass(s)
    n = int(40 * s.rate_hz / s.cutoff_hz)  # the response has decayed by e^-80 by then
    step = np.full(n, 1.0 / s.rate_hz)
    step[0] = 0.0  # the integrator's response to a unit acceleration sample at k = 0
    h = signal.lfilter(b, a, step)
    return float(np.sum(h * h))


def expected_std(s: PerturbationSettings) -> float:
    """Stationary standard deviation of the speed [m/s] (before the 0–3.6 m/s limit)."""
    return math.sqrt(_clipped_variance(s.variance, s.max_accel) * _gain(s))


def calibrate(mean_speed: float, target_std: float, cutoff_hz: float = SEED_CUTOFF_HZ,
              rate_hz: float = RATE_HZ, max_accel: float = MAX_ACCEL) -> PerturbationSettings:
    """Settings whose expected speed standard deviation is ``target_std`` [m/s] at the given cut-off:
    the acceleration variance by a root find on :func:`expected_std`. BadInput when the target is out
    of reach (the saturation caps the variance of the acceleration at ``max_accel²``)."""
    if not (math.isfinite(target_std) and target_std > 0):
        raise BadInput(f"perturbation target standard deviation must be > 0 m/s, got {target_std}")
    base = PerturbationSettings(mean_speed, 1.0, cutoff_hz, rate_hz, max_accel)
    gain = _gain(base)
    reach = max_accel * math.sqrt(gain)  # all-saturated (bang-bang) limit
    if target_std >= reach:
        raise BadInput(f"a speed SD of {target_std} m/s needs more than the ±{max_accel} m/s² saturation allows "
                       f"at a {cutoff_hz} Hz cut-off (at most {reach:.3f} m/s); lower the cut-off")

    def excess(log_var: float) -> float:
        return math.log(math.sqrt(_clipped_variance(math.exp(log_var), max_accel) * gain) / target_std)

    lo = math.log(target_std**2 / gain)  # the unsaturated answer; saturation only raises it
    hi = lo + 1.0
    while excess(hi) < 0:
        hi += 2.0
    log_var = optimize.brentq(excess, lo - 1e-9, hi, xtol=1e-12)
    return PerturbationSettings(mean_speed, math.exp(log_var), cutoff_hz, rate_hz, max_accel)


class RandomSpeed:
    """A treadmill speed profile from generated samples: linear between samples, held outside."""

    __slots__ = ("settings", "seed", "samples", "rate", "_n", "_list")

    def __init__(self, settings: PerturbationSettings, duration: float, seed: int = 0):
        self.settings = settings
        self.seed = int(seed)
        self.samples = generate(settings, duration, self.seed)
        self.rate = settings.rate_hz
        self._n = self.samples.size
        self._list = self.samples.tolist()  # Python floats: cheap to evaluate every physics step

    def __call__(self, t: float) -> float:
        x = t * self.rate
        if x <= 0.0:
            return self._list[0]
        i = int(x)
        if i >= self._n - 1:
            return self._list[-1]
        f = x - i
        return self._list[i] + f * (self._list[i + 1] - self._list[i])

    def sample(self, t) -> np.ndarray:
        grid = np.arange(self._n) / self.rate
        return np.interp(t, grid, self.samples)

    def __repr__(self) -> str:
        s = self.settings
        return (f"RandomSpeed(mean={s.mean_speed}, variance={s.variance:.4g}, cutoff_hz={s.cutoff_hz}, "
                f"n={self._n}, seed={self.seed})")


def random_speed(mean_speed: float, std: float | None = None, duration: float = 480.0, seed: int = 0,
                 cutoff_hz: float = SEED_CUTOFF_HZ) -> RandomSpeed:
    """The seed's perturbation profile at ``mean_speed`` with speed SD ``std`` (default: the seed's
    target at 0.8/1.2/1.6 m/s, else ±10 % of the mean speed as the seed intended)."""
    if std is None:
        std = SEED_TARGETS.get(float(mean_speed), 0.1 * float(mean_speed))
    return RandomSpeed(calibrate(mean_speed, std, cutoff_hz), duration, seed)
