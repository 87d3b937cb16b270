"""--controller, describe and compare on the command line: bad input (exit 2, one line), a user
controller's faults (exit 1, status controller_error, readable recordings), compare.json."""

from __future__ import annotations

import json
import textwrap

import pytest
from mcap.reader import make_reader

from leg_testbench.cli import main
from test_record import rrd_verify

CONTROLLERS = textwrap.dedent('''
    import math


    class Base:
        period = 0.001

        def reset(self, io):
            self.names = [a.name for a in io.actuators]

        def signals(self):
            return {"mine": 1.0}


    class UnknownActuator(Base):
        def step(self, t, y):
            return {**{n: 0.0 for n in self.names}, "no_such_motor": 1.0}


    class NotANumber(Base):
        def step(self, t, y):
            return {n: (math.nan if t >= 0.1 else 0.0) for n in self.names}


    class Missing(Base):
        def step(self, t, y):
            return {}


    def no_protocol():
        return object()


    def zeros():
        c = Base()
        c.step = lambda t, y: {n: 0.0 for n in c.names}
        return c
''')


@pytest.fixture(scope="module")
def user_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("mine")
    (d / "mine.py").write_text(CONTROLLERS)
    (d / "broken.py").write_text("class Oops:\n    def step(self, t, y)\n        return {}\n")
    return d


@pytest.mark.parametrize("spec, needle", [
    ("{d}/nosuch.py:X", "file not found"),
    ("{d}/broken.py:Oops", "broken.py:2"),
    ("{d}/mine.py:NoSuchName", "has no 'NoSuchName'"),
    ("{d}/mine.py:no_protocol", "lacks period, reset, step, signals"),
    ("nosuchslot={d}/mine.py:zeros", "no controller slot 'nosuchslot'"),
    ("no_such_package.module:X", "no module 'no_such_package'"),
    ("{d}/mine.py", "expected path/to/file.py:NAME"),
])
def test_bad_controller_specs_exit_2_with_one_line(spec, needle, user_dir, tmp_path, capsys):
    code = main(["run", "int2bot-squat", "--duration", "0.1", "--controller", spec.format(d=user_dir),
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name, needle", [
    ("UnknownActuator", "unknown actuator 'no_such_motor'"),
    ("NotANumber", "= nan at t=0.1000 s"),
    ("Missing", "no command for actuator"),
])
def test_a_faulty_controller_exits_1_with_controller_error_and_readable_recordings(name, needle, user_dir,
                                                                                 tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "int2bot-squat", "--duration", "1", "--controller", f"{user_dir}/mine.py:{name}",
                 "--out", str(out), "--quiet"])
    assert code == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "controller_error"
    assert needle in summary["message"]
    assert summary["controller"] == {summary_slot(summary): f"{user_dir}/mine.py:{name}"}
    assert rrd_verify(out / "recording.rrd") == 0
    with open(out / "recording.mcap", "rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) > 0


def summary_slot(summary) -> str:
    return next(iter(summary["controller"]))


def test_describe_json_lists_slots_with_units_and_limits(capsys):
    assert main(["describe", "int2bot-squat", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    main_slots = [s for s in info["slots"] if s["main"]]
    assert len(main_slots) == 1
    for slot in info["slots"]:
        assert slot["period_s"] > 0 and slot["sensors"] and slot["actuators"]
        for actuator in slot["actuators"]:
            assert actuator["unit"] in ("N m", "N") and actuator["low"] < 0 < actuator["high"]
    names = {p["name"]: p for p in info["parameters"]}
    assert names["frequency_hz"]["default"] == 0.5 and names["frequency_hz"]["unit"] == "Hz"
    assert names["frequency_hz"]["low"] == 0.01 and names["frequency_hz"]["high"] == 3.0


def test_compare_two_controllers_on_two_seeds_writes_compare_json(user_dir, tmp_path, capsys):
    out = tmp_path / "cmp"
    code = main(["compare", "int2bot-squat", "--controller", "default", "--controller", f"{user_dir}/mine.py:zeros",
                 "--seeds", "2", "--workers", "2", "--duration", "0.5", "--out", str(out)])
    assert code == 0
    report = json.loads((out / "compare.json").read_text())
    assert [(r["controller"], r["seed"]) for r in report["runs"]] == [
        ("default", 0), ("default", 1), (f"{user_dir}/mine.py:zeros", 0), (f"{user_dir}/mine.py:zeros", 1)]
    assert all(r["status"] == "ok" for r in report["runs"])
    metric = "max_abs_error_knee_deg"
    stats = report["summary"][metric]
    values = [r["metrics"][metric] for r in report["runs"] if r["controller"] == "default"]
    assert stats["default"]["n"] == 2
    assert stats["default"]["mean"] == pytest.approx(sum(values) / 2)
    # zero torque: the robot sags under gravity instead of tracking the squat
    assert stats[f"{user_dir}/mine.py:zeros"]["mean"] > 10 * stats["default"]["mean"]
    assert (out / "compare.png").stat().st_size > 10_000
    table = capsys.readouterr().out
    assert "2/2 ok" in table and "n=2" in table


def test_the_python_api_gives_exactly_the_metrics_of_the_command_line(user_dir, tmp_path):
    import leg_testbench as lt

    args = ["--duration", "1.5", "--seed", "4", "--set", "frequency_hz=0.7", "--no-rerun", "--no-mcap", "--quiet"]
    assert main(["run", "int2bot-squat", *args, "--controller", f"{user_dir}/mine.py:zeros", "--out", str(tmp_path / "a")]) == 0
    assert main(["run", "int2bot-squat", *args, "--out", str(tmp_path / "b")]) == 0
    for out, controller in (("a", f"{user_dir}/mine.py:zeros"), ("b", None)):
        cli_summary = json.loads((tmp_path / out / "summary.json").read_text())
        api = lt.run("int2bot-squat", controller=controller, duration=1.5, seed=4, overrides={"frequency_hz": 0.7})
        assert json.dumps(api.metrics, sort_keys=True) == json.dumps(cli_summary["metrics"], sort_keys=True)
        assert api.controller == cli_summary["controller"]
    assert api.out is None
