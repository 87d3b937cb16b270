"""indego_leg rig: anthropometry (Winter Table 4.1), torque transmission through the straps (statics),
FSR sum = the plate's normal load."""

import math

import numpy as np
import pytest

from leg_testbench.registry import get_rig
from leg_testbench.experiments.indego_leg.rig import EXO_MASS, EXO_TOTAL, WINTER, CuffProbe, Dynamometer, RelaxedHuman, SimulatedHuman
from leg_testbench.rig import Rig
from leg_testbench.sensing import SensorSuite
from leg_testbench.sim import Runner
from leg_testbench.treadmill import Treadmill


@pytest.mark.parametrize("mass", [74.0, 90.0])
def test_segment_masses_follow_winter(mass):
    rig = Rig(get_rig("indego_leg"), {"station": "biodex", "body_mass": mass})
    m = rig.model
    assert m.body_mass[rig.body_id("thigh")] == pytest.approx(0.100 * mass)
    assert m.body_mass[rig.body_id("shank")] == pytest.approx(0.0465 * mass)
    # foot = rear foot + toes (MTP joint): together Winter's mass and COM (8 cm ahead, 4 cm below the ankle)
    foot, toes = rig.body_id("foot"), rig.body_id("toes")
    m_foot = m.body_mass[foot] + m.body_mass[toes]
    assert m_foot == pytest.approx(0.0145 * mass)
    com = (m.body_mass[foot] * m.body_ipos[foot] + m.body_mass[toes] * (m.body_pos[toes] + m.body_ipos[toes])) / m_foot
    assert com[[0, 2]] == pytest.approx([0.08, -0.04], abs=1e-9)
    assert m.jnt_stiffness[m.joint("mtp").id] == pytest.approx(0.13 / math.radians(25.0) * mass)
    # COM 0.433 of the segment length from the proximal joint (lengths 0.245 H, 0.246 H, H = 1.75 m)
    assert -m.body_ipos[rig.body_id("thigh"), 2] == pytest.approx(0.433 * 0.245 * 1.75)
    # thigh length: knee 0.245 H below the hip
    assert -m.body_pos[rig.body_id("shank"), 2] == pytest.approx(0.245 * 1.75, abs=1e-3)
    exo = sum(m.body_mass[rig.body_id(b)] for b in EXO_MASS)
    # hip segment + one leg; the other leg is the same: the device's 12 kg (devices.md §2)
    assert exo + (exo - EXO_MASS["exo_hip"]) == pytest.approx(EXO_TOTAL)
    assert list(m.actuator("exo_knee").forcerange) == [-40.0, 40.0]
    assert m.jnt_range[m.joint("exo_hip").id] == pytest.approx(np.radians([-30.0, 105.0]), abs=1e-4)
    assert m.jnt_range[m.joint("exo_knee").id] == pytest.approx(np.radians([-10.0, 105.0]), abs=1e-4)


class ConstantTorque:
    period = 1e-3

    def __init__(self, knee):
        self.knee = knee

    def reset(self, io):
        pass

    def step(self, t, y):
        return {"exo_hip": 0.0, "exo_knee": self.knee}

    def signals(self):
        return {}


def _biodex_hold(knee_torque, angle=math.radians(45.0), duration=1.0):
    rig = Rig(get_rig("indego_leg"), {"station": "biodex"})
    sensors = SensorSuite(rig.model, rig.sensor_specs, 1e-3)
    runner = Runner(rig, ConstantTorque(knee_torque), sensors=sensors,
                    devices=rig.devices + (Dynamometer(lambda t: angle),), probes=(CuffProbe(rig.model),))
    result = runner.run(duration, {"knee": angle, "exo_knee": angle, "dyno": angle})
    assert result.status == "ok"
    return result.trace


def test_straps_transmit_the_exo_torque_to_the_held_limb():
    # statics: with the shank held by the dynamometer, the torque the limb puts on the arm changes
    # by exactly the exo's knee torque (the motor acts on the exo, reaches the limb only via the cuffs)
    on, off = _biodex_hold(20.0), _biodex_hold(0.0)
    tail = on.t > 0.8
    delta = on["sensors/dyno_torque"][tail] - off["sensors/dyno_torque"][tail]
    assert np.mean(delta) == pytest.approx(20.0, rel=0.01)


def test_fsr_sum_is_the_plate_normal_load():
    rig = Rig(get_rig("indego_leg"), {"station": "treadmill", "fsr_noise": 0.0})
    treadmill = Treadmill(0.0)

    # standing still on a straight leg: the harness holds the pelvis 1 cm lower than contact height
    def stand(t):
        return np.zeros(3), np.zeros(3), -0.01, 0.0, 0.0

    toe_adr = rig.model.sensor("toe_pad").adr[0]

    class Probe:
        names = ("fz", "toe")
        after_step = True

        def read(self, t, data, out):
            out[0] = treadmill.plate_wrench(data, "belt_right")[0][2]
            out[1] = data.sensordata[toe_adr]

    sensors = SensorSuite(rig.model, rig.sensor_specs, 1e-3)
    runner = Runner(rig, ConstantTorque(0.0), sensors=sensors, devices=(treadmill, SimulatedHuman(stand)),
                    probes=(Probe(),))
    result = runner.run(1.0, {"pelvis_z": -0.005})
    assert result.status == "ok"
    tr = result.trace
    tail = tr.t > 0.8
    fsr = tr["sensors/fsr_heel"][tail] + tr["sensors/fsr_toe"][tail]
    fz = tr["probes/fz"][tail]
    assert np.mean(fz) > 200.0  # the leg carries load
    # the FSRs are under the plate (heel to the metatarsal heads); the toes' share is the toe pad's
    toe = tr["probes/toe"][tail]
    assert np.mean(fsr + toe) == pytest.approx(np.mean(fz), rel=0.01)
    assert 0.0 < np.mean(toe) < 0.2 * np.mean(fz)


def test_plantarflexed_foot_rolls_over_the_mtp_joint():
    """Statics of the toe rocker: with the foot pitched heel-up on the belt (ankle plantarflexed, leg
    straight, pelvis pushed down), the toes lie flat (MTP extension = the foot's pitch), the load is on
    the ball FSR and the toe pad, none on the heel; the MTP joint holds the toes with its passive
    spring, moment = k × angle."""
    rig = Rig(get_rig("indego_leg"), {"station": "treadmill", "fsr_noise": 0.0})
    treadmill = Treadmill(0.0)
    pitch = math.radians(-25.0)  # ankle plantarflexion
    # the ball pad bottom sits 0.145 m ahead of and 0.090 m below the ankle: pelvis height that puts it on the belt
    from leg_testbench.experiments.indego_leg.rig import SimulatedHuman as Human

    leg = 0.429 + 0.4305
    drop = leg + 0.145 * math.sin(-pitch) + 0.090 * math.cos(pitch)
    z_ref = drop - 0.95 - 0.01  # 1 cm into the belt: the harness loads the leg

    def stand(t):
        return np.zeros(3) + [0, 0, pitch], np.zeros(3), z_ref, 0.0, 0.0

    m = rig.model
    mtp = m.joint("mtp")

    class Probe:
        names = ("fz", "toe", "mtp", "mtp_moment", "foot_pitch", "toe_pitch")
        after_step = True

        def __init__(self):
            self.s = m.sensor("toe_pad").adr[0]

        def read(self, t, data, out):
            out[0] = treadmill.plate_wrench(data, "belt_right")[0][2]
            out[1] = data.sensordata[self.s]
            out[2] = data.qpos[mtp.qposadr[0]]
            out[3] = data.qfrc_passive[mtp.dofadr[0]]
            for k, body in ((4, "foot"), (5, "toes")):  # toe-down pitch in the world [rad]
                x = data.xmat[rig.body_id(body)].reshape(3, 3)[:, 0]
                out[k] = math.atan2(-x[2], x[0])

    sensors = SensorSuite(m, rig.sensor_specs, 1e-3)
    runner = Runner(rig, ConstantTorque(0.0), sensors=sensors, devices=(treadmill, Human(stand)), probes=(Probe(),))
    result = runner.run(1.0, {"pelvis_z": z_ref + 0.011, "ankle": pitch, "exo_ankle": pitch, "mtp": -pitch})
    assert result.status == "ok"
    tr = result.trace
    tail = tr.t > 0.8
    assert np.mean(tr["probes/fz"][tail]) > 200.0
    assert np.max(tr["sensors/fsr_heel"][tail]) == pytest.approx(0.0, abs=1e-6)  # heel up
    assert np.mean(tr["sensors/fsr_toe"][tail] + tr["probes/toe"][tail]) == pytest.approx(
        np.mean(tr["probes/fz"][tail]), rel=0.01)
    # the foot is heel-up (most of the commanded 25 degrees; the ankle servo yields under the load), the
    # toes flat on the belt: the MTP extension takes the foot's pitch. Within 5 degrees: the loaded ball
    # pad sinks a few mm more into the belt than the toe pad, over the toes' 35 mm (a rigid foot: ~20).
    foot_pitch = np.mean(tr["probes/foot_pitch"][tail])
    assert foot_pitch > math.radians(15.0)
    assert abs(np.mean(tr["probes/toe_pitch"][tail])) < math.radians(5.0)
    assert np.mean(tr["probes/mtp"][tail]) == pytest.approx(foot_pitch, abs=math.radians(5.0))
    k = m.jnt_stiffness[mtp.id]
    assert np.mean(tr["probes/mtp_moment"][tail]) == pytest.approx(-k * np.mean(tr["probes/mtp"][tail]), rel=0.02)
