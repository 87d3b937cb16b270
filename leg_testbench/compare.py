"""``leg-testbench compare``: several controllers on the same seeds, side by side.

Every controller set runs on seeds 0..N-1 (in parallel through the optimiser's local backend).
Walking rigs are chaotic, so one trajectory proves little: the summary gives each metric's mean,
standard deviation and count over the seeds that finished. Writes ``compare.json``
(``{"runs": [{controller, seed, status, metrics}], "summary": {metric: {controller: {mean, sd,
n}}}}``), ``compare.png`` (the main signals of seed 0 per controller; each main metric as a strip
plot over seeds) and returns the stdout table.
"""

from __future__ import annotations

import json
import math
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import controller_spec
from .errors import BadInput

MAX_POINTS = 2000  # per overlaid signal


@dataclass(frozen=True)
class CompareSpec:
    experiment: str
    overrides: Mapping[str, Any]
    duration: float | None
    signals: tuple[str, ...]  # trace columns returned with seed 0's run


def _one(spec: CompareSpec, index: int, task: tuple[str, dict[str, str], int]) -> dict[str, Any]:
    """One run; never raises (a failure is a run with its status and message)."""
    from .experiment import run_experiment
    from .registry import get_experiment

    label, assignments, seed = task
    t0 = time.perf_counter()
    record: dict[str, Any] = {"index": index, "controller": label, "seed": seed}
    try:
        summary = run_experiment(get_experiment(spec.experiment), out_dir=None, overrides=dict(spec.overrides),
                                 seed=seed, duration=spec.duration, controllers=assignments, keep_result=True)
    except Exception as exc:  # noqa: BLE001 - one bad run must not end the comparison
        record.update(status="error", message=traceback.format_exception_only(type(exc), exc)[-1].strip(), metrics={})
        return record
    result = summary.pop("result")
    record.update(status=summary["status"], message=summary.get("message", ""), metrics=summary["metrics"],
                  wall_s=time.perf_counter() - t0)
    if seed == 0 and result.trace.t.size:
        step = max(1, result.trace.t.size // MAX_POINTS)
        record["signals"] = {"time": result.trace.t[::step].tolist()}
        # the experiment's main signals, or the first two true joint angles
        names = spec.signals or tuple(n for n in result.trace.names if n.startswith("true/"))[:2]
        for name in names:
            if name in result.trace:
                record["signals"][name] = result.trace[name][::step].tolist()
    return record


def _died(index: int, task: tuple[str, dict[str, str], int]) -> dict[str, Any]:
    label, _, seed = task
    return {"index": index, "controller": label, "seed": seed, "status": "worker_died",
            "message": "the worker process died during this run (twice)", "metrics": {}}


def _numeric(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def summarise(runs: Sequence[Mapping[str, Any]], labels: Sequence[str]) -> dict[str, dict[str, dict[str, float]]]:
    """metric -> controller -> {mean, sd, n} over the runs that gave the metric a number."""
    metrics: list[str] = []
    for r in runs:
        for k, v in r["metrics"].items():
            if _numeric(v) and k not in metrics:
                metrics.append(k)
    out: dict[str, dict[str, dict[str, float]]] = {}
    for metric in metrics:
        out[metric] = {}
        for label in labels:
            values = [float(r["metrics"][metric]) for r in runs
                      if r["controller"] == label and _numeric(r["metrics"].get(metric))]
            n = len(values)
            out[metric][label] = {"mean": float(np.mean(values)) if n else None,
                                  "sd": float(np.std(values, ddof=1)) if n > 1 else (0.0 if n else None), "n": n}
    return out


def _table(summary: Mapping[str, Any], runs: Sequence[Mapping[str, Any]], labels: Sequence[str],
           metrics: Sequence[str]) -> str:
    width = max(12, *(len(m) for m in metrics)) if metrics else 12
    cols = [max(18, len(label)) for label in labels]
    lines = [" " * width + "  " + "  ".join(f"{label:>{w}}" for label, w in zip(labels, cols))]
    statuses = []
    for label in labels:
        mine = [r for r in runs if r["controller"] == label]
        statuses.append(f"{sum(r['status'] == 'ok' for r in mine)}/{len(mine)} ok")
    lines.append(f"{'runs':<{width}}  " + "  ".join(f"{s:>{w}}" for s, w in zip(statuses, cols)))
    for metric in metrics:
        cells = []
        for label, w in zip(labels, cols):
            stat = summary.get(metric, {}).get(label)
            cells.append(f"{'-':>{w}}" if not stat or stat["mean"] is None
                         else f"{stat['mean']:.4g} ± {stat['sd']:.2g} (n={stat['n']})".rjust(w))
        lines.append(f"{metric:<{width}}  " + "  ".join(cells))
    return "\n".join(lines)


def chosen_metrics(experiment, summary: Mapping[str, Any]) -> list[str]:
    """The metrics compare shows first: the experiment's main ones, or its cost metric and the next few."""
    named = [m for m in (experiment.main_metrics or ()) if m in summary]
    if named:
        return named
    first = [experiment.cost_metric] if experiment.cost_metric in summary else []
    return first + [m for m in summary if m not in first][: 6 - len(first)]


def compare(experiment_name: str, controllers: Sequence[str], *, seeds: int = 5, workers: int = 1,
            overrides: Mapping[str, Any] | None = None, duration: float | None = None,
            out_dir: Path | None = None, progress: bool = False) -> dict[str, Any]:
    """Run every controller set on seeds 0..seeds-1; returns the report (also compare.json)."""
    from .api import main_slot_name
    from .experiment import check_duration
    from .optimize.backends import LocalBackend, SerialBackend
    from .registry import get_experiment

    experiment = get_experiment(experiment_name)
    if len(controllers) < 1:
        raise BadInput("compare needs at least one --controller (e.g. --controller default --controller my.py:Mine)")
    if seeds < 1:
        raise BadInput(f"--seeds must be at least 1, got {seeds}")
    if workers < 1:
        raise BadInput(f"--workers must be at least 1, got {workers}")
    check_duration(duration)
    if len(set(controllers)) != len(controllers):
        raise BadInput("compare: the same --controller is given twice")
    main = main_slot_name(experiment)
    sets = []
    for label in controllers:
        assignments = controller_spec.parse_assignments([label], main)
        for spec in assignments.values():
            if spec != controller_spec.DEFAULT:
                controller_spec.load(spec)  # bad input now, not in every worker
        sets.append((label, assignments))
    # a bad --set is also bad input before any run starts
    from .experiment import split_overrides
    from .registry import get_rig

    split_overrides(experiment, get_rig(experiment.rig), dict(overrides or {}))
    spec = CompareSpec(experiment.name, dict(overrides or {}), duration, tuple(experiment.main_signals))
    tasks = [(i, (label, assignments, seed)) for i, ((label, assignments), seed)
             in enumerate((s, k) for s in sets for k in range(seeds))]
    backend = SerialBackend(spec, task=_one) if workers == 1 else LocalBackend(spec, workers, task=_one, died=_died)
    runs: list[dict[str, Any]] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), desc=f"compare {experiment.name}", unit="run", leave=False)
    try:
        for record in backend.run(tasks):
            runs.append(record)
            if bar is not None:
                bar.update(1)
    finally:
        backend.close()
        if bar is not None:
            bar.close()
    runs.sort(key=lambda r: r["index"])
    labels = [label for label, _ in sets]
    summary = summarise(runs, labels)
    metrics = chosen_metrics(experiment, summary)
    table = _table(summary, runs, labels, metrics)
    report = {
        "experiment": experiment.name, "seeds": list(range(seeds)), "controllers": labels,
        "overrides": dict(overrides or {}), "duration_s": duration,
        "runs": [{k: r[k] for k in ("controller", "seed", "status", "message", "metrics") if k in r} for r in runs],
        "summary": summary, "main_metrics": metrics,
    }
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "compare.json").write_text(json.dumps(report, indent=2, default=str) + "\n")
        (out_dir / "compare.txt").write_text(table + "\n")
        compare_plot(runs, labels, metrics, experiment.name, out_dir / "compare.png")
    return {**report, "table": table}


def compare_plot(runs: Sequence[Mapping[str, Any]], labels: Sequence[str], metrics: Sequence[str],
                 title: str, path: Path) -> Path:
    """Seed 0's main signals overlaid per controller (top), each main metric over seeds (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    signal_names: list[str] = []
    for r in runs:
        for name in r.get("signals", {}):
            if name != "time" and name not in signal_names:
                signal_names.append(name)
    n_top, n_bottom = len(signal_names), len(metrics)
    cols = 3
    rows_bottom = max(1, math.ceil(n_bottom / cols)) if n_bottom else 0
    rows = n_top + rows_bottom
    fig = plt.figure(figsize=(11, 2.3 * max(rows, 1) + 0.8))
    grid = fig.add_gridspec(max(rows, 1), cols)
    colours = {label: f"C{k}" for k, label in enumerate(labels)}
    for i, name in enumerate(signal_names):
        ax = fig.add_subplot(grid[i, :])
        for r in runs:
            sig = r.get("signals", {})
            if name in sig:
                ax.plot(sig["time"], sig[name], color=colours[r["controller"]], lw=1.0, label=r["controller"])
        ax.set_ylabel(name, fontsize=8)
        ax.grid(alpha=0.3)
        if i == 0:
            ax.set_title(f"{title}: seed 0")
            ax.legend(fontsize=8, loc="upper right")
        if i == n_top - 1:
            ax.set_xlabel("time [s]")
    for j, metric in enumerate(metrics):
        ax = fig.add_subplot(grid[n_top + j // cols, j % cols])
        for k, label in enumerate(labels):
            values = [r["metrics"].get(metric) for r in runs if r["controller"] == label]
            values = [float(v) for v in values if _numeric(v)]
            jitter = np.linspace(-0.15, 0.15, len(values)) if len(values) > 1 else np.zeros(len(values))
            ax.scatter(k + jitter, values, s=18, color=colours[label], alpha=0.8)
            if values:
                ax.hlines(np.mean(values), k - 0.3, k + 0.3, color="k", lw=1.5)
        ax.set_xticks(range(len(labels)), [_short(label) for label in labels], fontsize=7)
        ax.set_xlim(-0.6, len(labels) - 0.4)
        ax.set_title(metric, fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _short(label: str, width: int = 22) -> str:
    return label if len(label) <= width else "…" + label[-(width - 1):]
