"""The running-foot gait's stance: the reference the foot's contact with the belt allows (issue 17).

Posed with the model's own kinematics (running_foot.xml, the shoe's pad geometry) at the planned,
unloaded stance pose, the sole must touch the belt without being asked into it: today's defect was an
MTPJ reference of 26° at toe-off while the foot pitches 40°, i.e. toes 14° (and their pads ~2 cm) into
the belt, an error the ground holds and the adaptive law integrates."""

import math

import mujoco
import numpy as np
import pytest

from leg_testbench.experiments.running_foot.gait import RunningGait
from leg_testbench.experiments.running_foot.rig import PAD_RADIUS, pad_names
from leg_testbench.experiments.running_foot.rig import shoe as shoe_figures
from leg_testbench.registry import get_rig
from leg_testbench.rig import Rig

DEF = get_rig("running_foot")
AXES = ("ankle", "mtpj", "shank_pitch", "shank_x", "shank_z")


def _lowest_sole_points(shoe: str, phase: str = "stance"):
    """Per stance (or swing) sample: (lowest toe-pad bottom, lowest foot-pad bottom) above the belt top [m],
    foot pitch."""
    rig = Rig(DEF, {"shoe": shoe})
    m, d = rig.model, rig.data
    p = rig.params
    s = shoe_figures(p)
    gait = RunningGait(p["treadmill_speed_kmh"] / 3.6, s["shoe_thickness_m"], p["loaded_mass_kg"],
                       p["leg_stiffness_n_per_m"])
    adr = [rig.qpos_adr(a) for a in AXES]
    toes = [m.geom(n).id for n in pad_names(m, "toe")]
    foot = [m.geom(n).id for n in pad_names(m) if n not in pad_names(m, "toe")]
    out = []
    for i in np.flatnonzero(gait.stance if phase == "stance" else ~gait.stance):
        mujoco.mj_resetData(m, d)
        q = gait.q[i].copy()
        q[4] += gait.force_profile[i] / p["leg_stiffness_n_per_m"]  # the unloaded pose (no F/k lowering)
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        low = lambda ids: float(min(d.geom_xpos[g][2] for g in ids)) - PAD_RADIUS
        out.append((low(toes), low(foot), float(q[2] - q[0])))
    return np.array(out)


@pytest.mark.parametrize("shoe", ["soft", "stiff"])
def test_planned_stance_sole_touches_the_belt_and_no_pad_is_asked_into_it(shoe):
    pts = _lowest_sole_points(shoe)
    toe, foot, pitch = pts[:, 0], pts[:, 1], pts[:, 2]
    lowest = np.minimum(toe, foot)
    # rolling without slipping: some part of the sole is on the belt all through the stance
    assert np.max(np.abs(lowest)) < 1e-3
    # no pad asked below the belt top by more than 1 mm (the old MTPJ reference: toes ~2 cm in at toe-off)
    assert np.min(toe) > -1e-3 and np.min(foot) > -1e-3
    # heel rising (pitch > 0): the toes carry the contact, flat on the belt
    rising = pitch > math.radians(2.0)
    assert rising.any() and np.max(np.abs(toe[rising])) < 1e-3


@pytest.mark.parametrize("shoe", ["soft", "stiff"])
def test_no_pad_is_asked_into_the_belt_in_swing(shoe):
    """After toe-off the foot pitches on (40 -> 55°) while the MTPJ unwinds: the toes must not drag (the old
    reference had them 36 mm in the belt in early swing)."""
    pts = _lowest_sole_points(shoe, "swing")
    assert np.min(pts[:, :2]) > -1e-3


def test_toes_flat_mtpj_reference_equals_the_foot_pitch_and_the_mtpj_axis_moves_with_the_belt():
    g = RunningGait(3.5, 0.03, 70.0, 20e3)
    pitch = g.q[:, 2] - g.q[:, 0]
    flat = g.toes_flat
    assert flat.any()
    np.testing.assert_allclose(g.q[flat, 1], pitch[flat], atol=1e-12)
    # MTPJ axis (0.14 m ahead of the ankle in the foot frame, at ankle height) in the world: x moves at
    # the belt speed (no slip), z stays at h = ankle height + shoe thickness
    x_axis = g.q[:, 3] + 0.14 * np.cos(pitch)
    z_axis = g.q[:, 4] + g.force_profile / 20e3 - 0.14 * np.sin(pitch)
    idx = np.flatnonzero(flat)[1:-1]
    vx = (x_axis[idx + 1] - x_axis[idx - 1]) / (2 * g.dt)
    np.testing.assert_allclose(vx, -3.5, rtol=1e-3)
    np.testing.assert_allclose(z_axis[flat], 0.07 + 0.03, atol=1e-9)
