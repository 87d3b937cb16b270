"""Optimisers (PSO, BBO, CMA-ES), campaigns (history, checkpoint, resume, failures), backends."""

import json

import numpy as np
import pytest

from leg_testbench.registry import get_experiment
from leg_testbench.errors import BadInput
from leg_testbench.optimize import FAILED_COST, ParameterSpace, make_optimizer
from leg_testbench.optimize.base import optimizer_options
from leg_testbench.optimize.bbo import migration_rates
from leg_testbench.optimize.campaign import Campaign, CampaignConfig, campaign_config

SPACE = ParameterSpace(tuple(f"x{i}" for i in range(5)), [-2.0] * 5, [2.0] * 5)


def sphere(x):
    return np.sum((x - 0.3) ** 2, axis=1)


def rosenbrock(x):
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


def minimise(name, f, population, generations, seed=0, **options):
    opt = make_optimizer(name, SPACE, population, seed=seed, **options)
    for _ in range(generations):
        x = opt.ask()
        opt.tell(x, f(x))
    return opt


# Budgets (evaluations) and tolerances per optimiser. Rosenbrock's 5-D local minimum near
# x = (-0.78, 0.61, 0.38, 0.16, 0.02) has f = 3.70; BBO as the seed specifies it (copying
# migration, uniform mutation) has no local refinement, so it is asked only to leave that basin.
@pytest.mark.parametrize("name, population, generations, sphere_tol, rosen_tol", [
    ("pso", 30, 1000, 1e-8, 0.1),
    ("bbo", 40, 400, 2e-3, 3.0),
    ("cmaes", 12, 300, 1e-12, 1e-6),
])
def test_finds_minimum_of_sphere_and_rosenbrock_in_5d(name, population, generations, sphere_tol, rosen_tol):
    opt = minimise(name, sphere, population, generations)
    assert opt.best_cost < sphere_tol
    np.testing.assert_allclose(opt.best_x, 0.3, atol=np.sqrt(sphere_tol) * 2)
    assert minimise(name, rosenbrock, population, generations, seed=1).best_cost < rosen_tol


@pytest.mark.parametrize("name", ["pso", "bbo", "cmaes"])
def test_initial_candidate_is_evaluated_first(name):
    x0 = np.array([0.1, -0.2, 0.3, -0.4, 0.5])
    first = make_optimizer(name, SPACE, 8, seed=3, x0=x0).ask()[0]
    np.testing.assert_array_equal(first, x0)


@pytest.mark.parametrize("name", ["pso", "bbo", "cmaes"])
def test_fixed_seed_is_reproducible(name):
    a, b = (minimise(name, rosenbrock, 10, 20, seed=5) for _ in range(2))
    assert a.best_cost == b.best_cost
    np.testing.assert_array_equal(a.best_x, b.best_x)
    assert minimise(name, rosenbrock, 10, 20, seed=6).best_cost != a.best_cost


def test_bbo_migration_rates_match_eq_4_1():
    rank, immigration, emigration = migration_rates(np.array([3.0, 1.0, 2.0, 10.0]))
    np.testing.assert_array_equal(rank, [3, 1, 2, 4])
    np.testing.assert_allclose(immigration, [3 / 4, 1 / 4, 2 / 4, 1.0])  # λ_i = f_i / n
    np.testing.assert_allclose(emigration, [1 / 4, 3 / 4, 2 / 4, 0.0])  # μ_i = 1 - λ_i


def test_bbo_elitism_never_loses_the_best_on_a_noise_free_cost():
    opt = make_optimizer("bbo", SPACE, 20, seed=2, elites=2, mutation=0.2)
    previous_best = np.inf
    for _ in range(60):
        x = opt.ask()
        costs = rosenbrock(x)
        assert costs.min() <= previous_best  # the elite is in every new population
        previous_best = costs.min()
        opt.tell(x, costs)


def test_bbo_averages_costs_of_reappearing_candidates():
    opt = make_optimizer("bbo", SPACE, 6, seed=0, elites=1)
    x = opt.ask()
    opt.tell(x, np.arange(6.0))  # candidate 0 is best, an elite
    x2 = opt.ask()
    assert any(np.array_equal(row, x[0]) for row in x2)
    costs = np.full(6, 50.0)
    costs[[i for i, row in enumerate(x2) if np.array_equal(row, x[0])]] = 4.0  # noisy re-measurement
    opt.tell(x2, costs)
    assert opt.best_cost == pytest.approx((0.0 + 4.0) / 2)  # averaged over both generations


# -- campaigns on a real (short) experiment ------------------------------------------------------
SQUAT = get_experiment("int2bot-squat")


def squat_config(**kw):
    return campaign_config(SQUAT, optimizer=kw.pop("optimizer", "pso"), population=kw.pop("population", 4),
                           generations=kw.pop("generations", 3), seed=kw.pop("seed", 1),
                           duration=kw.pop("duration", 2.5), **kw)


def test_campaign_writes_history_best_and_plot(tmp_path):
    out = tmp_path / "c"
    best = Campaign.create(out, squat_config()).run()
    history = [json.loads(line) for line in (out / "history.jsonl").read_text().splitlines()]
    assert len(history) == 3 and all(len(h["costs"]) == 4 for h in history)
    assert [h["best_cost"] for h in history] == sorted([h["best_cost"] for h in history], reverse=True)
    assert best["cost"] == min(c for h in history for c in h["costs"])
    # the nominal candidate is the first evaluation
    first = json.loads((out / "evaluations.jsonl").read_text().splitlines()[0])
    assert first["params"]["fc_coulomb_ratio"] == 0.8 and first["index"] == 0
    saved = json.loads((out / "best.json").read_text())
    assert saved["params"] == best["params"] and (out / "convergence.png").stat().st_size > 0


def test_resume_after_a_kill_ends_where_an_uninterrupted_campaign_ends(tmp_path):
    for optimizer in ("pso", "bbo", "cmaes"):
        whole = Campaign.create(tmp_path / f"whole-{optimizer}", squat_config(optimizer=optimizer)).run()
        killed = Campaign.create(tmp_path / f"killed-{optimizer}", squat_config(optimizer=optimizer))
        with pytest.raises(KeyboardInterrupt):
            killed.run(stop_after=6)  # in the middle of the second generation
        evaluations = []
        resumed = Campaign.resume(tmp_path / f"killed-{optimizer}")
        best = resumed.run(on_evaluation=evaluations.append)
        assert best == whole, optimizer
        assert len(evaluations) == 3 * 4 - 6 - _cached(tmp_path / f"whole-{optimizer}")  # nothing run twice


def _cached(out):
    """Evaluations the uninterrupted campaign answered from its cache (re-appearing candidates)."""
    lines = (out / "evaluations.jsonl").read_text().splitlines()
    return 3 * 4 - len(lines)


def test_failing_evaluations_get_the_worst_cost_and_are_logged(tmp_path):
    # fc_speed_high below the fixed fc_speed_low makes the controller refuse the candidate.
    config = CampaignConfig(experiment="int2bot-squat", optimizer="bbo", population=6, generations=2,
                            bounds={"fc_speed_high": (0.0, 0.2)}, initial={"fc_speed_high": 0.15},
                            cost_metric="mean_abs_error_after_deg", seed=0,
                            fixed={"fc_speed_low": 0.1, "fc_switch_time": 0.0}, duration=0.5)
    best = Campaign.create(tmp_path / "f", config).run()
    records = [json.loads(line) for line in (tmp_path / "f" / "evaluations.jsonl").read_text().splitlines()]
    failed = [r for r in records if r["status"] != "ok"]
    assert failed and all(r["status"] == "error" and r["cost"] == FAILED_COST for r in failed)
    assert all((r["status"] == "ok") == (r["params"]["fc_speed_high"] > 0.1) for r in records)
    assert all("fc_speed_high" in r["message"] for r in failed)
    assert best["params"]["fc_speed_high"] > 0.1 and best["cost"] < FAILED_COST


def test_nan_cost_is_a_failure(tmp_path):
    # 0.5 s ends before friction compensation switches on at 2.25 s: no "after" window, NaN cost.
    best = Campaign.create(tmp_path / "n", squat_config(population=2, generations=1, duration=0.5)).run()
    records = [json.loads(line) for line in (tmp_path / "n" / "evaluations.jsonl").read_text().splitlines()]
    assert {r["status"] for r in records} == {"nan_cost"} and best["cost"] == FAILED_COST


def test_timeout_per_evaluation(tmp_path):
    config = squat_config(population=2, generations=1, timeout=1e-4)
    best = Campaign.create(tmp_path / "t", config).run()
    records = [json.loads(line) for line in (tmp_path / "t" / "evaluations.jsonl").read_text().splitlines()]
    assert [r["status"] for r in records] == ["timeout", "timeout"]
    assert best["cost"] == FAILED_COST


def test_local_pool_matches_serial_costs(tmp_path):
    serial = Campaign.create(tmp_path / "s", squat_config(generations=2)).run(workers=1)
    pooled = Campaign.create(tmp_path / "p", squat_config(generations=2)).run(workers=2)
    assert serial == pooled


def test_bad_campaign_input():
    with pytest.raises(BadInput, match="valid keys"):
        squat_config(fixed={"no_such_key": 1})
    with pytest.raises(BadInput, match="generations"):
        squat_config(generations=0)
    with pytest.raises(BadInput, match="optimizer"):
        make_optimizer("annealing", SPACE, 4)


def test_ray_backend_returns_the_local_costs(tmp_path):
    pytest.importorskip("ray")
    local = Campaign.create(tmp_path / "l", squat_config(generations=1)).run(workers=2)
    remote = Campaign.create(tmp_path / "r", squat_config(generations=1)).run(workers=2, backend="ray")
    assert remote == local


def test_cli_optimize_then_run_best(tmp_path, capsys):
    from leg_testbench.cli import main

    out = tmp_path / "opt"
    assert main(["optimize", "int2bot-squat", "--optimizer", "pso", "--population", "3", "--generations", "2",
                 "--duration", "2.5", "--out", str(out), "--quiet"]) == 0
    best = json.loads((out / "best.json").read_text())
    run_dir = tmp_path / "run"
    assert main(["run", "int2bot-squat", "--params", str(out / "best.json"), "--duration", "2.5",
                 "--no-rerun", "--no-mcap", "--quiet", "--out", str(run_dir)]) == 0
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["metrics"][best["cost_metric"]] == pytest.approx(best["cost"], rel=1e-12)
    # the same directory again is refused; resuming a finished campaign changes nothing
    assert main(["optimize", "int2bot-squat", "--out", str(out), "--quiet"]) == 2
    assert main(["optimize", "--resume", str(out), "--quiet"]) == 0
    assert json.loads((out / "best.json").read_text()) == best


def test_ray_backend_without_ray_is_bad_input(monkeypatch, tmp_path, capsys):
    import sys

    from leg_testbench.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    assert main(["optimize", "int2bot-squat", "--backend", "ray", "--generations", "1", "--population", "2",
                 "--out", str(tmp_path / "r"), "--quiet"]) == 2
    assert "pip install" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
    assert main(["optimize", "--quiet"]) == 2


def test_a_candidate_reappearing_under_new_scheduled_conditions_is_run_again(tmp_path, monkeypatch):
    """The cache answers a re-appearing candidate only under its generation's own conditions: with an
    experiment's campaign_overrides varying a fixed parameter per generation (seed 001's rising bumps,
    a new noise draw), BBO's re-appearing elites are simulated again, and a resumed campaign still ends
    where an uninterrupted one does."""
    assert _cached_run(tmp_path / "plain") > 0  # without a schedule, elites come from the cache
    monkeypatch.setattr(SQUAT, "campaign_overrides",
                        lambda generation, generations, fixed: {"fc_switch_time": 0.1 * generation}, raising=False)
    assert _cached_run(tmp_path / "scheduled") == 0
    whole = json.loads((tmp_path / "scheduled" / "best.json").read_text())
    killed = Campaign.create(tmp_path / "killed", squat_config(optimizer="bbo"))
    with pytest.raises(KeyboardInterrupt):
        killed.run(stop_after=6)
    assert Campaign.resume(tmp_path / "killed").run()["cost"] == whole["cost"]


def _cached_run(out):
    Campaign.create(out, squat_config(optimizer="bbo")).run()
    return _cached(out)


def test_experiments_may_score_runs_that_stopped(tmp_path, monkeypatch):
    """A stopped run gets the worst cost, unless the experiment scores that status (a walker's fall
    is scored by how long it walked, as in seed 001's staged objective)."""
    from leg_testbench.optimize.backends import EvaluationSpec, evaluate

    # a knee drive too weak to hold the thigh: the rig's safety check stops the run at ~1 s
    spec = EvaluationSpec("int2bot-squat", {"knee_peak_torque": 0.05, "safety_margin_deg": 0.5, "friction_side": "link",
                                            "fc_switch_time": 0.0}, "mean_abs_error_after_deg", 0, 2.5)
    stopped = evaluate(spec, 0, {"fc_coulomb_ratio": 0.8})
    assert stopped.status == "safety_stop" and stopped.cost == FAILED_COST
    monkeypatch.setattr(SQUAT, "scored_statuses", ("safety_stop",))
    scored = evaluate(spec, 0, {"fc_coulomb_ratio": 0.8})
    assert scored.status == "safety_stop" and 0 < scored.cost < FAILED_COST


def test_repeats_score_a_candidate_by_its_worst_seed(tmp_path, monkeypatch):
    """--repeats K: each candidate runs on seeds SEED .. SEED+K-1 and its cost is the worst of them, so
    a walker chosen for one lucky noise draw does not win; the setting survives a resume."""
    from leg_testbench.optimize.backends import EvaluationSpec, evaluate

    original = type(SQUAT).metrics

    def seeded(self, run):  # a cost that depends on the seed (the squat's own does not)
        m = original(self, run)
        m["mean_abs_error_after_deg"] += 0.1 * (run.seed % 3)
        return m

    monkeypatch.setattr(type(SQUAT), "metrics", seeded)
    spec = EvaluationSpec("int2bot-squat", {}, "mean_abs_error_after_deg", 4, 4.5)
    single = [evaluate(EvaluationSpec("int2bot-squat", {}, "mean_abs_error_after_deg", s, 4.5), 0, {}).cost
              for s in (4, 5, 6)]
    repeated = evaluate(EvaluationSpec("int2bot-squat", {}, "mean_abs_error_after_deg", 4, 4.5, None, 3), 0, {})
    assert len(set(single)) == 3 and repeated.cost == max(single) == single[1]
    assert repeated.message.startswith("worst of 3 seeds")
    assert evaluate(spec, 0, {}).cost == single[0]  # one run: its own seed
    config = squat_config(repeats=2)
    assert config.spec().repeats == 2
    Campaign.create(tmp_path / "r", config)
    assert Campaign.resume(tmp_path / "r").config.repeats == 2
    with pytest.raises(BadInput, match="repeats"):
        squat_config(repeats=0)


@pytest.mark.parametrize("sigma0", [0.02, 0.25])
def test_cmaes_sigma0_option_sets_the_first_generations_spread(sigma0):
    """--option sigma0=s: CMA-ES's first samples lie around x0 with a standard deviation of s of each
    bound's range (400 samples: the estimate is within 10 % at 3.5 standard errors)."""
    options = optimizer_options("cmaes", {"sigma0": str(sigma0)})
    assert options == {"sigma0": sigma0}
    opt = make_optimizer("cmaes", SPACE, 400, seed=2, x0=np.zeros(5), **options)
    unit = SPACE.to_unit(opt.ask()[1:])
    assert np.std(unit - 0.5) == pytest.approx(sigma0, rel=0.1)


def test_optimizer_options_are_checked_and_kept_for_resume(tmp_path):
    with pytest.raises(BadInput, match="no such option; its options: sigma0"):
        optimizer_options("cmaes", {"sigma": "0.1"})
    with pytest.raises(BadInput, match="whole number"):
        optimizer_options("pso", {"neighbours": "2.5"})
    with pytest.raises(BadInput, match="a number is needed"):
        optimizer_options("bbo", {"mutation": "high"})
    with pytest.raises(BadInput, match=r"must be in \(0, 1\]"):
        make_optimizer("cmaes", SPACE, 4, sigma0=2.0)
    config = squat_config(generations=1, optimizer="cmaes", options={"sigma0": "0.05"})
    Campaign.create(tmp_path / "c", config)
    assert Campaign.resume(tmp_path / "c").config.options == {"sigma0": 0.05}
