"""Durable optimisation campaigns over an experiment's tunable parameters.

A campaign directory holds:
- ``campaign.json`` — what is optimised and how (experiment, optimiser, bounds, seed, settings);
- ``evaluations.jsonl`` — every finished evaluation, appended as it completes (params, cost,
  status, message): the record of failures too, and what a resume reuses;
- ``history.jsonl`` — one line per generation (candidates, costs, best so far, timing);
- ``checkpoint.json`` — how many generations are complete, for a person or a script. No optimiser object is ever stored
  (a pickle would run whatever code a crafted file holds): a resume builds the optimiser from
  ``campaign.json`` and replays the completed generations of ``history.jsonl`` through ask/tell,
  checking that every replayed generation asks for the recorded candidates. Every optimiser draws
  from one seeded generator, so the replayed one is the one that was running;
- ``best.json`` — the best parameters, in the form ``leg-testbench run --params`` takes;
- ``convergence.png`` — best and population costs per generation.

A killed campaign resumes from its history; evaluations of the unfinished generation that
were already written are not run again, so the resumed campaign ends exactly where an
uninterrupted one would. A line cut by a kill at the end of a JSONL file is dropped (with a
warning) before anything is appended.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BadInput
from .backends import EvaluationSpec, make_backend
from .base import FAILED_COST, Optimizer, make_optimizer, optimizer_options
from .space import ParameterSpace


@dataclass
class CampaignConfig:
    experiment: str
    optimizer: str
    population: int
    generations: int
    bounds: dict[str, tuple[float, float]]
    initial: dict[str, float]
    cost_metric: str
    seed: int = 0
    fixed: dict[str, Any] = field(default_factory=dict)
    duration: float | None = None
    timeout: float | None = None
    options: dict[str, Any] = field(default_factory=dict)  # optimiser options (neighbours, elites, ...)
    # the optimiser's own seed when it differs from the evaluations' (a multi-phase experiment: hip-robot-bbo)
    optimizer_seed: int | None = None
    repeats: int = 1  # runs per candidate on consecutive seeds; its cost is the worst (--repeats)

    def spec(self) -> EvaluationSpec:
        return EvaluationSpec(self.experiment, self.fixed, self.cost_metric, self.seed, self.duration, self.timeout,
                              self.repeats)

    def space(self) -> ParameterSpace:
        return ParameterSpace.from_bounds(self.bounds)

    def optimizer_seeded(self) -> int:
        return self.seed if self.optimizer_seed is None else int(self.optimizer_seed)


DEFAULT_POPULATION = {"pso": 50, "bbo": 40, "cmaes": 12}  # seed 002 §4.2; seed 004 Table VII; cma's 4+3 ln n ~ 12


def campaign_config(experiment, *, optimizer: str, population: int | None, generations: int, seed: int = 0,
                    fixed: Mapping[str, Any] | None = None, duration: float | None = None,
                    timeout: float | None = None, options: Mapping[str, Any] | None = None,
                    repeats: int = 1) -> CampaignConfig:
    """A campaign over ``experiment.tunable``; the initial candidate is the nominal parameter set
    (the experiment's and rig's defaults, or a value fixed with --set for a tunable key)."""
    from ..registry import get_rig

    from ..experiment import SCENE_PARAM, check_duration, split_overrides
    from ..rig import resolve_params

    if not experiment.tunable or not experiment.cost_metric:
        raise BadInput(f"experiment {experiment.name!r} declares no tunable parameters or cost metric")
    if generations < 1:
        raise BadInput(f"--generations must be at least 1, got {generations}")
    check_duration(duration)
    if timeout is not None and not timeout > 0:
        raise BadInput(f"--timeout must be > 0, got {timeout}")
    if not isinstance(repeats, int) or repeats < 1:
        raise BadInput(f"--repeats must be a whole number of at least 1, got {repeats}")
    fixed = dict(fixed or {})
    rig_def = get_rig(experiment.rig)
    # unknown keys and bad values are bad input now, not a failure in every worker
    exp_fixed, rig_fixed = split_overrides(experiment, rig_def, fixed)
    resolve_params(experiment.params + (SCENE_PARAM,), exp_fixed, what=f"{experiment.name} experiment")
    resolve_params(rig_def.params, rig_fixed, what=f"{rig_def.name} rig")
    defaults = {p.name: p.default for p in (*rig_def.params, *experiment.params, SCENE_PARAM)}
    defaults.update(experiment.with_defaults(fixed))  # e.g. a mode's own parameter set
    initial = {}
    for name in experiment.tunable:
        declared = next(p for p in (*rig_def.params, *experiment.params) if p.name == name)
        initial[name] = float(declared.coerce(fixed.pop(name)) if name in fixed else defaults[name])
    return CampaignConfig(experiment=experiment.name, optimizer=optimizer,
                          population=int(population or DEFAULT_POPULATION.get(optimizer, 20)),
                          generations=int(generations), bounds={k: tuple(v) for k, v in experiment.tunable.items()},
                          initial=initial, cost_metric=experiment.cost_metric, seed=seed, fixed=fixed,
                          duration=duration, timeout=timeout, options=optimizer_options(optimizer, options or {}),
                          repeats=int(repeats))


def _key(params: Mapping[str, float], overrides: Mapping[str, Any] | None = None) -> str:
    """A finished evaluation's identity: its candidate, and the fixed parameters its generation's
    schedule set (a candidate re-appearing under another bump height or noise draw is a new run)."""
    return json.dumps({"params": {k: float(v) for k, v in sorted(params.items())}, "overrides": overrides or {}},
                      sort_keys=True, default=str)


class Campaign:
    def __init__(self, out_dir: Path, config: CampaignConfig, optimizer: Optimizer):
        self.out_dir, self.config, self.optimizer = Path(out_dir), config, optimizer
        self.space = config.space()
        self._done: dict[str, float] = {}  # finished evaluations: _key(candidate, overrides) -> cost
        self._on_generation: Callable[[dict], None] | None = None

    # -- creation --------------------------------------------------------------------------------
    @classmethod
    def create(cls, out_dir: Path, config: CampaignConfig) -> "Campaign":
        out_dir = Path(out_dir)
        if (out_dir / "campaign.json").exists():
            raise BadInput(f"{out_dir} already holds a campaign; use --resume {out_dir} or another --out")
        out_dir.mkdir(parents=True, exist_ok=True)
        space = config.space()
        optimizer = make_optimizer(config.optimizer, space, config.population, seed=config.optimizer_seeded(),
                                   x0=space.from_dict(config.initial), **config.options)
        (out_dir / "campaign.json").write_text(json.dumps(asdict(config), indent=2) + "\n")
        return cls(out_dir, config, optimizer)

    @classmethod
    def open(cls, out_dir: Path, config: CampaignConfig, *, what: str = "--set campaign") -> "Campaign":
        """A new campaign in ``out_dir``, or the one there (resumed) when it was made with this very
        configuration; another configuration there is bad input (for experiments that run their own
        campaigns, such as hip-robot-bbo and indego-vmr-fit)."""
        out_dir = Path(out_dir)
        if not (out_dir / "campaign.json").exists():
            return cls.create(out_dir, config)
        wanted = json.loads(json.dumps(asdict(config), default=str))
        try:
            stored = json.loads((out_dir / "campaign.json").read_text())
        except (OSError, ValueError, UnicodeDecodeError) as exc:
            raise BadInput(f"{what}: {out_dir / 'campaign.json'} is unreadable ({exc})") from None
        if not isinstance(stored, dict) or stored != wanted:
            keys = set(stored if isinstance(stored, dict) else {}) | set(wanted)
            differ = sorted(k for k in keys if not isinstance(stored, dict) or stored.get(k) != wanted.get(k))
            raise BadInput(f"{what}: {out_dir} holds a campaign made with other settings ({', '.join(differ)} "
                           f"differ); give another directory")
        return cls.resume(out_dir)

    @classmethod
    def resume(cls, out_dir: Path) -> "Campaign":
        out_dir = Path(out_dir)
        path = out_dir / "campaign.json"
        try:
            config = CampaignConfig(**json.loads(path.read_text()))
            config.bounds = {k: (float(v[0]), float(v[1])) for k, v in config.bounds.items()}
            space = config.space()
            optimizer = make_optimizer(config.optimizer, space, config.population, seed=config.optimizer_seeded(),
                                       x0=space.from_dict(config.initial), **config.options)
        except FileNotFoundError:
            raise BadInput(f"--resume {out_dir}: no campaign.json there") from None
        except BadInput:
            raise
        except (ValueError, TypeError, KeyError, AttributeError, IndexError, UnicodeDecodeError) as exc:
            raise BadInput(f"--resume {out_dir}: {path} is not a campaign file of this program "
                           f"({type(exc).__name__}: {exc})") from None
        for name in ("evaluations.jsonl", "history.jsonl"):
            repair_jsonl(out_dir / name)
        campaign = cls(out_dir, config, optimizer)
        _checkpoint_generations(out_dir)  # a corrupt or foreign checkpoint is bad input
        campaign._replay(_read_jsonl(out_dir / "history.jsonl"))
        base_fixed = config.spec().fixed
        for line in _read_jsonl(out_dir / "evaluations.jsonl"):
            overrides = campaign._overrides(int(line["generation"]), base_fixed)
            campaign._done[_key(line["params"], overrides)] = float(line["cost"])
        return campaign

    def _replay(self, history: list[dict]) -> None:
        """Bring a new optimiser to where the campaign was: ask, check, tell each recorded generation
        (history.jsonl is the record; a generation whose line was written is complete)."""
        path = self.out_dir / "history.jsonl"
        for k, line in enumerate(history):
            try:
                recorded = np.array([self.space.from_dict(c) for c in line["candidates"]], dtype=float)
                costs = np.array(line["costs"], dtype=float)
            except (KeyError, TypeError, ValueError) as exc:
                raise BadInput(f"--resume: {path} line {k + 1} is not a generation record ({exc})") from None
            x = self.optimizer.ask()
            if x.shape != recorded.shape or not np.array_equal(x, recorded):
                raise BadInput(f"--resume: {path} generation {k} does not match this campaign's optimiser "
                               f"(another campaign's file, or edited)")
            self.optimizer.tell(x, costs)

    def _overrides(self, generation: int, fixed: Mapping[str, Any]) -> dict[str, Any]:
        """The fixed parameters an experiment varies with the generation (seed 001 §III-D: bumps rising
        over the optimisation): its campaign_overrides(generation, generations, fixed), or none."""
        from ..registry import get_experiment

        schedule = getattr(get_experiment(self.config.experiment), "campaign_overrides", None)
        return dict(schedule(generation, self.config.generations, fixed)) if schedule is not None else {}

    # -- running ---------------------------------------------------------------------------------
    def run(self, *, workers: int = 1, backend: str = "local", address: str | None = None,
            progress: bool = False, stop_after: int | None = None,
            on_evaluation: Callable[[dict], None] | None = None,
            on_generation: Callable[[dict], None] | None = None) -> dict[str, Any]:
        """Run the remaining generations; ``stop_after`` evaluations (for tests) simulates a kill.
        ``on_generation`` gets each finished generation's history line (after it is written)."""
        self._on_generation = on_generation
        base_spec = self.config.spec()
        runner = make_backend(backend, base_spec, workers, address)
        bar = _bar(self.config.generations, self.optimizer.generation, self.config.experiment) if progress else None
        evaluated = 0
        try:
            while self.optimizer.generation < self.config.generations:
                t0 = time.perf_counter()
                extra = self._overrides(self.optimizer.generation, base_spec.fixed)
                runner.spec = replace(base_spec, fixed={**base_spec.fixed, **extra})
                x = self.optimizer.ask()
                candidates = [self.space.to_dict(row) for row in x]
                costs = np.full(len(candidates), np.nan)
                tasks = []
                for i, params in enumerate(candidates):
                    previous = self._done.get(_key(params, extra))
                    if previous is not None:  # finished before a kill, or a re-appearing candidate
                        costs[i] = previous
                    else:
                        tasks.append((i, params))
                fresh = 0
                for evaluation in runner.run(tasks):
                    costs[evaluation.index] = evaluation.cost
                    record = {"generation": self.optimizer.generation, **evaluation.to_json()}
                    _append(self.out_dir / "evaluations.jsonl", record)
                    self._done[_key(evaluation.params, extra)] = evaluation.cost
                    fresh += 1
                    evaluated += 1
                    if on_evaluation is not None:
                        on_evaluation(record)
                    if stop_after is not None and evaluated >= stop_after:
                        raise KeyboardInterrupt("stop_after reached")
                self.optimizer.tell(x, costs)
                self._end_generation(candidates, costs, fresh, time.perf_counter() - t0, bar)
        except BaseException:  # interrupted (a signal, stop_after): abandon running evaluations at once
            getattr(runner, "terminate", runner.close)()
            raise
        finally:
            if bar is not None:
                bar.close()
            runner.close()
        self.plot()
        return self.best()

    def _end_generation(self, candidates, costs, fresh, wall, bar) -> None:
        opt = self.optimizer
        ok = costs < FAILED_COST
        line = {
            "generation": opt.generation - 1,
            "candidates": candidates,
            "costs": [float(c) for c in costs],
            "best_cost": float(opt.best_cost),
            "best_params": self.space.to_dict(opt.best_x),
            "mean_cost": float(np.mean(costs[ok])) if ok.any() else None,
            "n_failed": int((~ok).sum()),
            "n_evaluated": int(fresh),
            "wall_s": wall,
            "evals_per_s": fresh / wall if wall > 0 else None,
        }
        _append(self.out_dir / "history.jsonl", line)
        # The checkpoint follows the history line: a resume replays exactly the generations it counts.
        tmp = self.out_dir / "checkpoint.json.tmp"
        tmp.write_text(json.dumps({"generations": opt.generation, "replay": "history.jsonl"}) + "\n")
        tmp.replace(self.out_dir / "checkpoint.json")
        self._write_best()
        if bar is not None:
            bar.set_postfix(best=f"{opt.best_cost:.4g}", mean=f"{line['mean_cost'] or float('nan'):.4g}",
                            evals_s=f"{line['evals_per_s'] or 0:.2f}")
            bar.update(1)
        if self._on_generation is not None:
            self._on_generation(line)

    def failure_summary(self) -> str:
        """How the evaluations failed: their statuses counted, and the first message."""
        records = _read_jsonl(self.out_dir / "evaluations.jsonl")
        failed = [r for r in records if r.get("cost", FAILED_COST) >= FAILED_COST]
        counts: dict[str, int] = {}
        for r in failed:
            counts[r.get("status", "?")] = counts.get(r.get("status", "?"), 0) + 1
        first = next((r.get("message") for r in failed if r.get("message")), "")
        told = ", ".join(f"{n} {status}" for status, n in sorted(counts.items())) or "no evaluations"
        return f"{told}; first: {first}" if first else told

    def _write_best(self) -> None:
        best = self.best()
        (self.out_dir / "best.json").write_text(json.dumps(best, indent=2) + "\n")

    def best(self) -> dict[str, Any]:
        opt = self.optimizer
        params = self.space.to_dict(opt.best_x) if opt.best_x is not None else {}
        return {"experiment": self.config.experiment, "cost_metric": self.config.cost_metric,
                "cost": float(opt.best_cost), "generation": opt.generation, "params": params}

    def plot(self) -> Path | None:
        history = _read_jsonl(self.out_dir / "history.jsonl")
        if not history:
            return None
        from ..plots import convergence_plot

        return convergence_plot(history, self.out_dir / "convergence.png", cost_metric=self.config.cost_metric,
                                title=f"{self.config.experiment}: {self.config.optimizer}, cost {self.config.cost_metric}")


def _append(path: Path, record: Mapping[str, Any]) -> None:
    with open(path, "a") as f:
        f.write(json.dumps(record) + "\n")
        f.flush()


def _read_jsonl(path: Path) -> list[dict]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:  # a line cut by a kill (repair_jsonl drops it before a resume)
            break
    return out


def repair_jsonl(path: Path) -> int:
    """Cut a JSONL file after its last complete, parseable line (a kill can leave half a line);
    returns how many bytes were dropped, and warns when any were."""
    if not path.exists():
        return 0
    data = path.read_bytes()
    keep = 0
    for line in data.splitlines(keepends=True):
        if not line.endswith(b"\n"):
            break
        try:
            json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            break
        keep += len(line)
    dropped = len(data) - keep
    if dropped:
        with open(path, "r+b") as f:
            f.truncate(keep)
        print(f"leg-testbench: warning: {path.name}: dropped {dropped} bytes after the last complete line "
              f"(cut by a kill)", file=sys.stderr)
    return dropped


def _checkpoint_generations(out_dir: Path) -> int | None:
    """Complete generations by checkpoint.json (None: none written yet; then history decides)."""
    path = out_dir / "checkpoint.json"
    if not path.exists():
        return None
    try:
        value = json.loads(path.read_text())["generations"]
        if not isinstance(value, int) or value < 0:
            raise ValueError(value)
        return value
    except (ValueError, KeyError, TypeError, UnicodeDecodeError):
        raise BadInput(f"--resume: {path} is not a checkpoint of this program") from None


def experiment_campaign_dir(path: str | Path, name: str) -> tuple[Path, bool]:
    """(directory, temporary) for an experiment that runs its own campaign (``--set campaign=DIR``):
    DIR, or, when empty, a temporary directory removed when the process exits (the experiment's
    plots() copies it into the run directory)."""
    import atexit
    import shutil
    import tempfile

    if path:
        root = Path(path)
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BadInput(f"--set campaign={root}: cannot write there ({exc.strerror})") from None
        return root, False
    root = Path(tempfile.mkdtemp(prefix=f"{name}-campaign-"))
    atexit.register(shutil.rmtree, root, True)
    return root, True


def copy_campaign(root: Path, temporary: bool, out_dir: Path) -> Path | None:
    """A temporary campaign directory joins the run directory as ``campaign/`` (and is removed)."""
    import shutil

    if not temporary or not Path(root).is_dir():
        return None
    shutil.copytree(root, out_dir / "campaign", dirs_exist_ok=True)
    shutil.rmtree(root, ignore_errors=True)
    return out_dir / "campaign"


def _bar(total: int, start: int, label: str):
    from tqdm import tqdm

    return tqdm(total=total, initial=start, desc=f"optimize {label}", unit="gen", file=sys.stderr, leave=False)
