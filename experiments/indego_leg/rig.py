"""``indego_leg``: a human right leg wearing the Indego exoskeleton (seed 002 chapter 5), on a
dynamometer or over a split-belt instrumented treadmill.

Model: ``models/indego_leg/indego_leg.xml`` (figures and sources in the model card, README.md there).
The human (pelvis, thigh, shank, foot; Winter's segment tables, :data:`WINTER`) and the Indego
(hip segment, thigh segment with the hip and knee motors, shank segment, un-actuated ankle with an
encoder, foot plate with two force-sensing resistors) are separate bodies. The exo's thigh and shank
segments hold cuffs on spring-damper strap joints (``<cuff>_strap_x``, ``_z``, ``_rot``); each cuff
is welded to the limb, so everything the exo gives the leg passes through the straps, and the strap
joints' spring-damper force is the *cuff interaction force* (:func:`cuff_forces`).

Stations (``--set station=``; the engine's ``scene`` key stays a path to another MJCF file):

* ``treadmill`` (default, ``treadmill.xml``): the pelvis on a harness over the right belt of a split
  treadmill built by :func:`edit_spec` (``add_treadmill(split=True)``): slides ``pelvis_x``,
  ``pelvis_z`` and hinge ``pelvis_tilt``, each with a servo actuator (``harness_*``), and
  ``contra_leg``, a vertical force on the pelvis standing in for the absent left leg. The
  :class:`SimulatedHuman` device owns the human's joint actuators and the harness; the experiment
  builds it with its gait reference. The belt device is the engine's
  :class:`~leg_testbench.treadmill.Treadmill` with the roller pitch-inertia artifact
  (``pitch_inertia``, the figure ``treadmill-compensation`` uses).
* ``biodex`` (``biodex.xml``): the pelvis fixed in the chair, the hip held at 0° by the thigh
  strap, the dynamometer arm on the knee axis strapped to the shin; the :class:`Dynamometer` device
  servoes it to the protocol's angle, and ``dyno_torque`` reads the torque the leg puts on the arm.
  The human is relaxed (:class:`RelaxedHuman`).

Sensors the controller sees: exo encoders ``hip_angle``, ``knee_angle``, ``ankle_angle`` (+
``_velocity``), FSRs ``fsr_heel``, ``fsr_toe`` [N]; treadmill: ``trunk_pitch`` (+ velocity; the
Indego's trunk sensor, pelvis tilt, the hip's flexion sense) and ``contra_load`` [N] (the other
leg's foot load); biodex: ``dyno_angle``, ``dyno_torque``. Actuators: ``exo_hip``, ``exo_knee``
[N m], 40 N m (devices.md §2; ``exo_motors=off``: 0). Convention: natural (hip/knee flexion, ankle
dorsiflexion > 0). Constants told to a controller: ``body_mass``, ``exo_mass`` [kg], ``g``,
``exo_torque_limit`` [N m].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import mujoco
import numpy as np

from leg_testbench.actuators import PowerLimitedDrive
from leg_testbench.rig import Param, RigDefinition, spec_element
from leg_testbench.sensing import Encoder, ForceSensor, Noise
from leg_testbench.treadmill import add_treadmill

# Winter, D.A. (2009) Biomechanics and Motor Control of Human Movement, 4th ed., Table 4.1:
# segment mass / body mass, COM / segment length from the proximal end, radius of gyration about
# the COM / segment length; lengths / height from Drillis & Contini (Winter Fig. 4.1).
WINTER = {
    "thigh": dict(mass=0.100, com=0.433, gyration=0.323, length=0.245),
    "shank": dict(mass=0.0465, com=0.433, gyration=0.302, length=0.246),
    "foot": dict(mass=0.0145, com=0.50, gyration=0.475, length=0.152),
}
BODY_MASS, BODY_HEIGHT = 74.0, 1.75  # seed 002 §2.1 subject means [kg, m]; the XML's geometry
FOOT_SEGMENT = 0.16  # m, ankle to metatarsal II head (Winter's foot segment; estimate for H = 1.75 m)
FOOT_COM = (0.08, -0.04)  # Winter's foot COM from the ankle (x ahead, z up) [m]: foot + toes together
# Toes (the segment distal to the metatarsophalangeal joint): share of the foot mass from the OpenSim
# gait2392 model's segments (calcn 1.25 kg, toes 0.2166 kg: 0.148); COM in the toe frame [m] (box centre)
TOE_MASS_SHARE = 0.2166 / (1.25 + 0.2166)
TOE_COM = (0.035, 0.01)
# MTP joint: 0.73 of the foot length (0.266 m) from the heel, 0.145 m ahead of the ankle, 12 mm above
# the sole (XML). Passive quasi-stiffness: Kim et al. (2012, Int. J. Precis. Eng. Manuf. 13(8)
# 1481-1485, 22 adults, barefoot walking): peak MTP moment 0.13 N m/kg at pre-swing; at a typical MTP
# extension there of ~25 deg (0.44 rad) that is 0.30 N m/(rad kg) (the angle is an estimate), 22 N m/rad
# at 74 kg. Damping: estimate.
MTP_STIFFNESS_PER_KG = 0.13 / math.radians(25.0)
MTP_DAMPING = 0.5
# Indego, one leg + the hip segment (devices.md §2: 12 kg device; the split is an estimate)
EXO_MASS = {"exo_hip": 2.0, "exo_thigh": 3.4, "exo_shank": 1.1, "exo_foot": 0.3, "thigh_cuff": 0.1, "shank_cuff": 0.1}
EXO_TOTAL = 12.0
EXO_TORQUE_LIMIT = 40.0  # N m, hip and knee (devices.md §2, Farris et al. 2011)
CUFFS = ("thigh", "shank")
HUMAN_JOINTS = ("hip", "knee", "ankle")
RIGHT_BELT_Y = -0.16  # centre of belt_right of the default split treadmill [m]
# roller / belt-loop pitch inertia J [kg m]: the figure treadmill-compensation fits to the shared files
PITCH_INERTIA = 2.75
# fall-arrest harness rope slack below the pelvis target [m] (SimulatedHuman vertical="contra_leg"; estimate)
HARNESS_SLACK = 0.05

PARAMS = (
    Param("station", "treadmill", "", "'treadmill': harness over the split-belt treadmill; 'biodex': in the "
          "dynamometer", choices=("treadmill", "biodex")),
    Param("body_mass", BODY_MASS, "kg", "the wearer's mass (segments by Winter's Table 4.1)", 40.0, 150.0),
    Param("strap_stiffness", 10000.0, "N/m", "cuff strap + soft tissue, each translational axis (estimate)", 100.0, 1e6),
    Param("strap_rot_stiffness", 20.0, "N m/rad", "cuff strap rotational stiffness on the limb (estimate)", 0.1, 1e4),
    Param("strap_damping", 200.0, "N s/m", "cuff strap damping, translational (estimate)", 0.0, 1e5),
    Param("fsr_noise", 2.0, "N", "FSR noise, std (estimate)", 0.0, 100.0),
    Param("encoder_counts", 65536, "1/rev", "exo joint encoders (estimate: 16-bit absolute)", 16, 10**9),
    Param("velocity_cutoff_hz", 50.0, "Hz", "encoder velocity low-pass (estimate)", 1.0, 1e4),
    Param("pitch_inertia", PITCH_INERTIA, "kg m", "treadmill roller/belt pitch inertia: My artifact -J dv/dt", 0.0, 100.0),
    Param("mtp_stiffness", MTP_STIFFNESS_PER_KG, "N m/(rad kg)", "passive MTP (toe) joint quasi-stiffness per body "
          "mass (Kim et al. 2012: 0.13 N m/kg peak at ~25 deg)", 0.0, 100.0),
    Param("mtp_damping", MTP_DAMPING, "N m s/rad", "passive MTP joint damping (estimate)", 0.0, 100.0),
    Param("exo_motors", "on", "", "the Indego's hip and knee motor amplifiers: 'off' delivers no torque whatever "
          "the controller commands (the experiments' motors-off reference runs)", choices=("on", "off")),
)


def human_masses(body_mass: float) -> dict[str, float]:
    """Segment masses [kg] of the wearer (Winter Table 4.1)."""
    return {seg: WINTER[seg]["mass"] * body_mass for seg in WINTER}


def carried_mass(body_mass: float) -> float:
    """Pelvis load over the treadmill: the wearer minus this leg, plus the exo's other leg [kg]."""
    leg = sum(human_masses(body_mass).values())
    exo_leg = sum(m for name, m in EXO_MASS.items() if name != "exo_hip")
    return body_mass - leg + (EXO_TOTAL - EXO_MASS["exo_hip"] - exo_leg)


def edit_spec(spec: mujoco.MjSpec, p: Mapping[str, Any]) -> None:
    for seg, mass in human_masses(p["body_mass"]).items():
        body = spec_element(spec, "body", seg)
        w = WINTER[seg]
        length = FOOT_SEGMENT if seg == "foot" else w["length"] * BODY_HEIGHT
        body.mass = mass
        i = mass * (w["gyration"] * length) ** 2
        body.inertia = [i, i, 0.1 * i]
        if seg != "foot":
            body.ipos = [0.0, 0.0, -w["com"] * length]
    _split_toes(spec, human_masses(p["body_mass"])["foot"])
    mtp = spec_element(spec, "joint", "mtp")
    mtp.stiffness[0] = p["mtp_stiffness"] * p["body_mass"]
    mtp.damping[0] = p["mtp_damping"]
    for name, mass in EXO_MASS.items():
        spec_element(spec, "body", name).mass = mass
    for cuff in CUFFS:
        for axis in ("x", "z"):
            j = spec_element(spec, "joint", f"{cuff}_strap_{axis}")
            j.stiffness[0] = p["strap_stiffness"]
            j.damping[0] = p["strap_damping"]
        spec_element(spec, "joint", f"{cuff}_strap_rot").stiffness[0] = p["strap_rot_stiffness"]
    if p["station"] == "treadmill":
        _mount_on_treadmill(spec, p)


def _split_toes(spec: mujoco.MjSpec, foot_mass: float) -> None:
    """Winter's foot (mass, COM) shared between the rear foot and the toes (TOE_MASS_SHARE): the two
    together have Winter's mass and COM."""
    foot, toes = spec_element(spec, "body", "foot"), spec_element(spec, "body", "toes")
    m_toe = TOE_MASS_SHARE * foot_mass
    m_rear = foot_mass - m_toe
    toe_com = np.array(toes.pos)[[0, 2]] + np.array(TOE_COM)  # in the foot frame
    rear = (foot_mass * np.array(FOOT_COM) - m_toe * toe_com) / m_rear
    foot.mass, toes.mass = m_rear, m_toe
    foot.ipos = [float(rear[0]), 0.0, float(rear[1])]
    toes.ipos = [TOE_COM[0], 0.0, TOE_COM[1]]
    i = foot.inertia[0]
    foot.inertia = [i * m_rear / foot_mass, i * m_rear / foot_mass, 0.1 * i * m_rear / foot_mass]
    it = m_toe * 0.02**2  # toe box about its COM (estimate)
    toes.inertia = [it, it, 0.5 * it]


def _mount_on_treadmill(spec: mujoco.MjSpec, p: Mapping[str, Any]) -> None:
    add_treadmill(spec, split=True)
    pelvis = spec_element(spec, "body", "pelvis")
    pelvis.pos = [0.0, RIGHT_BELT_Y, 0.95]
    pelvis.mass = carried_mass(p["body_mass"])
    pelvis.inertia = [2.0, 2.0, 2.0]  # the carried trunk's pitch inertia is servoed away (estimate)
    hinge, slide = mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE
    pelvis.add_joint(name="pelvis_x", type=slide, axis=[1, 0, 0])
    pelvis.add_joint(name="pelvis_z", type=slide, axis=[0, 0, 1])
    pelvis.add_joint(name="pelvis_tilt", type=hinge, axis=[0, -1, 0])
    for name, joint in (("harness_x", "pelvis_x"), ("harness_z", "pelvis_z"), ("harness_tilt", "pelvis_tilt"),
                        ("contra_leg", "pelvis_z")):
        act = spec.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    spec.add_sensor(name="contra_leg_force", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                    objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname="contra_leg")


def sensors(p: Mapping[str, Any]) -> tuple:
    counts, fc = p["encoder_counts"], p["velocity_cutoff_hz"]
    out = [Encoder(f"{j}_angle", f"exo_{j}", counts, velocity=f"{j}_velocity", velocity_cutoff_hz=fc)
           for j in HUMAN_JOINTS]
    out += [ForceSensor(f"fsr_{pad}", f"fsr_{pad}", noise=Noise(p["fsr_noise"])) for pad in ("heel", "toe")]
    if p["station"] == "treadmill":
        out += [Encoder("trunk_pitch", "pelvis_tilt", counts, velocity="trunk_pitch_velocity", velocity_cutoff_hz=fc),
                ForceSensor("contra_load", "contra_leg_force", noise=Noise(p["fsr_noise"]))]
    else:
        out += [Encoder("dyno_angle", "dyno", 2**20),
                # torque of the leg on the arm = minus the servo's torque (knee-flexion sense)
                ForceSensor("dyno_torque", "dyno_torque", "N m", scale=-1.0)]
    return tuple(out)


def drives(p: Mapping[str, Any]) -> tuple:
    src = "devices.md §2 (Farris et al. 2011): 40 N m maximum, hip and knee"
    limit = EXO_TORQUE_LIMIT if p["exo_motors"] == "on" else 0.0  # amplifiers off: no torque
    return tuple(PowerLimitedDrive(a, limit, source=src) for a in ("exo_hip", "exo_knee"))


def constants(p: Mapping[str, Any]) -> dict[str, float]:
    """Figures a controller may be told: the wearer's and the exo's mass [kg], g [m/s^2], the motors'
    torque limit [N m]."""
    return {"body_mass": float(p["body_mass"]), "exo_mass": EXO_TOTAL, "g": 9.81, "exo_torque_limit": EXO_TORQUE_LIMIT}


def devices(p: Mapping[str, Any]) -> tuple:
    return (RelaxedHuman(),) if p["station"] == "biodex" else ()


def scene_for(p: Mapping[str, Any]) -> str:
    return f"indego_leg/{p['station']}.xml"


# -- devices and measurements ---------------------------------------------------------------------

class RelaxedHuman:
    """A relaxed wearer: the human's joint actuators give no moment (the device owns them)."""

    NAMES = tuple(f"human_{j}" for j in HUMAN_JOINTS)

    def owned_actuators(self, model: mujoco.MjModel) -> tuple[int, ...]:
        return tuple(model.actuator(n).id for n in self.NAMES)

    def reset(self, model, data) -> None:
        for i in self.owned_actuators(model):
            data.ctrl[i] = 0.0

    def control(self, model, data) -> None:
        pass

    def compiled_control(self, model, data) -> tuple:
        return ()  # nothing after reset


class Dynamometer:
    """The Biodex servo: holds (isometric) or moves (isokinetic) its arm along ``angle(t)`` [rad,
    knee-flexion sense]; owns actuator ``dyno``."""

    def __init__(self, angle: Callable[[float], float]):
        self.angle = angle
        self._act = -1

    def owned_actuators(self, model: mujoco.MjModel) -> tuple[int, ...]:
        return (model.actuator("dyno").id,)

    def reset(self, model, data) -> None:
        self._act = model.actuator("dyno").id
        data.ctrl[self._act] = self.angle(float(data.time))

    def control(self, model, data) -> None:
        data.ctrl[self._act] = self.angle(data.time)

    def compiled_control(self, model, data):
        """:meth:`control` as a compiled-loop part where the angle is a protocol Timeline's knee angle."""
        timeline = getattr(self.angle, "__self__", None)
        table = timeline.table() if getattr(self.angle, "__name__", "") == "knee_angle" and hasattr(
            timeline, "table") else None
        if table is None:
            return None
        from leg_testbench.compiled import Call

        from .biodex import _knee_on_timeline

        return (Call(_knee_on_timeline, (*table, data.ctrl, self._act), with_time=True),)


class SimulatedHuman:
    """The wearer on the treadmill: joint servos on the human's hip, knee and ankle following
    ``reference(t) -> (q[3], qd[3], pelvis_z, pelvis_tilt, contra_force[, pelvis_z_rate])`` (rad,
    rad/s, m, rad, N, m/s), the harness holding the pelvis and the other leg's vertical load on it.
    Servo torque = kp (q_ref − q) + kd (q̇_ref − q̇); these are the human's net joint moments (the
    "inverse dynamics" of the rig's human).

    Harness: x, z and tilt are spring-dampers on the error to the reference (x at 0; z on the height and,
    if the reference gives one, its rate, else rate 0; tilt on the reference), ``harness_k``,
    ``harness_c``, plus a constant upward force ``lift`` [N] on the pelvis (the body-weight share a
    harness carries; default 0). Default z: 10 kN/m, 2 kN·s/m, a stiff height servo: the vertical load
    on the belt is then set by how far the kinematic leg is pushed into the belt (see the model card's
    Known limits; indego-walk's ``height_reference``, ``harness_kz`` and ``harness_cz`` change it)."""

    ACTUATORS = ("human_hip", "human_knee", "human_ankle", "harness_x", "harness_z", "harness_tilt", "contra_leg")

    def __init__(self, reference, kp=(6000.0, 3000.0, 1000.0), kd=(150.0, 60.0, 15.0), harness_k=(3000.0, 10000.0, 3000.0),
                 harness_c=(1000.0, 2000.0, 150.0), lift: float = 0.0, vertical: str = "harness"):
        if vertical not in ("harness", "contra_leg"):
            raise ValueError(f"vertical {vertical!r}: 'harness' or 'contra_leg'")
        self.vertical = vertical
        self.reference = reference
        self.kp, self.kd = np.array(kp), np.array(kd)
        self.hk, self.hc = np.array(harness_k), np.array(harness_c)
        self.lift = float(lift)

    def owned_actuators(self, model: mujoco.MjModel) -> tuple[int, ...]:
        return tuple(model.actuator(n).id for n in self.ACTUATORS)

    def reset(self, model, data) -> None:
        self._act = self.owned_actuators(model)
        jq = [model.joint(j) for j in HUMAN_JOINTS + ("pelvis_x", "pelvis_z", "pelvis_tilt")]
        self._qadr = np.array([int(j.qposadr[0]) for j in jq])
        self._dadr = np.array([int(j.dofadr[0]) for j in jq])
        self.control(model, data)

    def control(self, model, data) -> None:
        ref = self.reference(data.time)
        q_ref, qd_ref, z_ref, tilt_ref, contra = ref[:5]
        zd_ref = ref[5] if len(ref) > 5 else 0.0
        q, qd = data.qpos[self._qadr], data.qvel[self._dadr]
        tau = self.kp * (q_ref - q[:3]) + self.kd * (qd_ref - qd[:3])
        if len(ref) > 6:
            tau = tau + ref[6]  # the feedforward moments of the reference (inverse dynamics)
        target, rate = (0.0, z_ref, tilt_ref), (0.0, zd_ref, 0.0)
        ctrl, act = data.ctrl, self._act
        for i in range(3):
            ctrl[act[i]] = tau[i]
            ctrl[act[3 + i]] = self.hk[i] * (target[i] - q[3 + i]) + self.hc[i] * (rate[i] - qd[3 + i])
        if self.vertical == "contra_leg":
            # the height spring-damper is the other leg's, acting only while that foot is on the ground
            # (its reference load > 0) and only pushing: this leg alone holds the pelvis in its single support
            spring = ctrl[act[4]]
            # the harness itself is a fall-arrest rope, slack until the pelvis is HARNESS_SLACK below its
            # target (then the same spring-damper, pulling up only): it holds a wearer hung clear of the belt
            rope = self.hk[1] * (z_ref - HARNESS_SLACK - q[4]) + self.hc[1] * (zd_ref - qd[4])
            ctrl[act[4]] = self.lift + (max(rope, 0.0) if q[4] < z_ref - HARNESS_SLACK else 0.0)
            ctrl[act[6]] = max(contra + spring, 0.0) if contra > 0.0 else 0.0
        else:
            ctrl[act[4]] += self.lift
            ctrl[act[6]] = contra


def cuff_forces(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
    """In-plane strap force magnitude [N] of each cuff (the spring-damper force of its strap slides)."""
    out = {}
    for cuff in CUFFS:
        fx = data.qfrc_passive[model.joint(f"{cuff}_strap_x").dofadr[0]]
        fz = data.qfrc_passive[model.joint(f"{cuff}_strap_z").dofadr[0]]
        out[cuff] = math.hypot(fx, fz)
    return out


class CuffProbe:
    """Probe: cuff interaction forces [N] (thigh, shank) and the strap moments [N m], after the step."""

    names = ("thigh_cuff_force", "shank_cuff_force", "thigh_cuff_moment", "shank_cuff_moment")
    after_step = True

    def __init__(self, model: mujoco.MjModel):
        self._d = [(int(model.joint(f"{c}_strap_x").dofadr[0]), int(model.joint(f"{c}_strap_z").dofadr[0]),
                    int(model.joint(f"{c}_strap_rot").dofadr[0])) for c in CUFFS]

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        f = data.qfrc_passive
        for k, (dx, dz, dr) in enumerate(self._d):
            out[k] = math.hypot(f[dx], f[dz])
            out[2 + k] = f[dr]


RIG = RigDefinition(
    name="indego_leg",
    scene="indego_leg/treadmill.xml",
    scene_for=scene_for,
    description="human leg wearing the Indego (hip/knee motors, strapped cuffs, FSRs) on a Biodex or a split-belt "
                "treadmill (seed 002)",
    params=PARAMS,
    edit_spec=edit_spec,
    sensors=sensors,
    drives=drives,
    devices=devices,
    constants=constants,
    control_period=0.001,
    bench_experiment="indego-biodex",
    bench_overrides={"tests": "max_df"},
)

__all__ = ["RIG", "WINTER", "CuffProbe", "Dynamometer", "RelaxedHuman", "SimulatedHuman", "carried_mass",
           "cuff_forces", "human_masses"]
