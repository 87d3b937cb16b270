"""Hip robot (seed 004): ballscrew vertical stage + 80:1 rotary stage walking a passive
transfemoral prosthesis (hydraulic knee, shank load cell, keel foot) on a treadmill.

Figures: Tables I-II (components), IV-V (stage models), eq. 2.1-2.8; everything else is an
estimate or from ../shared/reference/devices.md, listed in models/hip_robot/README.md.

Devices owned by the rig: the treadmill belt and the knee's hydraulic damper
(:class:`leg_testbench.prosthesis.HydraulicKneeDamper`, with the Mauch S-N-S stance control). Safety (§3.4) is
:func:`safety_check`: limit switches (travel), amplifier velocity and acceleration limits, the
excessive-load trigger and knee hyperextension, each ending the run with ``safety_stop``.

Convention: the MJCF joints are natural (vertical slide up, 0 at the top limit switch; thigh
flexion > 0; knee flexion > 0). The seed's controllers work in ballscrew radians, positive
lowering the hip: :func:`to_seed_vertical` / :func:`from_seed_vertical` are the one place that
converts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np
from numba import njit

from leg_testbench.compiled import contact_words, mj_contactForce
from leg_testbench.prosthesis import HydraulicKneeDamper
from leg_testbench.rig import Param, RigDefinition, spec_element
from leg_testbench.sensing import Encoder, ForceSensor, Noise
from leg_testbench.treadmill import Treadmill

# Tables I and IV: linear drive-stage.
LEAD_M = 0.5 * 0.0254  # ballscrew lead 0.5 in/rev
SCREW_EFFICIENCY = 0.84  # η
LINEAR_J = 0.0015  # kg m², motor + screw
K1 = 375.0  # N/V
TRAVEL_M = 12 * 0.0254  # usable travel 12 in
LINEAR_MAX_MOTOR_TORQUE = 8.36  # N m (Table I)
LINEAR_MAX_SPEED_RPM = 6000.0  # Table I
# Tables II and V: rotary drive-stage.
GEAR_RATIO = 80.0
K2 = 15.0  # N m/V
J0 = 0.3352  # kg m²
JM = 1.82e-4  # kg m²
ROTARY_B = 9.75  # N m s/rad
ROTARY_MAX_TORQUE = 75.0  # N m, measured (Table II)
ROTARY_MAX_SPEED_RPM = 2250.0  # motor (Table II)
AMPLIFIER_MAX_V = 10.0

# Geometry of models/hip_robot/hip_robot.xml (estimates, model card).
TOP_HEIGHT_M = 1.1  # rotary axis above the belt with the carriage at the top switch
THIGH_LENGTH_M = 0.43  # rotary axis to knee axis
SHANK_LENGTH_M = 0.43  # knee axis to the foot's ankle point
ANKLE_HEIGHT_M = 0.07  # ankle point above the sole
LEG_LENGTH_M = THIGH_LENGTH_M + SHANK_LENGTH_M + ANKLE_HEIGHT_M
KEEL_TEST_MASS = 53.0  # kg, the Flex-Run modal test mass (devices.md 3.2)
HEEL_LEVER_M, FOREFOOT_LEVER_M = 0.06, 0.13  # keel pivot to its load point: heel end, ball of the foot (estimates)


def linear_reflected_mass() -> float:
    """Motor and screw inertia seen at the carriage, η J (2π/l)² [kg], from eq. 2.5."""
    return SCREW_EFFICIENCY * LINEAR_J * (2.0 * math.pi / LEAD_M) ** 2


def to_seed_vertical(q: float) -> float:
    """Slide position [m, up, 0 at the top switch] -> the seed's ballscrew angle [rad, > 0 lowers]."""
    return -q * 2.0 * math.pi / LEAD_M


def from_seed_vertical(y: float) -> float:
    """The seed's ballscrew angle [rad] -> slide position [m]. Rates scale the same way."""
    return -y * LEAD_M / (2.0 * math.pi)


PARAMS = (
    Param("knee_flexion_damping", 1.5, "N m s/rad", "hydraulic knee: flexion resistance setting (estimate)", 0.0, 100.0),
    Param("knee_extension_damping", 0.75, "N m s/rad", "hydraulic knee: extension resistance setting (estimate)", 0.0, 100.0),
    Param("knee_stance_damping", 26.2, "N m s/rad", "S-N-S stance control: flexion resistance in stance mode, 0 = swing "
          "control only (estimate: 3R60 template stance cylinder 65579 N s/m at a 20 mm lever, devices.md 3.1)", 0.0, 1000.0),
    Param("knee_stance_release", 20.0, "N m", "S-N-S stance control: hyperextension moment on the extension stop that "
          "switches the knee to swing mode (estimate, model card)", 0.01, 1000.0),
    Param("knee_stance_release_load", 100.0, "N", "S-N-S stance control: the release needs the shank loaded at least "
          "this much (load cell, compression; estimate: the toe-loaded knee, well above swing's inertial loads)",
          0.0, 5000.0),
    Param("knee_swing_flexion", 0.2, "rad", "S-N-S stance control: swing flexion after which a return to the stop "
          "re-engages stance mode (estimate)", 0.01, 2.0),
    Param("knee_stance_reset", 0.02, "rad", "S-N-S stance control: knee angle from the stop at which stance mode "
          "re-engages in terminal swing (estimate)", 0.0, 0.5),
    Param("knee_damper_exponent", 1, "", "1: viscous, 2: orifice (torque ~ speed²)", 1, 2),
    Param("knee_assist_stiffness", 7.5, "N m/rad", "extension-assist spring (estimate: 3R60 template k_swing "
          "18750 N/m at a 20 mm lever, devices.md 3.1)", 0.0, 200.0),
    Param("knee_assist_preload", 1.5, "N m", "extension-assist spring torque at the extension stop: its preload "
          "(estimate, model card)", 0.0, 50.0),
    Param("socket_flexion", 0.0873, "rad", "initial socket flexion: the socket is flexed this much against the pylon "
          "with the knee at its stop (estimate: 5° initial socket flexion, model card)", -0.5, 0.5),
    Param("heel_keel_stiffness", 180.0, "N m/rad", "heel keel (estimate: 50 N/mm at its 60 mm lever)", 1.0, 1e5),
    Param("forefoot_keel_stiffness", 845.0, "N m/rad", "forefoot keel (estimate: 50 N/mm at its 130 mm lever, the ball)", 1.0, 1e5),
    Param("keel_damping_ratio", 0.02, "", "keel damping ratio (Flex-Run modal test 1.5-2 %, devices.md 3.2)", 0.0, 1.0),
    Param("carriage_mass", 20.0, "kg", "carriage + rotary stage + motor moving on the slide (estimate)", 1.0, 200.0),
    Param("carriage_friction", 20.0, "N", "carriage friction on the guides (seed measured it, no value given: estimate)",
          0.0, 1000.0),
    Param("treadmill_speed", 1.0, "m/s", "belt speed (estimate: the built-in stride's foot speed in mid-stance)", 0.0, 3.0),
    Param("load_cell_noise", 2.0, "N", "load-cell noise, std (estimate)", 0.0, 100.0),
    Param("vertical_encoder_counts", 262144, "1/rev", "ballscrew motor encoder (estimate: HF-KP series 18 bit)", 16, 10**9),
    Param("rotary_encoder_counts", 640000, "1/rev", "rotary stage, counts per stage revolution (estimate: "
          "2000-line motor encoder x4 x 80)", 16, 10**9),
    Param("encoder_velocity_cutoff_hz", 5000.0, "Hz", "low-pass on encoder difference velocities (estimate)", 1.0, 1e5),
    Param("knee_pot_counts", 69391, "1/rev", "knee potentiometer resolution (estimate: 16-bit ADC over 340°)", 16, 10**9),
    Param("vertical_speed_limit", LINEAR_MAX_SPEED_RPM / 60.0 * LEAD_M, "m/s",
          "amplifier velocity limit, linear stage (6000 rpm x lead, Table I)", 0.01, 10.0),
    Param("thigh_speed_limit", 5.0, "rad/s", "amplifier velocity limit, rotary stage (estimate; Table II's 2250 rpm / 80 "
          "= 2.95 rad/s is below normal gait's peak thigh speed)", 0.1, 50.0),
    Param("vertical_accel_limit", 30.0, "m/s^2", "acceleration limit, linear stage (estimate)", 0.1, 1e4),
    Param("thigh_accel_limit", 300.0, "rad/s^2", "acceleration limit, rotary stage (estimate)", 0.1, 1e5),
    Param("max_load", 2500.0, "N", "excessive-load trigger on the load cell (estimate)", 1.0, 1e5),
    Param("knee_hyperextension", 0.1, "rad", "stop when the knee passes its extension stop by this much", 0.0, 1.0),
)


def constants(p: Mapping[str, Any]) -> dict[str, float]:
    """Figures a controller may be told (the seed's stage models and the rig's geometry)."""
    return {"lead_m": LEAD_M, "screw_efficiency": SCREW_EFFICIENCY, "linear_J": LINEAR_J, "k1": K1,
            "k2": K2, "J0": J0, "Jm": JM, "gear_ratio": GEAR_RATIO, "rotary_b": ROTARY_B,
            "amplifier_max_v": AMPLIFIER_MAX_V, "top_height_m": TOP_HEIGHT_M, "leg_length_m": LEG_LENGTH_M,
            "travel_m": TRAVEL_M}


def _keel_damping(stiffness: float, lever: float, ratio: float) -> float:
    # c = 2 ζ sqrt(k I) with I the test mass at the keel's lever: a loaded keel's modal damping.
    return 2.0 * ratio * math.sqrt(stiffness * KEEL_TEST_MASS * lever**2)


def edit_spec(spec: mujoco.MjSpec, p: Mapping[str, Any]) -> None:
    vertical = spec_element(spec, "joint", "vertical")
    vertical.armature = linear_reflected_mass()
    vertical.frictionloss = p["carriage_friction"]
    vertical.range = [-TRAVEL_M, 0.0]
    spec_element(spec, "body", "carriage").mass = p["carriage_mass"]
    thigh = spec_element(spec, "joint", "thigh")
    thigh.armature = J0 + GEAR_RATIO**2 * JM
    thigh.damping[0] = ROTARY_B
    knee = spec_element(spec, "joint", "knee")
    knee.stiffness[0] = p["knee_assist_stiffness"]
    # preload: the spring's rest angle lies past the extension stop, so it still pushes at the stop
    knee.springref = -p["knee_assist_preload"] / p["knee_assist_stiffness"] if p["knee_assist_stiffness"] > 0 else 0.0
    # socket flexion: with the knee at its stop the pylon is extended by this much against the socket
    a = 0.5 * p["socket_flexion"]
    spec_element(spec, "body", "shank").quat = [math.cos(a), 0.0, math.sin(a), 0.0]
    for name, lever in (("heel_keel", HEEL_LEVER_M), ("forefoot_keel", FOREFOOT_LEVER_M)):
        joint = spec_element(spec, "joint", name)
        k = p[f"{name}_stiffness"]
        joint.stiffness[0] = k
        joint.damping[0] = _keel_damping(k, lever, p["keel_damping_ratio"])
    spec_element(spec, "actuator", "vertical_amp").gear[0] = K1
    spec_element(spec, "actuator", "rotary_amp").gear[0] = K2


def sensors(p: Mapping[str, Any]) -> tuple:
    cutoff = p["encoder_velocity_cutoff_hz"]
    # The slide is in metres: "counts per revolution" of 2π metres gives a quantum of lead/counts.
    vertical_counts = int(round(p["vertical_encoder_counts"] * 2.0 * math.pi / LEAD_M))
    return (
        Encoder("vertical_position", "vertical", vertical_counts, velocity="vertical_velocity", velocity_cutoff_hz=cutoff),
        Encoder("thigh_angle", "thigh", p["rotary_encoder_counts"], velocity="thigh_velocity", velocity_cutoff_hz=cutoff),
        Encoder("knee_angle", "knee", p["knee_pot_counts"]),
        # compression along the shank positive: the force sensor gives the shank's force on the
        # load-cell body, which points down (-z of the site) when the foot is loaded
        ForceSensor("load_cell", "load_cell_force", "N", component=2, scale=-1.0, noise=Noise(p["load_cell_noise"])),
    )


def devices(p: Mapping[str, Any]) -> tuple:
    return (
        Treadmill(p["treadmill_speed"]),
        HydraulicKneeDamper("knee", "knee_damper", p["knee_flexion_damping"], p["knee_extension_damping"],
                            exponent=int(p["knee_damper_exponent"]), stance_flexion_damping=p["knee_stance_damping"],
                            stance_release_moment=p["knee_stance_release"], swing_flexion=p["knee_swing_flexion"],
                            stance_reset_angle=p["knee_stance_reset"], load_sensor="load_cell_force",
                            load_component=2, load_scale=-1.0, stance_release_load=p["knee_stance_release_load"]),
    )


def safety_check(model: mujoco.MjModel, p: Mapping[str, Any]):
    """§3.4 triggers: limit switches, velocity and acceleration limits, excessive load, knee
    hyperextension. Accelerations are velocity differences between checks (every ~5 ms), as an
    amplifier's limit acts on a filtered signal, not on one contact step."""
    jv, jt, jk = (model.joint(n) for n in ("vertical", "thigh", "knee"))
    qv, qt, qk = int(jv.qposadr[0]), int(jt.qposadr[0]), int(jk.qposadr[0])
    dv, dt_ = int(jv.dofadr[0]), int(jt.dofadr[0])
    lo_v, hi_v = model.jnt_range[jv.id]
    lo_t, hi_t = model.jnt_range[jt.id]
    adr = int(model.sensor_adr[model.sensor("load_cell_force").id]) + 2
    v_lim, t_lim = p["vertical_speed_limit"], p["thigh_speed_limit"]
    a_lim, ta_lim = p["vertical_accel_limit"], p["thigh_accel_limit"]
    max_load, hyper = p["max_load"], p["knee_hyperextension"]
    margin = 0.002  # limit switches trip 2 mm / 2 mrad beyond the soft range (estimate)
    last = {"t": None, "v": 0.0, "w": 0.0}

    def check(data: mujoco.MjData) -> str | None:
        z, th = data.qpos[qv], data.qpos[qt]
        if not lo_v - margin <= z <= hi_v + margin:
            return f"vertical travel limit switch (carriage at {z:.4f} m, travel [{lo_v:.4f}, {hi_v:.4f}])"
        if not lo_t - margin <= th <= hi_t + margin:
            return f"rotary limit switch (thigh at {th:.3f} rad)"
        v, w = float(data.qvel[dv]), float(data.qvel[dt_])
        if abs(v) > v_lim:
            return f"vertical velocity limit ({v:.3f} m/s, limit {v_lim:.3f})"
        if abs(w) > t_lim:
            return f"thigh velocity limit ({w:.3f} rad/s, limit {t_lim:.3f})"
        t = float(data.time)
        if last["t"] is not None and t > last["t"]:
            h = t - last["t"]
            a, alpha = (v - last["v"]) / h, (w - last["w"]) / h
            if abs(a) > a_lim:
                return f"vertical acceleration limit ({a:.1f} m/s^2, limit {a_lim})"
            if abs(alpha) > ta_lim:
                return f"thigh acceleration limit ({alpha:.1f} rad/s^2, limit {ta_lim})"
        last["t"], last["v"], last["w"] = t, v, w
        load = -float(data.sensordata[adr])
        if load > max_load:
            return f"excessive load ({load:.0f} N on the load cell, limit {max_load:.0f})"
        if data.qpos[qk] < -hyper:
            return f"knee hyperextension ({data.qpos[qk]:.3f} rad)"
        return None

    return check


class SoleContactProbe:
    """Ground truth for the foot's roll-over (a Probe, not a sensor the controller sees): the normal
    contact force [N] under the heel keel (``heel``) and under the forefoot keel, ball and toe
    (``forefoot``), summed over the belt contacts at each control tick."""

    names = ("heel_contact", "forefoot_contact")

    def __init__(self, model: mujoco.MjModel):
        gid = {n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
               for n in ("heel_sole", "forefoot_sole", "toe_sole")}
        self._heel = {gid["heel_sole"]}
        self._fore = {gid["forefoot_sole"], gid["toe_sole"]}
        self._f = np.zeros(6)
        self._model = model

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        heel = fore = 0.0
        for i in range(data.ncon):
            c = data.contact[i]
            g = (int(c.geom1), int(c.geom2))
            which = 1 if (g[0] in self._heel or g[1] in self._heel) else (
                2 if (g[0] in self._fore or g[1] in self._fore) else 0)
            if which:
                mujoco.mj_contactForce(self._model, data, i, self._f)
                if which == 1:
                    heel += self._f[0]
                else:
                    fore += self._f[0]
        out[0], out[1] = heel, fore

    def compiled(self, model: mujoco.MjModel, data: mujoco.MjData, start: int, stop: int):
        """:meth:`read` as a compiled-loop part, or None where mjData's contacts cannot be read from numba."""
        from leg_testbench.compiled import Call, arena_views

        arena = arena_views(data)
        if arena is None:
            return None
        heel = np.array(sorted(self._heel), dtype=np.int64)
        fore = np.array(sorted(self._fore), dtype=np.int64)
        return (Call(_sole_contact, (start, np.uintp(model._address), np.uintp(data._address), arena.sizes,
                                     arena.pointers, arena.contact_words, arena.geom_word, heel, fore,
                                     np.uintp(self._f.ctypes.data), self._f)),)


@njit(cache=True)
def _member(g, ids):
    for k in range(ids.shape[0]):
        if ids[k] == g:
            return True
    return False


@njit(cache=True)
def _sole_contact(t, row, start, mp, dp, sizes, pointers, stride, geom_word, heel_ids, fore_ids, f_address, f):
    """SoleContactProbe.read over mjData's contacts (the same sums, in contact order)."""
    n, words = contact_words(sizes, pointers, stride)
    heel = fore = 0.0
    for i in range(n):
        g0, g1 = words[i * stride + geom_word], words[i * stride + geom_word + 1]
        which = 1 if (_member(g0, heel_ids) or _member(g1, heel_ids)) else (
            2 if (_member(g0, fore_ids) or _member(g1, fore_ids)) else 0)
        if which:
            mj_contactForce(mp, dp, i, f_address)
            if which == 1:
                heel += f[0]
            else:
                fore += f[0]
    row[start], row[start + 1] = heel, fore


RIG = RigDefinition(
    name="hip_robot",
    scene="hip_robot/scene.xml",
    description="hip robot (ballscrew + rotary stage) walking a passive prosthesis on a treadmill (seed 004)",
    params=PARAMS,
    edit_spec=edit_spec,
    sensors=sensors,
    devices=devices,
    constants=constants,
    control_period=0.0001,
    bench_experiment="hip-robot-tracking",
    actuator_units={"vertical_amp": "V", "rotary_amp": "V"},  # servo-amplifier command voltages (±10 V)
)

SENSOR_NAMES = ("vertical_position", "vertical_velocity", "thigh_angle", "thigh_velocity", "knee_angle", "load_cell")
__all__ = ["RIG", "SoleContactProbe", "safety_check", "to_seed_vertical", "from_seed_vertical", "linear_reflected_mass"]
