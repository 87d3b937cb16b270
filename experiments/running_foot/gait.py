"""Running-foot protocol: the running-gait references, as protocol inputs to the foot's controller.

Gait (all figures estimates for running at ~3.5 m/s, shapes after Novacheck 1998, "The biomechanics of
running", Gait & Posture 7: 77-95; model card): stride 0.70 s, contact 32 % of the stride (0.224 s);
keypoints (phase of stride from initial contact, degrees) of the ankle (dorsiflexion +), the MTPJ
(dorsiflexion +; in stance with the toes on the belt the contact's value replaces it, below) and the
foot's pitch to the ground (toes down +), joined by monotone cubics (PCHIP), so that the foot-flat
segment stays flat. The shank pitch follows as foot pitch + ankle angle.

Stance: the foot rolls without slipping on the belt, which moves back at the belt speed: about the
heel's sole point while toes-up, flat, then, heel rising, about the MTPJ axis with the toes flat on the
belt; the ankle position follows from that. While the toes are flat (foot pitch φ > 0 in stance) the
MTPJ reference is the one the contact allows, MTPJ dorsiflexion = φ (the toe segment at 0 pitch to the
belt); a table value below φ would ask for the toes to be inside the belt (the table's 26° at toe-off
against φ = 40°: 14°, an error the ground holds and the adaptive law integrates, issue 17). After toe-off
a C1 cubic takes the MTPJ from the toe-off angle and rate back to the table at ``MTPJ_REJOIN_PHASE``;
in swing the MTPJ is held no lower than keeps the front toe pads off the belt (the foot pitches on to
55° while the toes unwind; the old reference dragged them 36 mm through the belt), that floor released
at no more than the gait's peak MTPJ rate.
In this model the MTPJ axis sits at the ankle's height (toes body of running_foot.xml), h above the belt
when the toes are flat; rolling about the sole point under it, as before issue 17, would push flat toes
h (1 - cos φ) into the belt (23 mm at 40°). The load axis
``shank_z`` is a spring (leg stiffness k); its reference is lowered by F(t)/k, with
F(t) = F_peak sin(π t/T_c) the vertical force of a spring-mass runner of the loaded mass, whose impulse
per contact is M g T/2: F_peak = π M g T / (4 T_c). That reference is the top of the leg spring, the
path of the body the shank mechanism stands in for (seed §2: "the dynamic effect of the upper leg on the
foot can be replicated by a three-degrees-of-freedom shank"). Swing (``load_axis_velocity = body``, the
default; issue 17, model card): a cubic Hermite that joins that reference C1 at toe-off and at
touchdown, plus a 6 cm lift, so the body's path has no velocity step: the leg is at its free length at
touchdown (F = 0) and the foot arrives at the leg's compression rate ż(0+) - F'(0)/k (1.2 m/s with the
defaults), then the lower-limb mass is stopped by the midsole (the impact peak of the two-mass model,
Clark et al. 2017). ``reference`` and ``path`` keep the pre-issue-17 swing (touchdown at
``TOUCHDOWN_VZ`` = 0.5 m/s down, an estimate), whose reference steps from -0.5 to -1.2 m/s at touchdown
(and back at toe-off); they differ in the velocity input of the load axis (:class:`RunningGait`).

The references are a table over one stride, played on the clock (``index(t)`` = t mod T): nothing in
them depends on the plant's measured state (``touchdown_vz`` is the swing spline's planned end velocity,
not a detected touchdown). :class:`GaitReference` hands them to the controller as the protocol inputs
``reference/<axis>`` and ``reference/<axis>_velocity`` (DESIGN.md "Controller slots"); the shipped
controller is :class:`leg_testbench.controllers.running_foot.RunningFootController`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import mujoco
import numpy as np
from numba import njit
from scipy.interpolate import PchipInterpolator

from leg_testbench.control import SignalInfo, Slot
from leg_testbench.controllers.running_foot import ACTUATORS, READS

from .rig import ANKLE_HEIGHT, PAD_RADIUS

STRIDE_S = 0.70
CONTACT_FRACTION = 0.32
# (phase, degrees)
ANKLE_KEYS = ((0.0, 3.0), (0.04, -2.0), (0.16, 18.0), (0.26, 5.0), (0.32, -18.0), (0.40, -22.0),
              (0.65, 5.0), (0.85, 6.0))
MTPJ_KEYS = ((0.0, 10.0), (0.05, 0.0), (0.16, 0.0), (0.29, 35.0), (0.34, 20.0), (0.5, 12.0), (0.8, 10.0))
FOOT_PITCH_KEYS = ((0.0, -10.0), (0.05, 0.0), (0.16, 0.0), (0.32, 40.0), (0.45, 55.0), (0.7, 15.0), (0.9, -5.0))
HEEL_X, MTPJ_X, HEEL_TO_MTPJ = -0.05, 0.14, 0.19  # sole points the foot rolls over, from the ankle [m]
TOE_PAD_X_MAX = 0.04  # the front toe pads, ahead of the MTPJ axis [m] (running_foot.xml)
TOUCHDOWN_VZ = -0.5  # touchdown velocity of the pre-issue-17 swing (load_axis_velocity = reference | path; estimate)
MTPJ_REJOIN_PHASE = 0.5  # after toe-off the MTPJ reference blends back to MTPJ_KEYS by this phase (estimate)
LIFT_M = 0.06
LOAD_AXIS_VELOCITY = ("body", "reference", "path")  # what reference/shank_z_velocity is (RunningGait docstring)


def _periodic_pchip(keys, period: float = 1.0) -> PchipInterpolator:
    ph = np.array([k[0] for k in keys])
    v = np.radians([k[1] for k in keys])
    ph = np.concatenate([ph - period, ph, ph + period])
    return PchipInterpolator(ph, np.tile(v, 3))


class RunningGait:
    """One stride of references tabulated at ``dt``; ``index(t)`` picks the sample at t mod T.

    ``load_axis_velocity``: ``body`` (default) makes the load axis' reference z - F/k (the top of the leg
    spring, the body's path) continuous in velocity through touchdown and toe-off: the swing joins it with
    its stance velocity, so the foot touches down at the leg's compression rate (``touchdown_vz``), and the
    servo's lead is that reference's derivative (the leg's damper sees the leg's compression rate).
    ``reference`` (the pre-issue-17 default): swing ending at ``TOUCHDOWN_VZ``, velocity input the
    derivative of z - F/k, which steps at touchdown by -F'(0)/k, so the servo adds b F'/k to the force as
    a step (+0.69 BW with the default leg, 400 N s/m and 20 kN/m). ``path``: the same swing, velocity
    input the kinematic path's ż only, so that the axis applies F(t) plus the leg's spring-damper about
    the foot's path (a force-controlled axis; issue 17, model card)."""

    names = ("ankle", "mtpj", "shank_pitch", "shank_x", "shank_z")

    def __init__(self, speed: float, shoe_thickness: float, loaded_mass: float, leg_stiffness: float,
                 stride: float = STRIDE_S, contact_fraction: float = CONTACT_FRACTION, dt: float = 0.001,
                 x_touchdown: float | None = None, load_axis_velocity: str = "body"):
        if load_axis_velocity not in LOAD_AXIS_VELOCITY:
            raise ValueError(f"load_axis_velocity must be one of {LOAD_AXIS_VELOCITY}, got {load_axis_velocity!r}")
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
            if phi <= 0.0:  # rolling on the heel: the heel's sole point is the pivot on the belt
                px, pz, gx, gz = HEEL_X, -h, ground, 0.0
            else:  # toes flat on the belt, the foot pivoting about the MTPJ axis (h above the belt, HEEL_TO_MTPJ ahead)
                px, pz, gx, gz = MTPJ_X, 0.0, ground + HEEL_TO_MTPJ, h
                mtpj[i] = phi  # toes flat: MTPJ dorsiflexion = foot pitch (toe segment at 0 pitch to the belt)
            # ankle = pivot - R(φ) p, R rotates about +y by φ (toes down +)
            c, s = math.cos(phi), math.sin(phi)
            x[i] = gx - (c * px + s * pz)
            z[i] = gz - (-s * px + c * pz)
        i_to = int(np.flatnonzero(stance)[-1])
        # MTPJ after toe-off: a C1 cubic from the toe-off angle and rate (the foot pitch's) back to the
        # swing table at MTPJ_REJOIN_PHASE (the table's value and slope there)
        if pitch[i_to] > 0.0:
            table = _periodic_pchip(MTPJ_KEYS)
            i_join = int(round(MTPJ_REJOIN_PHASE * stride / dt))
            T_b = (i_join - i_to) * dt
            m0 = (pitch[i_to] - pitch[i_to - 1]) / dt * T_b
            m1 = float(table(MTPJ_REJOIN_PHASE, 1)) / stride * T_b
            for i in range(i_to + 1, i_join):
                mtpj[i] = _hermite((t[i] - t[i_to]) / T_b, pitch[i_to], mtpj[i_join], m0, m1)
        self.toes_flat = stance & (pitch > 0.0)
        # the load axis' stance force: reference lowered by F(t)/k
        self.force_peak = math.pi * loaded_mass * 9.81 * stride / (4.0 * self.contact)
        force = np.where(stance, self.force_peak * np.sin(np.pi * np.clip(t / self.contact, 0, 1)), 0.0)
        xs = x[stance]
        vx_to = (xs[-1] - xs[-2]) / dt
        if load_axis_velocity == "body":
            # the swing joins the load axis' stance reference z - F/k (the top of the leg spring, the
            # body's path) with its position and velocity: no velocity step at touchdown or toe-off,
            # so the foot touches down at the leg's compression rate ż(0+) - F'(0)/k
            zr = z - force / leg_stiffness
            z_to, vz_to = zr[i_to], (zr[i_to] - zr[i_to - 1]) / dt
            vz_td = (zr[1] - zr[0]) / dt
        else:
            zs = z[stance]
            z_to, vz_to, vz_td = z[i_to], (zs[-1] - zs[-2]) / dt, TOUCHDOWN_VZ
        self.touchdown_vz = vz_td
        xs0, zs0 = x[0], z[0]
        swing = ~stance
        T_sw = (n - i_to - 1) * dt
        for i in np.flatnonzero(swing):
            s_ = (t[i] - t[i_to]) / (T_sw + dt)
            x[i] = _hermite(s_, x[i_to], xs0, vx_to * T_sw, -speed * T_sw)
            z[i] = _hermite(s_, z_to, zs0, vz_to * T_sw, vz_td * T_sw) + LIFT_M * math.sin(math.pi * s_) ** 2
        # swing: the MTPJ no lower than keeps the front toe pads off the belt (toe pitch ψ = φ - MTPJ at most
        # ψ_max with (h - r) cos ψ + x_t sin ψ <= z_axis - r, the MTPJ axis at z_axis = z - MTPJ_X sin φ)
        r_pad = PAD_RADIUS
        R_t = math.hypot(h - r_pad, TOE_PAD_X_MAX)
        theta = math.atan2(TOE_PAD_X_MAX, h - r_pad)
        # (a branch that ends where the pads clear at every ψ; the floor is then released at no more than
        # the gait's peak MTPJ rate, so the reference stays continuous)
        table_rate = float(np.max(np.abs(np.gradient(mtpj, dt))))
        floor = -math.inf
        for i in np.flatnonzero(swing):
            a = z[i] - MTPJ_X * math.sin(pitch[i]) - r_pad
            floor -= table_rate * dt
            if a < R_t:
                floor = max(floor, pitch[i] - max(0.0, theta - math.acos(max(-1.0, a / R_t))))
            mtpj[i] = max(mtpj[i], floor)
        z_ref = z - force / leg_stiffness
        shank_pitch = pitch + ankle
        q = np.column_stack([ankle, mtpj, shank_pitch, x, z_ref])
        qd = (np.roll(q, -1, axis=0) - np.roll(q, 1, axis=0)) / (2 * dt)
        if load_axis_velocity == "path":
            # the load axis' velocity input: the kinematic path's (z), not the F/k lowering's
            qd[:, 4] = (np.roll(z, -1) - np.roll(z, 1)) / (2 * dt)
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
        rate = (f"time derivative of reference/{axis}" if axis != "shank_z" else
                "time derivative of reference/shank_z (load_axis_velocity = path: of the kinematic path, "
                "without the F/k lowering)")
        out += [SignalInfo(f"reference/{axis}", _UNITS[axis], description=what),
                SignalInfo(f"reference/{axis}_velocity", f"{_UNITS[axis]}/s", description=rate)]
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

    def compiled(self, model, data, out: np.ndarray):
        """:meth:`read` as a compiled-loop part (leg_testbench.compiled)."""
        from leg_testbench.compiled import Call

        return (Call(_stride_row, (np.array(self._rows, dtype=float), float(self.gait.dt), out)),)


@njit(cache=True)
def _stride_index(t, dt, n):
    """RunningGait.index: the stride table's sample at t mod T (round half to even, as Python's round)."""
    return int(np.rint(t / dt)) % n


@njit(cache=True)
def _stride_row(t, rows, dt, out):
    k = _stride_index(t, dt, rows.shape[0])
    for j in range(out.shape[0]):
        out[j] = rows[k, j]


class LoadForceReference:
    """Probe: the stance force profile F(t) the load axis' reference assumes [N] (protocol, for the record)."""

    names = ("load_force_reference",)

    def __init__(self, gait: RunningGait):
        self.gait = gait

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        out[0] = self.gait.force_list[self.gait.index(t)]

    def compiled(self, model, data, start: int, stop: int):
        from leg_testbench.compiled import Call

        return (Call(_force_at, (start, np.array(self.gait.force_list, dtype=float), float(self.gait.dt))),)


@njit(cache=True)
def _force_at(t, row, start, force, dt):
    row[start] = force[_stride_index(t, dt, force.shape[0])]
