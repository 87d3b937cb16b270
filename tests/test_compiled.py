"""The compiled loop (leg_testbench.compiled) gives the Python loop's run bit for bit: the same
MuJoCo functions on the same memory, the same kernels in the same order."""

import math

import mujoco
import numpy as np
import pytest
from numba import njit

from leg_testbench import compiled, kernels
from leg_testbench.compiled import Call, CompiledController
from leg_testbench.experiment import prepare
from leg_testbench.registry import get_experiment
from leg_testbench.sensing import ForceSensor, Noise, SensorSuite


def _run(name, duration, overrides=None, recorder=None):
    p = prepare(get_experiment(name), overrides or {}, 0, duration)
    return p.runner(recorder=recorder).run(duration, p.setup.initial_qpos)


@pytest.mark.parametrize("name, duration, overrides", [
    ("int2bot-squat", 1.5, {}),  # inputs, a limited and an unlimited drive, friction compensation switching on
    ("gh2010-walker", 0.6, {"initial_perturbation": 1e-9}),  # three devices, 14 muscles, a tick every step
    # the treadmill, the knee damper's stance valve on the stop's constraint force, the sole contacts'
    # probe over mjData's contacts, a noisy load cell, the reference table, two sliding-mode laws
    ("hip-robot-tracking", 1.2, {}),
    # the belt drive's ramps to a generated speed profile, the plate's pitch moment before each tick and
    # its noise drawn ahead in blocks (a probe's own random stream)
    ("treadmill-compensation", 12.0, {"mode": "sim"}),
    # cables, pad sole, Nussbaum laws; the routing change at 0.6 s hands the loop back to Python for its
    # step (the laws' state synced both ways), then compiled again
    ("running-foot-shoe-test", 1.0, {"routing_change_s": 0.6}),
    # two slots (reflex legs after their start-up PD, held arms), SEA loops with their noise in blocks,
    # the self-paced belt, the walk probe's velocities, uniform sensor noise; after the rope is unhooked
    ("coman-walk", 2.0, {"initial_perturbation": 1e-9}),
    # the dynamometer on the protocol's timeline (the sawtooth: scipy's triangle, replicated), the virtual
    # ankle's VMR muscles, a noisy sensor
    ("indego-biodex", 8.0, {"tests": "sawtooth,isokinetic"}),
])
def test_the_compiled_loop_gives_the_python_loops_run_bit_for_bit(name, duration, overrides):
    with kernels.python_loop():
        python = _run(name, duration, overrides)
    fast = _run(name, duration, overrides)
    assert (python.loop, fast.loop) == ("python", "compiled")
    assert fast.status == python.status == "ok" and fast.steps == python.steps
    assert fast.sim_time == python.sim_time
    assert fast.trace.names == python.trace.names
    np.testing.assert_array_equal(fast.trace.t, python.trace.t)
    np.testing.assert_array_equal(fast.trace.values, python.trace.values)
    assert fast.drive_saturation == python.drive_saturation


@pytest.mark.parametrize("name, duration", [
    ("int2bot-squat", 2.5),        # two full chunks flushed from the loop, then the rest at close
    ("hip-robot-tracking", 1.2),   # a probe that writes the tick's row after the step: the sample sees it
])
def test_the_compiled_loop_records_the_same_samples(tmp_path, monkeypatch, name, duration):
    """The loop takes the recorder's samples itself (Recorder.compiled): the same messages as the
    Python loop's, and it hands back to Python once a full chunk (1 s), not at every 10 ms sample."""
    from mcap.reader import make_reader

    from leg_testbench.record import Recorder

    from leg_testbench import sim

    monkeypatch.setattr(sim, "_CHUNK_WALL_S", math.inf)  # no chunk cut short by the machine's speed
    handbacks = []
    advance = compiled.CompiledRun.advance
    monkeypatch.setattr(compiled.CompiledRun, "advance", lambda self, *a: handbacks.append(1) or advance(self, *a))

    def messages(folder):
        rec = Recorder(folder, rerun=False, rate_hz=100.0)
        run = _run(name, duration, recorder=rec)
        with open(folder / "recording.mcap", "rb") as f:
            return run.loop, [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages()]

    with kernels.python_loop():
        loop_a, a = messages(tmp_path / "python")
    _run(name, duration)
    unrecorded = len(handbacks)  # a noise block, a check only Python makes (the hip robot's safety)
    handbacks.clear()
    loop_b, b = messages(tmp_path / "compiled")
    assert (loop_a, loop_b) == ("python", "compiled")
    assert len(a) > int(duration * 100) * 2 and a == b  # every sample, of at least two topics
    # recording adds a hand-back per full chunk (and the one where the loop first samples), not per sample
    assert len(handbacks) - unrecorded <= math.ceil(duration) + 1, (len(handbacks), unrecorded)


def test_a_reference_run_uses_the_python_loop():
    with kernels.reference_implementations():
        assert _run("int2bot-squat", 0.05).loop == "python"


def test_arena_views_follow_the_contacts_and_constraint_rows_step_by_step():
    """mjData's contact and constraint arrays move in its arena; the views read them where they are."""
    from numba import njit as _njit

    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><geom type='plane' size='1 1 .1'/><body pos='0 0 .3'><freejoint/>"
        "<geom type='box' size='.1 .1 .1'/></body></worldbody></mujoco>")
    data = mujoco.MjData(model)
    arena = compiled.arena_views(data)
    assert arena is not None
    seen = set()
    for _ in range(400):  # falls, lands, bounces: the counts change
        mujoco.mj_step(model, data)
        n, kinds, ids, force = compiled.efc_rows(arena.sizes, arena.pointers, arena.efc_force)
        ncon, words = compiled.contact_words(arena.sizes, arena.pointers, arena.contact_words)
        assert (n, ncon) == (data.nefc, data.ncon)
        np.testing.assert_array_equal(force[:n], data.efc_force)
        np.testing.assert_array_equal(kinds[:n], data.efc_type)
        for i in range(ncon):
            g = arena.geom_word + i * arena.contact_words
            assert tuple(words[g:g + 2]) == tuple(data.contact.geom[i])
        seen.add(ncon)
    assert 0 in seen and len(seen) > 1


def test_time_view_is_data_time():
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><joint/><geom size='.1'/></body>"
                                           "</worldbody></mujoco>")
    data = mujoco.MjData(model)
    view = compiled.time_view(data)
    mujoco.mj_step(model, data)
    mujoco.mj_step(model, data)
    assert view[0] == data.time == 2 * model.opt.timestep
    view[0] = 0.25
    assert data.time == 0.25


def test_the_compiled_sensor_read_draws_the_noise_of_the_python_read():
    """Across noise blocks (512 ticks each): the compiled read, refilled when its cursor runs out,
    gives the Python read's numbers."""
    xml = ("<mujoco><worldbody><body><freejoint/><geom size='.1' mass='1'/><site name='s'/></body></worldbody>"
           "<sensor><force name='f' site='s'/></sensor></mujoco>")
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    specs = [ForceSensor("fz", "f", component=2, noise=Noise(0.5)), ForceSensor("fx", "f", noise=Noise(0.1))]
    python, fast = SensorSuite(model, specs, 0.001, seed=3), SensorSuite(model, specs, 0.001, seed=3)
    python.reset(data)
    fast.reset(data)
    out_python, out_fast = np.zeros(2), np.zeros(2)
    (call,), cursor, refill = fast.compiled(data, out_fast)
    for _ in range(1100):
        python.read(data, out_python)
        if cursor[0] >= cursor[1]:
            refill()
        call.fn(*call.args)
        assert np.array_equal(out_python, out_fast)


@njit(cache=True)
def _diverging_tick(frame, command, signals):
    """Commands NaN once the squat's reference knee angle passes 0.2 rad (a compiled controller of a test)."""
    signals[0] = frame[1]
    command[0] = math.nan if frame[1] > 0.2 else 0.0
    command[1] = 0.0


class _Diverging:
    """A user controller with its own compiled form, whose command goes non-finite mid-run."""

    period = 0.001

    def reset(self, io):
        names = [s.name for s in io.sensors]
        self._knee = names.index("reference/knee")
        self._command, self._signals = np.zeros(2), np.zeros(1)

    def step(self, t, y):
        v = float(y.values[self._knee])
        self._signals[0] = v
        return {"ankle_torque": math.nan if v > 0.2 else 0.0, "knee_torque": 0.0}

    def signals(self):
        return {"reference_knee": float(self._signals[0])}

    def compiled(self, frame):
        view = np.zeros(2)  # [unused, reference/knee]: the kernel reads index 1
        self._view = view
        return None if frame is None else CompiledController(
            (Call(_gather_knee, (frame, self._knee, view)), Call(_diverging_tick, (view, self._command, self._signals))),
            ("ankle_torque", "knee_torque"), self._command, self._signals)


@njit(cache=True)
def _gather_knee(frame, knee, view):
    view[1] = frame[knee]


def test_a_bad_command_in_the_compiled_loop_is_the_python_loops_controller_fault():
    from leg_testbench.sim import Runner

    def run():
        p = prepare(get_experiment("int2bot-squat"), {}, 0, 1.0)
        runner = Runner(p.rig, _Diverging(), sensors=p.sensors, inputs=p.setup.inputs)
        return runner.run(1.0, p.setup.initial_qpos)

    with kernels.python_loop():
        python = run()
    fast = run()
    assert (python.loop, fast.loop) == ("python", "compiled")
    assert python.status == fast.status == "controller_error"
    assert "controller commanded ankle_torque = nan" in fast.message
    assert fast.message == python.message and fast.steps == python.steps
    np.testing.assert_array_equal(fast.trace.values, python.trace.values)


def test_a_controller_whose_step_a_user_replaced_runs_in_the_python_loop():
    """A shipped controller with a compiled form, its step overridden on the instance or in a
    subclass: the user's step must run, so the loop is Python's."""
    from leg_testbench.controllers.int2bot_tracking import Int2BotTrackingController

    from leg_testbench.compiled import own_compiled_form

    class Mine(Int2BotTrackingController):
        def step(self, t, y):
            return super().step(t, y)

    class Faster(Mine):
        def compiled(self, frame):
            return super().compiled(frame)

    shipped = Int2BotTrackingController.__new__(Int2BotTrackingController)
    patched = Int2BotTrackingController.__new__(Int2BotTrackingController)
    patched.step = lambda t, y: {}
    assert own_compiled_form(shipped, "compiled")
    assert not own_compiled_form(patched, "compiled")
    assert not own_compiled_form(Mine.__new__(Mine), "compiled")
    assert own_compiled_form(Faster.__new__(Faster), "compiled")  # its own compiled form, its responsibility


@njit(cache=True)
def _push_tick(frame, command, signals):
    """Full torque on both joints once the squat's reference knee passes 0.2 rad."""
    signals[0] = frame[1]
    push = 500.0 if frame[1] > 0.2 else 0.0
    command[0], command[1] = push, push


class _Pushing(_Diverging):
    """Drives both joints through their stops (a user controller with a compiled form)."""

    def step(self, t, y):
        v = float(y.values[self._knee])
        self._signals[0] = v
        push = 500.0 if v > 0.2 else 0.0
        return {"ankle_torque": push, "knee_torque": push}

    def compiled(self, frame):
        view = np.zeros(2)
        self._view = view
        return CompiledController(
            (Call(_gather_knee, (frame, self._knee, view)), Call(_push_tick, (view, self._command, self._signals))),
            ("ankle_torque", "knee_torque"), self._command, self._signals)


@pytest.mark.parametrize("overrides, status", [({}, "safety_stop"), ({"drive_limits": False}, "safety_stop")])
def test_a_safety_stop_in_the_compiled_loop_is_the_python_loops(overrides, status):
    """The joint-range check runs inside the loop at the runner's check steps; the stop, its step and
    its message are the Python loop's."""
    def run():
        p = prepare(get_experiment("int2bot-squat"), overrides, 0, 3.0)
        return p.runner().__class__(p.rig, _Pushing(), sensors=p.sensors, inputs=p.setup.inputs,
                                    safety=p.runner().safety).run(3.0, p.setup.initial_qpos)

    with kernels.python_loop():
        python = run()
    fast = run()
    assert (python.loop, fast.loop) == ("python", "compiled")
    assert python.status == fast.status == status, python.message
    assert fast.message == python.message and fast.steps == python.steps and fast.sim_time == python.sim_time
    np.testing.assert_array_equal(fast.trace.values, python.trace.values)
