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


def _commands_alone(tests=None):
    """The virtual ankle's knee command over a protocol, the dynamometer taken as exact (no MuJoCo: the
    law is pure; the rig's run of the full protocol gives 18.5 % saturated against 18.6 % here)."""
    import math

    import numpy as np

    from leg_testbench.controllers.indego_virtual_ankle import IndegoVirtualAnkle
    from leg_testbench.experiments.indego_leg.biodex import TESTS, Timeline, protocol

    tl = Timeline(protocol(tests or TESTS, (10.0, 0.0, -10.0, -20.0, -30.0), math.radians(10.0)))
    from leg_testbench.control import RigIO, SignalFrame, SignalInfo
    from leg_testbench.controllers.indego_virtual_ankle import SENSORS

    law = IndegoVirtualAnkle(1e-3, 5)
    law.reset(RigIO("indego_leg", tuple(SignalInfo(n, "") for n in SENSORS), ()))
    y = SignalFrame(SENSORS)
    t = np.arange(int(tl.duration / 1e-3)) * 1e-3
    cmd, u_pf = np.empty(t.size), np.empty(t.size)
    for k, tk in enumerate(t):
        u_pf[k], u_df = tl.excitation(tk)
        y.values[:] = (tl.knee_angle(tk), u_pf[k], u_df)
        cmd[k] = law.step(tk, y)["exo_knee"]
    return tl, t, cmd, u_pf


def test_the_seeds_protocol_asks_the_knee_motor_for_more_than_40_nm():
    # Issue 17's target (saturated < 5 %) against the seed's protocol as printed (§5.1: maximal and
    # 0 -> 1 activations of human-sized muscles, SOL 4000 N at 5 cm, no scaling to the exo): the
    # *commands* exceed the Indego's 40 N m (devices.md §2) for more than 5 % of the protocol, so no
    # drive of that size meets it; every over-limit sample is a plantarflexion command (the TA,
    # 800 N at 4 cm, never asks more than 32 N m), and the §5.1 isometric maxima (DF at 0°, PF at
    # 25° PF, where SOL is short) stay within the motor. See the model card.
    from leg_testbench.experiments.indego_leg.biodex import DRIVE_LIMIT_NM

    tl, t, cmd, u_pf = _commands_alone()
    over = abs(cmd) > DRIVE_LIMIT_NM
    assert over.mean() > 0.05
    assert (cmd[over] < 0).all()  # plantarflexion
    assert over.mean() == pytest.approx(0.185, abs=0.01)  # the rig's full run: 18.5 %
    assert cmd.max() < DRIVE_LIMIT_NM  # dorsiflexion (TA) within the drive
    for i, seg in enumerate(tl.segments):
        if seg.test in ("max_df", "max_pf"):
            w = (t >= tl.starts[i]) & (t < tl.starts[i + 1])
            assert abs(cmd[w]).max() < DRIVE_LIMIT_NM, seg.test
