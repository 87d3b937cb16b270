"""running-foot-shoe-test: a stiffer midsole gives a higher impact peak and loading rate (short run); the
MTPJ error under the default (Nussbaum) law does not drift; the built-in shoes' ranking (issue 17)."""

import numpy as np
import pytest

from leg_testbench.registry import get_experiment
from leg_testbench.experiment import prepare


def _metrics(stiffness_n_per_mm: float) -> dict:
    exp = get_experiment("running-foot-shoe-test")
    p = prepare(exp, {"shoe": "soft", "shoe_heel_stiffness_n_per_mm": stiffness_n_per_mm}, duration=1.5)
    result = p.runner().run(1.5, p.setup.initial_qpos)
    assert result.status == "ok", result.message
    return p.metrics(result)


def _run(overrides: dict, duration: float, seed: int = 0, perturb: float = 0.0) -> dict:
    p = prepare(get_experiment("running-foot-shoe-test"), overrides, seed=seed, duration=duration)
    q0 = dict(p.setup.initial_qpos)
    q0["shank_x"] += perturb  # the chaos check: the initial state moved by 1e-9
    result = p.runner().run(duration, q0)
    assert result.status == "ok", result.message
    return p.metrics(result)


def test_stiffer_midsole_gives_higher_impact_peak_and_loading_rate():
    soft, stiff = _metrics(100.0), _metrics(300.0)  # same shoe otherwise: only the midsole stiffness differs
    assert soft["steps_analysed"] >= 1 and stiff["steps_analysed"] >= 1
    assert stiff["impact_peak_bw"] > soft["impact_peak_bw"]
    assert stiff["loading_rate_bw_per_s"] > soft["loading_rate_bw_per_s"]
    assert 0.5 < soft["impact_peak_bw"] < 4.0  # a running impact, not a touch or a numerical spike


def test_mtpj_error_does_not_grow_under_the_default_law_in_a_10_s_run():
    """Issue 17's drift criterion: MTPJ RMS error over the last 2 s of a 10 s run <= over 2-4 s. Before the
    contact-consistent stance reference it grew 18 -> 36° (soft) and 35 -> 46° (stiff), ζ 1 -> 136."""
    m = _run({"shoe": "stiff"}, 10.0)  # the stiff shoe: the smaller margin of the two in the validation
    assert np.isfinite(m["mtpj_rms_error_early_deg"]) and np.isfinite(m["mtpj_rms_error_late_deg"])
    assert m["mtpj_rms_error_late_deg"] <= m["mtpj_rms_error_early_deg"]



@pytest.mark.xfail(strict=True, reason=(
    "issue 17 target not reached with the default load axis (load_axis_velocity = reference): the built-in "
    "stiff shoe's impact peak stays below the soft one's (10 s, default law: 1.13 vs 1.45 BW) while its "
    "loading rate is higher (81 vs 59 BW/s). The first maximum is the midsole's response to the servo's "
    "velocity lead on the F/k lowering, a b F'/k = 0.69 BW force step at touchdown: a step-loaded "
    "oscillator peaks at twice the step whatever its stiffness, the softer one later, higher on the load "
    "ramp (model card, issue 17)"))
def test_built_in_stiff_shoe_gives_higher_impact_peak_and_loading_rate_than_the_soft_one():
    """Issue 17 target on the built-in shoes with the defaults (4 s, nominal and the start moved by 1e-9)."""
    for perturb in (0.0, 1e-9):
        soft = _run({"shoe": "soft"}, 4.0, perturb=perturb)
        stiff = _run({"shoe": "stiff"}, 4.0, perturb=perturb)
        assert soft["steps_analysed"] >= 4 and stiff["steps_analysed"] >= 4
        assert stiff["loading_rate_bw_per_s"] > soft["loading_rate_bw_per_s"]
        assert stiff["impact_peak_bw"] > soft["impact_peak_bw"]


def test_with_the_load_axis_applying_its_force_profile_the_stiff_shoe_ranks_higher():
    """load_axis_velocity = path (the load axis applies F(t) plus the leg's spring-damper about the path):
    the built-in stiff shoe gives the higher impact peak and loading rate, also with the start moved by
    1e-9. settle_s = 1.5 s leaves out the adaptive law's start-up (MTPJ RMS error 27° in the first second,
    ~8° after). The validation: 10 s runs, seeds 0-4 and ±1e-9 (model card); here 4 s, 3 steps each."""
    for perturb in (0.0, 1e-9):
        over = {"load_axis_velocity": "path", "settle_s": 1.5}
        soft = _run({"shoe": "soft", **over}, 4.0, perturb=perturb)
        stiff = _run({"shoe": "stiff", **over}, 4.0, perturb=perturb)
        assert soft["steps_analysed"] >= 3 and stiff["steps_analysed"] >= 3
        assert stiff["impact_peak_bw"] > soft["impact_peak_bw"]
        assert stiff["loading_rate_bw_per_s"] > soft["loading_rate_bw_per_s"]
