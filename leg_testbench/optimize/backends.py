"""Where evaluations run: in this process, in a local process pool, or as Ray tasks.

A task is (index, candidate parameters); every backend returns :class:`Evaluation` records as
they complete. Workers keep a cache of compiled rigs (``prepare(..., rig_cache=...)``), so each
builds its MuJoCo model once and reuses it for every candidate that leaves the rig unchanged.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import subprocess
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from ..errors import BadInput, Interrupted
from .base import FAILED_COST
from .reaper import watch


@dataclass(frozen=True)
class EvaluationSpec:
    """What every evaluation of a campaign shares."""

    experiment: str
    fixed: Mapping[str, Any]  # --set overrides that are not optimised
    cost_metric: str
    seed: int = 0
    duration: float | None = None
    timeout: float | None = None  # wall-clock seconds per evaluation
    repeats: int = 1  # runs per candidate, seeds seed .. seed + repeats - 1; the cost is the worst


@dataclass
class Evaluation:
    index: int
    params: dict[str, float]
    cost: float
    status: str  # "ok", or why it failed: the run's status, "nan_cost", "error"
    message: str = ""
    wall_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {"index": self.index, "params": self.params, "cost": self.cost, "status": self.status,
                "message": self.message, "wall_s": self.wall_s}


_RIG_CACHE: dict = {}


def evaluate(spec: EvaluationSpec, index: int, params: Mapping[str, float]) -> Evaluation:
    """Run one candidate (``spec.repeats`` times, on consecutive seeds: the worst of them counts, so a
    candidate is not chosen for one lucky noise draw); any failure becomes FAILED_COST with the reason,
    never an exception."""
    t0 = time.perf_counter()
    worst: Evaluation | None = None
    for k in range(max(int(spec.repeats), 1)):
        one = _evaluate_once(spec, spec.seed + k, index, params)
        if worst is None or one.cost > worst.cost:
            worst = one
        if one.cost >= FAILED_COST:
            break
    worst.wall_s = time.perf_counter() - t0
    if spec.repeats > 1 and worst.cost < FAILED_COST:
        worst.message = f"worst of {spec.repeats} seeds; {worst.message}".rstrip("; ")
    return worst


def _evaluate_once(spec: EvaluationSpec, seed: int, index: int, params: Mapping[str, float]) -> Evaluation:
    from ..registry import get_experiment

    from ..experiment import prepare

    t0 = time.perf_counter()
    params = {k: float(v) for k, v in params.items()}
    try:
        experiment = get_experiment(spec.experiment)
        prepared = prepare(experiment, {**spec.fixed, **params}, seed, spec.duration, rig_cache=_RIG_CACHE)
        result = prepared.runner().run(prepared.params["duration_s"], prepared.setup.initial_qpos,
                                       wall_timeout=spec.timeout)
        _stop_if_interrupted(result)
        if result.status != "ok" and result.status not in experiment.scored_statuses:
            return Evaluation(index, params, FAILED_COST, result.status, result.message, time.perf_counter() - t0)
        baseline = None
        overrides = experiment.baseline(prepared.params)
        if overrides is not None and _needs_baseline(spec.cost_metric):
            other = prepare(experiment, {**spec.fixed, **params, **overrides}, seed, spec.duration,
                            rig_cache=_RIG_CACHE)
            baseline = other.runner().run(other.params["duration_s"], other.setup.initial_qpos,
                                          wall_timeout=spec.timeout)
            _stop_if_interrupted(baseline)
        metrics = prepared.metrics(result, baseline)
        cost = float(metrics[spec.cost_metric])
        if not math.isfinite(cost):
            return Evaluation(index, params, FAILED_COST, "nan_cost", f"{spec.cost_metric} = {cost}",
                              time.perf_counter() - t0)
        return Evaluation(index, params, cost, result.status, result.message, time.perf_counter() - t0)
    except Exception as exc:  # a crashing evaluation must not end the campaign
        last = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return Evaluation(index, params, FAILED_COST, "error", last, time.perf_counter() - t0)


def _stop_if_interrupted(result) -> None:
    """A run the user's signal stopped is the campaign's stop, not a failed candidate: the runner
    turns the signal into status ``interrupted`` (so a plain run keeps its partial trace); an
    evaluation in this process (``--workers 1``) raises it again, so the campaign ends resumable
    and the candidate is not scored as the worst."""
    if result.status == "interrupted":
        raise Interrupted(result.signum)


def _needs_baseline(metric: str) -> bool:
    # Baseline runs double an evaluation's cost; only metrics defined against them need one.
    return "reduction" in metric or "without" in metric


class SerialBackend:
    """Evaluations one after another in this process (``--workers 1``)."""

    workers = 1

    def __init__(self, spec: EvaluationSpec, task: Callable = evaluate):
        self.spec, self.task = spec, task

    def run(self, tasks: Sequence[tuple[int, Mapping[str, float]]]) -> Iterator[Evaluation]:
        for index, params in tasks:
            yield self.task(self.spec, index, params)

    def close(self) -> None:
        pass


class LocalBackend:
    """A process pool over this machine's cores; each worker keeps its compiled rigs.

    ``task(spec, index, params)`` is what a worker runs (an optimiser's evaluation by default;
    ``leg-testbench compare`` hands its own). A worker that dies (the OOM killer, a crash in
    compiled code) breaks the pool: the pool is replaced, the tasks that had not started go back in
    the queue, and each task that was running runs again alone; one whose worker dies again gets
    ``died(index, params)`` (the worst cost with status ``worker_died``). Which tasks were running is
    told by a marker file each task leaves as it starts. Workers end with their driver, however it ends (Linux: a parent-death
    signal; otherwise when the driver's pool shuts down)."""

    def __init__(self, spec: EvaluationSpec, workers: int, task: Callable = evaluate,
                 died: Callable[[int, Mapping[str, float]], Any] | None = None):
        self.spec, self.workers, self.task = spec, int(workers), task
        self.died = died or _died_evaluation
        # fork: workers start in milliseconds and inherit the imported modules.
        self._context = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")
        self.pool = self._new_pool()
        import tempfile

        self._started = tempfile.mkdtemp(prefix="leg-testbench-started-")

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=self.workers, mp_context=self._context, initializer=_worker_signals)

    def run(self, tasks: Sequence[tuple[int, Mapping[str, float]]]) -> Iterator[Any]:
        queue = list(tasks)
        suspects: list[tuple[int, Mapping[str, float]]] = []  # running when a worker died
        while queue or suspects:
            # a suspect runs alone, so that a second death is its own; the rest run in parallel
            batch = [suspects.pop(0)] if suspects else queue
            alone = batch is not queue
            if not alone:
                queue = []
            for marker in os.listdir(self._started):
                os.unlink(os.path.join(self._started, marker))
            futures = {self.pool.submit(_tracked, self.task, self._started, self.spec, index, params): (index, params)
                       for index, params in batch}
            broken = []
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken.append(futures[future])
                        continue
                    yield result
            if not broken:
                continue
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = self._new_pool()
            if alone:
                index, params = broken[0]
                yield self.died(index, params)
                continue
            running = set(os.listdir(self._started))
            for index, params in sorted(broken, key=lambda t: t[0]):
                # queued behind the dead worker, it never started: back in the queue
                (suspects if f"{index}" in running else queue).append((index, params))

    def close(self) -> None:
        import shutil

        self.pool.shutdown(cancel_futures=True)
        shutil.rmtree(self._started, ignore_errors=True)

    def terminate(self) -> None:
        """Stop now (the driver was interrupted): the running evaluations are abandoned."""
        for process in list(getattr(self.pool, "_processes", {}).values()):
            process.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)


def _tracked(task: Callable, started: str, spec, index: int, params):
    """Run a task in a worker, leaving a marker that it started (a dead worker's pool cannot tell)."""
    open(os.path.join(started, f"{index}"), "w").close()
    return task(spec, index, params)


def _died_evaluation(index: int, params: Mapping[str, float]) -> Evaluation:
    return Evaluation(index, {k: float(v) for k, v in params.items()}, FAILED_COST, "worker_died",
                      "the worker process died during this evaluation (twice)")


def _worker_signals() -> None:
    """A forked worker keeps the driver's handlers: give SIGTERM back its default (the driver ends its
    workers) and ignore SIGINT (Ctrl-C reaches the whole process group; the driver stops the pool)."""
    import signal

    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):  # end with the driver even when it is SIGKILLed
        try:
            import ctypes

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
            if os.getppid() == 1:  # the driver died before prctl took effect
                os._exit(1)
        except OSError:
            pass


def require_ray():
    """The ray module, or bad input saying how to install it."""
    try:
        import ray
    except ImportError:
        raise BadInput("--backend ray needs Ray: pip install \"leg-testbench[ray]\" "
                       "(or pip install \".[ray]\" in a checkout)") from None
    return ray


class RayBackend:
    """The same evaluations as Ray tasks on a Ray cluster (``address``) or a local Ray."""

    def __init__(self, spec: EvaluationSpec, workers: int, address: str | None = None):
        ray = require_ray()
        self.ray, self.spec, self.workers = ray, spec, int(workers)
        self._started = False
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                      "logging_level": "ERROR", "configure_logging": True}
            if address:
                kwargs["address"] = address
            else:
                kwargs["num_cpus"] = self.workers
            # Workers import the project from where the driver runs.
            kwargs["runtime_env"] = {"env_vars": {"PYTHONPATH": os.pathsep.join(_project_paths())}}
            ray.init(**kwargs)
            self._started = True
        # a local Ray's head processes are the driver's children: a reaper ends them with the
        # driver, also when a SIGKILL leaves no time for ray.shutdown()
        self._reaper = watch(_local_ray_processes(ray)) if self._started and not address else None
        self._task = ray.remote(num_cpus=1)(evaluate)

    def run(self, tasks: Sequence[tuple[int, Mapping[str, float]]]) -> Iterator[Evaluation]:
        spec_ref = self.ray.put(self.spec)
        pending = [self._task.remote(spec_ref, index, params) for index, params in tasks]
        while pending:
            done, pending = self.ray.wait(pending, num_returns=1)
            for ref in done:
                yield self.ray.get(ref)

    def close(self) -> None:
        if self._started:
            self.ray.shutdown()
        if self._reaper is not None:
            self._reaper.stdin.close()  # nothing left for it to end, normally: it exits
            try:
                self._reaper.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._reaper.kill()
            self._reaper = None


def _local_ray_processes(ray) -> list[int]:
    """PIDs of the Ray head processes this driver started (Ray's private node record; [] if absent)."""
    try:
        node = ray._private.worker._global_node
        return [info.process.pid for infos in node.all_processes.values() for info in infos]
    except Exception:  # noqa: BLE001 - a Ray version without it: no reaper, ray.shutdown() as before
        return []


def _project_paths() -> list[str]:
    import leg_testbench

    # the folder that holds the leg_testbench package (a source checkout or site-packages)
    return [os.path.dirname(os.path.dirname(os.path.abspath(leg_testbench.__file__)))]


def make_backend(kind: str, spec: EvaluationSpec, workers: int, address: str | None = None):
    if workers < 1:
        raise BadInput(f"--workers must be at least 1, got {workers}")
    if kind == "local":
        return SerialBackend(spec) if workers == 1 else LocalBackend(spec, workers)
    if kind == "ray":
        return RayBackend(spec, workers, address)
    raise BadInput(f"unknown backend {kind!r}; backends: local, ray")
