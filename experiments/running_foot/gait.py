"""Running-foot protocol: the running-gait references, as protocol inputs to the foot's controller.

Gait (all figures estimates for running at ~3.5 m/s, shapes after Novacheck 1998, "The biomechanics of
running", Gait & Posture 7: 77-95; model card): stride 0.70 s, contact 32 % of the stride (0.224 s);
keypoints (phase of stride from initial contact, degrees) of the ankle (dorsiflexion +), the MTPJ
(dorsiflexion +) and the foot's pitch to the ground (toes down +), joined by monotone cubics (PCHIP),
so that the foot-flat segment stays flat. The shank pitch follows as foot pitch + ankle angle.

Stance: the foot rolls without slipping on the belt, which moves back at the belt speed: about the
heel while toes-up, flat, then about the MTPJ; the ankle position follows from that. The load axis
``shank_z`` is a spring (leg stiffness k); its reference is lowered by F(t)/k, with
F(t) = F_peak sin(π t/T_c) the vertical force of a spring-mass runner of the loaded mass, whose impulse
per contact is M g T/2: F_peak = π M g T / (4 T_c). Swing: cubic Hermite from toe-off to touchdown
(touchdown ankle speed: belt speed back, 0.5 m/s down; estimate) plus a 6 cm lift.

The references are a table over one stride, played on the clock (``index(t)`` = t mod T): nothing in
them depends on the plant's measured state (``TOUCHDOWN_VZ`` is the swing spline's planned end velocity,
not a detected touchdown). :class:`GaitReference` hands them to the controller as the protocol inputs
``reference/<axis>`` and ``reference/<axis>_velocity`` (DESIGN.md "Controller slots"); the shipped
controller is :class:`leg_testbench.controllers.running_foot.RunningFootController`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import mujoco
import numpy as np
from scipy.interpolate import PchipInterpolator

from leg_testbench.control import SignalInfo, Slot
from leg_testbench.controllers.running_foot import ACTUATORS, READS

from .rig import ANKLE_HEIGHT

STRIDE_S = 0.70
CONTACT_FRACTION = 0.32
# (phase, degrees)
ANKLE_KEYS = ((0.0, 3.0), (0.04, -2.0), (0.16, 18.0), (0.26, 5.0), (0.32, -18.0), (0.40, -22.0),
              (0.65, 5.0), (0.85, 6.0))
MTPJ_KEYS = ((0.0, 10.0), (0.05, 0.0), (0.16, 0.0), (0.29, 35.0), (0.34, 20.0), (0.5, 12.0), (0.8, 10.0))
FOOT_PITCH_KEYS = ((0.0, -10.0), (0.05, 0.0), (0.16, 0.0), (0.32, 40.0), (0.45, 55.0), (0.7, 15.0), (0.9, -5.0))
HEEL_X, MTPJ_X, HEEL_TO_MTPJ = -0.05, 0.14, 0.19  # sole points the foot rolls over, from the ankle [m]
TOUCHDOWN_VZ = -0.5
LIFT_M = 0.06


def _periodic_pchip(keys, period: float = 1.0) -> PchipInterpolator:
    ph = np.array([k[0] for k in keys])
    v = np.radians([k[1] for k in keys])
    ph = np.concatenate([ph - period, ph, ph + period])
    return PchipInterpolator(ph, np.tile(v, 3))


class RunningGait:
    """One stride of references tabulated at ``dt``; ``index(t)`` picks the sample at t mod T."""

    names = ("ankle", "mtpj", "shank_pitch", "shank_x", "shank_z")

    def __init__(self, speed: float, shoe_thickness: float, loaded_mass: float, leg_stiffness: float,
                 stride: float = STRIDE_S, contact_fraction: float = CONTACT_FRACTION, dt: float = 0.001,
                 x_touchdown: float | None = None):
        self.stride, self.dt = stride, dt
        self.contact = contact_fraction * stride
        n = int(round(stride / dt))
        self.n = n
        t = np.arange(n) * dt
        phase = t / stride
        ankle = _periodic_pchip(ANKLE_KEYS)(phase)
        mtpj = _periodic_pchip(MTPJ_KEYS)(phase)
        pitch = _periodic_pchip(FOOT_PITCH_KEYS)(phase)
        h = ANKLE_HEIGHT + shoe_thickness  # ankle above the ground with the sole just touching
        travel = speed * self.contact
        x0 = 0.5 * travel if x_touchdown is None else x_touchdown  # heel's ground point at touchdown
        x = np.empty(n)
        z = np.empty(n)
        stance = t < self.contact
        for i in np.flatnonzero(stance):
            phi = pitch[i]
            ground = x0 - speed * t[i]  # the heel's ground point, moving with the belt
            if phi <= 0.0:  # rolling on the heel
                px, pz, gx = HEEL_X, -h, ground
            else:  # rolling on the MTPJ (flat before: the MTPJ point is HEEL_TO_MTPJ ahead)
                px, pz, gx = MTPJ_X, -h, ground + HEEL_TO_MTPJ
            # ankle = ground point - R(φ) p, R rotates about +y by φ (toes down +)
            c, s = math.cos(phi), math.sin(phi)
            x[i] = gx - (c * px + s * pz)
            z[i] = 0.0 - (-s * px + c * pz)
        i_to = int(np.flatnonzero(stance)[-1])
        xs, zs = x[stance], z[stance]
        vx_to = (xs[-1] - xs[-2]) / dt
        vz_to = (zs[-1] - zs[-2]) / dt
        xs0, zs0 = x[0], z[0]
        swing = ~stance
        T_sw = (n - i_to - 1) * dt
        for i in np.flatnonzero(swing):
            s_ = (t[i] - t[i_to]) / (T_sw + dt)
            x[i] = _hermite(s_, x[i_to], xs0, vx_to * T_sw, -speed * T_sw)
            z[i] = _hermite(s_, z[i_to], zs0, vz_to * T_sw, TOUCHDOWN_VZ * T_sw) + LIFT_M * math.sin(math.pi * s_) ** 2
        # the load axis: reference lowered by F(t)/k in stance
        self.force_peak = math.pi * loaded_mass * 9.81 * stride / (4.0 * self.contact)
        force = np.where(stance, self.force_peak * np.sin(np.pi * np.clip(t / self.contact, 0, 1)), 0.0)
        z_ref = z - force / leg_stiffness
        shank_pitch = pitch + ankle
        q = np.column_stack([ankle, mtpj, shank_pitch, x, z_ref])
        qd = (np.roll(q, -1, axis=0) - np.roll(q, 1, axis=0)) / (2 * dt)
        self.q, self.qd = q, qd
        # per-tick lookups as Python floats (numpy scalar indexing costs more than the arithmetic)
        self.rows = [tuple(a) + tuple(b) for a, b in zip(q.tolist(), qd.tolist())]
        self.force_list = force.tolist()
        self.force_profile = force
        self.stance = stance

    def index(self, t: float) -> int:
        return int(round(t / self.dt)) % self.n


def _hermite(s: float, p0: float, p1: float, m0: float, m1: float) -> float:
    s2, s3 = s * s, s * s * s
    return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1


# The protocol's inputs to the foot's controller, in the order GaitReference writes them.
_UNITS = {"ankle": "rad", "mtpj": "rad", "shank_pitch": "rad", "shank_x": "m", "shank_z": "m"}
_WHAT = {"ankle": "ankle angle (dorsiflexion +)", "mtpj": "MTPJ angle (dorsiflexion +)",
         "shank_pitch": "shank pitch (top forward +)", "shank_x": "shank carriage x (ankle fore-aft)",
         "shank_z": "load axis z (ankle height, lowered by the stance force / leg stiffness)"}


def reference_inputs(hold: Mapping[str, float] | None = None) -> tuple[SignalInfo, ...]:
    """The infos of :class:`GaitReference` (axes in ``hold`` are described as held there)."""
    hold = hold or {}
    out = []
    for axis in RunningGait.names:
        what = (f"held at {hold[axis]:g} {_UNITS[axis]}: {_WHAT[axis]}" if axis in hold
                else f"gait reference: {_WHAT[axis]}")
        out += [SignalInfo(f"reference/{axis}", _UNITS[axis], description=what),
                SignalInfo(f"reference/{axis}_velocity", f"{_UNITS[axis]}/s",
                           description=f"time derivative of reference/{axis}")]
    return tuple(out)


REFERENCE_INPUTS = reference_inputs()

if tuple(i.name for i in REFERENCE_INPUTS) != READS[len(READS) - len(REFERENCE_INPUTS):]:
    raise RuntimeError("the gait's reference inputs differ from what RunningFootController reads")

# The slot of the foot's controller in running-foot-shoe-test and running-foot-cable.
FOOT_SLOT = Slot("foot", "shank servos along the gait references; ankle and MTPJ drives by the law "
                 "(law = nussbaum | pid) through the Bowden cables", sensors=READS, actuators=ACTUATORS,
                 period=0.001)


class GaitReference:
    """Input: the gait's reference of every axis and its velocity at the tick's time (the stride table's
    sample at t mod T). ``hold`` parks axes at a fixed value with zero velocity (the cable test holds the
    shank still with the foot in the air)."""

    def __init__(self, gait: RunningGait, hold: Mapping[str, float] | None = None):
        self.gait = gait
        hold = dict(hold or {})
        unknown = sorted(set(hold) - set(gait.names))
        if unknown:
            raise ValueError(f"GaitReference: no axis {unknown[0]!r}; axes: {gait.names}")
        self.infos = reference_inputs(hold)
        n = len(gait.names)
        rows = []
        for row in gait.rows:
            out = []
            for j, axis in enumerate(gait.names):
                if axis in hold:
                    out += [float(hold[axis]), 0.0]
                else:
                    out += [row[j], row[n + j]]
            rows.append(tuple(out))
        self._rows = rows

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        out[:] = self._rows[self.gait.index(t)]


class LoadForceReference:
    """Probe: the stance force profile F(t) the load axis' reference assumes [N] (protocol, for the record)."""

    names = ("load_force_reference",)

    def __init__(self, gait: RunningGait):
        self.gait = gait

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        out[0] = self.gait.force_list[self.gait.index(t)]
