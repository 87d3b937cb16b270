"""Geyer & Herr (2010) planar seven-segment human walker (reference ``geyer_herr_2010.md`` §4).

Segments, masses and inertias §4.1; joint soft limits §4.4 (a rig device, as in [MDL] they are part
of the body, not of the controller). Ground contact (``contact``): ``"gh"`` (default) is the [MDL]
model of §4.2, a rig device (:class:`GHGroundContact`: nonlinear spring-damper normal force and
stick-slip friction at the ball and heel points, applied through world-frame actuators); ``"mujoco"``
is MuJoCo's soft contact on ball and heel spheres. In mujoco 4.0.1 a sphere that slides on a plane
hops (its normal force jumps between 0 and several m g while sliding at >= 0.1 m/s), so every foot
that lands with some slip chatters in and out of contact, and the GRF-based stance detection and
load signals chatter with it; see models/gh2010_walker/README.md.

With ``contact="gh"`` each contact point's height over the ground is a sensor (``<point>_height``,
a framepos sensor of its site): [MDL]'s stance signal is "ball or heel at or below the ground"
(§4.2), which the GRF cannot give (the GH normal force is zero while a point in the ground rises at
≥ v_y,max). The GH contact runs as one numba kernel per physics step (:func:`_gh_contact_control`;
:meth:`GHGroundContact.point_forces_reference` is its plain form). ``timestep`` sets the free
walker's physics step, 0.05 ms (the scene file's 0.5 ms stays for the hanging mount): at 0.5 ms the
contact's lift-off chatters, and the gait's speed converges only below 0.1 ms, with the reflex
slot's period (models/gh2010_walker/README.md, "Why the nominal set walked at 1.08 m/s").

Leg load λ (§3.2, §4.3): the GH pressure sheet is not modelled; the experiment uses the port the
reference allows, the leg's vertical GRF / (m_HAT g). (A MuJoCo ``force`` sensor at the hip would not
see the GH ground forces: they enter as actuator generalized forces, which ``cfrc_int`` omits.)

Convention: MJCF joints are natural (hip and knee flexion > 0, ankle dorsiflexion > 0, 0 upright,
foot at right angles). Geyer–Herr inner angles: φ_ankle = π/2 − q_ankle, φ_knee = π − q_knee,
φ_hip = π − q_hip; a GH torque (positive increases φ) is τ_MJ = −τ_GH. :func:`to_gh` / :data:`GH_SIGN`
are the one place that converts. Trunk pitch θ (forward lean > 0) is the root hinge angle.

``ground="treadmill"`` adds the common treadmill (single belt, default belt speed 1.3 m/s); the GH
ground forces then act between the feet and the belt (their actuators' refsite is on the belt).

``mount="hanging"`` removes the root joints and hangs the HAT 0.5 m above the floor: a fixed-base leg
rig for the kinematic muscle protocols (muscle-isometric, muscle-isokinetic, vmr-step-size-study).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np
from numba import njit

from leg_testbench.errors import BadInput
from leg_testbench.rig import Param, RigDefinition, spec_element
from leg_testbench.sensing import Encoder, ForceSensor
from leg_testbench.treadmill import Treadmill, add_treadmill

JOINTS = ("l_ankle", "l_knee", "l_hip", "r_ankle", "r_knee", "r_hip")  # GH controller order
GH_OFFSET = np.array([math.pi / 2, math.pi, math.pi] * 2)
GH_SIGN = -1.0  # φ_GH = GH_OFFSET + GH_SIGN q, τ_MJ = GH_SIGN τ_GH, φ̇_GH = GH_SIGN q̇
M_TOTAL, M_HAT = 80.0, 53.5
LEG_MASS = 8.5 + 3.5 + 1.25


def to_gh(q: np.ndarray) -> np.ndarray:
    """Natural joint angles (JOINTS order) [rad] -> Geyer–Herr inner angles [rad]."""
    return GH_OFFSET + GH_SIGN * np.asarray(q)


def from_gh(phi: np.ndarray) -> np.ndarray:
    return (np.asarray(phi) - GH_OFFSET) / GH_SIGN


PARAMS = (
    Param("mount", "free", "", "'free': planar walker on the floor; 'hanging': HAT fixed 0.5 m above it",
          choices=("free", "hanging")),
    Param("ground", "floor", "", "'floor': level ground; 'treadmill': the common treadmill (single belt, "
          "contact=gh only)", choices=("floor", "treadmill")),
    Param("treadmill_speed", 1.3, "m/s", "belt speed (ground=treadmill; GH2010's walking speed)", 0.0, 3.0),
    Param("soft_limits", True, "", "Geyer–Herr soft joint limits (reference §4.4)"),
    Param("ground_friction", 0.8, "", "foot-ground sliding friction (reference §4.2: μ_slide 0.8, μ_stick 0.9)",
          0.05, 3.0),
    Param("contact", "gh", "", "'gh': reference §4.2 spring-damper/stick-slip ground model (device); "
          "'mujoco': MuJoCo soft contact on ball/heel spheres", choices=("gh", "mujoco")),
    Param("timestep", 0.00005, "s", "physics step of the free walker (the hanging mount keeps the scene's 0.5 ms); "
          "0.05 ms: the gait (speed, stride) is converged in the step, see models/gh2010_walker/README.md",
          1e-5, 0.001),
    Param("contact_timeconst", 0.005, "s", "MuJoCo solref time constant of the foot contacts (contact=mujoco; "
          "estimate)", 0.001, 0.1),
    Param("encoder_counts", 1_000_000, "1/rev", "joint and trunk-pitch encoder resolution (near-ideal; GH "
          "senses exactly)", 16, 10**9),
    Param("velocity_cutoff_hz", 500.0, "Hz", "encoder velocity low-pass (estimate)", 1.0, 1e5),
)


CONTACT_POINTS = ("l_heel", "l_ball", "r_heel", "r_ball")
GRF_ACTUATORS = tuple(f"{c}_f{ax}" for c in CONTACT_POINTS for ax in "xz")


def edit_spec(spec: mujoco.MjSpec, p: Mapping[str, Any]) -> None:
    ref = "ground_ref"
    if p["ground"] == "treadmill":
        if p["contact"] != "gh":
            raise BadInput("ground=treadmill needs contact=gh (the GH ground forces act on the belt)")
        add_treadmill(spec, length=3.0)
        spec_element(spec, "body", "belt").add_site(name="belt_ref", pos=[0.0, 0.0, 0.0], size=[0.005] * 3)
        ref = "belt_ref"  # the actuators' reaction acts on the belt, their velocity is relative to it
    if p["contact"] == "gh":
        # MuJoCo contacts off for the feet; the GH ground forces enter through world-frame actuators at
        # each contact point (force x, force z; site transmission with the world site as refsite, so
        # the actuator velocity is the point's world velocity and the implicit integrator can treat the
        # contact damping implicitly, see GHGroundContact).
        for c in CONTACT_POINTS:
            g = spec_element(spec, "geom", c)
            g.contype = 0
            g.conaffinity = 0
            for ax, gear in (("x", [1, 0, 0, 0, 0, 0]), ("z", [0, 0, 1, 0, 0, 0])):
                a = spec.add_actuator()
                a.name = f"{c}_f{ax}"
                a.trntype = mujoco.mjtTrn.mjTRN_SITE
                a.target = f"{c}_pt"
                a.refsite = ref
                a.gear = gear
                a.ctrllimited = 0
                a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
                sen = spec.add_sensor()
                sen.name = f"{c}_f{ax}"
                sen.type = mujoco.mjtSensor.mjSENS_ACTUATORFRC
                sen.objtype = mujoco.mjtObj.mjOBJ_ACTUATOR
                sen.name, sen.objname = f"{c}_f{ax}", f"{c}_f{ax}"
            # the point's height over the ground surface (z = 0, floor or belt top): the [MDL] contact
            # signal ("contact?" on Δy = y − y_ground, reference §4.2) is Δy <= 0, whatever the force
            sen = spec.add_sensor()
            sen.name = f"{c}_pos"
            sen.type = mujoco.mjtSensor.mjSENS_FRAMEPOS
            sen.objtype = mujoco.mjtObj.mjOBJ_SITE
            sen.objname = f"{c}_pt"
    if p["mount"] == "free":
        spec.option.timestep = p["timestep"]
    if p["mount"] == "hanging":
        for name in ("root_x", "root_z", "root_pitch"):
            spec.delete(spec_element(spec, "joint", name))
        spec_element(spec, "body", "hat").pos = [0.0, 0.0, 1.55]
    for s in "lr":
        for part in ("heel", "ball"):
            g = spec_element(spec, "geom", f"{s}_{part}")
            g.friction[0] = p["ground_friction"]
            g.solref[0] = p["contact_timeconst"]
    spec_element(spec, "geom", "floor").friction[0] = p["ground_friction"]


def sensors(p: Mapping[str, Any]) -> tuple:
    n, fc = p["encoder_counts"], p["velocity_cutoff_hz"]
    out = [Encoder(j, j, n, velocity=f"{j}_velocity", velocity_cutoff_hz=fc) for j in JOINTS]
    if p["mount"] == "free":
        out.append(Encoder("trunk_pitch", "root_pitch", n, velocity="trunk_pitch_velocity", velocity_cutoff_hz=fc))
    if p["contact"] == "gh":  # per contact point; GH2010Control sums heel + ball
        out += [ForceSensor(f"{c}_grf", f"{c}_fz") for c in CONTACT_POINTS]
        # per contact point, its height over the ground [m]: the GH contact switch (in contact at <= 0)
        out += [ForceSensor(f"{c}_height", f"{c}_pos", unit="m", component=2) for c in CONTACT_POINTS]
    else:
        out += [ForceSensor("l_grf", "l_touch"), ForceSensor("r_grf", "r_touch")]
    return tuple(out)



@njit(cache=True)
def _soft_limits(qadr, dofs, lo, hi, c, w, qpos, qvel, qfrc, damping):
    """SoftJointLimits.control per joint (same arithmetic as the numpy form of torque_gh)."""
    for k in range(qadr.shape[0]):
        phi = GH_OFFSET[k] + GH_SIGN * qpos[qadr[k]]
        dphi = GH_SIGN * qvel[dofs[k]]
        a = phi - hi[k] if (phi > hi[k] and dphi > -w) else 0.0
        b = phi - lo[k] if (phi < lo[k] and dphi < w) else 0.0
        e = a + b
        qfrc[dofs[k]] = GH_SIGN * (-c * e)
        damping[dofs[k]] = c * abs(e) / w


# GHGroundContact's parameter vector (kernel argument)
PRM_XG, PRM_VG, PRM_Z, PRM_KY, PRM_KX, PRM_VYMAX, PRM_VXMAX, PRM_VLIMIT, PRM_MUSTICK, PRM_MUSLIDE = range(10)


@njit(cache=True)
def _gh_point_forces(site_xpos, cvel, subtree_com, idx, prm, contact, stick, anchor, force, vel, dfdv, xd_prev):
    """:meth:`GHGroundContact.point_forces_reference` over preallocated arrays: each point's world
    velocity from its body's ``cvel`` (as ``mj_objectVelocity``: linear + angular × (site − subtree
    CoM of the tree's root)), then the reference §4.2 laws; same arithmetic, in the same order, as
    the reference. ``idx`` (3, n): site, body, root body per point; ``prm``: PRM_* (ground x and
    speed, ground z, k_y, k_x, v_y,max, v_x,max, v_limit, μ_stick, μ_slide)."""
    xg, vg, ground_z = prm[PRM_XG], prm[PRM_VG], prm[PRM_Z]
    k_y, k_x, vy_max, vx_max = prm[PRM_KY], prm[PRM_KX], prm[PRM_VYMAX], prm[PRM_VXMAX]
    v_limit, mu_stick, mu_slide = prm[PRM_VLIMIT], prm[PRM_MUSTICK], prm[PRM_MUSLIDE]
    for i in range(idx.shape[1]):
        s, b, r = idx[0, i], idx[1, i], idx[2, i]
        ox = site_xpos[s, 0] - subtree_com[r, 0]
        oy = site_xpos[s, 1] - subtree_com[r, 1]
        # linear velocity at the site: v + ω × (p − c); x and z components
        vx = cvel[b, 3] + (cvel[b, 1] * (site_xpos[s, 2] - subtree_com[r, 2]) - cvel[b, 2] * oy)
        vz = cvel[b, 5] + (cvel[b, 0] * oy - cvel[b, 1] * ox)
        x, z = site_xpos[s, 0] - xg, site_xpos[s, 2] - ground_z
        vel[i, 0], vel[i, 1] = vx - vg, vz
        if z > 0.0:
            contact[i] = False
            stick[i] = False
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            dfdv[i, 0] = 0.0
            dfdv[i, 1] = 0.0
            xd_prev[i] = 0.0
            continue
        xd, zd = vx - vg, vz
        if zd < vy_max:
            fz, dz = -k_y * z * (1.0 - zd / vy_max), k_y * z / vy_max
        else:
            fz, dz = 0.0, 0.0
        if not contact[i]:  # touch-down: a sliding step first
            contact[i] = True
            stick[i] = False
        fx = 0.0
        dx_ = 0.0
        if stick[i]:
            dx = x - anchor[i]
            if fz > 0.0:
                fx = -k_x * dx * (1.0 + math.copysign(1.0, dx) * xd / vx_max)
                dx_ = -k_x * abs(dx) / vx_max
            if abs(fx) > mu_stick * abs(fz):
                stick[i] = False
        if not stick[i]:
            fx = -math.copysign(mu_slide * fz, xd) if xd != 0.0 else 0.0
            dx_ = 0.0
            if abs(xd) < v_limit or (xd_prev[i] != 0.0 and xd * xd_prev[i] < 0.0):
                stick[i] = True
                anchor[i] = x
        dfdv[i, 0], dfdv[i, 1] = dx_, dz
        xd_prev[i] = xd if not stick[i] else 0.0
        force[i, 0], force[i, 1] = fx, fz


@njit(cache=True)
def _contact_actuators(act, force, dfdv, vel, ctrl, bias):
    """GHGroundContact.control's writes: ctrl = F − b ẋ and the affine bias b per point actuator."""
    for i in range(force.shape[0]):
        ax, az = act[2 * i], act[2 * i + 1]
        bx, bz = dfdv[i, 0], dfdv[i, 1]
        ctrl[ax] = force[i, 0] - bx * vel[i, 0]
        ctrl[az] = force[i, 1] - bz * vel[i, 1]
        bias[ax, 2] = bx
        bias[az, 2] = bz


@njit(cache=True)
def _gh_contact_control(site_xpos, cvel, subtree_com, idx, prm, contact, stick, anchor, force, vel, dfdv, xd_prev,
                        act, ctrl, bias):
    """GHGroundContact.control in one call per physics step: the point forces, then the actuator writes."""
    _gh_point_forces(site_xpos, cvel, subtree_com, idx, prm, contact, stick, anchor, force, vel, dfdv, xd_prev)
    _contact_actuators(act, force, dfdv, vel, ctrl, bias)


class SoftJointLimits:
    """Reference §4.4 ([MECH] §1.6): beyond a limit, M = −c (φ − φ_lim)(1 ± φ̇/ω_max) while the joint
    is not already returning faster than ω_max; c = 0.3 N m/deg, ω_max = 1°/s. GH angles: ankle
    [70°, 130°], knee ≤ 175°, hip ≤ 230°. Applied as generalized forces on the natural joints."""

    c = 0.3 / math.radians(1.0)
    w_max = math.radians(1.0)
    limits = {"ankle": (math.radians(70), math.radians(130)), "knee": (None, math.radians(175)),
              "hip": (None, math.radians(230))}

    def __init__(self):
        self._dofs = self._qpos = None

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in JOINTS]
        self._qpos = np.array([model.jnt_qposadr[i] for i in ids], dtype=np.int64)
        self._dofs = np.array([model.jnt_dofadr[i] for i in ids], dtype=np.int64)
        self._lo = np.array([self.limits[j[2:]][0] or -np.inf for j in JOINTS])
        self._hi = np.array([self.limits[j[2:]][1] or np.inf for j in JOINTS])
        model.dof_damping[self._dofs] = 0.0
        # views into this MjData and model, valid while they live (each access builds a new one)
        self._views = (data.qpos, data.qvel, data.qfrc_applied, model.dof_damping)

    def compiled_control(self, model: mujoco.MjModel, data: mujoco.MjData):
        """:meth:`control` as a compiled-loop part (leg_testbench.compiled)."""
        from leg_testbench.compiled import Call

        return (Call(_soft_limits, (self._qpos, self._dofs, self._lo, self._hi, self.c, self.w_max, *self._views)),)

    def torque_gh(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        c, w = self.c, self.w_max
        up = np.where((phi > self._hi) & (dphi > -w), -c * (phi - self._hi) * (1 + dphi / w), 0.0)
        lo = np.where((phi < self._lo) & (dphi < w), -c * (phi - self._lo) * (1 - dphi / w), 0.0)
        return up + lo

    def control(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """M = −c e − (c|e|/ω_max) φ̇ with e the excess over the limit: the spring part goes to
        qfrc_applied, the damping part (c|e|/ω_max ≈ 985 N m s/rad per rad of excess, far too stiff for
        an explicit force on a 0.005 kg m² foot at 0.5 ms) to ``dof_damping``, which MuJoCo's
        implicitfast integrator treats implicitly. Same torque as :meth:`torque_gh`."""
        _soft_limits(self._qpos, self._dofs, self._lo, self._hi, self.c, self.w_max, *self._views)


class GHGroundContact:
    """Reference §4.2 ([MECH] §4, [MDL] "Ball/Heel Contact", "Ground Friction Model") at the four
    points ball/heel × left/right (sites on the foot line), ground at z = ``ground_z``:

    * normal: F_z = −k_y Δz (1 − ż/v_y,max) while Δz ≤ 0 and ż < v_y,max, else 0;
      k_y = m g / 0.01 m, v_y,max = 0.03 m/s.
    * stiction: F_x = −k_x Δx (1 + sgn(Δx) ẋ/v_x,max), Δx = x − x_anchor, k_x = m g / 0.1 m,
      v_x,max = 0.03 m/s, zero while F_z ≤ 0; stick → slide when |F_x| > μ_stick F_z (0.9).
    * sliding: F_x = −sgn(ẋ) μ_slide F_z (0.8); slide → stick when |ẋ| < 0.01 m/s, anchoring at x.
    * the first step after touch-down slides; losing contact resets the friction state.

    x and ẋ are relative to the ground surface: the floor, or the belt of ``treadmill`` (unwrapped
    travel and speed; the actuators' refsite is then on the belt, so their reaction loads the belt).
    Each point's force goes to its two world-frame actuators (``GRF_ACTUATORS``), so ``actuator_force``
    is the GRF the sensors read. Called at every physics step, as one numba kernel
    (:func:`_gh_contact_control`); :meth:`point_forces_reference` is the plain form it equals.
    """

    def __init__(self, m_total: float = M_TOTAL, g: float = 9.81, mu_stick: float = 0.9, mu_slide: float = 0.8,
                 ground_z: float = 0.0, treadmill: Treadmill | None = None):
        self.k_y, self.k_x = m_total * g / 0.01, m_total * g / 0.1
        self.vy_max = self.vx_max = 0.03
        self.v_limit = 0.01
        self.mu_stick, self.mu_slide = mu_stick, mu_slide
        self.ground_z = ground_z
        self.treadmill = treadmill  # None: the floor; else the belt surface is the ground
        self.contact = np.zeros(4, dtype=bool)
        self.stick = np.zeros(4, dtype=bool)
        self.anchor = np.zeros(4)
        self.force = np.zeros((4, 2))  # (F_x, F_z) per point, world frame
        self.vel = np.zeros((4, 2))  # the points' (ẋ, ż) [m/s] (world; ẋ not relative to the ground)
        self.dfdv = np.zeros((4, 2))  # dF_x/dẋ, dF_z/dż
        self.xd_prev = np.zeros(4)  # sliding speed at the previous step (0: not sliding)
        self._v = np.zeros(6)

    @staticmethod
    def owned_actuators(model: mujoco.MjModel) -> tuple[int, ...]:
        return tuple(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in GRF_ACTUATORS)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        sid = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n)
        self._pts = np.array([sid(f"{c}_pt") for c in CONTACT_POINTS], dtype=np.int64)
        bodies = [int(model.site_bodyid[s]) for s in self._pts]
        self._idx = np.array([self._pts, bodies, [int(model.body_rootid[b]) for b in bodies]], dtype=np.int64)
        self._prm = np.zeros(10)
        self._prm[[PRM_Z, PRM_KY, PRM_KX, PRM_VYMAX, PRM_VXMAX, PRM_VLIMIT, PRM_MUSTICK, PRM_MUSLIDE]] = (
            self.ground_z, self.k_y, self.k_x, self.vy_max, self.vx_max, self.v_limit, self.mu_stick, self.mu_slide)
        self._act = np.array(self.owned_actuators(model), dtype=np.int64)
        self.contact[:] = False
        self.stick[:] = False
        self.anchor[:] = 0.0
        self.force[:] = 0.0
        self.vel[:] = 0.0
        self.dfdv[:] = 0.0
        self.xd_prev[:] = 0.0
        # views into this MjData and model, valid while they live (each access builds a new one)
        self._views = (data.site_xpos, data.cvel, data.subtree_com, data.ctrl, model.actuator_biasprm)

    def _ground_motion(self, data: mujoco.MjData) -> tuple[float, float]:
        """(x, ẋ) of the ground surface in the world: (0, 0) on the floor; the belt's travel and
        speed towards −x, negated, on the treadmill."""
        tm = self.treadmill
        return (-tm.belt_travel(data), -tm.belt_speed(data)) if tm is not None else (0.0, 0.0)

    def point_forces(self, data: mujoco.MjData, model: mujoco.MjModel) -> None:
        """The four points' forces, velocities, force derivatives and friction states at the current
        state (the numba kernel :func:`_gh_point_forces`; ``point_forces_reference`` is the plain
        form it is tested against)."""
        if self.treadmill is not None:
            self._prm[PRM_XG], self._prm[PRM_VG] = self._ground_motion(data)
        _gh_point_forces(data.site_xpos, data.cvel, data.subtree_com, self._idx, self._prm, self.contact, self.stick,
                         self.anchor, self.force, self.vel, self.dfdv, self.xd_prev)

    def point_forces_reference(self, data: mujoco.MjData, model: mujoco.MjModel) -> None:
        """Reference §4.2 in plain Python (MuJoCo's ``mj_objectVelocity`` for the point velocities):
        what :meth:`point_forces` computes."""
        v = self._v
        tm = self.treadmill
        vg, xg = (-tm.belt_speed(data), -tm.belt_travel(data)) if tm is not None else (0.0, 0.0)
        for i, s in enumerate(int(p) for p in self._pts):
            x, z = data.site_xpos[s, 0] - xg, data.site_xpos[s, 2] - self.ground_z
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, s, v, 0)
            self.vel[i, 0], self.vel[i, 1] = v[3] - vg, v[5]
            if z > 0.0:
                self.contact[i] = self.stick[i] = False
                self.force[i] = 0.0
                self.dfdv[i] = 0.0
                self.xd_prev[i] = 0.0
                continue
            xd, zd = v[3] - vg, v[5]
            if zd < self.vy_max:
                fz, dz = -self.k_y * z * (1.0 - zd / self.vy_max), self.k_y * z / self.vy_max
            else:
                fz, dz = 0.0, 0.0
            if not self.contact[i]:  # touch-down: a sliding step first
                self.contact[i], self.stick[i] = True, False
            fx = dx_ = 0.0
            if self.stick[i]:
                dx = x - self.anchor[i]
                if fz > 0.0:
                    fx = -self.k_x * dx * (1.0 + math.copysign(1.0, dx) * xd / self.vx_max)
                    dx_ = -self.k_x * abs(dx) / self.vx_max
                if abs(fx) > self.mu_stick * abs(fz):
                    self.stick[i] = False
            if not self.stick[i]:
                fx = -math.copysign(self.mu_slide * fz, xd) if xd != 0.0 else 0.0
                dx_ = 0.0
                # slide -> stick, anchored here, when |ẋ| < v_limit or ẋ crossed zero since the last
                # step (the zero crossing a variable-step solver would stop at; with an explicit
                # friction force the light foot's ẋ otherwise overshoots v_limit at every step)
                if abs(xd) < self.v_limit or (self.xd_prev[i] != 0.0 and xd * self.xd_prev[i] < 0.0):
                    self.stick[i] = True
                    self.anchor[i] = x
            self.dfdv[i, 0], self.dfdv[i, 1] = dx_, dz
            self.xd_prev[i] = xd if not self.stick[i] else 0.0
            self.force[i, 0], self.force[i, 1] = fx, fz

    def compiled_control(self, model: mujoco.MjModel, data: mujoco.MjData):
        """:meth:`control` as a compiled-loop part, on the floor (on the treadmill the belt's motion is
        read in Python: None)."""
        if self.treadmill is not None:
            return None
        from leg_testbench.compiled import Call

        site_xpos, cvel, subtree_com, ctrl, biasprm = self._views
        return (Call(_gh_contact_control, (site_xpos, cvel, subtree_com, self._idx, self._prm, self.contact, self.stick,
                                           self.anchor, self.force, self.vel, self.dfdv, self.xd_prev, self._act, ctrl,
                                           biasprm)),)

    def control(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Force = ctrl + b ẋ (affine bias): b is the force's velocity derivative at the current state,
        ctrl = F − b ẋ, so MuJoCo applies exactly F now, and implicitfast integrates the (very stiff:
        k_y|Δz|/v_y,max ≈ 26 kN s/m at 1 cm) contact damping implicitly."""
        if self.treadmill is not None:
            self._prm[PRM_XG], self._prm[PRM_VG] = self._ground_motion(data)
        site_xpos, cvel, subtree_com, ctrl, biasprm = self._views
        _gh_contact_control(site_xpos, cvel, subtree_com, self._idx, self._prm, self.contact, self.stick,
                            self.anchor, self.force, self.vel, self.dfdv, self.xd_prev, self._act, ctrl, biasprm)


def devices(p: Mapping[str, Any]) -> tuple:
    out = (SoftJointLimits(),) if p["soft_limits"] else ()
    tm = None
    if p["ground"] == "treadmill":
        tm = Treadmill(p["treadmill_speed"])
        out += (tm,)
    if p["contact"] == "gh":
        out += (GHGroundContact(mu_slide=p["ground_friction"], mu_stick=p["ground_friction"] + 0.1, treadmill=tm),)
    return out


def constants(p: Mapping[str, Any]) -> dict[str, float]:
    return {"m_total": M_TOTAL, "m_hat": M_HAT, "g": 9.81, "leg_length": 1.0}


RIG = RigDefinition(
    name="gh2010_walker",
    scene="gh2010_walker/scene.xml",
    description="Geyer & Herr (2010) planar 7-segment human walker, reflex-driven by 14 virtual muscles",
    params=PARAMS,
    edit_spec=edit_spec,
    sensors=sensors,
    devices=devices,
    constants=constants,
    control_period=0.001,
    bench_experiment="gh2010-walker",
    bench_overrides={},  # the default (nominal gains) walks: the bench times a full walk
)
