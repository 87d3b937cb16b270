"""COMAN rig: the model against the public URDF figures (coman_links.csv), the modes, standing on the
stopped belt with the weight on the force plate, the F/T sensors."""

import csv
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from leg_testbench.experiments.coman.stand import EXPERIMENT as STAND
from leg_testbench.registry import get_rig
from leg_testbench.experiments.coman.rig import ACCESSORIES, JOINTS, SEA_JOINTS, STAND_HEIGHT
from leg_testbench.experiment import prepare
from leg_testbench.rig import Rig

CSV = Path(__file__).resolve().parent.parent / "models" / "coman" / "coman_links.csv"
ROWS = {r["link"]: r for r in csv.DictReader(CSV.open())}
ACCESSORY_LINKS = {"Xtion_body", "Xtion_cam_body", "RSoftHand", "LSoftHand"}
SEED_MASS, SEED_HEIGHT = 31.0, 0.95  # seed §II-A


def _rig(**over):
    return Rig(get_rig("coman"), over)


def _robot_mass(rig):
    return float(rig.model.body_subtreemass[rig.body_id("Waist")])


def test_mass_is_the_csv_sum_and_the_seed_figure():
    csv_sum = sum(float(r["mass"]) for link, r in ROWS.items() if r["mass"] and link not in ACCESSORY_LINKS)
    full = sum(float(r["mass"]) for r in ROWS.values() if r["mass"])
    rig = _rig()
    assert _robot_mass(rig) == pytest.approx(csv_sum, abs=1e-4)  # 6 rotor bodies of 1e-6 kg
    assert _robot_mass(rig) == pytest.approx(SEED_MASS, rel=0.02)  # 30.86 kg vs the seed's 31 kg
    assert _robot_mass(_rig(accessories=True)) == pytest.approx(full, abs=1e-4)  # 32.05 kg (devices.md §1.3)


def test_23_dof_with_the_csv_axes_limits_and_origins():
    rig = _rig(mode="3d")
    m = rig.model
    hinges = [m.joint(i).name for i in range(m.njnt) if int(m.jnt_type[i]) == int(mujoco.mjtJoint.mjJNT_HINGE)
              and not m.joint(i).name.endswith("_rotor")]
    assert sorted(hinges) == sorted(JOINTS) and len(JOINTS) == 23
    for j in JOINTS:
        r = next(r for r in ROWS.values() if r["parent_joint"] == j)
        jid = rig.joint_id(j)
        axis = np.array([float(v) for v in r["axis"].split()])
        assert np.allclose(m.jnt_axis[jid], axis / np.linalg.norm(axis), atol=1e-8), j
        assert m.jnt_range[jid] == pytest.approx([float(r["lower"]), float(r["upper"])]), j
        body = m.jnt_bodyid[jid]
        assert m.body(body).name == r["link"]
        assert m.body_pos[body] == pytest.approx([float(v) for v in r["origin_xyz"].split()], abs=1e-9), j
        assert m.body_mass[body] == pytest.approx(float(r["mass"])), j
        assert m.body_ipos[body] == pytest.approx([float(v) for v in r["com_xyz"].split()], abs=1e-9), j
    for j in SEA_JOINTS:  # the motor side sits on the same axis
        assert np.allclose(m.jnt_axis[rig.joint_id(f"{j}_rotor")], m.jnt_axis[rig.joint_id(j)])
    foot = rig.model.geom("l_foot")
    assert 2 * foot.size == pytest.approx([0.20, 0.10, 0.04])  # devices.md §1.5


def test_height_from_the_csv_chain_and_the_seed_figure():
    """Sole -> shoulder axis is the CSV's chain of joint origins (exact); the top of the torso shell
    (an estimate: the URDF's torso is a mesh) is the seed's 95 cm."""
    rig = _rig(mode="3d")
    m, d = rig.model, rig.data
    d.qpos[2] = STAND_HEIGHT  # straight legs, sole at z = 0
    mujoco.mj_forward(m, d)
    z = lambda link: float(ROWS[link]["origin_xyz"].split()[2])
    shoulder = (-float(ROWS["l_sole"]["origin_xyz"].split()[2]) - sum(z(l) for l in ("LFootmot", "LLowLeg", "LThighLowLeg"))
                + sum(z(l) for l in ("DWL", "DWYTorso", "LShp")))
    assert d.site_xpos[rig.site_id("l_sole")][2] == pytest.approx(0.0, abs=1e-9)
    assert d.xpos[rig.body_id("LShp")][2] == pytest.approx(shoulder, abs=1e-9)  # 0.8411 m
    top = max(d.geom_xpos[g][2] + m.geom_rbound[g] if int(m.geom_type[g]) != int(mujoco.mjtGeom.mjGEOM_BOX)
              else d.geom_xpos[g][2] + np.abs(d.geom_xmat[g].reshape(3, 3)[2]) @ m.geom_size[g]
              for g in range(m.ngeom) if m.body_rootid[m.geom_bodyid[g]] == rig.body_id("Waist"))
    assert top == pytest.approx(SEED_HEIGHT, rel=0.02)


def test_modes_and_accessories():
    planar = _rig()
    assert [planar.model.joint(i).name for i in range(3)] == ["root_x", "root_z", "root_pitch"]
    mujoco.mj_forward(planar.model, planar.data)
    assert planar.data.qpos[planar.qpos_adr("root_z")] == pytest.approx(planar.data.xpos[planar.body_id("Waist")][2])
    free = _rig(mode="3d")
    assert int(free.model.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)
    hanging = _rig(mount="hanging")
    assert hanging.model.body_dofnum[hanging.body_id("Waist")] == 0
    for name in ACCESSORIES:
        assert mujoco.mj_name2id(planar.model, mujoco.mjtObj.mjOBJ_BODY, name) < 0
    assert mujoco.mj_name2id(_rig(accessories=True).model, mujoco.mjtObj.mjOBJ_BODY, "Xtion_body") >= 0


@pytest.fixture(scope="module")
def stand():
    prepared = prepare(STAND, {}, 0, 2.5)
    result = prepared.runner().run(2.5, prepared.setup.initial_qpos)
    return prepared, result, prepared.metrics(result)


def test_stands_on_the_stopped_belt_with_its_weight_on_the_plate(stand):
    prepared, result, m = stand
    assert result.status == "ok" and not m["fell"]
    weight = _robot_mass(prepared.rig) * 9.81
    assert m["weight_n"] == pytest.approx(weight, rel=1e-6)
    assert abs(m["grf_error_pct"]) < 2.0
    assert m["grf_std_n"] < 0.01 * weight  # stable: no chatter, no rocking
    assert m["ft_sum_mean_n"] == pytest.approx(weight, rel=0.02)  # the ankle F/T sensors see it too
    assert m["waist_height_m"] > STAND_HEIGHT - 0.02  # upright in the knee-bent posture


def test_ft_sensors_read_the_ground_wrench_in_their_frame(stand):
    prepared, result, _ = stand
    tr = result.trace
    w = tr.t > 1.0
    # quasi-static, nearly symmetric stance: each foot carries about half the weight, little shear
    for s in "lr":
        fz = tr[f"sensors/{s}_ft_fz"][w]
        assert np.mean(fz) == pytest.approx(0.5 * _robot_mass(prepared.rig) * 9.81, rel=0.1)
        assert abs(np.mean(tr[f"sensors/{s}_ft_fx"][w])) < 0.05 * np.mean(fz)


def _yaw_creep_deg(over: dict, moment: float) -> float:
    """Yaw [deg] the standing robot (3d, both feet flat on the stopped belt) turns in 1 s under a constant
    yaw moment on the waist, applied after 0.5 s of settling."""
    import dataclasses

    prepared = prepare(STAND, {"mode": "3d", **over}, 0, 1.5)
    waist = prepared.rig.body_id("Waist")

    class Twist:
        def reset(self, model, data):
            pass

        def control(self, model, data):
            data.xfrc_applied[waist, 5] = moment if data.time >= 0.5 else 0.0

    class Yaw:
        names, after_step = ("yaw",), True

        def read(self, t, data, out):
            w, x, y, z = data.xquat[waist]
            out[0] = math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))

    setup = dataclasses.replace(prepared.setup, devices=(*prepared.setup.devices, Twist()),
                                probes=(*prepared.setup.probes, Yaw()))
    prepared.setup = setup
    result = prepared.runner().run(1.5, setup.initial_qpos)
    assert result.status == "ok"
    yaw, t = result.trace["probes/yaw"], result.trace.t
    return float(yaw[-1] - yaw[np.searchsorted(t, 0.5)])


def test_feet_hold_a_yaw_moment_with_the_rig_contacts_and_creep_with_mujocos_default():
    """5 N m about the vertical, about 1/7 of what Coulomb friction of the two flat feet can hold
    (μ W × ~0.12 m ≈ 36 N m): a real foot does not turn. The rig's contacts (elliptic cone, impratio 10)
    hold it to < 1°/s; MuJoCo's default soft pyramidal contacts let it creep (≈ 9°/s, the 3d walker's yaw
    spin, model card)."""
    creep_rig = _yaw_creep_deg({}, 5.0)
    creep_mujoco_default = _yaw_creep_deg({"friction_cone": "pyramidal", "impratio": 1.0}, 5.0)
    assert 0.0 < creep_rig < 1.0
    assert creep_mujoco_default > 5.0
