"""The controller seam on every rig's main experiment: a user's controller from a file outside the
package, what describe lists, and what a faulty controller does to a run."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from mcap.reader import make_reader

import leg_testbench as lt
from leg_testbench import kernels
from leg_testbench.control import SignalFrame
from leg_testbench.experiment import prepare
from leg_testbench.registry import get_experiment
from leg_testbench.slots import SlotBank
from test_record import rrd_verify

# each rig's main experiment, with settings that keep a test short
MAIN = {
    "int2bot-squat": ({}, 1.0),
    "hip-robot-tracking": ({"calibrate_centre": False}, 1.0),
    "running-foot-shoe-test": ({}, 0.8),
    "indego-walk": ({"settle_s": 0.5}, 1.0),  # the metrics' windows start after settle_s
    # simulated belt (the default's metrics come from the packaged measured trial, not the run)
    "treadmill-compensation": ({"mode": "sim", "fit": "equation_error"}, 2.0),
    "coman-walk": ({}, 1.0),
    "gh2010-walker": ({}, 0.6),
}

USER_FILE = textwrap.dedent('''
    class Delegate:
        """Wraps the shipped controller of the slot it fills."""

        def __init__(self, ctx):
            self.inner = ctx.default()
            self.period = self.inner.period

        def reset(self, io):
            self.inner.reset(io)

        def step(self, t, y):
            return self.inner.step(t, y)

        def signals(self):
            return self.inner.signals()


    class Zeros:
        """Commands zero to every actuator of its slot, at the shipped controller's period."""

        def __init__(self, ctx):
            self.period = ctx.period
            self.names = [a.name for a in ctx.io.actuators]

        def reset(self, io):
            assert [a.name for a in io.actuators] == self.names

        def step(self, t, y):
            return {n: 0.0 for n in self.names}

        def signals(self):
            return {}
''')


@pytest.fixture(scope="module")
def user_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("user") / "my_controllers.py"
    path.write_text(USER_FILE)
    return path


def _same(a: dict, b: dict) -> bool:
    return json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


@pytest.mark.parametrize("name", sorted(MAIN))
def test_a_user_controller_that_delegates_gives_the_default_metrics(name, user_file):
    overrides, duration = MAIN[name]
    default = lt.run(name, duration=duration, overrides=overrides, seed=1)
    mine = lt.run(name, controller=f"{user_file}:Delegate", duration=duration, overrides=overrides, seed=1)
    assert default.metrics and _same(mine.metrics, default.metrics)
    assert mine.status == default.status
    assert set(mine.controller.values()) == {f"{user_file}:Delegate", "default"} or \
        list(mine.controller.values()) == [f"{user_file}:Delegate"]
    zeros = lt.run(name, controller=f"{user_file}:Zeros", duration=duration, overrides=overrides, seed=1)
    assert not _same(zeros.metrics, default.metrics)


class TrackingArray(np.ndarray):
    """An array that remembers which of its elements were read."""

    def __getitem__(self, key):
        self.read_keys.append(key)
        return super().__getitem__(key)


def tracking_frame(names) -> SignalFrame:
    frame = SignalFrame(names)
    frame.values = np.zeros(len(names)).view(TrackingArray)
    frame.values.read_keys = []
    original = frame.__class__.__getitem__

    class Tracking(SignalFrame):
        __slots__ = ()

        def __getitem__(self, name):
            self.values.read_keys.append(self.index[name])
            return original(self, name)

    frame.__class__ = Tracking
    return frame


def read_names(frame: SignalFrame) -> set[str]:
    n = len(frame.names)
    read = np.zeros(n, dtype=bool)
    for key in frame.values.read_keys:
        read[np.arange(n)[key]] = True
    return {frame.names[i] for i in np.flatnonzero(read)}


@pytest.mark.parametrize("name", sorted(MAIN))
def test_describe_lists_what_each_shipped_controller_reads_and_writes(name):
    overrides, duration = MAIN[name]
    info = lt.describe(name, {k: v for k, v in overrides.items()})
    listed = {s["name"]: ({x["name"] for x in s["sensors"]}, [a["name"] for a in s["actuators"]]) for s in info["slots"]}
    prepared = prepare(get_experiment(name), overrides, 0, duration)
    runner = prepared.runner()
    if isinstance(prepared.controller, SlotBank):
        frames = {}
        for entry in prepared.controller._entries:
            entry.frame = tracking_frame(entry.frame.names)
            frames[entry.slot.name] = entry.frame
    else:
        runner.frame = tracking_frame(runner.frame.names)
        runner.frame.values[:] = 0.0
        frames = {prepared.slots[0].name: runner.frame}
    # on the reference implementations: a compiled controller tick (int2bot) reads its frame inside
    # numba, where the tracking array sees nothing; the reference reads the same entries in Python
    with kernels.reference_implementations():  # controllers pick their implementation at reset
        result = runner.run(duration, prepared.setup.initial_qpos)
    assert result.status in ("ok",) + get_experiment(name).scored_statuses
    written = {s: sorted(a.name for a in (e.io.actuators)) for s, e in
               ((e.slot.name, e) for e in getattr(prepared.controller, "_entries", []))} or \
        {prepared.slots[0].name: sorted(runner.command_names)}
    assert set(listed) == set(frames)
    for slot, frame in frames.items():
        assert read_names(frame) == listed[slot][0], slot
        assert written[slot] == sorted(listed[slot][1]), slot


@pytest.mark.parametrize("name", sorted(MAIN))
def test_a_controller_that_raises_stops_the_run_as_a_controller_error(name, tmp_path):
    overrides, duration = MAIN[name]
    path = tmp_path / "faulty.py"
    path.write_text(textwrap.dedent('''
        def Faulty(ctx):
            inner = ctx.default()
            step = inner.step

            def failing(t, y):
                if t >= 0.05:
                    raise ZeroDivisionError("my controller divided by zero")
                return step(t, y)

            inner.step = failing
            return inner
    '''))
    out = tmp_path / "run"
    s = lt.run(name, controller=f"{path}:Faulty", duration=duration, overrides=overrides, seed=0, out=out)
    assert s.status == "controller_error"
    assert "my controller divided by zero" in s.message and "ZeroDivisionError" in s.message
    assert s.trace["time"].size and s.trace["time"][-1] < 0.05 + 0.01
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "controller_error" and summary["message"] == s.message
    assert rrd_verify(out / "recording.rrd") == 0
    with open(out / "recording.mcap", "rb") as f:
        assert any(True for _ in make_reader(f).iter_messages())
