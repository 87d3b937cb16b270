"""A gait cycle as a hip robot's reference: thigh angle, vertical hip displacement, knee angle and
the ground reaction force, one stride from heel strike, repeated periodically.

Sources: the built-in cycle (``leg_testbench/data/normal_walking_*.mot``, one stride of OpenSim's
subject01, cited in the files' headers), or a user's files:

* kinematics (OpenSim ``.mot``/``.sto`` or CSV with a header): ``pelvis_ty`` [m], ``hip_flexion_r``
  and ``knee_angle_r`` [deg as OpenSim writes them; a .mot with ``inDegrees=no`` is in rad], and
  optionally ``pelvis_tilt``. The thigh's angle in the lab frame, which the robot's rotary stage
  sets, is ``hip_flexion_r + pelvis_tilt`` (both rotations about the same sagittal axis in
  OpenSim); without ``pelvis_tilt`` it is the hip flexion. Knee flexion is taken positive: OpenSim
  models differ in sign (gait2354/gait10dof: flexion < 0), so the sign making the cycle's mean
  flexion positive is used.
* GRF (an OpenSim GRF ``.mot``): ``ground_force_vx`` (forward), ``ground_force_vy`` (vertical) [N].
  The first full cycle (heel strike, toe-off, next heel strike, vertical force through 20 N) is
  cut from both files, which share a time axis. Without a GRF file the kinematics file must hold
  one cycle from heel strike, and the built-in GRF is time-normalised onto it.

Positions, velocities and accelerations come analytically from periodic C2 splines (§3.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import BadInput
from .events import first_cycle
from .io import Table, load_table
from .spline import PeriodicSpline, fit_periodic

__all__ = ["GaitCycle", "load_cycle", "builtin_cycle", "shank_force", "DATA_DIR"]

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
BUILTIN_KINEMATICS = DATA_DIR / "normal_walking_ik.mot"
BUILTIN_GRF = DATA_DIR / "normal_walking_grf.mot"
KINEMATIC_COLUMNS = ("pelvis_ty", "hip_flexion_r", "knee_angle_r")
GRF_COLUMNS = ("ground_force_vx", "ground_force_vy")
HEEL_STRIKE_THRESHOLD_N = 20.0


def shank_force(fx, fy, thigh, knee):
    """Force along the lower shank from the GRF, seed eq. 2.7-2.8: F_a = Fx cos θ + Fy sin θ with
    θ = h - k + π/2 (h thigh angle, k knee flexion [rad]); standing straight, F_a = Fy."""
    theta = np.asarray(thigh) - np.asarray(knee) + 0.5 * math.pi
    return np.asarray(fx) * np.cos(theta) + np.asarray(fy) * np.sin(theta)


@dataclass(frozen=True)
class GaitCycle:
    """One stride from heel strike (cycle time τ in [0, period)), periodic."""

    period: float  # stride time [s]
    toe_off: float  # cycle time of toe-off [s]
    thigh: PeriodicSpline  # thigh angle, flexion > 0 [rad]
    vertical: PeriodicSpline  # hip height minus its cycle mean [m], up > 0
    knee: PeriodicSpline  # knee flexion > 0 [rad]
    grf_time: np.ndarray  # cycle times of the GRF samples [s]
    grf_fx: np.ndarray  # forward GRF [N]
    grf_fy: np.ndarray  # vertical GRF [N]
    source: str = ""

    def fx(self, tau):
        return np.interp(np.mod(tau, self.period), self.grf_time, self.grf_fx, period=self.period)

    def fy(self, tau):
        return np.interp(np.mod(tau, self.period), self.grf_time, self.grf_fy, period=self.period)

    def shank_force(self, tau):
        """Reference force along the lower shank, eq. 2.7 ("GRF" in the seed from §2.6 on) [N]."""
        tau = np.asarray(tau, dtype=float)
        return shank_force(self.fx(tau), self.fy(tau), self.thigh(tau), self.knee(tau))

    def in_stance(self, tau):
        return np.mod(tau, self.period) < self.toe_off

    @property
    def stance_fraction(self) -> float:
        return self.toe_off / self.period


def _angle(table: Table, name: str) -> np.ndarray:
    x = table.column(name)
    return x if table.in_degrees is False else np.radians(x)


def _kinematics(table: Table, t0: float, period: float) -> tuple[PeriodicSpline, PeriodicSpline, PeriodicSpline]:
    table.require(KINEMATIC_COLUMNS)
    keep = (table.time >= t0 - 1e-9) & (table.time < t0 + period - 1e-9)
    if keep.sum() < 8:
        raise BadInput(f"{table.path}: fewer than 8 kinematic samples in the gait cycle "
                       f"[{t0:.4f}, {t0 + period:.4f}) s")
    dt = float(np.median(np.diff(table.time)))
    if table.time[0] > t0 + 1.5 * dt or table.time[-1] < t0 + period - 1.5 * dt:
        raise BadInput(f"{table.path}: the kinematics (t = {table.time[0]:.3f}..{table.time[-1]:.3f} s) do not cover "
                       f"the gait cycle {t0:.3f}..{t0 + period:.3f} s")
    t = table.time[keep] - t0
    thigh = _angle(table, "hip_flexion_r")
    if "pelvis_tilt" in table:
        thigh = thigh + _angle(table, "pelvis_tilt")
    knee = _angle(table, "knee_angle_r")
    knee = -knee if np.mean(knee[keep]) < 0 else knee
    height = table.column("pelvis_ty")[keep]
    splines = [fit_periodic(t, x[keep] if x.size == keep.size else x, period=period)
               for x in (thigh, height - height.mean(), knee)]
    return splines[0], splines[1], splines[2]


def load_cycle(kinematics: str | Path | None = None, grf: str | Path | None = None) -> GaitCycle:
    """The gait cycle from a user's files (module docstring), or the built-in one with no files."""
    if kinematics is None and grf is None:
        return builtin_cycle()
    if kinematics is None:
        raise BadInput("reference_grf needs a reference (kinematics) file recorded with it")
    kin = load_table(kinematics)
    if grf is not None:
        forces = load_table(grf)
        forces.require(GRF_COLUMNS)
        hs, to, hs2 = first_cycle(forces.time, forces.column("ground_force_vy"), HEEL_STRIKE_THRESHOLD_N,
                                  what=str(grf))
        period = hs2 - hs
        thigh, vertical, knee = _kinematics(kin, hs, period)
        w = forces.window(hs, hs2)
        return GaitCycle(period, to - hs, thigh, vertical, knee, w.time - hs, w.column("ground_force_vx"),
                         w.column("ground_force_vy"), source=f"{kinematics} + {grf}")
    # One cycle from heel strike: the seed's additional knot closes it; the built-in GRF is mapped on.
    kin.require(KINEMATIC_COLUMNS)
    period = float(kin.time[-1] - kin.time[0] + np.median(np.diff(kin.time)))
    thigh, vertical, knee = _kinematics(kin, float(kin.time[0]), period)
    base = builtin_cycle()
    scale = period / base.period
    return GaitCycle(period, base.toe_off * scale, thigh, vertical, knee, base.grf_time * scale, base.grf_fx,
                     base.grf_fy, source=f"{kinematics} + built-in GRF")


_BUILTIN: GaitCycle | None = None


def builtin_cycle() -> GaitCycle:
    """The shipped stride (OpenSim subject01, first full right cycle: see the files' headers)."""
    global _BUILTIN
    if _BUILTIN is None:
        cycle = load_cycle(BUILTIN_KINEMATICS, BUILTIN_GRF)
        _BUILTIN = GaitCycle(**{**cycle.__dict__, "source": "built-in: OpenSim subject01 (Delp et al. 2007)"})
    return _BUILTIN
