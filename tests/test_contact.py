"""Contact GRF, moment and CoP per foot (leg_testbench.contact)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from leg_testbench import treadmill as tm
from leg_testbench.contact import ContactSensor, subtree_geoms
from leg_testbench.errors import BadInput

G = 9.81


def settle(model, data, seconds=0.5):
    for _ in range(int(round(seconds / model.opt.timestep))):
        mujoco.mj_step(model, data)


def scene():
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    spec.option.gravity = [0, 0, -G]
    tm.add_treadmill(spec)  # belt at rest: no device needed (velocity actuator holds ctrl = 0)
    return spec


def add_foot(spec, name, pos, mass, com=(0.0, 0.0, 0.0), kind="box"):
    """A foot on a free joint; its COM may sit off the geom centre (heel-heavy foot)."""
    body = spec.worldbody.add_body(name=name, pos=list(pos))
    body.add_freejoint()
    body.explicitinertial = True
    body.mass = mass
    body.ipos = list(com)
    body.inertia = [0.02, 0.05, 0.06]
    if kind == "box":  # sole 0.24 x 0.10 m, 0.04 m high
        body.add_geom(name=f"{name}_sole", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.12, 0.05, 0.02], mass=0)
        body.add_geom(name=f"{name}_upper", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.04, 0.03],
                      pos=[0, 0, 0.05], mass=0, contype=0, conaffinity=0)
    else:  # heel and toe spheres: foot geoms collide as geom1 with the belt box
        for tag, x in (("heel", -0.08), ("toe", 0.1)):
            for y in (-0.03, 0.03):
                body.add_geom(name=f"{name}_{tag}{y:+.2f}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                              size=[0.02, 0, 0], pos=[x, y, 0], mass=0)
    return body


@pytest.mark.parametrize("kind", ["box", "spheres"])
def test_standing_foot_reads_body_weight_and_cop_under_com(kind):
    m = 4.0
    com = (-0.03, 0.012, 0.01)
    spec = scene()
    add_foot(spec, "foot", (0.2, -0.1, 0.02), m, com=com, kind=kind)
    model = spec.compile()
    data = mujoco.MjData(model)
    settle(model, data)
    belt = [model.geom("belt").id]
    sensor = ContactSensor(model, {"foot": "foot"}, belt)
    if kind == "spheres":  # the sign flip for a foot that is geom1 of its contacts is exercised
        assert data.ncon > 0 and set(data.contact.geom2[: data.ncon]) == set(belt)
    f, cop = sensor.read(data)["foot"]
    assert f[2] == pytest.approx(m * G, rel=5e-3)
    assert np.all(np.abs(f[:2]) < 1e-3 * m * G)
    xc = data.xipos[model.body("foot").id]
    assert np.allclose(cop[:2], xc[:2], atol=2e-3)
    assert cop[2] == 0.0
    assert abs(sensor.free_moment[0]) < 1e-6
    # the moment about the origin is that of the weight acting at the COM
    assert np.allclose(sensor.moment[0], np.cross(xc, [0, 0, m * G]), atol=2e-3 * m * G)
    assert sensor.ncontacts[0] >= 3


@pytest.mark.parametrize("ground_z", [0.0, 0.3])
def test_horizontal_push_moves_cop_by_h_times_force_over_weight(ground_z):
    """Foot held by static friction against a horizontal force P at its COM (diagonal in x-y),
    height h above the ground: GRF = -P horizontally and the CoP moves towards the push by
    h P / (m g) (moment balance). On a platform at z = 0.3 m the CoP lies on that plane (ground_z)."""
    m, h, p = 4.0, 0.02, 0.3 * 4.0 * G
    spec = scene()
    if ground_z:
        spec.worldbody.add_geom(name="platform", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.3, 0.05],
                                pos=[1.5, 0.0, ground_z - 0.05])
    add_foot(spec, "foot", (1.5 if ground_z else 0.0, 0.0, ground_z + 0.02), m)
    model = spec.compile()
    data = mujoco.MjData(model)
    body = model.body("foot").id
    push = np.array([0.6, 0.8]) * p
    data.xfrc_applied[body, :2] = push
    settle(model, data, 1.0)
    ground = model.geom("platform" if ground_z else "belt").id
    sensor = ContactSensor(model, {"foot": [model.geom("foot_sole").id]}, [ground], ground_z=ground_z)
    f, cop = sensor.read(data)["foot"]
    assert np.allclose(f[:2], -push, rtol=5e-3)
    assert f[2] == pytest.approx(m * G, rel=5e-3)
    xc = data.xipos[body]
    h_actual = xc[2] - ground_z
    assert h_actual == pytest.approx(h, abs=1e-3)
    assert cop[2] == ground_z
    assert np.allclose(cop[:2] - xc[:2], h_actual * push / (m * G), atol=5e-4)  # 4-5 mm shift


def test_ground_filter_and_sign_of_other_contacts():
    """A 2 kg block stands on a 4 kg foot. Counting only the belt, the foot carries 6 kg; counting
    every contact, the block pushes down on the foot and the net is the foot's own 4 kg."""
    m_foot, m_top = 4.0, 2.0
    spec = scene()
    add_foot(spec, "foot", (0.0, 0.0, 0.02), m_foot)
    upper = spec.geom("foot_upper")  # the top of the foot (z = 0.10) collides in this test
    upper.contype = upper.conaffinity = 1
    top = spec.worldbody.add_body(name="top", pos=[0.0, 0.0, 0.12])
    top.add_freejoint()
    top.add_geom(name="top", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.04, 0.04, 0.02], mass=m_top)
    model = spec.compile()
    data = mujoco.MjData(model)
    settle(model, data, 1.0)
    belt = model.geom("belt").id
    only_belt = ContactSensor(model, {"foot": "foot"}, [belt])
    anything = ContactSensor(model, {"foot": "foot", "top": "top"})
    f_belt, _ = only_belt.read(data)["foot"]
    out = anything.read(data)
    assert f_belt[2] == pytest.approx((m_foot + m_top) * G, rel=5e-3)
    assert out["foot"][0][2] == pytest.approx(m_foot * G, rel=5e-3)
    assert out["top"][0][2] == pytest.approx(m_top * G, rel=5e-3)
    # the returned views are refilled in place, and geoms of a subtree are found
    assert out is anything.read(data)
    assert set(anything.geoms["foot"]) == set(subtree_geoms(model, "foot"))


def test_no_contact_gives_zero_force_and_nan_cop():
    spec = scene()
    add_foot(spec, "foot", (0.0, 0.0, 0.5), 1.0)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    sensor = ContactSensor(model, {"foot": "foot"})
    f, cop = sensor.read(data)["foot"]
    assert np.all(f == 0) and np.all(np.isnan(cop)) and sensor.ncontacts[0] == 0
    with pytest.raises(BadInput):
        ContactSensor(model, {"foot": "no_such_body"})
    with pytest.raises(BadInput):
        ContactSensor(model, {"a": [0], "b": [0]})
