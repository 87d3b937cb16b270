"""running-foot-shoe-test: a stiffer midsole gives a higher impact peak and loading rate (short run)."""

from leg_testbench.registry import get_experiment
from leg_testbench.experiment import prepare


def _metrics(stiffness_n_per_mm: float) -> dict:
    exp = get_experiment("running-foot-shoe-test")
    p = prepare(exp, {"shoe": "soft", "shoe_heel_stiffness_n_per_mm": stiffness_n_per_mm}, duration=1.5)
    result = p.runner().run(1.5, p.setup.initial_qpos)
    assert result.status == "ok", result.message
    return p.metrics(result)


def test_stiffer_midsole_gives_higher_impact_peak_and_loading_rate():
    soft, stiff = _metrics(100.0), _metrics(300.0)  # same shoe otherwise: only the midsole stiffness differs
    assert soft["steps_analysed"] >= 1 and stiff["steps_analysed"] >= 1
    assert stiff["impact_peak_bw"] > soft["impact_peak_bw"]
    assert stiff["loading_rate_bw_per_s"] > soft["loading_rate_bw_per_s"]
    assert 0.5 < soft["impact_peak_bw"] < 4.0  # a running impact, not a touch or a numerical spike
