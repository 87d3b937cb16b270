"""coman-friction: joint friction in the plant only, compared with the same seed frictionless."""

import pytest

from leg_testbench.registry import get_experiment
from leg_testbench.experiment import run_experiment


def test_friction_run_is_compared_with_the_frictionless_one_even_when_it_falls(tmp_path):
    exp = get_experiment("coman-friction")
    summary = run_experiment(exp, out_dir=tmp_path, overrides={"joint_friction": 1.0}, duration=5.0,
                             rerun=False, mcap=False, plots=False)
    m = summary["metrics"]
    # the frictionless baseline ran its full duration, whatever the friction run did (a fall is scored)
    assert m["walk_time_s_frictionless"] == pytest.approx(5.0, abs=0.01)
    assert m["fell_frictionless"] is False
    assert m["walk_time_s"] <= m["walk_time_s_frictionless"]


def test_joint_friction_shortens_and_slows_the_steps(tmp_path):
    """Coulomb friction only takes energy out of the gait: shorter, slower steps (seed §IV-C: on the real
    robot the steps are shorter and the speed halves, 0.4 -> 0.2 m/s)."""
    summary = run_experiment(get_experiment("coman-friction"), out_dir=tmp_path, duration=20.0,
                             rerun=False, mcap=False, plots=False)
    m = summary["metrics"]
    assert m["joint_friction_nm"] == pytest.approx(0.3)
    assert not m["fell"] and not m["fell_frictionless"]
    assert m["step_length_m"] < m["step_length_m_frictionless"]
    assert m["mean_speed_m_s"] < m["mean_speed_m_s_frictionless"]
