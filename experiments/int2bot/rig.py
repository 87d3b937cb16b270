"""Int²Bot (seed 003): 2-DOF ankle/knee leg robot on a fixed foot.

Figures: Table III (masses, lengths, COM distances, inertias), eq. (4) friction, §III-A drives,
§III-B encoders. Estimates are marked and explained in models/int2bot/README.md, which also argues
the reading used here: I_a = 0.16939 kg m² (Table III prints 16.939) and eq. (4) as motor-shaft
torques over the joint speed (reflected to the joint with one gear ratio, ``friction_side=drive``).

Convention: the MJCF joints are natural (ankle dorsiflexion > 0, knee flexion > 0, 0 = upright,
both in rad). The seed writes ψ (shank from the downward vertical, 180° upright) and φ (knee,
0 straight). :func:`to_seed` and :func:`from_seed` are the one place that converts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from leg_testbench.actuators import PowerLimitedDrive
from leg_testbench.errors import BadInput
from leg_testbench.rig import Param, RigDefinition, spec_element
from leg_testbench.sensing import ActuatorTorqueSensor, Encoder

# Table III, at the default 0.6 m shank and thigh.
SHANK_LENGTH = 0.6
THIGH_LENGTH = 0.6
SHANK_MASS = 0.8001
THIGH_MASS = 0.2054
SHANK_COM = 0.4557  # from the ankle
THIGH_COM = 0.3411  # from the knee
THIGH_INERTIA = 0.0062  # about its COM
KNEE_ROTOR_INERTIA = 0.0305
# Table III prints I_a = 16.939 kg m²; read as 0.16939 kg m² (a factor-100 slip, model card "Reading of
# Table III"): the shank alone gives m_s l_s'² = 0.1662 kg m² of it, and only this reading fits the
# seed's own 0.5 Hz errors and its 0.8 Hz squats. `--set ankle_reduced_inertia=16.939` for the print.
ANKLE_REDUCED_INERTIA_AS_PRINTED = 16.939
ANKLE_REDUCED_INERTIA = 0.16939
# The rest of I_a after m_s l_s'² (0.0032 kg m²): the shank's inertia about its COM together with the
# drive train's share, which Table III does not separate; all of it is put on the shank body (estimate).
SHANK_COM_INERTIA = ANKLE_REDUCED_INERTIA - SHANK_MASS * SHANK_COM**2

ANKLE_GEAR = 50.0  # i_a = 1:50 (1:40 planetary and 4:5 belt), seed §III-A
KNEE_GEAR = 135.0  # i_k = 1:135

# Eq. (4) coefficients, seed units -> SI. 1 N cm = 0.01 N m; 1 N mm/rpm = 1e-3 N m / (2π/60 rad/s).
# The default reading (friction_side="drive"): torques at the motor shaft (N cm / N mm, the units of
# the drives' data), as functions of the joint speed q̇ of eq. (4), so both reflect to the link with
# one gear ratio; model card "Reading of eq. (4)".
N_MM_PER_RPM = 1e-3 * 60.0 / (2.0 * math.pi)
ANKLE_COULOMB = 4.02e-2  # N m
KNEE_COULOMB = 0.16e-2
ANKLE_VISCOUS = 0.45 * N_MM_PER_RPM  # N m s/rad
KNEE_VISCOUS = 0.016 * N_MM_PER_RPM

PARAMS = (
    Param("shank_length", SHANK_LENGTH, "m", "ankle-knee distance; shank parts keep their distance to the knee", 0.3, 0.9),
    Param("thigh_length", THIGH_LENGTH, "m", "knee-hip distance; thigh parts keep their distance to the hip", 0.3, 0.9),
    Param("ankle_reduced_inertia", ANKLE_REDUCED_INERTIA, "kg m^2",
          "I_a: shank about the ankle incl. drive train, at the default shank length (Table III's 16.939 read "
          "as 0.16939, model card)", 0.05, 100.0),
    Param("knee_rotor_inertia", KNEE_ROTOR_INERTIA, "kg m^2", "I_rt: knee actuator inertia (Table III)", 0.0, 1.0),
    Param("ankle_coulomb", ANKLE_COULOMB, "N m", "eq. (4) Coulomb friction, ankle, as printed in SI; "
          "at the joint x the factor of friction_side", 0.0, 50.0),
    Param("knee_coulomb", KNEE_COULOMB, "N m", "eq. (4) Coulomb friction, knee, as printed in SI; "
          "at the joint x the factor of friction_side", 0.0, 50.0),
    Param("ankle_viscous", ANKLE_VISCOUS, "N m s/rad", "eq. (4) viscous friction, ankle, as printed in SI; "
          "at the joint x the factor of friction_side", 0.0, 100.0),
    Param("knee_viscous", KNEE_VISCOUS, "N m s/rad", "eq. (4) viscous friction, knee, as printed in SI; "
          "at the joint x the factor of friction_side", 0.0, 100.0),
    Param("friction_side", "drive", "", "how eq. (4)'s coefficients are read: 'drive' (motor-shaft torques as functions "
          "of the joint speed q̇: Coulomb x i, viscous x i; the model card's reading), 'link' (as the joint's own, "
          "SI-converted) or 'motor' (motor-shaft torque per motor speed: Coulomb x i, viscous x i^2)",
          choices=("drive", "link", "motor")),
    Param("ankle_peak_power", 150.0, "W", "ankle drive output power limit (150 W motor, seed §III-A)", 1.0, 1e6),
    Param("knee_peak_power", 10.0, "W", "knee drive peak power (4.34 W motor overloaded to ~10 W, seed §III-A)", 0.1, 1e6),
    Param("ankle_peak_torque", 150.0, "N m", "ankle drive peak link torque (estimate, model card)", 0.1, 1e6),
    Param("knee_peak_torque", 4.0, "N m", "knee drive peak link torque (estimate, model card)", 0.01, 1e6),
    Param("drive_limits", True, "", "apply the drives' torque/power limits"),
    Param("ankle_encoder_counts", 40_000, "1/rev", "ankle encoder pulses per link revolution (seed §III-B)", 16, 10**9),
    Param("knee_encoder_counts", 108_000, "1/rev", "knee encoder pulses per link revolution (seed §III-B)", 16, 10**9),
    Param("safety_margin_deg", 5.0, "deg", "stop the run when a joint passes its range by this much "
          "(the hard stop gave way; estimate of a limit-switch margin)", 0.0, 180.0),
    Param("encoder_velocity_cutoff_hz", 100.0, "Hz",
          "low-pass on the encoder difference velocity (estimate; the seed does not say)", 0.1, 1e5),
)


# (Coulomb, viscous) factors from eq. (4)'s SI-converted coefficients to link-side joint friction.
FRICTION_REFLECTION = {
    "drive": ((ANKLE_GEAR, KNEE_GEAR), (ANKLE_GEAR, KNEE_GEAR)),
    "link": ((1.0, 1.0), (1.0, 1.0)),
    "motor": ((ANKLE_GEAR, KNEE_GEAR), (ANKLE_GEAR**2, KNEE_GEAR**2)),
}


def _ankle_armature(p: Mapping[str, Any]) -> float:
    """Drive-train share of I_a: Table III's I_a minus the shank's own inertia about the ankle."""
    own = SHANK_COM_INERTIA + SHANK_MASS * SHANK_COM**2
    armature = p["ankle_reduced_inertia"] - own
    if armature < -1e-12:
        raise BadInput(f"--set ankle_reduced_inertia: must be at least the shank's own {own:.4f} kg m^2")
    return max(armature, 0.0)


def constants(p: Mapping[str, Any]) -> dict[str, float]:
    """The figures of the seed's analytic model (eq. 1) for the rig as built with parameters p."""
    reflect_c, reflect_v = FRICTION_REFLECTION[p["friction_side"]]
    shank_com = SHANK_COM + (p["shank_length"] - SHANK_LENGTH)
    thigh_com = THIGH_COM + (p["thigh_length"] - THIGH_LENGTH)
    return {
        "I_a": _ankle_armature(p) + SHANK_COM_INERTIA + SHANK_MASS * shank_com**2,
        "I_rt": p["knee_rotor_inertia"], "I_t": THIGH_INERTIA,
        "m_s": SHANK_MASS, "m_t": THIGH_MASS,
        "l_s": p["shank_length"], "l_t": p["thigh_length"], "l_sp": shank_com, "l_tp": thigh_com, "g": 9.81,
        # Friction as seen at the joint (link side), eq. (4).
        "ankle_coulomb": p["ankle_coulomb"] * reflect_c[0], "knee_coulomb": p["knee_coulomb"] * reflect_c[1],
        "ankle_viscous": p["ankle_viscous"] * reflect_v[0], "knee_viscous": p["knee_viscous"] * reflect_v[1],
    }


def edit_spec(spec: mujoco.MjSpec, p: Mapping[str, Any]) -> None:
    """Apply lengths, inertias and friction to the spec before compiling."""
    c = constants(p)
    shank, thigh = spec_element(spec, "body", "shank"), spec_element(spec, "body", "thigh")
    thigh.pos = [0.0, 0.0, p["shank_length"]]
    shank.ipos = [0.0, 0.0, c["l_sp"]]
    # about the sagittal axis (y): Table III's remainder; the other axes do not move (planar chain)
    shank.inertia = [SHANK_COM_INERTIA, SHANK_COM_INERTIA, min(SHANK_COM_INERTIA, 0.0008)]
    spec_element(spec, "geom", "shank_link").fromto = [0, 0, 0, 0, 0, p["shank_length"]]
    thigh.ipos = [0.0, 0.0, c["l_tp"]]
    spec_element(spec, "geom", "thigh_link").fromto = [0, 0, 0, 0, 0, p["thigh_length"]]
    spec_element(spec, "site", "hip_site").pos = [0.0, 0.0, p["thigh_length"]]
    ankle, knee = spec_element(spec, "joint", "ankle"), spec_element(spec, "joint", "knee")
    ankle.armature = _ankle_armature(p)
    knee.armature = p["knee_rotor_inertia"]
    ankle.frictionloss, knee.frictionloss = c["ankle_coulomb"], c["knee_coulomb"]
    ankle.damping[0], knee.damping[0] = c["ankle_viscous"], c["knee_viscous"]


def drives(p: Mapping[str, Any]) -> tuple[PowerLimitedDrive, ...]:
    if not p["drive_limits"]:
        return ()
    return (
        PowerLimitedDrive("ankle_torque", p["ankle_peak_torque"], p["ankle_peak_power"], "seed §III-A + estimate"),
        PowerLimitedDrive("knee_torque", p["knee_peak_torque"], p["knee_peak_power"], "seed §III-A + estimate"),
    )


def sensors(p: Mapping[str, Any]) -> tuple:
    """§III-B: incremental encoders, 40,000 (ankle) and 108,000 (knee) pulses per link revolution."""
    cutoff = p["encoder_velocity_cutoff_hz"]
    return (
        Encoder("ankle_angle", "ankle", p["ankle_encoder_counts"], velocity="ankle_velocity", velocity_cutoff_hz=cutoff),
        Encoder("knee_angle", "knee", p["knee_encoder_counts"], velocity="knee_velocity", velocity_cutoff_hz=cutoff),
        ActuatorTorqueSensor("ankle_motor_torque", "ankle_torque"),
        ActuatorTorqueSensor("knee_motor_torque", "knee_torque"),
    )


RIG = RigDefinition(
    name="int2bot",
    scene="int2bot/scene.xml",
    description="Int²Bot: 2-DOF ankle/knee squatting robot, foot fixed (seed 003)",
    params=PARAMS,
    edit_spec=edit_spec,
    sensors=sensors,
    drives=drives,
    constants=constants,
    control_period=0.001,
    bench_experiment="int2bot-squat",
    joint_range_margin=lambda p: math.radians(p["safety_margin_deg"]),
)


def to_seed(q_ankle: float, q_knee: float) -> tuple[float, float]:
    """Natural joint angles [rad] -> the seed's (ψ, φ) [rad]. Velocities: (-q̇_ankle, q̇_knee)."""
    return math.pi - q_ankle, q_knee


def from_seed(psi: float, phi: float) -> tuple[float, float]:
    """The seed's (ψ, φ) [rad] -> natural joint angles [rad]. Torques: τ_ankle = -τ_ψ, τ_knee = τ_φ."""
    return math.pi - psi, phi


SEED_SIGN = np.array([-1.0, 1.0])  # d(natural)/d(seed) for velocities, accelerations and torques
