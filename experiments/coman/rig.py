"""COMAN (seed 001 §II): 23-DOF compliant humanoid on the instrumented treadmill.

Model: ``models/coman/coman.xml`` (generated from the public URDF figures, ``models/coman/README.md``).
The six sagittal leg joints (HipSag, KneeSag, AnkSag) are series elastic (``leg_testbench.sea``): the
controller commands a torque reference ``<J>_torque_ref`` [N m] that the drive's PI torque loop tracks
(seed §III-A); the other 17 joints are stiff position servos, commanded by ``<J>_position`` [rad].

Sensors the controller sees (seed §II-A/B): joint encoders on the 23 link joints (``<J>``, velocity
``<J>_velocity``) and on the 6 SEA motors (``<J>_motor_angle``); torque sensors ``<J>_torque`` on the
SEA joints (spring deflection × k, uniform noise ± ``torque_noise``, 0.4 N m: §II-B); 6-axis F/T
sensors below the ankles ``<s>_ft_{fx,fy,fz,tx,ty,tz}`` (s = l, r; the wrench the ground puts on the
sole, in the sensor frame: fz > 0 standing, torques about the sensor point 0.065 m below the ankle);
an IMU on the waist ``imu_gyro_{x,y,z}`` [rad/s], ``imu_acc_{x,y,z}`` [m/s²] and an orientation output
``imu_quat_{w,x,y,z}`` (sensor frame of the URDF's imu_link).

Modes (``--set mode=``): ``planar`` (default; the seed's simulation, §II-B): the waist on root joints
``root_x`` (slide x), ``root_z`` (slide z, qpos = waist height above the belt) and ``root_pitch``
(hinge y); ``3d``: floating base (free joint ``root``). ``mount=hanging`` removes the root joints and
hangs the waist ``hang_height`` above the belt (the seed's start: suspended above the treadmill).

Conventions: the URDF's (MuJoCo) joint signs, which are the seed's Fig. 1 for the sagittal joints:
hip flexion < 0, knee flexion > 0, ankle dorsiflexion < 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco

from leg_testbench.rig import Param, RigDefinition, compile_scene, resolve_params, spec_element
from leg_testbench.sea import SEAFigures, SeriesElasticActuators, configure
from leg_testbench.sensing import Encoder, ForceSensor, Noise
from leg_testbench.treadmill import Treadmill

SEA_JOINTS = ("RHipSag", "RKneeSag", "RAnkSag", "LHipSag", "LKneeSag", "LAnkSag")
WAIST_JOINTS = ("WaistLat", "WaistSag", "WaistYaw")
LEG_JOINTS = tuple(f"{s}{j}" for s in "RL" for j in ("HipSag", "HipLat", "HipYaw", "KneeSag", "AnkLat", "AnkSag"))
ARM_JOINTS = tuple(f"{s}{j}" for s in "RL" for j in ("ShSag", "ShLat", "ShYaw", "Elbj"))
JOINTS = WAIST_JOINTS + LEG_JOINTS + ARM_JOINTS  # the 23 DOF
STIFF_JOINTS = tuple(j for j in JOINTS if j not in SEA_JOINTS)
ARM_TORQUE_JOINTS = tuple(f"{s}{j}" for s in "LR" for j in ("ShSag", "ShLat", "Elbj"))  # eq. (5) joints
ACCESSORIES = ("Xtion_body", "RSoftHand", "LSoftHand")
STAND_HEIGHT = 0.09 + 0.201 + 0.1234 + 0.1024  # waist origin above the sole, straight legs (URDF) [m]
FT_AXES = ("fx", "fy", "fz", "tx", "ty", "tz")

PARAMS = (
    Param("mode", "planar", "", "'planar': waist on root joints slide x, slide z, hinge pitch (seed §II-B); "
          "'3d': floating base", choices=("planar", "3d")),
    Param("mount", "free", "", "'free': on the belt; 'hanging': waist fixed hang_height above the belt",
          choices=("free", "hanging")),
    Param("hang_height", STAND_HEIGHT + 0.05, "m", "waist height above the belt with mount=hanging", 0.3, 2.0),
    Param("accessories", False, "", "keep the configured URDF's Xtion camera (0.59 kg) and SoftHands (2 x 0.3 kg)"),
    Param("treadmill_speed", 0.0, "m/s", "belt speed (positive: belt top moves towards -x)", 0.0, 3.0),
    Param("sea_stiffness", 300.0, "N m/rad", "SEA spring stiffness, all six sagittal joints (ESTIMATE, model card; "
          "not in the public URDF)", 10.0, 1e5),
    Param("sea_rotor_inertia", 0.1, "kg m^2", "SEA motor-side inertia reflected to the link (ESTIMATE: ~1e-5 kg m^2 "
          "rotor + wave generator x 100^2)", 1e-4, 10.0),
    Param("sea_rotor_damping", 3.0, "N m s/rad", "SEA motor-side viscous damping (the URDF's joint damping 3.0, "
          "placed on the motor side)", 0.0, 100.0),
    Param("sea_spring_damping", 0.5, "N m s/rad", "damping of the SEA spring (ESTIMATE)", 0.0, 100.0),
    Param("sea_kp", 5.0, "", "PI torque loop proportional gain (motor N m per N m of error)", 0.0, 100.0),
    Param("sea_ki", 60.0, "1/s", "PI torque loop integral gain", 0.0, 1e4),
    Param("sea_kd", 12.0, "N m s/rad", "damping on the spring deflection rate (motor - link encoder velocity) "
          "in the torque loop; 0 = pure PI", 0.0, 1000.0),
    Param("sea_torque_limit", 50.0, "N m", "SEA motor torque limit, link side (URDF effort 50: a placeholder)",
          0.1, 1000.0),
    Param("sea_loop_period", 0.0005, "s", "PI torque loop sample time (ESTIMATE: every physics step, 2 kHz)",
          1e-5, 0.01),
    Param("torque_noise", 0.4, "N m", "uniform noise amplitude of the SEA torque sensors (seed §II-B: 0.4 N m)",
          0.0, 10.0),
    Param("joint_damping", 3.0, "N m s/rad", "viscous damping of the 17 stiff joints (URDF: 3.0)", 0.0, 100.0),
    Param("servo_kp", 1000.0, "N m/rad", "position servo stiffness of the stiff joints (ESTIMATE)", 1.0, 1e5),
    Param("servo_kv", 10.0, "N m s/rad", "position servo damping of the stiff joints (ESTIMATE)", 0.0, 1e3),
    Param("servo_torque_limit", 50.0, "N m", "stiff joints' torque limit (URDF effort 50: a placeholder)", 0.1, 1000.0),
    Param("encoder_counts", 2**16, "1/rev", "link and motor encoder resolution (ESTIMATE)", 16, 10**9),
    Param("velocity_cutoff_hz", 100.0, "Hz", "encoder velocity low-pass (ESTIMATE)", 1.0, 1e5),
    Param("ground_friction", 1.0, "", "foot-belt sliding friction (ESTIMATE; MuJoCo default)", 0.05, 3.0),
    Param("friction_cone", "elliptic", "", "MuJoCo friction cone of the contacts: 'elliptic' with impratio 10 "
          "holds a loaded foot; 'pyramidal' (MuJoCo's default) lets it creep on the belt under a sustained "
          "tangential load or yaw moment (model card)", choices=("pyramidal", "elliptic")),
    Param("impratio", 10.0, "", "MuJoCo impratio: frictional-to-normal constraint impedance (MuJoCo's default 1 "
          "lets feet creep; 10 stops most of it)", 1.0, 100.0),
    Param("joint_friction", 0.0, "N m", "Coulomb friction (MuJoCo frictionloss) on the six sagittal leg joints, "
          "link side: the plant's unmodelled friction of seed 001 §IV-C (0: the seed's frictionless model)",
          0.0, 50.0),
    Param("rotor_friction", 0.0, "N m", "Coulomb friction on the SEA motor sides (inside the torque loop)",
          0.0, 50.0),
    Param("arm_control", "position", "", "'position': the arms' stiff servos; 'torque': ShSag, ShLat, Elbj "
          "torque-driven (<J>_torque, for eq. (5) impedance; no joint damping on them), ShYaw stays a servo",
          choices=("position", "torque")),
    Param("arm_rotor_inertia", 0.1, "kg m^2", "arm_control=torque: the reflected motor inertia (armature) of the "
          "torque-driven ShSag, ShLat, Elbj, link side (ESTIMATE, the figure of sea_rotor_inertia: the motor drives "
          "the joint through its gear whatever the control law); the position servos stand for joint and motor "
          "together", 0.0, 10.0),
    Param("bumps", False, "", "two trapezoidal bumps (one per foot lane) as mocap bodies, hidden under the belt "
          "until an experiment places them (seed 001 §III-D)"),
)

# Trapezoidal bump (seed 001 §III-D): base BUMP_BASE long, top BUMP_TOP long, BUMP_HEIGHT high, BUMP_WIDTH
# wide; its mocap body is placed at z = h − BUMP_HEIGHT for a protrusion h above the belt (the rest is
# inside the belt, with which it does not collide). Only the feet collide with it (contype 2).
BUMP_BASE, BUMP_TOP, BUMP_HEIGHT, BUMP_WIDTH = 0.16, 0.08, 0.05, 0.10
BUMP_HIDDEN_Z = -0.2


def sea_figures(p: Mapping[str, Any]) -> SEAFigures:
    return SEAFigures(stiffness=p["sea_stiffness"], rotor_inertia=p["sea_rotor_inertia"],
                      rotor_damping=p["sea_rotor_damping"], spring_damping=p["sea_spring_damping"],
                      kp=p["sea_kp"], ki=p["sea_ki"], kd=p["sea_kd"], torque_limit=p["sea_torque_limit"])


def edit_spec(spec: mujoco.MjSpec, p: Mapping[str, Any]) -> None:
    waist = spec_element(spec, "body", "Waist")
    spec.delete(spec_element(spec, "joint", "root"))
    if p["mount"] == "hanging":
        waist.pos = [0.0, 0.0, p["hang_height"]]
    elif p["mode"] == "planar":
        # qpos of root_z = waist height: the body sits at its pos when qpos = ref
        waist.pos = [0.0, 0.0, STAND_HEIGHT + 0.002]
        waist.add_joint(name="root_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
        waist.add_joint(name="root_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0], ref=STAND_HEIGHT + 0.002)
        waist.add_joint(name="root_pitch", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 1.0, 0.0])
        for j in ("root_x", "root_z", "root_pitch"):
            joint = spec_element(spec, "joint", j)
            joint.damping[0] = 0.0
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    else:
        waist.add_freejoint(name="root")
    if not p["accessories"]:
        for name in ACCESSORIES:
            spec.delete(spec_element(spec, "body", name))
    configure(spec, SEA_JOINTS, sea_figures(p))
    for j in STIFF_JOINTS:
        spec_element(spec, "joint", j).damping[0] = p["joint_damping"]
        a = spec_element(spec, "actuator", f"{j}_position")
        a.set_to_position(kp=p["servo_kp"], kv=p["servo_kv"])
        a.forcerange = [-p["servo_torque_limit"], p["servo_torque_limit"]]
    spec.option.cone = (mujoco.mjtCone.mjCONE_ELLIPTIC if p["friction_cone"] == "elliptic"
                        else mujoco.mjtCone.mjCONE_PYRAMIDAL)
    spec.option.impratio = p["impratio"]
    for s in "lr":
        spec_element(spec, "geom", f"{s}_foot").friction[0] = p["ground_friction"]
    spec_element(spec, "geom", "belt").friction[0] = p["ground_friction"]
    for j in SEA_JOINTS:
        spec_element(spec, "joint", j).frictionloss = p["joint_friction"]
        spec_element(spec, "joint", f"{j}_rotor").frictionloss = p["rotor_friction"]
    for s, body in (("l", "LWrMot3"), ("r", "RWrMot3")):  # the wrist the operator holds (seed §III-C)
        spec_element(spec, "body", body).add_site(name=f"{s}_wrist", size=[0.01] * 3)
    if p["bumps"]:
        add_bumps(spec)
    if p["arm_control"] == "torque":
        for j in ARM_TORQUE_JOINTS:
            spec.delete(spec_element(spec, "actuator", f"{j}_position"))
            joint = spec_element(spec, "joint", j)
            joint.damping[0] = 0.0
            joint.armature = p["arm_rotor_inertia"]
            a = spec.add_actuator(name=f"{j}_torque", target=j, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.set_to_motor()
            a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.forcerange = [-p["servo_torque_limit"], p["servo_torque_limit"]]


def add_bumps(spec: mujoco.MjSpec) -> None:
    b, t, h, w = BUMP_BASE / 2, BUMP_TOP / 2, BUMP_HEIGHT, BUMP_WIDTH / 2
    verts = [(-b, -w, 0), (b, -w, 0), (-b, w, 0), (b, w, 0), (-t, -w, h), (t, -w, h), (-t, w, h), (t, w, h)]
    spec.add_mesh(name="bump", uservert=[c for v in verts for c in v])
    for s in "lr":
        body = spec.worldbody.add_body(name=f"{s}_bump", mocap=True, pos=[0.0, 0.0, BUMP_HIDDEN_Z])
        body.add_geom(name=f"{s}_bump", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="bump", contype=2, conaffinity=2,
                      friction=[1.0, 0.005, 0.0001], rgba=[0.8, 0.5, 0.2, 1.0])
        spec_element(spec, "geom", f"{s}_foot").conaffinity = 3


def sensors(p: Mapping[str, Any]) -> tuple:
    n, fc = p["encoder_counts"], p["velocity_cutoff_hz"]
    out = [Encoder(j, j, n, velocity=f"{j}_velocity", velocity_cutoff_hz=fc) for j in JOINTS]
    out += [Encoder(f"{j}_motor_angle", f"{j}_rotor", n) for j in SEA_JOINTS]
    noise = Noise(p["torque_noise"], "uniform")
    out += [ForceSensor(f"{j}_torque", f"{j}_deflection", "N m", scale=p["sea_stiffness"], noise=noise)
            for j in SEA_JOINTS]
    for s in "lr":
        # MuJoCo's force/torque sensors give the wrench the child (the sole) exerts on the parent (the
        # foot); the ground's wrench on the sole is its opposite (the sole body is massless).
        out += [ForceSensor(f"{s}_ft_{ax}", f"{s}_leg_ft_force", "N", component=i, scale=-1.0)
                for i, ax in enumerate(FT_AXES[:3])]
        out += [ForceSensor(f"{s}_ft_{ax}", f"{s}_leg_ft_torque", "N m", component=i, scale=-1.0)
                for i, ax in enumerate(FT_AXES[3:])]
    out += [ForceSensor(f"imu_gyro_{a}", "imu_gyro", "rad/s", component=i) for i, a in enumerate("xyz")]
    out += [ForceSensor(f"imu_acc_{a}", "imu_acc", "m/s^2", component=i) for i, a in enumerate("xyz")]
    out += [ForceSensor(f"imu_quat_{a}", "imu_quat", "", component=i) for i, a in enumerate("wxyz")]
    return tuple(out)


def devices(p: Mapping[str, Any]) -> tuple:
    sea = SeriesElasticActuators(SEA_JOINTS, sea_figures(p), noise=p["torque_noise"], period=p["sea_loop_period"])
    return (Treadmill(p["treadmill_speed"]), sea)


def constants(p: Mapping[str, Any]) -> dict[str, float]:
    return {"g": 9.81, "stand_height": STAND_HEIGHT, "sea_stiffness": p["sea_stiffness"]}


def sea_device(rig) -> SeriesElasticActuators:
    """The rig's SEA device (its torque loops)."""
    return next(d for d in rig.devices if isinstance(d, SeriesElasticActuators))


def treadmill_device(rig) -> Treadmill:
    return next(d for d in rig.devices if isinstance(d, Treadmill))


def onboard_model(params: Mapping[str, Any]) -> mujoco.MjModel:
    """COMAN as a controller's own (onboard) model holds it: compiled afresh from the rig's description
    with the rig parameters found in ``params`` (a ControllerContext's ``params``; ``scene`` too), a
    model separate from the plant's. A controller given other figures is a model mismatch, on purpose."""
    names = {q.name for q in PARAMS}
    p = resolve_params(PARAMS, {k: v for k, v in params.items() if k in names}, what="coman rig")
    scene = params.get("scene") or RIG.scene_path
    return compile_scene(scene, lambda spec: edit_spec(spec, p))[1]


RIG = RigDefinition(
    name="coman",
    scene="coman/scene.xml",
    description="COMAN 23-DOF compliant humanoid (SEA sagittal leg joints, PI torque loops) on the treadmill",
    params=PARAMS,
    edit_spec=edit_spec,
    sensors=sensors,
    devices=devices,
    constants=constants,
    control_period=0.001,
    bench_experiment="coman-walk",  # the gait under the reflex controller (falls end the timing early)
    joint_range_margin=lambda p: 0.1,
)
