"""Treadmill: speed profiles, belt drive, wrap, force plates, split belt (leg_testbench.treadmill)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from leg_testbench import treadmill as tm
from leg_testbench.contact import ContactSensor
from leg_testbench.errors import BadInput
from leg_testbench.models import MODELS_DIR

G = 9.81
DT = 0.001


# -- helpers -------------------------------------------------------------------------------------

def run(model, data, device, steps, each=None):
    """Tiny runner: device.control inside mjcb_control, post_step after every mj_step."""
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(lambda m, d: device.control(m, d))
    try:
        for i in range(steps):
            mujoco.mj_step(model, data)
            device.post_step(model, data)
            if each is not None:
                each(i)
    finally:
        mujoco.set_mjcb_control(previous)


def scene(split=False, **treadmill):
    spec = mujoco.MjSpec()
    spec.option.timestep = DT
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.gravity = [0, 0, -G]
    tm.add_treadmill(spec, split=split, **treadmill)
    return spec


def add_block(spec, name, pos, mass, half=0.05, friction=0.1, spring=None, free=True):
    """A cube resting on the belt. spring=k: slides x (spring to the world at its start) and z only."""
    body = spec.worldbody.add_body(name=name, pos=[pos[0], pos[1], half])
    if spring is None and free:
        body.add_freejoint()
    else:
        c = 2.0 * math.sqrt(spring * mass)
        body.add_joint(name=f"{name}_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0],
                       stiffness=spring, damping=c)
        body.add_joint(name=f"{name}_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[half] * 3, mass=mass,
                  friction=[friction, 0.005, 0.0001])
    return body


def build(spec, device):
    model = spec.compile()
    data = mujoco.MjData(model)
    device.reset(model, data)
    mujoco.mj_forward(model, data)
    return model, data


# -- speed profiles ------------------------------------------------------------------------------

def test_profiles_analytic():
    assert tm.constant(1.25)(0.0) == 1.25 and tm.constant(1.25)(99.0) == 1.25
    r = tm.ramp(0.5, 1.5, 2.0, 4.0)
    assert r(0.0) == 0.5 and r(2.0) == 0.5 and r(4.0) == 1.5 and r(10.0) == 1.5
    assert r(3.0) == pytest.approx(1.0, abs=1e-15)
    assert r(2.5) == pytest.approx(0.75, abs=1e-15)
    p = tm.piecewise([0.0, 1.0, 3.0], [0.0, 2.0, 1.0])
    assert p(-1.0) == 0.0 and p(0.0) == 0.0 and p(1.0) == 2.0 and p(3.0) == 1.0 and p(5.0) == 1.0
    assert p(0.25) == pytest.approx(0.5, abs=1e-15)
    assert p(2.0) == pytest.approx(1.5, abs=1e-15)
    assert p(2.5) == pytest.approx(1.25, abs=1e-15)
    ts = np.linspace(-1, 6, 701)
    for prof in (r, p, tm.constant(0.7)):
        assert np.allclose(prof.sample(ts), [prof(t) for t in ts], atol=1e-14)
    assert tm.as_profile(0.3)(1.0) == 0.3
    f = lambda t: 0.1 * t  # noqa: E731
    assert tm.as_profile(f) is f
    with pytest.raises(BadInput):
        tm.ramp(0, 1, 2.0, 2.0)
    with pytest.raises(BadInput):
        tm.piecewise([0.0, 1.0, 1.0], [0, 1, 2])
    with pytest.raises(BadInput):
        tm.piecewise([0.0, 1.0], [0.0])


# -- the model -----------------------------------------------------------------------------------

def test_xml_file_is_the_default_add_treadmill():
    xml = (MODELS_DIR / "common" / "treadmill.xml").read_bytes()
    included = mujoco.MjModel.from_xml_string(
        '<mujoco><include file="treadmill.xml"/></mujoco>', assets={"treadmill.xml": xml})
    spec = mujoco.MjSpec()
    tm.add_treadmill(spec)
    built = spec.compile()
    for field in ("body_pos", "body_mass", "body_inertia", "body_parentid", "geom_size", "geom_pos",
                  "geom_type", "geom_friction", "geom_contype", "geom_conaffinity", "jnt_type", "jnt_axis",
                  "jnt_limited", "dof_armature", "actuator_gainprm", "actuator_biasprm", "actuator_trnid",
                  "actuator_ctrllimited", "actuator_forcelimited", "sensor_type", "sensor_objid",
                  "site_pos", "numeric_data", "exclude_signature"):
        assert np.array_equal(getattr(included, field), getattr(built, field)), field
    names = lambda m, obj, n: [mujoco.mj_id2name(m, obj, i) for i in range(n)]  # noqa: E731
    for obj, n in ((mujoco.mjtObj.mjOBJ_BODY, "nbody"), (mujoco.mjtObj.mjOBJ_GEOM, "ngeom"),
                   (mujoco.mjtObj.mjOBJ_SENSOR, "nsensor"), (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu")):
        assert names(included, obj, getattr(included, n)) == names(built, obj, getattr(built, n))
    assert tm.Treadmill.find_belts(included) == ("belt",)
    # the walking surface is z = 0 and the box covers length + wrap
    g = mujoco.mj_name2id(built, mujoco.mjtObj.mjOBJ_GEOM, "belt")
    data = mujoco.MjData(built)
    mujoco.mj_forward(built, data)
    assert data.geom_xpos[g][2] + built.geom_size[g][2] == pytest.approx(0.0, abs=1e-15)
    assert 2 * built.geom_size[g][0] == pytest.approx(tm.DEFAULTS["length"] + tm.DEFAULTS["wrap_length"])


def test_unknown_belt_is_bad_input():
    spec = scene()
    model = spec.compile()
    with pytest.raises(BadInput, match="belt_left"):
        tm.Treadmill({"belt_left": 1.0}).reset(model, mujoco.MjData(model))
    empty = mujoco.MjModel.from_xml_string("<mujoco/>")
    with pytest.raises(BadInput):
        tm.Treadmill(1.0).reset(empty, mujoco.MjData(empty))


# -- belt drive ----------------------------------------------------------------------------------

def test_block_is_carried_at_belt_speed_once_friction_wins():
    """A block settled on the stopped belt; the belt then starts at v (10 ms ramp). The block slips
    until friction, at most mu m g, has brought it to -v: reaching 0.99 v takes at least
    0.99 v/(mu g), and with the motor holding the belt speed not much more than v/(mu g)."""
    mu, v, t0 = 0.5, 1.0, 0.2
    spec = scene(friction=mu)
    add_block(spec, "block", (0.6, 0.0), 10.0, friction=mu)
    dev = tm.Treadmill(tm.ramp(0.0, v, t0, t0 + 0.01))
    model, data = build(spec, dev)
    n = 700
    vx = np.zeros(n)
    belt = np.zeros(n)
    dof = model.jnt_dofadr[model.body("block").jntadr[0]]

    def each(i):
        vx[i] = data.qvel[dof]
        belt[i] = dev.belt_speed(data)

    run(model, data, dev, n, each)
    t = (np.arange(n) + 1) * DT
    assert np.all(np.abs(vx[t <= t0]) < 1e-9)  # still while the belt stands
    off = np.abs(vx + v) > 0.01 * v
    t_settle = t[np.flatnonzero(off)[-1] + 1] - t0
    assert 0.99 * v / (mu * G) <= t_settle <= v / (mu * G) + 0.02
    assert abs(vx[-1] + v) < 1e-3 * v
    # the motor holds the belt speed within 1 % while the block drags on it
    assert np.all(np.abs(belt[t > t0 + 0.05] - v) < 0.01 * v)


def test_belt_follows_ramp_and_plate_removes_belt_inertia():
    """Unloaded belt on a ramp 0 -> 2 m/s over 0.5 s (4 m/s^2): the belt tracks the ramp with the
    drive's lag (M+armature)/kv; the raw plate reads the belt box's m*a, the zeroed reading does not,
    and the optional pitch artefact reads -J dv/dt."""
    J = 1.5
    spec = scene()
    dev = tm.Treadmill(tm.ramp(0.0, 2.0, 0.1, 0.6), pitch_inertia=J)
    model, data = build(spec, dev)
    out = {}

    def each(i):
        if i == 349:  # t = 0.35 s, mid-ramp, lag transient long gone
            out["v"] = dev.belt_speed(data)
            out["raw"] = dev.plate_wrench_raw(data)
            out["zeroed"] = dev.plate_wrench(data)

    run(model, data, dev, 400, each)
    lag = (tm.DEFAULTS["belt_mass"] + tm.DEFAULTS["armature"]) / tm.DEFAULTS["kv"]
    t = 0.349  # sensors belong to the state before the last step
    assert out["v"] == pytest.approx(4.0 * (t + DT - 0.1 - lag), abs=2e-3)
    (fr, tr), (fz, tz) = out["raw"], out["zeroed"]
    m_treadmill = tm.DEFAULTS["belt_mass"] + tm.DEFAULTS["plate_mass"]
    assert fr[2] == pytest.approx(m_treadmill * G, rel=1e-9)
    assert fr[0] == pytest.approx(-tm.DEFAULTS["belt_mass"] * 4.0, rel=1e-3)  # belt accelerates to -x
    assert np.all(np.abs(fz) < 1e-6)
    assert tz[1] == pytest.approx(-J * 4.0, rel=1e-3)
    assert abs(tz[0]) < 1e-6 and abs(tz[2]) < 1e-6


# -- force plates --------------------------------------------------------------------------------

def test_plate_reads_static_weight_and_cop():
    m = 10.0
    spec = scene()
    add_block(spec, "block", (0.2, -0.1), m)
    dev = tm.Treadmill(0.0)
    model, data = build(spec, dev)
    run(model, data, dev, 500)
    f, t = dev.plate_wrench(data)
    assert f[2] == pytest.approx(m * G, rel=5e-3)
    assert np.all(np.abs(f[:2]) < 1e-3 * m * G)
    cop = dev.plate_cop(data)
    com = data.xipos[model.body("block").id]
    assert np.allclose(cop[:2], com[:2], atol=1e-3)
    # the raw sensor carries the treadmill's own weight too: the tare is real work
    fr, _ = dev.plate_wrench_raw(data)
    assert fr[2] == pytest.approx((m + tm.DEFAULTS["belt_mass"] + tm.DEFAULTS["plate_mass"]) * G, rel=5e-3)


def test_plate_reads_weight_with_belt_running():
    """A block riding the belt at constant speed: the plate reads Fz = m g, no horizontal force,
    the CoP under the block, and the same ground reaction as the block's contacts."""
    m, v = 10.0, 1.2
    spec = scene()
    add_block(spec, "block", (0.6, 0.05), m)
    dev = tm.Treadmill(v)
    model, data = build(spec, dev)
    block = model.body("block")
    data.qvel[model.jnt_dofadr[block.jntadr[0]]] = -v  # at rest on the belt
    run(model, data, dev, 500)
    assert dev.belt_speed(data) == pytest.approx(v, rel=1e-6)
    assert data.qvel[model.jnt_dofadr[block.jntadr[0]]] == pytest.approx(-v, rel=1e-6)
    f, t = dev.plate_wrench(data)
    assert f[2] == pytest.approx(m * G, rel=5e-3)
    assert np.all(np.abs(f[:2]) < 1e-3 * m * G)
    assert np.allclose(dev.plate_cop(data)[:2], data.xipos[block.id][:2], atol=1e-3)
    sensor = ContactSensor(model, {"block": "block"}, dev.ground_geoms())
    fc, cop = sensor.read(data)["block"]
    assert np.allclose(fc, f, atol=1e-6 * m * G)
    assert np.allclose(cop, dev.plate_cop(data), atol=1e-6)


# -- wrap ----------------------------------------------------------------------------------------

def _wrap_run(wrap: bool, length: float, steps: int):
    """A block riding a belt that runs back and forth: belt displacement 0.2 (1 - cos(pi t)) m
    towards -x, peak acceleration 2 m/s^2 < mu g, so the block sticks to the belt. With a 0.1 m
    wrap the slide wraps four times each way per second."""
    m = 10.0
    spec = scene(length=length, wrap_length=0.1)
    add_block(spec, "block", (0.2, 0.0), m)
    dev = tm.Treadmill(lambda t: 0.2 * math.pi * math.sin(math.pi * t), wrap=wrap)  # any callable
    model, data = build(spec, dev)
    sensor = ContactSensor(model, {"block": "block"}, dev.ground_geoms())
    body = model.body("block").id
    rec = np.zeros((steps, 6))  # contact Fx, Fz, plate Fz, block x, belt travel, wraps so far

    def each(i):
        f, _ = sensor.read(data)["block"]
        rec[i, 0], rec[i, 1] = f[0], f[2]
        rec[i, 2] = dev.plate_wrench(data)[0][2]
        rec[i, 3] = data.xipos[body][0]
        rec[i, 4] = dev.belt_travel(data)
        rec[i, 5] = dev.wraps()

    run(model, data, dev, steps, each)
    return rec, m * G, dev, data


def test_wrap_is_seamless():
    steps = 4000  # two back-and-forth cycles
    rec, weight, dev, data = _wrap_run(True, 1.6, steps)
    wraps = rec[:, 5]
    assert wraps[-1] >= 12
    q = data.qpos[0]
    assert -0.05 <= q <= 0.05  # the slide never leaves its wrap range
    # the block rides the belt and stays near where it started
    x = rec[:, 3]
    assert np.ptp(x) < 0.41 and abs(x[-1] - 0.2) < 1e-3
    travel = rec[:, 4]
    assert np.abs((x - 0.2) + np.concatenate([[0.0], travel[:-1]])).max() < 1e-3
    # the step after a wrap (its forces are the first computed on the shifted belt) jumps no more
    # than any other step
    after = np.flatnonzero(np.diff(wraps) > 0) + 1
    after = after[(after >= 1) & (after < steps - 1)]
    jumps = np.abs(np.diff(rec[:, :3], axis=0))  # jumps[i] = rec[i+1] - rec[i]
    away = jumps[np.setdiff1d(np.arange(50, steps - 1), np.concatenate([after, after - 1]))]
    at_wrap = jumps[after]
    assert np.all(at_wrap.max(axis=0) <= 1.5 * away.max(axis=0) + 1e-9 * weight)
    assert at_wrap[:, 1:].max() < 1e-3 * weight
    # a belt long enough never to wrap gives the same forces and motion
    ref, *_ = _wrap_run(False, 12.0, steps)
    assert ref[-1, 5] == 0
    assert np.abs(rec[:, :3] - ref[:, :3]).max() < 1e-6 * weight
    assert np.abs(rec[:, 3] - ref[:, 3]).max() < 1e-9
    assert np.abs(rec[:, 4] - ref[:, 4]).max() < 1e-9  # unwrapped travel: each wrap shifts exactly w


# -- split belt ----------------------------------------------------------------------------------

def test_split_belt_plates_read_their_own_load():
    m_left, m_right = 10.0, 25.0
    spec = scene(split=True)
    add_block(spec, "left", (0.3, 0.16), m_left)
    add_block(spec, "right", (0.3, -0.16), m_right)
    dev = tm.Treadmill({"belt_left": 0.6, "belt_right": 1.2})
    model, data = build(spec, dev)
    assert tuple(dev.belts) == ("belt_left", "belt_right")
    assert tm.Treadmill.owned_actuators(model) == (model.actuator("belt_left").id, model.actuator("belt_right").id)
    run(model, data, dev, 400)
    for belt, m, block, v in (("belt_left", m_left, "left", 0.6), ("belt_right", m_right, "right", 1.2)):
        f, _ = dev.plate_wrench(data, belt)
        assert f[2] == pytest.approx(m * G, rel=5e-3), belt
        cop = dev.plate_cop(data, belt)
        com = data.xipos[model.body(block).id]
        assert np.allclose(cop[:2], com[:2], atol=2e-3), belt
        assert dev.belt_speed(data, belt) == pytest.approx(v, rel=1e-3)
        vel = data.qvel[model.jnt_dofadr[model.body(block).jntadr[0]]]
        assert vel == pytest.approx(-v, rel=1e-2), block
    y_left = data.site_xpos[model.site("belt_left_plate").id][1]
    assert y_left == pytest.approx(0.5 * (tm.DEFAULTS["gap"] + tm.DEFAULTS["split_width"]))
