"""The human side of the Int²Bot mirror (seed 003 §II-B/C, §III-B/C, §V-B): a simulated human squat,
the RGB-D skeleton tracker that measures it, the knee-orthosis encoder, the fusion of the two and the
trajectory generator that turns the measurements into the robot's reference (q_d, q̇_d, q̈_d).

Everything here is a pure function of time, parameters and a seed, computed for the whole run at
once on the controller's time grid (the human's motion is known in advance in simulation), so the
controller only looks rows up. Angles are in the seed's convention [rad]: ψ the shank from the
downward vertical (180° upright), φ the knee (0 straight); column 0 is ψ, column 1 is φ.

Chain (one squat, rest before and after):

    human ψ, φ (minimum-jerk down, minimum-jerk up)
      -> skeleton tracker: 30 Hz frames, each showing the human ``latency`` s ago plus Gaussian noise
      -> generator (per joint): moving average over ``window`` frames -> dead band (the output holds
         until the average has moved more than ``deadband`` from it) -> clip to the robot's range
         -> critically damped 2nd-order filter (natural frequency ω) whose states are q_d, q̇_d, q̈_d
    knee only, with fusion:
      orthosis encoder (1 kHz, quantised, no latency) + a complementary filter that takes the absolute
      level from the tracker: fused = encoder + LP_τ(tracker - encoder delayed by the tracker latency)
      -> clip -> a faster critically damped filter (the fused signal is far less noisy than the
      tracker, so it needs less smoothing). The ankle reference stays tracker-only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.signal import cont2discrete, lfilter, lfilter_zi, ss2tf

KNEE_RANGE_DEG = (0.0, 110.0)  # φ rest -> deepest, seed §V-A
ANKLE_RANGE_DEG = (180.0, 125.0)  # ψ rest -> deepest
TRACKER_RATE_HZ = 30.0  # Kinect v1 skeleton stream


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """Flash & Hogan's minimum-jerk position profile on s in [0, 1] (0 -> 1, zero end velocity/acceleration)."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def onset_fraction(fraction: float) -> float:
    """Normalised time at which the minimum-jerk profile reaches ``fraction`` of its excursion."""
    return brentq(lambda s: float(minimum_jerk(np.array(s))) - fraction, 0.0, 0.5)


@dataclass(frozen=True)
class HumanSquat:
    """One squat: rest, minimum-jerk descent to the deepest pose, minimum-jerk ascent, rest.

    ``duration`` is the squat's duration *as measured* by the onset/offset criterion (``fraction`` of
    the knee excursion, the same criterion applied to the robot), so it matches the seed's Fig. 6
    durations; the profile itself lasts ``profile_duration`` = duration / (1 - 2 s_f) with s_f the
    normalised onset time of each half.
    """

    duration: float  # measured squat duration [s]
    start: float = 1.0  # rest before the squat [s]
    fraction: float = 0.05  # onset/offset criterion
    knee_deg: tuple[float, float] = KNEE_RANGE_DEG
    ankle_deg: tuple[float, float] = ANKLE_RANGE_DEG

    @property
    def profile_duration(self) -> float:
        # Each half lasts T/2 and crosses the criterion s_f T/2 from its end: measured = T (1 - s_f).
        return self.duration / (1.0 - onset_fraction(self.fraction))

    @property
    def end(self) -> float:
        return self.start + self.profile_duration

    def depth(self, t: np.ndarray) -> np.ndarray:
        """Normalised squat depth in [0, 1] at times t."""
        half = 0.5 * self.profile_duration
        u = (np.asarray(t, dtype=float) - self.start) / half
        return minimum_jerk(np.where(u <= 1.0, u, 2.0 - u))

    def angles(self, t: np.ndarray) -> np.ndarray:
        """(len(t), 2) array of [ψ, φ] in rad."""
        d = self.depth(t)
        psi = np.radians(self.ankle_deg[0] + (self.ankle_deg[1] - self.ankle_deg[0]) * d)
        phi = np.radians(self.knee_deg[0] + (self.knee_deg[1] - self.knee_deg[0]) * d)
        return np.column_stack([psi, phi])


@dataclass(frozen=True)
class SkeletonTracker:
    """Kinect-like skeleton tracker: frames at ``rate`` Hz, latency, white Gaussian angle noise.

    Frame j is delivered at t_j = j / rate and shows the human at t_j - latency plus noise of
    standard deviation ``noise`` [rad] per joint, independent between frames and joints.
    """

    latency: float = 0.1  # [s]
    noise: float = math.radians(3.0)  # [rad]
    rate: float = TRACKER_RATE_HZ

    def frames(self, human: HumanSquat, horizon: float, rng: np.random.Generator,
               warmup: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """(delivery times (n,), measured [ψ, φ] (n, 2)) for frames from -warmup to ``horizon``.

        The tracker has been running for ``warmup`` s before t = 0 (the human standing still), so the
        filters downstream start in their steady state rather than on one noisy frame.
        """
        first = -int(math.ceil(warmup * self.rate - 1e-9))
        n = int(math.floor(horizon * self.rate + 1e-9)) + 1 - first
        t = (np.arange(n) + first) / self.rate
        values = human.angles(t - self.latency)
        noise = rng.standard_normal((n, 2))  # drawn even when noise = 0: the stream does not depend on it
        return t, values + self.noise * noise


def frames_on_grid(frame_t: np.ndarray, dt: float, n: int) -> np.ndarray:
    """For each grid sample i (time i dt), the index of the latest frame delivered by then."""
    grid = np.arange(n) * dt
    return np.clip(np.searchsorted(frame_t, grid + 1e-9, side="right") - 1, 0, len(frame_t) - 1)


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Causal mean of the last ``window`` samples, the first sample repeated before the start."""
    if window <= 1:
        return x.copy()
    padded = np.concatenate([np.repeat(x[:1], window - 1, axis=0), x])
    c = np.cumsum(padded, axis=0)
    c = np.concatenate([np.zeros((1,) + x.shape[1:]), c])
    return (c[window:] - c[:-window]) / window


def dead_band(x: np.ndarray, width: float, initial: np.ndarray | None = None) -> np.ndarray:
    """Hold the output (from ``initial``, default x[0]) until the input has moved more than ``width``
    away from it, then jump to the input."""
    y = x.copy()
    if width <= 0:
        return y
    held = np.array(x[0] if initial is None else initial, dtype=float)
    for j in range(len(x)):
        moved = np.abs(x[j] - held) > width
        held = np.where(moved, x[j], held)
        y[j] = held
    return y


def critically_damped(u: np.ndarray, dt: float, omega: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q̇, q̈ of q̈ = ω²(u - q) - 2ω q̇ driven by u (held over each dt), starting at rest at u[0].

    Exact (zero-order-hold) discretisation; the filter's unit-DC-gain position follows a ramp with a
    lag of 2/ω and has a non-negative impulse response (no overshoot, so a clipped input stays in range).
    """
    w = float(omega)
    A = np.array([[0.0, 1.0], [-w * w, -2.0 * w]])
    B = np.array([[0.0], [w * w]])
    C = np.array([[1.0, 0.0], [0.0, 1.0], [-w * w, -2.0 * w]])
    D = np.array([[0.0], [0.0], [w * w]])
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), dt, method="zoh")
    out = []
    for k in range(3):
        b, a = ss2tf(Ad, Bd, Cd[k:k + 1], Dd[k:k + 1])
        b = b[0]
        y, _ = lfilter(b, a, u, zi=lfilter_zi(b, a) * u[0])
        out.append(y)
    out[1][0] = out[2][0] = 0.0  # at rest: exact, not round-off
    return out[0], out[1], out[2]


@dataclass(frozen=True)
class Generator:
    """Trajectory generator for the tracker stream (see module docstring)."""

    window: int = 5  # frames in the moving average
    deadband: float = math.radians(4.0)  # [rad]
    natural_hz: float = 1.0  # critically damped filter, ω = 2π natural_hz

    def gate(self, frames: np.ndarray) -> np.ndarray:
        """Moving average then dead band, at the frame rate (the band starts on the first full average)."""
        average = moving_average(frames, self.window)
        return dead_band(average, self.deadband, initial=average[min(self.window, len(average)) - 1])


@dataclass(frozen=True)
class OrthosisEncoder:
    """Incremental encoder on the knee orthosis, zeroed at power-up with the knee at ``offset`` below."""

    counts_per_rev: int = 4096  # 1024-line quadrature encoder (estimate; the seed gives no figure)
    offset: float = 0.0  # knee angle at which the count was zeroed [rad]: the encoder reads φ - offset

    def read(self, phi: np.ndarray) -> np.ndarray:
        q = 2.0 * math.pi / self.counts_per_rev
        return np.round((phi - self.offset) / q) * q


@dataclass
class MirrorPipeline:
    """All human-side signals of one run on the control grid t = i dt (seed convention, rad)."""

    t: np.ndarray  # (n,)
    human: np.ndarray  # (n, 2) [ψ, φ] true
    tracker: np.ndarray  # (n, 2) latest tracker frame
    encoder: np.ndarray  # (n,) orthosis encoder knee reading
    fused: np.ndarray  # (n,) encoder + tracker-derived bias
    kinect: tuple[np.ndarray, np.ndarray, np.ndarray]  # reference from the tracker only: q, q̇, q̈ (n, 2)
    fused_knee: tuple[np.ndarray, np.ndarray, np.ndarray]  # knee reference from the fusion: q, q̇, q̈ (n,)

    def reference(self, fusion: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈), each (n, 2): tracker-only, or with the knee column from the fusion."""
        if not fusion:
            return self.kinect
        out = tuple(a.copy() for a in self.kinect)
        for full, knee in zip(out, self.fused_knee):
            full[:, 1] = knee
        return out


def build_pipeline(human: HumanSquat, tracker: SkeletonTracker, generator: Generator, encoder: OrthosisEncoder,
                   *, fusion_time_constant: float, fusion_natural_hz: float, dt: float, horizon: float,
                   q_low: np.ndarray, q_high: np.ndarray, rng: np.random.Generator) -> MirrorPipeline:
    """Run the whole chain for t in [0, horizon] on a grid of step dt; q_low/q_high: robot range [ψ, φ]."""
    n = int(math.floor(horizon / dt + 1e-9)) + 1
    t = np.arange(n) * dt
    human_q = human.angles(t)
    frame_t, frames = tracker.frames(human, horizon, rng, warmup=max(1.0, 2.0 * generator.window / tracker.rate))
    on_grid = frames_on_grid(frame_t, dt, n)

    # Tracker-only generator.
    gated = np.clip(generator.gate(frames), q_low, q_high)
    omega = 2.0 * math.pi * generator.natural_hz
    cols = [critically_damped(gated[on_grid, j], dt, omega) for j in range(2)]
    kinect = tuple(np.column_stack([cols[0][k], cols[1][k]]) for k in range(3))

    # Knee fusion: complementary filter at the frame rate, bias held between frames.
    enc = encoder.read(human_q[:, 1])
    enc_at_frame = np.interp(frame_t - tracker.latency, t, enc, left=enc[0])  # delay-matched encoder
    alpha = 1.0 - math.exp(-1.0 / (tracker.rate * fusion_time_constant))
    # bias_j = bias_{j-1} + α (d_j - bias_{j-1}), bias_{-1} = 0 (prior: the encoder's zero is right)
    bias = lfilter([alpha], [1.0, alpha - 1.0], frames[:, 1] - enc_at_frame)
    fused = enc + bias[on_grid]
    fused_knee = critically_damped(np.clip(fused, q_low[1], q_high[1]), dt, 2.0 * math.pi * fusion_natural_hz)
    return MirrorPipeline(t, human_q, frames[on_grid], enc, fused, kinect, fused_knee)


def motion_interval(t: np.ndarray, x: np.ndarray, threshold: float) -> tuple[float, float]:
    """(start, stop) of the excursion above ``threshold`` that contains the signal's peak.

    start: the first sample of that excursion (the last upward crossing before the peak); stop: the
    first sample after it (the first return to or below the threshold after the peak). On a smooth
    signal this is simply the first and last crossing; on a noisy one (the raw tracker stream) it
    ignores noise flicker across the threshold while the human stands still. NaN where the signal
    never exceeds the threshold (both) or has not come back by the end (stop).
    """
    x = np.asarray(x)
    peak = int(np.argmax(x))
    if not x[peak] > threshold:
        return math.nan, math.nan
    below_before = np.flatnonzero(x[:peak] <= threshold)
    first = int(below_before[-1]) + 1 if below_before.size else 0
    below_after = np.flatnonzero(x[peak:] <= threshold)
    stop = float(t[peak + int(below_after[0])]) if below_after.size else math.nan
    return float(t[first]), stop
