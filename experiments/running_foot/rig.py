"""Robotic running foot for shoe testing (seed 000): 5 DOF, Bowden-cable ankle and MTPJ, pad sole.

Figures: seed §2 (DOF, cables AT/TA and TFL/TEX, motors and gearboxes, 12-bit joint encoders, 4096-count
drive-pulley encoders, drive-pulley torque sensors); everything else is an estimate, listed with its
reasoning in models/running_foot/README.md.

Devices owned by the rig: :class:`leg_testbench.cable.CableTransmission` (sheath friction from the
cables' tensions and the routing schedule) and the treadmill. Shoes are parameter sets
(:data:`SHOES`); ``--set shoe=soft|stiff`` picks one and the ``shoe_*`` keys override single figures
(a user's shoe is a ``--params FILE`` of ``shoe_*`` keys).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import mujoco

from leg_testbench.cable import CablePair, CableTransmission, Routing
from leg_testbench.errors import BadInput
from leg_testbench.rig import Param, RigDefinition, spec_element
from leg_testbench.sensing import ActuatorTorqueSensor, Encoder
from leg_testbench.treadmill import Treadmill

# Geometry of models/running_foot/running_foot.xml (kept in step with the file).
FOOT_LENGTH = 0.26  # heel (x = -0.06 from the ankle) to toe tip (+0.20) [m]
ANKLE_HEIGHT = 0.07  # ankle axis above the bare sole [m]
PAD_PITCH = (0.02, 0.03)  # pad spacing along x and y [m] -> each pad's share of the sole
PAD_AREA = PAD_PITCH[0] * PAD_PITCH[1]
PAD_RADIUS = 0.008
REGIONS = ("heel", "midfoot", "meta", "toe")
N_HEEL_PADS = 9
# Pad dof inertia [kg] (numerical, model card): ω_pad dt <= 0.5 for the stiffest built-in shoe at 0.5 ms.
PAD_ARMATURE_KG = 0.03
PAD_OMEGA_DT_MAX = 0.5

# Drive trains (seed §2). Ratios read from the gearbox part numbers (GBPH-1202-NP-015 -> 15:1,
# GBPN-0802-032 -> 32:1); motor torques are estimates for the motor frames named (model card).
ANKLE_GEAR, MTPJ_GEAR = 15.0, 32.0
ANKLE_MOTOR_PEAK_NM, MTPJ_MOTOR_PEAK_NM = 5.0, 1.2

# Shoes under test: heel-region stiffness and damping of the midsole (as an impact tester reads
# them), heel midsole thickness, mass of one shoe. Estimates (model card): soft ≈ cushioned trainer,
# stiff ≈ racing flat.
SHOES: dict[str, dict[str, float]] = {
    "soft": {"shoe_heel_stiffness_n_per_mm": 100.0, "shoe_heel_damping_ns_per_m": 400.0,
             "shoe_thickness_m": 0.030, "shoe_mass_kg": 0.30},
    "stiff": {"shoe_heel_stiffness_n_per_mm": 300.0, "shoe_heel_damping_ns_per_m": 600.0,
              "shoe_thickness_m": 0.018, "shoe_mass_kg": 0.20},
}

PARAMS = (
    Param("shoe", "soft", "", "built-in shoe (its figures unless a shoe_* key overrides them)", choices=tuple(SHOES)),
    Param("shoe_heel_stiffness_n_per_mm", 0.0, "N/mm", "midsole stiffness under the heel region (0: the shoe's)", 0.0, 1e4),
    Param("shoe_heel_damping_ns_per_m", 0.0, "N s/m", "midsole damping under the heel region (0: the shoe's)", 0.0, 1e5),
    Param("shoe_thickness_m", 0.0, "m", "midsole thickness (0: the shoe's)", 0.0, 0.06),
    Param("shoe_mass_kg", 0.0, "kg", "mass of the shoe (0: the shoe's)", 0.0, 2.0),
    Param("loaded_mass_kg", 70.0, "kg", "body mass the rig emulates: body weight for the GRF metrics and the "
          "load axis' force profile (estimate: adult runner)", 1.0, 200.0),
    Param("leg_stiffness_n_per_m", 20e3, "N/m", "stiffness of the series-elastic load axis shank_z "
          "(estimate: human vertical stiffness in running)", 1e3, 1e6),
    Param("leg_damping_ns_per_m", 400.0, "N s/m", "damping of the load axis (estimate)", 0.0, 1e5),
    Param("treadmill_speed_kmh", 12.6, "km/h", "belt speed (seed §1: 3.5 m/s wear trials; 8-12 km/h running)", 0.0, 30.0),
    Param("ankle_drive_radius_m", 0.03, "m", "ankle drive pulley radius (estimate)", 0.005, 0.2),
    Param("ankle_joint_radius_m", 0.06, "m", "ankle joint pulley effective radius incl. the timing belt (estimate)", 0.005, 0.3),
    Param("mtpj_drive_radius_m", 0.02, "m", "MTPJ drive pulley radius (estimate)", 0.005, 0.2),
    Param("mtpj_joint_radius_m", 0.02, "m", "MTPJ joint pulley radius (estimate)", 0.005, 0.2),
    Param("cable_ea_n", 1.8e5, "N", "axial stiffness EA of one cable (estimate: 1.5 mm 7x7 steel rope)", 1e3, 1e8),
    Param("ankle_backlash_mm", 1.0, "mm", "total slack of the AT/TA pair (estimate)", 0.0, 20.0),
    Param("mtpj_backlash_mm", 1.0, "mm", "total slack of the TFL/TEX pair (estimate)", 0.0, 20.0),
    Param("sheath_mu", 0.1, "", "cable-sheath friction coefficient (estimate: steel on PTFE liner)", 0.0, 1.0),
    Param("ankle_base_friction_nm", 0.2, "N m", "ankle friction with slack cables (estimate)", 0.0, 50.0),
    Param("mtpj_base_friction_nm", 0.02, "N m", "MTPJ friction with slack cables (estimate)", 0.0, 10.0),
    Param("cable_length_m", 1.5, "m", "free cable length, initial routing (estimate)", 0.1, 10.0),
    Param("wrap_angle_deg", 180.0, "deg", "total sheath wrap angle, initial routing (estimate)", 0.0, 3600.0),
    Param("routing_change_s", 10.0, "s", "time of the routing change (the seed's Δn disturbance)", 0.0, 1e6),
    Param("cable_length_after_m", 1.8, "m", "free cable length after the change (estimate)", 0.1, 10.0),
    Param("wrap_angle_after_deg", 450.0, "deg", "total wrap angle after the change (estimate)", 0.0, 3600.0),
    Param("routing_offset_after_mm", 1.0, "mm", "shift of the dead band's centre after the change (estimate)", -20.0, 20.0),
    Param("ankle_drive_kp", 3000.0, "N m/rad", "ankle motor drive position-loop stiffness at the pulley (estimate)", 1.0, 1e5),
    Param("mtpj_drive_kp", 1500.0, "N m/rad", "MTPJ motor drive position-loop stiffness at the pulley (estimate)", 1.0, 1e5),
)


def shoe(p: Mapping[str, Any]) -> dict[str, float]:
    """The shoe's figures: the built-in set, with any non-zero shoe_* key overriding."""
    figures = dict(SHOES[p["shoe"]])
    for key in figures:
        if p.get(key):
            figures[key] = float(p[key])
    if figures["shoe_thickness_m"] < 2 * PAD_RADIUS:
        raise BadInput(f"--set shoe_thickness_m: at least {2 * PAD_RADIUS} m (the pad's diameter)")
    return figures


def pad_names(model_or_spec, region: str | None = None) -> list[str]:
    names = [b.name for b in model_or_spec.bodies] if isinstance(model_or_spec, mujoco.MjSpec) else \
        [model_or_spec.body(i).name for i in range(model_or_spec.nbody)]
    pads = [n for n in names if n.startswith("pad_")]
    return [n for n in pads if region is None or n.split("_")[1] == region]


def edit_spec(spec: mujoco.MjSpec, p: Mapping[str, Any]) -> None:
    s = shoe(p)
    pads = pad_names(spec)
    dt = spec.option.timestep
    # Uniform midsole: the heel region's stiffness and damping per unit area, on every pad.
    k_pad = s["shoe_heel_stiffness_n_per_mm"] * 1e3 / N_HEEL_PADS
    b_pad = s["shoe_heel_damping_ns_per_m"] / N_HEEL_PADS
    m_pad = 0.6 * s["shoe_mass_kg"] / len(pads)  # midsole + outsole under the columns; the rest is upper
    for name in pads:
        j = spec_element(spec, "joint", name)
        j.stiffness[0] = k_pad
        j.damping[0] = b_pad
        j.range = [0.0, 0.8 * s["shoe_thickness_m"]]
        # Numerical inertia of the pad's dof (no weight): a few-gram pad on a 10-40 kN/m column is a
        # 250-500 Hz mode that the 0.5 ms explicit spring step does not resolve (ω dt = 1.6 on the
        # stiff shoe: the pads chattered on and off the belt and the GRF did not converge with dt).
        # Same for every shoe up to the stiffest built-in, so the comparison is not biased.
        j.armature = max(PAD_ARMATURE_KG, PAD_OMEGA_DT_MAX ** -2 * k_pad * dt ** 2)
        g = spec_element(spec, "geom", name)
        g.pos = [0.0, 0.0, -(s["shoe_thickness_m"] - PAD_RADIUS)]
        g.mass = m_pad
    spec_element(spec, "body", "foot").add_geom(
        name="shoe_upper", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.12, 0.05, 0.03], pos=[0.06, 0.0, -0.04],
        mass=0.4 * s["shoe_mass_kg"] + 1e-6, contype=0, conaffinity=0, rgba=[0.85, 0.85, 0.9, 0.35])
    # Tendons: the radii (the device sets stiffness and the dead band's position per routing).
    radii = {"ankle": (p["ankle_drive_radius_m"], p["ankle_joint_radius_m"]),
             "mtpj": (p["mtpj_drive_radius_m"], p["mtpj_joint_radius_m"])}
    for joint, (pos, neg) in (("ankle", ("ta", "at")), ("mtpj", ("tex", "tfl"))):
        r_d, r_j = radii[joint]
        _set_tendon_coefs(spec, pos, f"{joint}_drive", joint, r_d, -r_j)
        _set_tendon_coefs(spec, neg, f"{joint}_drive", joint, -r_d, r_j)
    # Drives: position servo stiffness and the motor + gearbox torque limit at the pulley.
    for name, kp, peak in (("ankle_drive", p["ankle_drive_kp"], ANKLE_MOTOR_PEAK_NM * ANKLE_GEAR),
                           ("mtpj_drive", p["mtpj_drive_kp"], MTPJ_MOTOR_PEAK_NM * MTPJ_GEAR)):
        a = spec_element(spec, "actuator", name)
        a.gainprm[0] = kp
        a.biasprm[1] = -kp
        a.biasprm[2] = -2.0 * 0.7 * math.sqrt(kp * 0.035)  # damping ratio 0.7 on the rotor inertia (estimate)
        a.forcerange = [-peak, peak]
    for name, (kp, kv) in servo_gains(p).items():
        a = spec_element(spec, "actuator", name)
        a.gainprm[0] = kp
        a.biasprm[1] = -kp
        a.biasprm[2] = -kv


def servo_gains(p: Mapping[str, Any]) -> dict[str, tuple[float, float]]:
    """(k_p, k_v) of the shank mechanism's position servos (estimates, model card); shank_z's k_p is the
    leg stiffness of the series-elastic load axis."""
    return {"shank_x": (5e4, 1.0e3), "shank_pitch": (3e3, 60.0),
            "shank_z": (p["leg_stiffness_n_per_m"], p["leg_damping_ns_per_m"])}


def constants(p: Mapping[str, Any]) -> dict[str, float]:
    """Figures the shank drives' own velocity feed-forward uses (k_v/k_p), and the loaded body weight."""
    out = {f"{name}_lead_s": kv / kp for name, (kp, kv) in servo_gains(p).items()}
    out["body_weight_n"] = p["loaded_mass_kg"] * 9.81
    return out


def _set_tendon_coefs(spec: mujoco.MjSpec, tendon: str, drive: str, joint: str, coef_drive: float,
                      coef_joint: float) -> None:
    """Rebuild a fixed tendon with new joint coefficients (MjSpec offers no access to existing ones)."""
    spec.delete(spec_element(spec, "tendon", tendon))
    new = spec.add_tendon(name=tendon)
    new.wrap_joint(drive, coef_drive)
    new.wrap_joint(joint, coef_joint)
    new.stiffness[0] = 1e5
    new.springlength = [-1e3, 0.0]


def cable_pairs(p: Mapping[str, Any]) -> tuple[CablePair, ...]:
    before = Routing(math.radians(p["wrap_angle_deg"]), p["cable_length_m"], 0.0)
    after = Routing(math.radians(p["wrap_angle_after_deg"]), p["cable_length_after_m"], p["routing_offset_after_mm"] * 1e-3)
    schedule = ((0.0, before), (p["routing_change_s"], after)) if p["routing_change_s"] > 0 else ((0.0, after),)
    return (
        CablePair("ankle", "ta", "at", p["ankle_joint_radius_m"], p["cable_ea_n"], p["ankle_backlash_mm"] * 1e-3,
                  p["sheath_mu"], p["ankle_base_friction_nm"], schedule),
        CablePair("mtpj", "tex", "tfl", p["mtpj_joint_radius_m"], p["cable_ea_n"], p["mtpj_backlash_mm"] * 1e-3,
                  p["sheath_mu"], p["mtpj_base_friction_nm"], schedule),
    )


def devices(p: Mapping[str, Any]) -> tuple:
    return (CableTransmission(cable_pairs(p)), Treadmill(p["treadmill_speed_kmh"] / 3.6))


def sensors(p: Mapping[str, Any]) -> tuple:
    """Seed §2: 12-bit absolute encoders at the joints, 4096-count incremental at the drive pulleys,
    Futek torque sensors at the drive pulleys (noise-free here: no figure in the seed)."""
    return (
        Encoder("ankle_angle", "ankle", 4096, velocity="ankle_velocity", velocity_cutoff_hz=50.0),
        Encoder("mtpj_angle", "mtpj", 4096, velocity="mtpj_velocity", velocity_cutoff_hz=50.0),
        Encoder("ankle_drive_angle", "ankle_drive", 4096, velocity="ankle_drive_velocity", velocity_cutoff_hz=50.0),
        Encoder("mtpj_drive_angle", "mtpj_drive", 4096, velocity="mtpj_drive_velocity", velocity_cutoff_hz=50.0),
        ActuatorTorqueSensor("ankle_drive_torque", "ankle_drive"),
        ActuatorTorqueSensor("mtpj_drive_torque", "mtpj_drive"),
    )


RIG = RigDefinition(
    name="running_foot",
    scene="running_foot/scene.xml",
    description="Robotic running foot for shoe testing: 3-DOF shank, Bowden-cable ankle and MTPJ, pad sole (seed 000)",
    params=PARAMS,
    edit_spec=edit_spec,
    sensors=sensors,
    devices=devices,
    constants=constants,
    control_period=0.001,
    bench_experiment="running-foot-shoe-test",
)
