"""indego-biodex (seed 002 §5.1/§5.3): dynamometer torque = commanded torque at steady state; PF torque is
plantarflexion, DF dorsiflexion; the seed's length dependence (§5.3: at 0° the PFs give more torque than
the DFs, at maximal PF (30°, the protocol's range) the DFs more than the PFs)."""

import pytest

from leg_testbench.registry import get_experiment
from leg_testbench.experiments.indego_leg.biodex import biodex_metrics, timeline
from leg_testbench.experiment import prepare


@pytest.fixture(scope="module")
def activation():
    experiment = get_experiment("indego-biodex")
    over = {"tests": "activation", "angles_deg": "0,-30"}
    runs = {}
    for on in (True, False):
        prepared = prepare(experiment, {**over, "motor_on": on}, 0, None)
        runs[on] = prepared.runner().run(timeline(prepared.params).duration, prepared.setup.initial_qpos)
        assert runs[on].status == "ok"
    return biodex_metrics(runs[True], runs[False], timeline(prepared.params))


def test_dynamometer_reads_the_commanded_torque_at_steady_state(activation):
    m = activation
    # below the 40 N m drive limit the gravity-corrected dynamometer torque is the VMR command
    # (at 30° PF the relaxed foot still creeps towards its limit after 1 s, and the reading is 1–2 %
    # low: not a steady state, so not tested here)
    assert abs(m["activation_0_df_command_nm"]) < 40.0
    assert m["activation_0_df_measured_nm"] == pytest.approx(m["activation_0_df_command_nm"], rel=0.01)
    # above it the drive delivers its maximum (devices.md §2: 40 N m)
    assert m["activation_0_pf_command_nm"] < -40.0
    assert m["activation_0_pf_measured_nm"] == pytest.approx(-40.0, rel=0.01)


def test_pf_plantarflexes_df_dorsiflexes_with_the_seeds_length_dependence(activation):
    m = activation
    for angle in ("0deg", "30deg_pf"):
        assert m[f"pf_torque_{angle}_nm"] < 0 < m[f"df_torque_{angle}_nm"]  # ankle DF positive
        assert m[f"pf_torque_{angle}_measured_nm"] < 0 < m[f"df_torque_{angle}_measured_nm"]
    assert abs(m["pf_torque_0deg_nm"]) > abs(m["df_torque_0deg_nm"])
    assert abs(m["df_torque_30deg_pf_nm"]) > abs(m["pf_torque_30deg_pf_nm"])
    # the dynamometer sees the same order (at 0° the PF command saturates the motor, still above DF)
    assert abs(m["pf_torque_0deg_measured_nm"]) > abs(m["df_torque_0deg_measured_nm"])
    assert abs(m["df_torque_30deg_pf_measured_nm"]) > abs(m["pf_torque_30deg_pf_measured_nm"])
