"""The hip robot's stage controller (controllers/hip_robot_tracking.py) and the reference inputs it
reads: what reaches it through y, in which coordinates, and that the BBO's modifications of the
reference reach it the same way."""

import math

import numpy as np
import pytest

from leg_testbench.control import SignalFrame
from leg_testbench.controllers.hip_robot_tracking import ACTUATORS, INPUTS, SENSORS, HipRobotController
from leg_testbench.controllers.sliding_mode import (LINEAR_GAINS, LINEAR_STAGE, ROTARY_GAINS, ROTARY_STAGE,
                                                    SlidingMode, SlidingModeGains)
from leg_testbench.errors import BadInput
from leg_testbench.experiment import prepare
from leg_testbench.experiments.hip_robot.reference import M_TO_RAD, REFERENCE_INPUTS, vertical_reference_m
from leg_testbench.experiments.hip_robot.rig import LEAD_M, to_seed_vertical
from leg_testbench.experiments.hip_robot.tracking import STAGES_SLOT
from leg_testbench.registry import get_experiment

PERIOD = 1e-4


@pytest.fixture(scope="module")
def prepared():
    return prepare(get_experiment("hip-robot-tracking"), {"calibrate_centre": False}, 0, 1.0)


def test_both_experiments_declare_the_stage_slot_and_the_reference_inputs():
    assert tuple(i.name for i in REFERENCE_INPUTS) == INPUTS
    assert STAGES_SLOT.sensors == SENSORS + INPUTS and STAGES_SLOT.actuators == ACTUATORS
    assert STAGES_SLOT.period == PERIOD
    for name in ("hip-robot-tracking", "hip-robot-bbo"):
        experiment = get_experiment(name)
        assert experiment.slots == (STAGES_SLOT,)
        assert experiment.inputs == REFERENCE_INPUTS


def test_the_reference_input_gives_the_table_row_of_each_tick_and_holds_the_last(prepared):
    source = prepared.setup.inputs[0]
    table = prepared.setup.state["table"]
    out = np.zeros(len(INPUTS))
    for k in (0, 1, 777, len(table.t) - 1):
        source.read(k * PERIOD, None, out)
        expected = [x[k] for x in table.vertical + table.thigh]
        assert out.tolist() == expected
    source.read(table.t[-1] + 1.0, None, out)  # past the end: the last row
    assert out.tolist() == [x[-1] for x in table.vertical + table.thigh]
    # half a tick late still reads the nearest tick (a controller with a coarser period)
    source.read(10.4 * PERIOD, None, out)
    assert out[0] == table.vertical[0][10]


def test_the_controller_reads_y_by_name_in_the_seeds_coordinates():
    names = ("knee_angle",) + tuple(reversed(SENSORS + INPUTS)) + ("load_cell",)
    frame = SignalFrame(names)
    z, vz, th, w = -0.18, -0.05, 0.2, 1.1  # slide down 180 mm moving down; thigh flexed, flexing
    v, vd, vdd, r, rd, rdd = 14.5, 3.0, -20.0, 0.25, 0.9, -2.0  # references, ballscrew rad and thigh rad
    values = dict(zip(SENSORS + INPUTS, (z, vz, th, w, v, vd, vdd, r, rd, rdd)))
    frame.values[:] = [values.get(n, 99.0) for n in names]
    controller = HipRobotController(PERIOD, LEAD_M)

    class IO:
        sensors = tuple(type("Info", (), {"name": n})() for n in names)

    controller.reset(IO)
    command = controller.step(0.0, frame)
    assert sorted(command) == sorted(ACTUATORS)
    vertical = SlidingMode(LINEAR_STAGE, LINEAR_GAINS).command(to_seed_vertical(z), to_seed_vertical(vz), v, vd, vdd)
    rotary = SlidingMode(ROTARY_STAGE, ROTARY_GAINS).command(th, w, r, rd, rdd)
    assert command["vertical_amp"] == pytest.approx(-vertical)  # seed u1 > 0 lowers; the slide's +z is up
    assert command["rotary_amp"] == pytest.approx(rotary)
    assert controller.signals()["vertical_reference"] == pytest.approx(-v * LEAD_M / (2 * math.pi))


def test_the_shipped_controller_takes_its_gains_from_the_parameters(prepared):
    p = {**prepared.params, "rotary_eta": 7.0, "linear_lambda": 500.0, "boundary_layer": False}
    controller = HipRobotController.from_params(p, prepared.rig.constants, PERIOD)
    assert controller.rotary.gains == SlidingModeGains(7.0, ROTARY_GAINS.lam, 0.0)
    assert controller.vertical.gains == SlidingModeGains(LINEAR_GAINS.eta, 500.0, 0.0)

    class SensorsOnly:  # a slot without the reference inputs
        sensors = tuple(type("Info", (), {"name": n})() for n in SENSORS)

    with pytest.raises(BadInput, match="reference/vertical"):
        controller.reset(SensorsOnly)


def test_the_bbo_modifications_reach_the_controller_as_the_reference_input():
    # zero-offsets and the stance delta change reference/vertical and reference/thigh, the controller's input
    p0 = prepare(get_experiment("hip-robot-tracking"), {"calibrate_centre": False}, 0, 3.0)
    changed = {"calibrate_centre": False, "thigh_bias": -0.05, "vertical_bias": 3.0, "delta_a1": 0.5}
    p1 = prepare(get_experiment("hip-robot-tracking"), changed, 0, 3.0)
    t0, t1 = p0.setup.state["table"], p1.setup.state["table"]
    out0, out1 = np.zeros(len(INPUTS)), np.zeros(len(INPUTS))
    swing = int(0.1 / PERIOD)  # cycle 0.75 + 0.1 s: swing, no delta
    p0.setup.inputs[0].read(swing * PERIOD, None, out0)
    p1.setup.inputs[0].read(swing * PERIOD, None, out1)
    assert out1[0] - out0[0] == pytest.approx(3.0) and out1[3] - out0[3] == pytest.approx(-0.05)
    stance = np.flatnonzero(np.mod(t1.tau, t1.cycle.period) < 0.5 * t1.cycle.toe_off)
    stance = stance[t1.tau[stance] > t1.cycle.period]  # stride 1 on: the delta is on
    assert np.abs(t1.vertical[0][stance] - t0.vertical[0][stance] - 3.0).max() > 0.1
    # the same table the metrics compare against
    assert vertical_reference_m(np.array([out0[0]]))[0] == pytest.approx(-out0[0] / M_TO_RAD)

