"""The running-foot rig: Bowden-cable backlash hysteresis, capstan friction, routing schedule, sole pads."""

import math

import mujoco
import numpy as np
import pytest

from leg_testbench.registry import get_rig
from leg_testbench.cable import CablePair, Routing, capstan_friction_fraction
from leg_testbench.errors import BadInput
from leg_testbench.pressure import SolePressure
from leg_testbench.rig import Rig
from leg_testbench.experiments.running_foot.rig import PAD_AREA, REGIONS, pad_names
from leg_testbench.experiments.running_foot.rig import shoe as shoe_figures

DEF = get_rig("running_foot")


def triangle_sweep(overrides, amplitude=0.3, period=4.0, cycles=1.5, gravity=False):
    """Slow triangle on the ankle drive pulley, foot in the air; returns (drive, joint) angles."""
    rig = Rig(DEF, overrides)
    m, d = rig.model, rig.data
    if not gravity:
        m.opt.gravity[:] = 0.0
    rig.reset({"shank_z": 0.25})
    for dev in rig.devices:
        dev.reset(m, d)
    names = rig.actuator_names()
    a_drive, a_z = names.index("ankle_drive"), names.index("shank_z")
    qd, qj = rig.qpos_adr("ankle_drive"), rig.qpos_adr("ankle")
    steps = int(cycles * period / m.opt.timestep)
    drive, joint = np.empty(steps), np.empty(steps)
    for i in range(steps):
        t = d.time
        phase = (t / period) % 1.0
        tri = 4 * phase - 1 if phase < 0.5 else 3 - 4 * phase  # -1..1..-1
        for dev in rig.devices:
            dev.control(m, d)
        d.ctrl[a_drive] = amplitude * tri
        d.ctrl[a_z] = 0.25
        mujoco.mj_step(m, d)
        drive[i], joint[i] = d.qpos[qd], d.qpos[qj]
    keep = slice(int(steps / cycles * 0.25), None)  # skip the first quarter cycle
    return drive[keep], joint[keep], rig


def loop_area(x, y):
    return abs(0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def band_width(drive, joint, at=0.0):
    """Input gap between the rising and falling branches at the joint angle ``at``."""
    rising = np.diff(drive, prepend=drive[0]) > 0
    xs_up = drive[rising][np.argmin(np.abs(joint[rising] - at))]
    xs_dn = drive[~rising][np.argmin(np.abs(joint[~rising] - at))]
    return xs_up - xs_dn


def test_capstan_fraction():
    assert capstan_friction_fraction(0.1, math.pi) == pytest.approx(1 - math.exp(-0.1 * math.pi))
    assert capstan_friction_fraction(0.0, 10.0) == 0.0


def test_dead_band_equals_set_backlash_without_friction():
    """No sheath friction: the loop's width in drive angle is the slack over the drive radius."""
    backlash_mm = 4.0
    drive, joint, rig = triangle_sweep(dict(sheath_mu=0.0, ankle_base_friction_nm=0.0, ankle_backlash_mm=backlash_mm,
                                            wrap_angle_after_deg=0.0, routing_change_s=100.0))
    width = band_width(drive, joint)
    expected = backlash_mm * 1e-3 / rig.params["ankle_drive_radius_m"]
    assert width == pytest.approx(expected, rel=0.15)
    # the slope of the loop's branches is the radius ratio r_d / r_j (no load, stiff cable)
    moving = np.abs(joint) < 0.1
    slope = np.polyfit(drive[moving & (np.diff(drive, prepend=0) > 0)], joint[moving & (np.diff(drive, prepend=0) > 0)], 1)[0]
    assert slope == pytest.approx(0.03 / 0.06, rel=0.05)


def test_hysteresis_loop_has_area_and_grows_with_wrap_angle():
    base = dict(ankle_backlash_mm=1.0, routing_change_s=100.0)
    d1, j1, _ = triangle_sweep({**base, "wrap_angle_deg": 90.0}, gravity=True)
    d2, j2, _ = triangle_sweep({**base, "wrap_angle_deg": 720.0}, gravity=True)
    a1, a2 = loop_area(d1, j1), loop_area(d2, j2)
    assert a1 > 0.002  # a real loop, rad²
    assert a2 > 1.2 * a1  # more wrap, more capstan friction, a fatter loop


def test_routing_schedule_changes_stiffness_and_friction_at_its_time():
    rig = Rig(DEF, dict(routing_change_s=0.01, cable_length_m=1.5, cable_length_after_m=3.0))
    m, d = rig.model, rig.data
    rig.reset()
    cable = rig.devices[0]
    cable.reset(m, d)
    k0 = float(m.tendon_stiffness[0])
    assert k0 == pytest.approx(rig.params["cable_ea_n"] / 1.5)
    d.time = 0.02
    cable.control(m, d)
    assert float(m.tendon_stiffness[0]) == pytest.approx(k0 / 2)
    assert float(m.tendon_lengthspring[0, 1]) == pytest.approx(0.5e-3 - 1e-3)  # dead band shifted 1 mm


def test_cable_pair_validates_schedule():
    with pytest.raises(BadInput):
        CablePair("ankle", "ta", "at", 0.06, 1e5, 1e-3, 0.1, 0.0, ((1.0, Routing(1.0, 1.0)),))


def press_foot(rig, z_command: float, steps: int = 3000) -> None:
    """Run the rig's devices and hold the load axis at ``z_command`` for ``steps`` physics steps."""
    m, d = rig.model, rig.data
    shank_z = rig.actuator_names().index("shank_z")
    for dev in rig.devices:
        dev.reset(m, d)
    for _ in range(steps):
        for dev in rig.devices:
            dev.control(m, d)
        d.ctrl[shank_z] = z_command
        mujoco.mj_step(m, d)


def test_sole_has_pads_in_every_region_and_reads_weight():
    """Standing still on the belt, the pad pressures integrate to the weight carried (Newton's 3rd law)."""
    rig = Rig(DEF, dict(treadmill_speed_kmh=0.0, loaded_mass_kg=70.0))
    m, d = rig.model, rig.data
    assert all(pad_names(m, r) for r in REGIONS)
    sole = SolePressure(m, {r: pad_names(m, r) for r in REGIONS}, PAD_AREA)
    assert len(sole.pads) == 36
    rig.reset()
    m.opt.gravity[:] = (0, 0, -9.81)
    # foot flat just above the belt; the load axis servo off (ctrl holds it at its reference height)
    z0 = 0.07 + 0.03 + 0.002
    d.qpos[rig.qpos_adr("shank_z")] = z0
    names = rig.actuator_names()
    press_foot(rig, z0 - 0.02)  # press down 2 cm on the 20 kN/m load axis
    out = np.zeros(len(sole.names))
    sole.read(d.time, d, out)
    total = out[:36].sum() * PAD_AREA
    # what the pads carry: the weight of everything on the z carriage + the load axis' push
    mass_below = sum(m.body_subtreemass[rig.body_id(b)] for b in ("carriage_z",))
    servo = -d.actuator_force[names.index("shank_z")]
    assert servo > 150.0  # the foot is loaded, not hanging
    assert total == pytest.approx(mass_below * 9.81 + servo, rel=0.05)


def test_stiffer_shoe_compresses_less_under_same_load():
    def compression(shoe):
        rig = Rig(DEF, dict(shoe=shoe, treadmill_speed_kmh=0.0))
        m, d = rig.model, rig.data
        rig.reset()
        z0 = 0.07 + shoe_figures(rig.params)["shoe_thickness_m"] + 0.002
        d.qpos[rig.qpos_adr("shank_z")] = z0
        press_foot(rig, z0 - 0.03)
        pads = [rig.qpos_adr(n) for n in pad_names(m)]
        return float(np.max(d.qpos[pads]))
    assert compression("stiff") < 0.6 * compression("soft")
