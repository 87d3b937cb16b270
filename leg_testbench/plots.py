"""PNG plots for run directories (matplotlib, headless)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np


def _figure(rows: int, cols: int, size: tuple[float, float]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, *plt.subplots(rows, cols, figsize=size, squeeze=False, constrained_layout=True)


def tracking_plot(t: np.ndarray, angles: Mapping[str, tuple[np.ndarray, np.ndarray]],
                  torques: Mapping[str, np.ndarray], path: Path, *, title: str = "",
                  marker_time: float | None = None, marker_label: str = "") -> Path:
    """Per joint: measured vs reference, tracking error, and the commanded torque."""
    plt, fig, axes = _figure(3, len(angles), (5.0 * len(angles), 8.0))
    for col, (label, (measured, reference)) in enumerate(angles.items()):
        ax_q, ax_e, ax_tau = axes[0, col], axes[1, col], axes[2, col]
        ax_q.plot(t, reference, "--", color="0.55", label="reference")
        ax_q.plot(t, measured, color="k", lw=1.0, label="measured")
        ax_q.set_ylabel(label)
        ax_q.legend(loc="upper right", fontsize=8)
        ax_e.plot(t, measured - reference, color="tab:red", lw=0.8)
        ax_e.set_ylabel("error [deg]")
        torque_label, torque = list(torques.items())[col]
        ax_tau.plot(t, torque, color="tab:blue", lw=0.8)
        ax_tau.set_ylabel(torque_label)
        ax_tau.set_xlabel("time [s]")
        for ax in (ax_q, ax_e, ax_tau):
            ax.grid(alpha=0.3)
            if marker_time is not None:
                ax.axvline(marker_time, color="0.6", lw=1.0)
        if marker_time is not None:
            ax_e.annotate(marker_label, (marker_time, 1.0), xycoords=("data", "axes fraction"),
                          xytext=(4, -12), textcoords="offset points", fontsize=8, color="0.4")
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def convergence_plot(history: list[dict], path: Path, *, title: str = "") -> Path:
    """Population costs (dots) and best so far (line) per generation, log scale when positive."""
    from .optimize.base import FAILED_COST

    plt, fig, axes = _figure(1, 1, (7.0, 4.2))
    ax = axes[0, 0]
    for line in history:
        costs = np.array(line["costs"], dtype=float)
        ok = costs < FAILED_COST
        ax.plot(np.full(ok.sum(), line["generation"]), costs[ok], ".", color="0.65", ms=4)
        if (~ok).any():
            ax.plot([line["generation"]], [np.nan], "x", color="tab:red")
    gens = [line["generation"] for line in history]
    best = [line["best_cost"] for line in history]
    ax.plot(gens, best, "-o", color="tab:blue", ms=4, label="best so far")
    positive = [c for line in history for c in line["costs"] if 0 < c < FAILED_COST]
    if positive and min(positive) > 0 and all(b > 0 for b in best):
        ax.set_yscale("log")
    ax.set_xlabel("generation")
    ax.set_ylabel("cost")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
