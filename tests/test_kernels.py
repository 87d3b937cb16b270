"""The loop at physics speed changes no result (issue 16): each compiled kernel equals its plain
reference, the split step (mj_step1, devices and controller, mj_step2) equals mj_step with the control
callback, and whole experiments run on the kernels give the reference's trace on short runs."""

import math

import mujoco
import numpy as np
import pytest

from leg_testbench import kernels
from leg_testbench.experiments.coman.rig import SEA_JOINTS, sea_device
from leg_testbench.muscles import reference as muscle_reference
from leg_testbench.muscles import vmr, vmr_leg_muscles
from leg_testbench.registry import get_rig
from leg_testbench.rig import Rig
from leg_testbench.sensing import ActuatorTorqueSensor, Encoder, ForceSensor, Noise, SensorSuite

PENDULUM = """
<mujoco>
  <option timestep="0.001"/>
  <worldbody>
    <body name="link" pos="0 0 1">
      <joint name="hinge" type="hinge" axis="0 1 0" damping="0.01"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02" mass="1"/>
      <site name="tip" pos="0.3 0 0"/>
    </body>
    <body name="slider" pos="0 1 1">
      <joint name="slide" type="slide" axis="1 0 0"/>
      <geom type="box" size="0.05 0.05 0.05" mass="2"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="drive" joint="hinge" gear="1"/>
  </actuator>
  <sensor>
    <force name="tip_force" site="tip"/>
    <torque name="tip_torque" site="tip"/>
  </sensor>
</mujoco>
"""


def _specs(kinds):
    noise = {k: Noise(0.3 if k == "gaussian" else 0.2, k) for k in kinds}
    gauss, unif = noise.get("gaussian", Noise()), noise.get("uniform", Noise())
    return [Encoder("angle", "hinge", 4096, velocity="speed", velocity_cutoff_hz=40.0),
            Encoder("position", "slide", 100_000, velocity="slide_speed"),
            ForceSensor("fx", "tip_force", component=0, noise=gauss, quantum=0.01),
            ForceSensor("tz", "tip_torque", "N m", component=2, scale=-2.0, noise=unif),
            ActuatorTorqueSensor("drive_torque", "drive", noise=gauss)]


@pytest.mark.parametrize("kinds", [(), ("gaussian",), ("uniform",), ("gaussian", "uniform")])
def test_sensor_kernel_equals_the_numpy_reference(kinds):
    """Over 3 resets x 700 ticks of a moving pendulum (noise blocks cross tick 512), the kernel's
    readings equal the reference's, noise draws included."""
    model = mujoco.MjModel.from_xml_string(PENDULUM)
    readings = {}
    for use_kernels in (True, False):
        data = mujoco.MjData(model)
        suite = SensorSuite(model, _specs(kinds), period=0.002, seed=11)
        rows = []
        for run in range(3):
            mujoco.mj_resetData(model, data)
            data.qvel[:] = [3.0 + run, -0.5]
            mujoco.mj_forward(model, data)
            if use_kernels:
                suite.reset(data)
            else:
                with kernels.reference_implementations():
                    suite.reset(data)
            out = np.zeros(len(suite.names))
            for k in range(700):
                data.ctrl[0] = math.sin(0.01 * k)
                mujoco.mj_step(model, data, nstep=2)
                suite.read(data, out)
                rows.append(out.copy())
        readings[use_kernels] = np.array(rows)
    kernel, reference = readings[True], readings[False]
    assert np.ptp(kernel[:, 0]) > 1.0  # the pendulum moved: the readings are not trivial
    np.testing.assert_allclose(kernel, reference, rtol=1e-12, atol=1e-12)


def test_sea_kernel_equals_the_python_reference():
    """The COMAN SEA loops with sensor noise, on random states and references."""
    outputs = {}
    for use_kernels in (True, False):
        rig = Rig(get_rig("coman"), {"mount": "hanging"})
        model, data = rig.model, rig.data
        device = sea_device(rig)
        assert device.noise > 0
        draw = np.random.default_rng(5)
        if use_kernels:
            device.reset(model, data)
        else:
            with kernels.reference_implementations():
                device.reset(model, data)
        rows = []
        for _ in range(2000):  # crosses the noise block boundary (1024 loop ticks)
            data.qpos[:] += draw.normal(0.0, 1e-3, model.nq)
            data.qvel[:] = draw.normal(0.0, 1.0, model.nv)
            data.ctrl[:] = draw.normal(0.0, 30.0, model.nu)
            data.time += model.opt.timestep
            device.control(model, data)
            rows.append(np.concatenate([data.ctrl, device.integral, device.measured, device.motor_torque,
                                        device.reference, device.saturated_steps]))
        outputs[use_kernels] = np.array(rows)
    assert outputs[True][:, -len(SEA_JOINTS):].max() > 0  # some loops saturated: both branches ran
    np.testing.assert_allclose(outputs[True], outputs[False], rtol=1e-12, atol=1e-12)


def test_vmr_step_kernel_equals_the_numpy_reference():
    """rosenbrock_step_k (constants once per run) against reference.vmr_rosenbrock_step, on states
    that cover concentric and eccentric contraction, slack and taut PEE/SEE."""
    params = vmr_leg_muscles()
    V = params.packed()
    K = vmr.step_constants(V)
    rng = np.random.default_rng(2)
    M = params.n
    for _ in range(200):
        state = np.column_stack([rng.uniform(0.5, 1.6, M), rng.uniform(0.01, 1.0, M),
                                 rng.uniform(-3.0, 3.0, M), rng.uniform(-5.0, 5.0, M)])
        lm0 = params.L0 + rng.normal(0.0, 0.02, M)
        lm1 = lm0 + rng.normal(0.0, 1e-4, M)
        u0, u1 = rng.uniform(0, 1, M), rng.uniform(0, 1, M)
        h = rng.choice([0.08e-3, 0.18e-3, 1e-3, 4e-3])
        expected = muscle_reference.vmr_rosenbrock_step(V, h, state.copy(), lm0, lm1, u0, u1)
        got, force = state.copy(), np.zeros(M)
        vmr.rosenbrock_step_k(K, h, got, lm0, lm1, u0, u1, force)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("variant", ["reconstructed", "as_printed"])
def test_int2bot_tracking_kernel_equals_the_reference_laws(variant):
    """The compiled tick (controllers/int2bot_kernel.py) against the readable laws (computed_torque,
    int2bot_model, friction_compensation) on random states, both speed branches of the compensation and
    both switch states: the same numbers, bit for bit (the same order of operations)."""
    from leg_testbench.control import RigIO, SignalFrame, SignalInfo
    from leg_testbench.controllers.int2bot_tracking import PARAMS, READS, Int2BotTrackingController

    rig = Rig(get_rig("int2bot"))
    p = {**{q.name: q.default for q in PARAMS}, "controller_model": variant}
    io = RigIO("int2bot", tuple(SignalInfo(n, "") for n in READS), ())
    fast = Int2BotTrackingController(p, rig.constants, 0.001)
    fast.reset(io)
    with kernels.reference_implementations():
        slow = Int2BotTrackingController(p, rig.constants, 0.001)
        slow.reset(io)
    assert fast._use_kernel and not slow._use_kernel
    y = SignalFrame(READS)
    draw = np.random.default_rng(4)
    branches = set()
    for k in range(3000):
        y.values[:] = draw.normal(0.0, 1.0, len(READS))
        y.values[2:4] *= (0.0, 0.01, 0.05, 1.0)[k % 4]  # at rest, ramp, blend and fast speeds
        y.values[-1] = float((k // 4) % 2)
        got, expected = dict(fast.step(0.0, y)), dict(slow.step(0.0, y))
        assert got == expected
        assert dict(fast.signals()) == dict(slow.signals())
        branches.add((k % 4, fast.signals()["friction_comp_on"]))
    assert len(branches) == 8


_COMPILE_ORDER = """
import sys
import numpy as np
from leg_testbench.muscles import vmr, vmr_leg_muscles

params = vmr_leg_muscles()
V, L0, d = params.packed(), np.ascontiguousarray(params.L0, dtype=float), np.ascontiguousarray(params.d, dtype=float)
q = np.zeros(len(params.joints))
if sys.argv[1] == "fastmath-first":  # the step-size study's whole-run kernel compiles first
    n = 20
    state = np.zeros((params.n, 4))
    lm = np.zeros(params.n)
    vmr.muscle_lengths(L0, d, q, lm)
    vmr.equilibrium(V, state, lm, np.full(params.n, 0.3))
    vmr.simulate(V, L0, d, 1e-3, np.zeros((n, q.size)), np.full((n, params.n), 0.3), state,
                 np.zeros((n, params.n)), np.zeros((n, q.size)))
muscles = vmr.VMRMuscles(params)
muscles.reset(q, activation=0.05)
out = []
for k in range(300):
    q[:] = 0.3 * np.sin(0.02 * k + np.arange(q.size))
    out += muscles.step(q, np.full(params.n, 0.5 + 0.4 * np.sin(0.05 * k)), 1e-3, 4).tolist()
print([x.hex() for x in out])
"""


def test_the_plain_muscle_kernels_do_not_depend_on_what_compiled_first(tmp_path):
    """numba compiles a callee with its caller's fastmath when that caller compiles it first (and
    caches it so); the step-size study's fastmath kernel once made the controllers' muscle steps
    differ by 1e-14 depending on which ran first on a machine. Two fresh processes, each with an
    empty numba cache, one compiling the fastmath kernel first: the same bits."""
    import os
    import subprocess
    import sys

    runs = {}
    for order in ("plain", "fastmath-first"):
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / order)}
        done = subprocess.run([sys.executable, "-c", _COMPILE_ORDER, order], env=env, capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
        runs[order] = done.stdout
    assert runs["plain"] == runs["fastmath-first"] and len(runs["plain"]) > 1000


def _run_trace(experiment, duration, use_kernels, overrides=None):
    import leg_testbench

    if use_kernels:
        summary = leg_testbench.run(experiment, duration=duration, overrides=overrides, rerun=False, mcap=False)
    else:
        with kernels.reference_implementations():
            summary = leg_testbench.run(experiment, duration=duration, overrides=overrides, rerun=False, mcap=False)
    names = sorted(summary.trace)
    return summary, np.column_stack([np.asarray(summary.trace[n], dtype=float) for n in names])


# One experiment per rig's device code (SEA, cable, treadmill, damper knee, muscles, drives), short
# runs: the split step and the kernels against the callback and the references, the whole trace.
EQUIVALENT = [("int2bot-squat", 0.6), ("coman-walk", 0.4), ("indego-walk", 0.5),
              ("indego-biodex", 0.5), ("running-foot-cable", 0.3)]


@pytest.mark.parametrize("experiment, duration", EQUIVALENT)
def test_experiments_give_the_reference_trace(experiment, duration):
    fast, fast_trace = _run_trace(experiment, duration, True)
    slow, slow_trace = _run_trace(experiment, duration, False)
    assert fast.status == slow.status == "ok"
    assert fast_trace.shape == slow_trace.shape and fast_trace.shape[0] > 50
    np.testing.assert_allclose(fast_trace, slow_trace, rtol=1e-9, atol=1e-12)


def test_knee_stop_force_kernel_equals_the_numpy_reference():
    """The extension stop's constraint force, read at every step by the hip robot's damper knee: the
    kernel's sum over the joint's limit rows equals the numpy mask, with contacts and another joint's
    limit among the rows."""
    from leg_testbench.prosthesis import _joint_limit_force

    xml = """<mujoco><option timestep="0.001"/><worldbody><geom type="plane" size="1 1 .1"/>
      <body pos="0 0 .3"><joint name="a" type="hinge" axis="0 1 0" range="-10 10"/>
        <geom type="capsule" fromto="0 0 0 .2 0 0" size=".02"/>
        <body pos=".2 0 0"><joint name="b" type="hinge" axis="0 1 0" range="-5 5"/>
          <geom type="capsule" fromto="0 0 0 .2 0 -.35" size=".02"/></body></body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    limit = int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT)
    seen_limit = 0
    for _ in range(600):
        mujoco.mj_step(model, data)
        n = data.nefc
        for joint in (0, 1):
            rows = (data.efc_type[:n] == limit) & (data.efc_id[:n] == joint)
            expected = float(np.sum(data.efc_force[:n][rows])) if rows.any() else 0.0
            assert _joint_limit_force(data.efc_type, data.efc_id, data.efc_force, n, joint) == expected
            seen_limit += int(rows.any())
    assert seen_limit > 100  # the links rested on their stops for much of the run


def test_the_fastmath_whole_run_kernel_follows_the_plain_step():
    """vmr.simulate (compiled with fastmath for the step-size study's speed figure) against the plain
    Rosenbrock step called sample by sample: torques within 1e-9 of their peak over a 2 s walk."""
    from leg_testbench.experiments.gh2010_walker.vmr_step_size_study import excitations, gait_angles

    params = vmr_leg_muscles()
    V, L0, d = params.packed(), np.ascontiguousarray(params.L0), np.ascontiguousarray(params.d)
    h = 0.18e-3
    t = np.arange(int(round(2.0 / h)) + 1) * h
    q = np.ascontiguousarray(gait_angles(t, 1.14))
    u = np.ascontiguousarray(excitations(t, params.names))
    lm = np.empty(params.n)
    vmr.muscle_lengths(L0, d, q[0], lm)
    state0 = np.zeros((params.n, 4))
    vmr.equilibrium(V, state0, lm, u[0])
    forces, torques = np.zeros((len(t), params.n)), np.zeros((len(t), 3))
    vmr.simulate(V, L0, d, h, q, u, state0.copy(), forces, torques)
    K, state, force = vmr.step_constants(V), state0.copy(), np.zeros(params.n)
    lm0, lm1, plain = lm.copy(), np.empty(params.n), np.zeros((len(t), 3))
    for k in range(1, len(t)):
        vmr.muscle_lengths(L0, d, q[k], lm1)
        vmr.rosenbrock_step_k(K, h, state, lm0, lm1, u[k - 1], u[k], force)
        lm0[:] = lm1
        plain[k] = d.T @ force
    peak = np.max(np.abs(plain[1:]), axis=0)
    assert peak.min() > 1.0  # a real walk: tens of N m at each joint
    np.testing.assert_allclose(torques[1:] / peak, plain[1:] / peak, rtol=0, atol=1e-9)
