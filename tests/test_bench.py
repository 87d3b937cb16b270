"""`leg-testbench bench` figures mean what its help says: the runner contains the bare physics, so it
cannot time faster than it (the ratios used to invert under scheduler noise: every timing is now
warmed up and the best of its repeats, in CPU time); a rig with a campaign experiment reports its
evaluations per hour, one without does not."""

import math

import pytest

from leg_testbench.bench import bench_rig, campaign_experiment


@pytest.fixture(scope="module")
def treadmill_figures():
    return bench_rig("treadmill", duration=0.4, repeats=3, evaluations=False)


def test_the_runner_never_times_faster_than_the_physics_it_steps(treadmill_figures):
    f = treadmill_figures
    assert f["run_completed"] == 1.0
    assert f["bare_replay_steps"] > 100
    # the runner contains the physics: at most as fast, within the repeats' own noise (the compiled loop
    # costs a few % above the physics, about what two timings of the same work differ by on a busy VM)
    noise = max(f["bare_spread"], f["controller_spread"])
    assert 0.0 < f["controller_vs_bare"] <= 1.0 + noise
    assert f["controller_us_per_step"] * (1.0 + noise) >= f["bare_us_per_step"]
    # recording adds work: without / with stays at or below 1 within the repeats' own noise
    assert f["recording_vs_none"] <= 1.0 + max(f["controller_spread"], f["recording_spread"])
    for key in ("bare_spread", "controller_spread", "recording_spread"):
        assert math.isfinite(f[key]) and f[key] >= 0.0


def test_campaign_experiments_are_the_ones_with_a_cost_metric():
    assert campaign_experiment("int2bot").name == "int2bot-squat"
    assert campaign_experiment("coman").name == "coman-walk"
    assert campaign_experiment("treadmill") is None  # nothing to optimise: no evaluations figure


def test_evaluations_per_hour_is_reported_for_a_campaign_rig():
    experiment = campaign_experiment("int2bot")
    # one evaluation simulates the experiment's default duration, and no faster than its physics alone:
    # evaluations/hour <= 3600 / (steps x bare us/step), the bare figure timed on the same trajectory (the
    # runner's compiled loop runs near the physics' own speed, so a bare figure of another stretch of the
    # squat, where contacts cost more or less a step, is no bound)
    f = bench_rig("int2bot", duration=experiment.duration, repeats=3)
    steps = experiment.duration / 0.0005  # models/int2bot/scene.xml: timestep 0.5 ms
    assert 0.0 < f["evaluations_per_hour_per_core"] <= 3600.0 / (steps * f["bare_us_per_step"] * 1e-6)
