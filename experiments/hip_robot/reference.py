"""The hip robot's gait reference (protocol): the periodic stage references of seed §3.3 at every
control tick, with the GRF-shaping modifications of §4.5 (zero-offsets and the stance-phase Fourier
delta-displacement, eq. 4.2), and the protocol input that hands them to the stage controller
(``controllers/hip_robot_tracking.py``) as entries of ``y``.

The reference is precomputed at every control tick (the run's length is known: ``p["duration_s"]``)
in the seed's coordinates: the vertical stage as the ballscrew angle [rad], > 0 lowering the hip
(experiments.hip_robot.rig.to_seed_vertical), the rotary stage as the thigh angle [rad].

Timeline: run time t = 0 is cycle time τ0 = start_phase x period (mid-swing: the foot starts
clear of the belt); cycle time τ = τ0 + t; stride n = floor(τ / period), so stride 0 is the partial
lead-in and stride n >= 1 runs from heel strike n of the reference.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from leg_testbench.control import SignalInfo
from leg_testbench.gait import GaitCycle, load_cycle
from leg_testbench.rig import Param

from .rig import LEAD_M

M_TO_RAD = 2.0 * math.pi / LEAD_M  # ballscrew radians per metre of carriage travel
N_FOURIER = 6  # Table X: M = 6, a0 = 0

REFERENCE_PARAMS = (
    Param("reference", "", "", "kinematics file (.mot/.sto/.csv: pelvis_ty, hip_flexion_r, knee_angle_r); "
          "empty: the built-in stride"),
    Param("reference_grf", "", "", "OpenSim GRF .mot recorded with the reference (ground_force_vx/vy)"),
    Param("spline_knots", 0, "", "knots of the periodic spline per stride; 0: one per sample (seed §3.3)", 0, 10000),
    Param("start_phase", 0.75, "", "cycle fraction at t = 0 (mid-swing: foot clear of the belt)", 0.0, 0.99),
    Param("centre_drop", 0.17, "m", "centre of oscillation: carriage drop below the top switch "
          "(used when calibrate_centre is off)", 0.0, 0.3048),
    Param("thigh_bias", 0.0, "rad", "zero-offset of the thigh reference (§4.5.1)", -0.5, 0.5),
    Param("vertical_bias", 0.0, "rad", "zero-offset of the vertical reference, ballscrew rad, > 0 lowers (§4.5.1)",
          -50.0, 50.0),
    *(Param(f"delta_a{k}", 0.0, "rad", f"Fourier cosine coefficient a{k} of the stance delta-displacement "
            "(eq. 4.2, ballscrew rad, > 0 lowers)", -10.0, 10.0) for k in range(1, N_FOURIER + 1)),
    Param("delta_from_stride", 1, "", "first stride that gets the delta-displacement", 0, 1000),
    Param("vertical_rate_limit", 0.3, "m/s", "rate limit on the vertical reference (§3.4 rate transition block; "
          "estimate)", 0.001, 10.0),
)


def reference_cycle(p: Mapping) -> GaitCycle:
    knots = p["spline_knots"] or None
    cycle = load_cycle(p["reference"] or None, p["reference_grf"] or None)
    if knots is not None:  # refit on the requested knots (the cycle's own samples, same period)
        from leg_testbench.gait import fit_periodic

        t = np.linspace(0.0, cycle.period, 400, endpoint=False)
        cycle = GaitCycle(cycle.period, cycle.toe_off, *(fit_periodic(t, s(t), cycle.period, knots)
                                                         for s in (cycle.thigh, cycle.vertical, cycle.knee)),
                          cycle.grf_time, cycle.grf_fx, cycle.grf_fy, cycle.source)
    return cycle


def fourier_delta(tau_stance: np.ndarray, duration: float, coefficients: Sequence[float]) -> tuple[np.ndarray, ...]:
    """Eq. 4.2 with a0 = 0 over the stance window [0, duration): u = Σ a_k cos(kπτ/duration), and
    its first two time derivatives. Reconstruction: the seed's cos(2πkt/T) "with T half of the
    control duration" reads as the half-range cosine series of an even function on [-T, T], i.e.
    period 2 x stance; so the argument is kπτ/stance. Zero outside stance."""
    u = np.zeros_like(tau_stance)
    ud = np.zeros_like(tau_stance)
    udd = np.zeros_like(tau_stance)
    inside = (tau_stance >= 0.0) & (tau_stance < duration)
    x = tau_stance[inside]
    for k, a in enumerate(coefficients, start=1):
        if a == 0.0:
            continue
        w = k * math.pi / duration
        u[inside] += a * np.cos(w * x)
        ud[inside] += -a * w * np.sin(w * x)
        udd[inside] += -a * w * w * np.cos(w * x)
    return u, ud, udd


@dataclass
class ReferenceTable:
    """Reference at every control tick k (t = k x period): seed coordinates."""

    period: float
    t: np.ndarray
    tau: np.ndarray  # cycle time (unwrapped) [s]
    vertical: tuple[np.ndarray, np.ndarray, np.ndarray]  # ballscrew rad, > 0 lowers
    thigh: tuple[np.ndarray, np.ndarray, np.ndarray]  # rad
    cycle: GaitCycle


def build_reference(cycle: GaitCycle, p: Mapping, duration: float, period: float) -> ReferenceTable:
    n = int(math.floor(duration / period + 1e-9)) + 2
    t = np.arange(n) * period
    tau = p["start_phase"] * cycle.period + t
    phase = np.mod(tau, cycle.period)
    # seed vertical coordinate: ballscrew rad below the top switch, > 0 lowers the hip
    v = M_TO_RAD * (p["centre_drop"] - cycle.vertical(phase)) + p["vertical_bias"]
    vd = -M_TO_RAD * cycle.vertical(phase, 1)
    vdd = -M_TO_RAD * cycle.vertical(phase, 2)
    coefficients = [p[f"delta_a{k}"] for k in range(1, N_FOURIER + 1)]
    if any(c != 0.0 for c in coefficients):
        stride = np.floor(tau / cycle.period)
        du, dud, dudd = fourier_delta(phase, cycle.toe_off, coefficients)
        on = stride >= p["delta_from_stride"]
        v, vd, vdd = v + du * on, vd + dud * on, vdd + dudd * on
        v, vd, vdd = _rate_limit(v, vd, vdd, p["vertical_rate_limit"] * M_TO_RAD, period)
    th = cycle.thigh(phase) + p["thigh_bias"]
    thd, thdd = cycle.thigh(phase, 1), cycle.thigh(phase, 2)
    return ReferenceTable(period, t, tau, (v, vd, vdd), (th, thd, thdd), cycle)


def _rate_limit(r: np.ndarray, rd: np.ndarray, rdd: np.ndarray, rate: float, period: float):
    """§3.4's rate transition block: the reference moves at most ``rate`` [rad/s]. Where it
    limits, the derivatives are the limiter's (±rate, 0)."""
    step = rate * period
    if not (np.abs(np.diff(r)) > step).any():
        return r, rd, rdd
    out, od, odd = r.copy(), rd.copy(), rdd.copy()
    for k in range(1, r.size):
        delta = r[k] - out[k - 1]
        if delta > step or delta < -step:
            out[k] = out[k - 1] + math.copysign(step, delta)
            od[k], odd[k] = math.copysign(rate, delta), 0.0
    return out, od, odd


# The protocol's inputs to the stage controller: the reference at each control tick.
REFERENCE_INPUTS = (
    SignalInfo("reference/vertical", "rad", description="vertical stage reference: ballscrew angle below the top "
               "limit switch, > 0 lowers the hip (seed y1 = -(2π/lead) x slide position; lead: constant lead_m)"),
    SignalInfo("reference/vertical_velocity", "rad/s", description="time derivative of reference/vertical"),
    SignalInfo("reference/vertical_acceleration", "rad/s^2", description="second time derivative of "
               "reference/vertical"),
    SignalInfo("reference/thigh", "rad", description="rotary stage reference: thigh angle, flexion > 0"),
    SignalInfo("reference/thigh_velocity", "rad/s", description="time derivative of reference/thigh"),
    SignalInfo("reference/thigh_acceleration", "rad/s^2", description="second time derivative of reference/thigh"),
)


class ReferenceInput:
    """The reference table as a protocol input: at time t the row of tick k = round(t / period)
    (the last row past the table's end), whatever the period of the controller that reads it."""

    infos = REFERENCE_INPUTS

    def __init__(self, table: ReferenceTable):
        self.table = table
        self._period = table.period
        self._rows = np.ascontiguousarray(np.column_stack(table.vertical + table.thigh))
        self._n = len(table.t)

    def read(self, t: float, data, out: np.ndarray) -> None:
        k = int(t / self._period + 0.5)
        if k >= self._n:
            k = self._n - 1
        out[:] = self._rows[k]

    def compiled(self, model, data, out: np.ndarray):
        """:meth:`read` as a compiled-loop part."""
        from leg_testbench.compiled import Call

        return (Call(_table_row, (self._rows, float(self._period), out)),)


@njit(cache=True)
def _table_row(t, rows, period, out):
    """ReferenceInput.read: the row of tick round(t / period), the last past the end."""
    k = int(t / period + 0.5)
    if k >= rows.shape[0]:
        k = rows.shape[0] - 1
    for j in range(out.shape[0]):
        out[j] = rows[k, j]


def vertical_reference_m(vertical_rad: np.ndarray) -> np.ndarray:
    """A trace's ``reference/vertical`` [ballscrew rad, > 0 lowers] in the slide's natural coordinate [m]."""
    return -vertical_rad / M_TO_RAD
