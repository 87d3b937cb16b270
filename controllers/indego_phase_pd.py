"""Phase-based PD control of the Indego's hip and knee, the kind of controller the device ships (seed 002
§5.2, ref. [8]: "phase-based switching between the single support, double support, and swing phases").

Pure law. The phase comes from the foot loads (FSRs under this foot, the other foot's load):

    swing           this foot unloaded
    double support  both feet loaded
    single support  this foot loaded, the other unloaded

and in each phase a joint PD pulls hip and knee to that phase's set-points:
τ = kp (q_set − q) − kd q̇, clipped to the drive's torque. The set-points and gains are estimates (the
seed gives none): single support near mid-stance (hip −5°, knee 5°), double support a pre-swing
posture (hip 0°, knee 20°), swing the mid-swing posture (hip 25°, knee 45°), from the normative
cycle. Fixed set-points per phase are what makes such a controller "stagnated" (seed §5.2).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum


class Phase(IntEnum):
    SWING = 0
    DOUBLE_SUPPORT = 1
    SINGLE_SUPPORT = 2


def phase_of(ipsi_load: float, contra_load: float, threshold: float) -> Phase:
    """Gait phase from this foot's and the other foot's load [N] against a contact threshold [N]."""
    if ipsi_load <= threshold:
        return Phase.SWING
    return Phase.DOUBLE_SUPPORT if contra_load > threshold else Phase.SINGLE_SUPPORT


@dataclass(frozen=True)
class PhasePDParams:
    threshold: float = 50.0  # N, foot contact (estimate)
    # (hip, knee) set-points [rad] per phase (natural convention: flexion > 0)
    setpoints: Mapping[Phase, tuple[float, float]] = field(default_factory=lambda: {
        Phase.SINGLE_SUPPORT: (math.radians(-5.0), math.radians(5.0)),
        Phase.DOUBLE_SUPPORT: (math.radians(0.0), math.radians(20.0)),
        Phase.SWING: (math.radians(25.0), math.radians(45.0)),
    })
    kp: tuple[float, float] = (60.0, 40.0)  # N m/rad (hip, knee), estimate
    kd: tuple[float, float] = (3.0, 2.0)  # N m s/rad
    torque_limit: float = 40.0  # N m (devices.md §2)


def phase_pd_torque(p: PhasePDParams, phase: Phase, q: tuple[float, float], qd: tuple[float, float]) -> tuple[float, float]:
    """(hip, knee) torque [N m] of the PD for ``phase`` at angles q and rates qd [rad, rad/s]."""
    lim = p.torque_limit
    out = []
    for j in range(2):
        tau = p.kp[j] * (p.setpoints[phase][j] - q[j]) - p.kd[j] * qd[j]
        out.append(min(max(tau, -lim), lim))
    return out[0], out[1]


class IndegoPhasePD:
    """Controller: reads ``hip_angle``, ``knee_angle`` (+ ``_velocity``), ``fsr_heel`` + ``fsr_toe``
    (this foot) and ``contra_load`` (the other foot) and commands ``exo_hip``, ``exo_knee``."""

    def __init__(self, params: PhasePDParams | None = None, period: float = 1e-3):
        self.params = params or PhasePDParams()
        self.period = period
        self.phase = Phase.SWING
        self._cmd = {"exo_hip": 0.0, "exo_knee": 0.0}

    def reset(self, io) -> None:
        self.phase = Phase.SWING

    def step(self, t: float, y: Mapping[str, float]) -> Mapping[str, float]:
        self.phase = phase_of(y["fsr_heel"] + y["fsr_toe"], y["contra_load"], self.params.threshold)
        hip, knee = phase_pd_torque(self.params, self.phase, (y["hip_angle"], y["knee_angle"]),
                                    (y["hip_velocity"], y["knee_velocity"]))
        self._cmd["exo_hip"], self._cmd["exo_knee"] = hip, knee
        return self._cmd

    def signals(self) -> Mapping[str, float]:
        return {"phase": float(self.phase)}


# what IndegoPhasePD reads (the entries of y), in the order of the rig's sensors
SENSORS = ("hip_angle", "hip_velocity", "knee_angle", "knee_velocity", "fsr_heel", "fsr_toe", "contra_load")
