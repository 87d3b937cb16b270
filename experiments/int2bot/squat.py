"""``int2bot-squat``: the seed's synthetic squats (§V-A, Fig. 5).

Sinusoidal references, knee φ 0–110° and ankle ψ 180–125° (seed convention) at ``frequency_hz``
(0.5 Hz default), starting upright at rest; computed torque alone until ``fc_switch_time`` (2.25 s),
then with friction compensation. Metrics: mean absolute tracking error of each joint before and
after the switch (true joint angles, degrees) and the reduction by friction compensation. The seed
reports 1.79°/3.91° -> 1.27°/2.84° (ankle/knee) on the hardware. The reduction by friction
compensation is measured against a second run with the same seed and compensation off.

Controller slot ``joints`` (shipped: controllers/int2bot_tracking.py): reads the encoders' angles and
velocities and the protocol's inputs ``reference/{ankle,knee}[_velocity|_acceleration]`` (natural
convention) and ``protocol/friction_compensation_on`` (1 from ``fc_switch_time``), writes
``ankle_torque`` and ``knee_torque``. The metrics compare ``true/*`` with ``reference/*``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from leg_testbench.experiment import DurationNeed, Experiment, RunContext, Setup
from leg_testbench.rig import Param, Rig
from leg_testbench.sim import RunResult

from .control import CONTROL_PARAMS, INPUTS, SLOT, FrictionSwitch, ReferenceInput, switch_time, tracking_controller

KNEE_RANGE_DEG = (0.0, 110.0)  # φ, seed §V-A
ANKLE_RANGE_DEG = (125.0, 180.0)  # ψ


class SquatReference:
    """q_d(t) = upright - amplitude (1 - cos 2πft)/2 per joint, in the seed's convention [rad]."""

    def __init__(self, frequency_hz: float):
        self.omega = 2.0 * math.pi * frequency_hz
        self.start = np.radians([ANKLE_RANGE_DEG[1], KNEE_RANGE_DEG[0]])
        # ψ decreases (shank tilts forward) while φ increases (knee flexes).
        self.amplitude = np.radians([-(ANKLE_RANGE_DEG[1] - ANKLE_RANGE_DEG[0]), KNEE_RANGE_DEG[1] - KNEE_RANGE_DEG[0]])
        self._q, self._qd, self._qdd = np.zeros(2), np.zeros(2), np.zeros(2)
        self._half, self._start = (0.5 * self.amplitude).tolist(), self.start.tolist()

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, qd, qdd = self._q, self._qd, self._qdd
        q[0], q[1], qd[0], qd[1], qdd[0], qdd[1] = self.values(t)
        return q, qd, qdd

    def values(self, t: float) -> tuple[float, float, float, float, float, float]:
        """(q, q̇, q̈) of ankle and knee as Python floats: at every control tick, without numpy's
        per-call cost on 2-vectors (the same IEEE operations as the array form)."""
        w = self.omega
        c, s = math.cos(w * t), math.sin(w * t)
        (ha, hk), (sa, sk) = self._half, self._start
        ws, wwc = w * s, w * w * c
        return ha * (1.0 - c) + sa, hk * (1.0 - c) + sk, ha * ws, hk * ws, ha * wwc, hk * wwc

    def compiled(self, out: np.ndarray):
        """ReferenceInput's read of this reference as a compiled-loop part."""
        from leg_testbench.compiled import Call

        (ha, hk), (sa, sk) = self._half, self._start
        return (Call(_squat_reference, (self.omega, ha, hk, sa, sk, out)),)


@njit(cache=True)
def _squat_reference(t, omega, half_ankle, half_knee, start_ankle, start_knee, out):
    """ReferenceInput.read of a SquatReference (natural convention), the same operations as values()."""
    c, s = math.cos(omega * t), math.sin(omega * t)
    ws, wwc = omega * s, omega * omega * c
    out[0], out[1] = math.pi - (half_ankle * (1.0 - c) + start_ankle), half_knee * (1.0 - c) + start_knee
    out[2], out[3] = -(half_ankle * ws), half_knee * ws
    out[4], out[5] = -(half_ankle * wwc), half_knee * wwc


def tracking_errors(result: RunResult) -> dict[str, np.ndarray]:
    """True joint angle minus the protocol's reference per joint [rad], natural convention."""
    tr = result.trace
    return {j: tr[f"true/{j}"] - tr[f"reference/{j}"] for j in ("ankle", "knee")}


def mean_abs_error_deg(t: np.ndarray, error: np.ndarray, start: float, stop: float) -> float:
    window = (t >= start) & (t < stop)
    if not window.any():
        return math.nan
    return float(np.degrees(np.mean(np.abs(error[window]))))


class Int2BotSquat(Experiment):
    name = "int2bot-squat"
    rig = "int2bot"
    controller = "computed_torque+friction_compensation"
    description = "Int²Bot synthetic sinusoidal squats, computed torque then friction compensation (seed Fig. 5)"
    duration = 10.0
    min_duration = 4.25  # the switch at 2.25 s + one squat period (0.5 Hz): duration_needs()
    params = (Param("frequency_hz", 0.5, "Hz", "squat frequency", 0.01, 3.0),) + CONTROL_PARAMS
    tunable = {"fc_coulomb_ratio": (0.0, 1.5), "fc_viscous_ratio": (0.0, 1.5),
               "fc_ramp_ankle": (0.01, 5.0), "fc_ramp_knee": (0.001, 0.5)}
    cost_metric = "mean_abs_error_after_deg"
    slots = (SLOT,)
    inputs = INPUTS
    main_signals = ("true/ankle", "reference/ankle", "true/knee", "reference/knee")
    main_metrics = ("mean_abs_error_ankle_deg_after", "mean_abs_error_knee_deg_after", "mean_abs_error_after_deg")

    def duration_needs(self, p: Mapping[str, Any]) -> tuple[DurationNeed, ...]:
        switch = switch_time(p)
        if not math.isfinite(switch):  # no compensation: the "after" window never opens, whatever the duration
            return ()
        return (DurationNeed(switch + 1.0 / p["frequency_hz"], ("*_after*", "friction_comp_error_reduction_*"),
                             f"one squat period after the friction compensation switches on at {switch:g} s"),)

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        inputs = [ReferenceInput(SquatReference(p["frequency_hz"])), FrictionSwitch(switch_time(p))]
        return Setup(controllers={SLOT.name: tracking_controller}, inputs=inputs,
                     initial_qpos={"ankle": 0.0, "knee": 0.0})

    def baseline(self, p: Mapping[str, Any]) -> Mapping[str, Any] | None:
        # The compensation's effect is measured against the same run without it: the seed's
        # before/after windows cover different phases of the squat, and "before" includes the
        # start from rest, so their difference is not the compensation's alone.
        return {"friction_compensation": False} if p["friction_compensation"] else None

    def metrics(self, run: RunContext) -> dict[str, Any]:
        result, rig, p, baseline = run.result, run.rig, run.params, run.baseline
        switch = switch_time(p)
        t = result.trace.t
        end = t[-1] + 1.0
        m: dict[str, Any] = {}
        errors = tracking_errors(result)
        for joint, err in errors.items():
            m[f"mean_abs_error_{joint}_deg_before"] = mean_abs_error_deg(t, err, 0.0, switch)
            m[f"mean_abs_error_{joint}_deg_after"] = mean_abs_error_deg(t, err, switch, end)
            m[f"max_abs_error_{joint}_deg"] = float(np.degrees(np.max(np.abs(err))))
        if baseline is not None and baseline.status == "ok":
            for joint, err in tracking_errors(baseline).items():
                without = mean_abs_error_deg(baseline.trace.t, err, switch, end)
                with_fc = m[f"mean_abs_error_{joint}_deg_after"]
                m[f"mean_abs_error_{joint}_deg_after_without_fc"] = without
                m[f"friction_comp_error_reduction_{joint}_pct"] = 100.0 * (without - with_fc) / without
        m["mean_abs_error_after_deg"] = m["mean_abs_error_ankle_deg_after"] + m["mean_abs_error_knee_deg_after"]
        tr = result.trace
        for joint in ("ankle", "knee"):
            m[f"peak_{joint}_torque_command_nm"] = float(np.max(np.abs(tr[f"commands/{joint}_torque"])))
            # delivered (after the drive's limits), from the drive's torque sensor and the encoder
            delivered = tr[f"sensors/{joint}_motor_torque"] * tr[f"sensors/{joint}_velocity"]
            m[f"peak_{joint}_power_w"] = float(np.max(np.abs(delivered)))
            m[f"{joint}_drive_saturated_pct"] = 100.0 * result.drive_saturation.get(f"{joint}_torque", 0.0)
        return m

    def plots(self, run: RunContext, out_dir: Path) -> list[Path]:
        result, rig, p = run.result, run.rig, run.params
        from leg_testbench.plots import tracking_plot

        tr = result.trace
        seed_angles = {  # the seed's convention, as in its Fig. 5
            "ankle ψ [deg]": (180.0 - np.degrees(tr["true/ankle"]), 180.0 - np.degrees(tr["reference/ankle"])),
            "knee φ [deg]": (np.degrees(tr["true/knee"]), np.degrees(tr["reference/knee"])),
        }
        switch = p["fc_switch_time"] if p["friction_compensation"] else None
        torques = {"ankle torque [N m]": tr["commands/ankle_torque"], "knee torque [N m]": tr["commands/knee_torque"]}
        path = out_dir / "tracking.png"
        tracking_plot(tr.t, seed_angles, torques, path, title=f"Int²Bot squats at {p['frequency_hz']} Hz",
                      marker_time=switch, marker_label="friction compensation on")
        return [path]


EXPERIMENT = Int2BotSquat()
