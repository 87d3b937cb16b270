"""``running-foot-shoe-test``: the robotic foot runs on the instrumented treadmill in the shoe under test.

Protocol (seed 000 §1-2): belt at ``treadmill_speed_kmh`` (rig parameter; default 12.6 km/h = 3.5 m/s,
the seed's wear-trial speed; the seed's running range is 8-12 km/h). The shank mechanism follows the
running gait of :class:`experiments.running_foot.gait.RunningGait`: in stance the foot rolls on the
belt *with* the belt (heel, flat, then about the MTPJ), so the sole does not slide on the belt; the
load axis ``shank_z`` (a spring of the runner's leg stiffness) is lowered by the spring-mass force
profile of the loaded body mass; that lowered reference is the body's path, continuous in velocity
through touchdown, so the foot lands at the leg's compression rate (``load_axis_velocity = body``, the
default; ``reference`` and ``path`` are the pre-issue-17 variants; model card, issue 17). The ankle and the MTPJ follow their running-gait angles through the
Bowden cables under the adaptive law (``law = nussbaum``, the defaults of ``running-foot-cable``; its
module docstring documents their choice) or the PID.

Controller slot ``foot`` (the shipped :class:`leg_testbench.controllers.running_foot.RunningFootController`):
reads the joint encoders ``ankle_angle``, ``ankle_velocity``, ``mtpj_angle``, ``mtpj_velocity`` and the
protocol's inputs ``reference/<axis>``, ``reference/<axis>_velocity`` (axes ankle, mtpj, shank_pitch,
shank_x, shank_z: :class:`experiments.running_foot.gait.GaitReference`, played on the clock); writes
``shank_x``, ``shank_z``, ``shank_pitch``, ``ankle_drive``, ``mtpj_drive``. The treadmill belt is the plant's.

Measurements
------------
* Vertical GRF: the load through the midsole columns (sum of the pads' spring-damper forces),
  ``probes/sole_load``; the pads are the only parts that touch the belt, and their inertia is small,
  so this is the vertical GRF up to the pads' own m·a. (The plate reading is not sampled: in the
  control callback it mixes the previous step's constraint forces with the present state.)
* Plantar pressure: :class:`leg_testbench.pressure.SolePressure` on the 36 pads, ``probes/pressure/*``
  and ``probes/region/*`` (region mean).
* ``probes/load_force_reference``: the stance force profile the load axis' reference assumes [N].

Metrics (mean over the analysed steps: every stance that starts after ``settle_s`` and ends before
the run does; body weight BW = ``loaded_mass_kg`` g):

* ``peak_vertical_grf_bw``: the stance's maximum Fz;
* ``impact_peak_bw``: the first local maximum of Fz (5 ms moving average) within ``impact_window_s``
  of touchdown, or the window's maximum if Fz rises monotonically through it;
* ``loading_rate_bw_per_s``: average vertical loading rate, (Fz(80 %) - Fz(20 %)) / Δt between 20 %
  and 80 % of the impact peak on the rising edge (the usual VALR definition);
* ``contact_time_s``: time Fz stays above ``contact_threshold_n``;
* ``peak_pressure_<region>_kpa``: the highest pad pressure in the region over the analysed steps;
* ``ankle_rms_error_deg``, ``mtpj_rms_error_deg``: joint tracking (true angle - reference) from
  ``settle_s`` on (the input ``reference/<joint>``); ``steps_analysed``;
* ``mtpj_rms_error_early_deg`` (2-4 s) and ``mtpj_rms_error_late_deg`` (the run's last 2 s): the MTPJ
  error early and late in the run, to show whether the adaptive law drifts (NaN when the run is shorter
  than 4 s, resp. 6 s, so that the two windows do not overlap).

Plot ``shoe_pressure.png``: vertical GRF [BW], per-region pressure over time, and the sole's pressure
map at the impact peak and at the peak GRF of the last analysed step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numba import njit

from leg_testbench.controllers.running_foot import PARAMS as CONTROL_PARAMS, RunningFootController
from leg_testbench.experiment import (DurationNeed, Experiment, RunContext, Setup, initial_perturbation_param,
                                      perturbed)
from leg_testbench.pressure import SolePressure
from leg_testbench.rig import Param, Rig
from leg_testbench.sim import RunResult

from .gait import (CONTACT_FRACTION, FOOT_SLOT, REFERENCE_INPUTS, STRIDE_S, GaitReference, LoadForceReference,
                   RunningGait)
from .rig import PAD_AREA, REGIONS, pad_names, shoe

JOINTS = ("ankle", "mtpj")
EARLY_WINDOW_S = (2.0, 4.0)  # mtpj_rms_error_early_deg (issue 17)
LATE_WINDOW_S = 2.0  # mtpj_rms_error_late_deg: the run's last 2 s


class SoleLoad:
    """Probe: the vertical load through the midsole columns (sum of the pads' spring-damper forces) [N],
    as read by the :class:`SolePressure` probe at the same tick (list it after that probe).

    Not the treadmill plate: in the control callback the plate's force sensor holds the previous
    step's constraint forces while the tare uses the present state (it read -1 BW in swing); a
    plate reading belongs after mj_step (engine change, see the model card)."""

    names = ("sole_load",)

    def __init__(self, sole: SolePressure):
        self.sole = sole

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        out[0] = self.sole.load

    def compiled(self, model, data, start: int, stop: int):
        from leg_testbench.compiled import Call

        return (Call(_last_of, (start, self.sole._reduced)),)


@njit(cache=True)
def _last_of(t, row, start, values):
    """SoleLoad.read: the sole's total load, the last of its reduced values."""
    row[start] = values[values.shape[0] - 1]


def stances(t: np.ndarray, fz: np.ndarray, threshold: float, stride: float, contact: float,
            hold: float = 0.01) -> list[tuple[int, int]]:
    """(first, last) sample indices of the contact in each planned stance window [kT - 30 ms, kT + T_c + 60 ms]
    (Fz above threshold; a brief lift-off inside the window does not split the step). Complete windows only.
    Touchdown is the first sample from which Fz stays above the threshold for ``hold`` seconds: a toe or
    heel grazing the belt for a few ms before the strike is not the start of the stance."""
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    n_hold = max(1, int(round(hold / dt)))
    above = fz > threshold
    # held[i]: Fz above threshold on all of [i, i + n_hold)
    run = np.convolve(above.astype(np.int32), np.ones(n_hold, dtype=np.int32), mode="full")[n_hold - 1:]
    held = run == n_hold
    out = []
    k = 0
    while (k * stride + contact + 0.06) <= t[-1]:
        window = (t >= k * stride - 0.03) & (t < k * stride + contact + 0.06)
        start = np.flatnonzero(window & held)
        if start.size:
            w = np.flatnonzero(window & above)
            out.append((int(start[0]), int(w[-1])))
        k += 1
    return out


def step_metrics(t: np.ndarray, fz: np.ndarray, s: int, e: int, bw: float, window: float) -> dict[str, float]:
    """Impact peak, loading rate, peak and contact time of one stance [s, e] (fz in N)."""
    dt = float(t[1] - t[0])
    k = max(1, int(round(0.005 / dt)))
    f = fz[s:e + 1]
    smooth = np.convolve(f, np.ones(k) / k, mode="same")
    n_win = min(len(f), max(3, int(round(window / dt))))
    w = smooth[:n_win]
    peaks = [i for i in range(1, n_win - 1) if w[i] >= w[i - 1] and w[i] > w[i + 1]]
    i_imp = peaks[0] if peaks else int(np.argmax(w))
    impact = float(w[i_imp])
    rise = smooth[:i_imp + 1]
    i20 = int(np.argmax(rise >= 0.2 * impact))
    i80 = int(np.argmax(rise >= 0.8 * impact))
    rate = (rise[i80] - rise[i20]) / ((i80 - i20) * dt) if i80 > i20 else (rise[i80] - rise[max(i80 - 1, 0)]) / dt
    return {"peak": float(np.max(f)) / bw, "impact": impact / bw, "rate": float(rate) / bw,
            "contact": float(t[e] - t[s]) + dt, "t_impact": float(t[s + i_imp]), "t_peak": float(t[s + int(np.argmax(f))])}


class RunningFootShoeTest(Experiment):
    name = "running-foot-shoe-test"
    rig = "running_foot"
    controller = "nussbaum (ankle, MTPJ through the cables) + shank servos"
    description = "The foot runs on the treadmill in the shoe under test: GRF, loading rate, plantar pressure"
    duration = 6.0  # the drift metrics' two windows (2-4 s and the last 2 s) need 6 s
    min_duration = 6.0  # duration_needs()
    slots = (FOOT_SLOT,)
    inputs = REFERENCE_INPUTS
    main_signals = ("probes/sole_load", "true/ankle", "true/mtpj")
    main_metrics = ("impact_peak_bw", "loading_rate_bw_per_s", "peak_vertical_grf_bw", "ankle_rms_error_deg",
                    "mtpj_rms_error_deg", "mtpj_rms_error_early_deg", "mtpj_rms_error_late_deg")
    params = CONTROL_PARAMS + (
        Param("settle_s", 0.6, "s", "steps starting before this are not analysed (first touchdown transient)", 0.0, 1e3),
        Param("contact_threshold_n", 20.0, "N", "vertical GRF above which the foot is in contact", 1.0, 1e3),
        Param("impact_window_s", 0.06, "s", "window after touchdown in which the impact peak is sought", 0.005, 0.2),
        Param("load_axis_velocity", "body", "", "load axis: 'body' its reference z - F/k is the body's path, C1 "
              "through touchdown (the foot lands at the leg's compression rate, 1.2 m/s); 'reference' the "
              "pre-issue-17 swing (lands at 0.5 m/s, the reference's velocity steps: + b F'/k = 0.69 BW); 'path' "
              "that swing with the kinematic path's velocity (applies F; issue 17, model card)",
              choices=("body", "reference", "path")),
        initial_perturbation_param("the five axes' start values; the rig has no noise, so this is what makes "
                                   "seeds differ", 0.01),
    )

    def duration_needs(self, p: Mapping[str, Any]) -> tuple[DurationNeed, ...]:
        lo, hi = EARLY_WINDOW_S
        return (DurationNeed(hi, ("mtpj_rms_error_early_deg",), f"its window is {lo:g}-{hi:g} s"),
                DurationNeed(hi + LATE_WINDOW_S, ("mtpj_rms_error_late_deg",),
                             f"its window, the last {LATE_WINDOW_S:g} s, must start after the early one ends at {hi:g} s"))

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        rp = rig.params
        gait = RunningGait(rp["treadmill_speed_kmh"] / 3.6, shoe(rp)["shoe_thickness_m"], rp["loaded_mass_kg"],
                           rp["leg_stiffness_n_per_m"], load_axis_velocity=p["load_axis_velocity"])
        sole = SolePressure(rig.model, {r: pad_names(rig.model, r) for r in REGIONS}, PAD_AREA)
        k0 = gait.n - 1  # start at the end of swing, just before touchdown
        q0 = gait.q[k0]
        initial = {"shank_pitch": float(q0[2]), "shank_x": float(q0[3]), "shank_z": float(q0[4]),
                   "ankle": float(q0[0]), "mtpj": float(q0[1])}
        initial = perturbed(initial, p["initial_perturbation"], seed)
        return Setup(controllers={FOOT_SLOT.name: RunningFootController.from_context}, inputs=(GaitReference(gait),),
                     initial_qpos=initial, probes=(sole, SoleLoad(sole), LoadForceReference(gait)))

    def metrics(self, run: RunContext) -> dict[str, Any]:
        result, rig, p, baseline = run.result, run.rig, run.params, run.baseline
        tr = result.trace
        t = tr.t
        bw = rig.constants["body_weight_n"]
        fz = tr["probes/sole_load"]
        steps = [(s, e) for s, e in stances(t, fz, p["contact_threshold_n"], STRIDE_S, CONTACT_FRACTION * STRIDE_S) if t[s] >= p["settle_s"]]
        per = [step_metrics(t, fz, s, e, bw, p["impact_window_s"]) for s, e in steps]
        mean = (lambda key: float(np.mean([x[key] for x in per]))) if per else (lambda key: math.nan)
        m: dict[str, Any] = {
            "peak_vertical_grf_bw": mean("peak"), "impact_peak_bw": mean("impact"),
            "loading_rate_bw_per_s": mean("rate"), "contact_time_s": mean("contact"), "steps_analysed": len(per),
        }
        window = np.zeros_like(t, dtype=bool)
        for s, e in steps:
            window[s:e + 1] = True
        for region in REGIONS:
            cols = [f"probes/pressure/{pad}" for pad in pad_names(rig.model, region)]
            peak = max(float(np.max(tr[c][window])) for c in cols) if window.any() else math.nan
            m[f"peak_pressure_{region}_kpa"] = peak / 1e3
        w = t >= p["settle_s"]
        for joint in JOINTS:
            err = tr[f"true/{joint}"][w] - tr[f"reference/{joint}"][w]
            m[f"{joint}_rms_error_deg"] = float(np.degrees(np.sqrt(np.mean(err ** 2)))) if err.size else math.nan
        # MTPJ error early (2-4 s) and late (the last 2 s; only when that window starts at or after 4 s): a
        # law that integrates an error the ground holds shows a late RMS above the early one
        dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
        t_end = float(t[-1]) + dt if len(t) else 0.0  # the run's end (the last sample covers one period)
        err = tr["true/mtpj"] - tr["reference/mtpj"]

        def rms(lo: float, hi: float) -> float:
            w = (t >= lo - 1e-9) & (t < hi - 1e-9)
            return float(np.degrees(np.sqrt(np.mean(err[w] ** 2)))) if w.any() else math.nan

        lo, hi = EARLY_WINDOW_S
        m["mtpj_rms_error_early_deg"] = rms(lo, hi) if t_end >= hi - 1e-9 else math.nan
        late = t_end - LATE_WINDOW_S
        m["mtpj_rms_error_late_deg"] = rms(late, t_end) if late >= hi - 1e-9 else math.nan
        m["belt_speed_mps"] = rig.params["treadmill_speed_kmh"] / 3.6
        return m

    def plots(self, run: RunContext, out_dir: Path) -> list[Path]:
        result, rig, p = run.result, run.rig, run.params
        from leg_testbench.plots import _figure

        tr = result.trace
        t = tr.t
        bw = rig.constants["body_weight_n"]
        fz = tr["probes/sole_load"]
        steps = [(s, e) for s, e in stances(t, fz, p["contact_threshold_n"], STRIDE_S, CONTACT_FRACTION * STRIDE_S) if t[s] >= p["settle_s"]]
        plt, fig, axes = _figure(2, 3, (15.0, 8.0))
        ax_f = axes[0, 0]
        ax_f.plot(t, fz / bw, color="k", lw=1.0, label="midsole load (sum of pad forces)")
        for k, (s, e) in enumerate(steps):
            x = step_metrics(t, fz, s, e, bw, p["impact_window_s"])
            ax_f.plot(x["t_impact"], x["impact"], "v", color="tab:red", label="impact peak" if k == 0 else None)
            ax_f.plot(x["t_peak"], x["peak"], "^", color="tab:blue", label="active (peak) GRF" if k == 0 else None)
        ax_f.set_ylabel("vertical GRF [BW]")
        ax_f.set_xlabel("time [s]")
        ax_f.legend(fontsize=8)
        ax_z = axes[1, 0]
        if steps:
            s, e = steps[-1]
            tt = (t[s:e + 1] - t[s]) * 1e3
            ax_z.plot(tt, fz[s:e + 1] / bw, color="k")
            ax_z.set_title("last analysed stance", fontsize=9)
        ax_z.set_xlabel("time from touchdown [ms]")
        ax_z.set_ylabel("vertical GRF [BW]")
        ax_r = axes[0, 1]
        for region in REGIONS:
            ax_r.plot(t, tr[f"probes/region/{region}"] / 1e3, lw=0.9, label=region)
        ax_r.set_ylabel("region mean pressure [kPa]")
        ax_r.set_xlabel("time [s]")
        ax_r.legend(fontsize=8)
        ax_j = axes[1, 1]
        for joint, colour in zip(JOINTS, ("tab:blue", "tab:green")):
            ax_j.plot(t, np.degrees(tr[f"reference/{joint}"]), "--", color=colour, lw=0.8)
            ax_j.plot(t, np.degrees(tr[f"true/{joint}"]), color=colour, lw=0.9, label=f"{joint} measured")
        ax_j.plot([], [], "--", color="0.4", lw=0.8, label="reference (dashed, same colour)")
        ax_j.set_ylabel("joint angle [deg]")
        ax_j.set_xlabel("time [s]")
        ax_j.legend(fontsize=8)
        # sole maps: pad positions in the foot's frame (toes at their rest pose)
        model = rig.model
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        foot = rig.body_id("foot")
        pads = pad_names(model)
        rot = data.xmat[foot].reshape(3, 3)
        xy = np.array([(rot.T @ (data.xpos[rig.body_id(n)] - data.xpos[foot]))[:2] for n in pads])
        cols = [tr.names.index(f"probes/pressure/{n}") for n in pads]
        if steps:
            s, e = steps[-1]
            x = step_metrics(t, fz, s, e, bw, p["impact_window_s"])
            moments = (("impact peak", x["t_impact"]), ("peak GRF", x["t_peak"]))
        else:
            moments = (("peak GRF", float(t[int(np.argmax(fz))])),)
        vmax = max(1.0, float(np.max(tr.values[:, cols])) / 1e3) if len(t) else 1.0
        for k, (label, when) in enumerate(moments):
            ax = axes[k, 2] if len(moments) > 1 else axes[0, 2]
            i = int(np.argmin(np.abs(t - when)))
            sc = ax.scatter(xy[:, 0] * 100, xy[:, 1] * 100, c=tr.values[i, cols] / 1e3, cmap="inferno", vmin=0,
                            vmax=vmax, marker="s", s=420)
            ax.set_aspect("equal")
            ax.set_xlim(-8, 21)
            ax.set_ylim(-5, 5)
            ax.set_xlabel("x along the foot [cm] (heel left, toes right)")
            ax.set_ylabel("y across [cm] (+ left)")
            ax.set_title(f"sole pressure at the {label}, t = {when:.3f} s", fontsize=9)
            fig.colorbar(sc, ax=ax, label="pad pressure [kPa]", shrink=0.7)
        if len(moments) == 1:
            axes[1, 2].set_axis_off()  # one sole map only (no analysed stance)
        fig.suptitle(f"Shoe test: shoe = {rig.params['shoe']}, belt {rig.params['treadmill_speed_kmh']:.1f} km/h, "
                     f"law = {p['law']}")
        path = out_dir / "shoe_pressure.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        return [path]


EXPERIMENT = RunningFootShoeTest()
