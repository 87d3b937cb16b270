"""The running-foot controller seam: the gait references as protocol inputs, the controller reading them
by name, and a replay's per-run state."""

import math

import numpy as np
import pytest

from leg_testbench.control import RigIO, SignalFrame, SignalInfo
from leg_testbench.controllers.running_foot import ACTUATORS, PARAMS, READS, Idle, RunningFootController
from leg_testbench.experiment import prepare
from leg_testbench.experiments.running_foot.gait import FOOT_SLOT, REFERENCE_INPUTS, GaitReference, RunningGait
from leg_testbench.experiments.running_foot.tsm import simulate_static_loop
from leg_testbench.registry import get_experiment
from leg_testbench.rig import resolve_params

LEAD = {"shank_pitch": 0.02, "shank_x": 0.02, "shank_z": 0.02}


def gait():
    return RunningGait(3.5, 0.03, 70.0, 20e3)


def controller_params(**over):
    return resolve_params(PARAMS, over, what="running-foot controller")


def test_gait_reference_writes_each_axis_and_its_velocity_from_the_stride_table():
    g = gait()
    ref = GaitReference(g)
    out = np.zeros(len(ref.infos))
    t = 0.7 * 3 + 0.1234  # three strides on: the table repeats
    ref.read(t, None, out)
    k = g.index(t)
    names = [i.name for i in ref.infos]
    for j, axis in enumerate(g.names):
        assert out[names.index(f"reference/{axis}")] == g.q[k, j]
        assert out[names.index(f"reference/{axis}_velocity")] == g.qd[k, j]


def test_gait_reference_holds_parked_axes_still():
    g = gait()
    ref = GaitReference(g, hold={"shank_z": 0.25, "shank_x": 0.0, "shank_pitch": 0.0})
    out = np.zeros(len(ref.infos))
    names = [i.name for i in ref.infos]
    for t in (0.0, 0.05, 0.33, 0.69):
        ref.read(t, None, out)
        assert out[names.index("reference/shank_z")] == 0.25
        assert out[names.index("reference/shank_z_velocity")] == 0.0
        assert out[names.index("reference/ankle")] == g.q[g.index(t), 0]
    with pytest.raises(ValueError):
        GaitReference(g, hold={"knee": 0.0})


def test_the_foot_slot_reads_the_encoders_and_the_gait_inputs():
    assert FOOT_SLOT.sensors == READS
    assert set(READS) == {"ankle_angle", "ankle_velocity", "mtpj_angle", "mtpj_velocity"} | \
        {i.name for i in REFERENCE_INPUTS}
    assert FOOT_SLOT.actuators == ACTUATORS


def _step(names, values, law="pid"):
    io = RigIO("running_foot", tuple(SignalInfo(n, "") for n in names),
               tuple(SignalInfo(a, "") for a in ACTUATORS))
    c = RunningFootController(controller_params(law=law), LEAD, 0.001)
    c.reset(io)
    frame = SignalFrame(tuple(names))
    frame.values[:] = [values[n] for n in names]
    return dict(c.step(0.0, frame))


def test_controller_reads_its_entries_by_name_and_leads_the_shank_servos():
    rng = np.random.default_rng(3)
    values = {n: float(rng.normal()) for n in READS + ("spare",)}
    straight = _step(READS, values)
    shuffled = _step(tuple(reversed(READS)) + ("spare",), values)  # another order, one entry more
    assert straight == shuffled
    for axis in ("shank_pitch", "shank_x", "shank_z"):
        expected = values[f"reference/{axis}"] + LEAD[axis] * values[f"reference/{axis}_velocity"]
        assert straight[axis] == expected
    # PID at t = 0: kp (y_ref - y) + ki * 0
    p = controller_params()
    assert straight["ankle_drive"] == pytest.approx(p["pid_kp"] * (values["reference/ankle"] - values["ankle_angle"]))
    with pytest.raises(KeyError):
        _step(READS[1:], values)


def test_idle_commands_zero_to_every_actuator_it_is_given():
    c = Idle(0.001)
    c.reset(RigIO("running_foot", (), tuple(SignalInfo(a, "") for a in ACTUATORS)))
    assert dict(c.step(0.0, {})) == {a: 0.0 for a in ACTUATORS}


def test_tsm_keeps_each_runs_solution_in_its_own_setup_and_replays():
    exp = get_experiment("running-foot-tsm")
    a = prepare(exp, {}, duration=0.5)
    b = prepare(exp, {"c": -1.0}, duration=0.5)
    assert a.setup.state["solution"] is not b.setup.state["solution"]
    result = a.runner().run(0.5, a.setup.initial_qpos)
    assert result.status == "ok", result.message
    m = a.metrics(result)
    sol = simulate_static_loop(0.5, 0.001)
    assert m["final_zeta"] == float(sol.zeta[-1])
    assert b.metrics(result)["final_zeta"] != m["final_zeta"]
    assert math.isfinite(m["rms_error_last_10s"])
