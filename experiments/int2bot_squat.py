"""``int2bot-squat``: the seed's synthetic squats (§V-A, Fig. 5).

Sinusoidal references, knee φ 0–110° and ankle ψ 180–125° (seed convention) at ``frequency_hz``
(0.5 Hz default), starting upright at rest; computed torque alone until ``fc_switch_time`` (2.25 s),
then with friction compensation. Metrics: mean absolute tracking error of each joint before and
after the switch (true joint angles, degrees) and the reduction by friction compensation. The seed
reports 1.79°/3.91° -> 1.27°/2.84° (ankle/knee) on the hardware.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from leg_testbench.experiment import Experiment, Setup
from leg_testbench.rig import Param, Rig
from leg_testbench.sim import RunResult

from .int2bot_control import CONTROL_PARAMS, Int2BotTrackingController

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

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = self.omega
        c, s = math.cos(w * t), math.sin(w * t)
        half = 0.5 * self.amplitude
        np.multiply(half, 1.0 - c, out=self._q)
        self._q += self.start
        np.multiply(half, w * s, out=self._qd)
        np.multiply(half, w * w * c, out=self._qdd)
        return self._q, self._qd, self._qdd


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
    params = (Param("frequency_hz", 0.5, "Hz", "squat frequency", 0.01, 3.0),) + CONTROL_PARAMS
    tunable = {"fc_coulomb_ratio": (0.0, 1.5), "fc_viscous_ratio": (0.0, 1.5),
               "fc_ramp_ankle": (0.01, 5.0), "fc_ramp_knee": (0.001, 0.5)}
    cost_metric = "mean_abs_error_after_deg"

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        reference = SquatReference(p["frequency_hz"])
        controller = Int2BotTrackingController(reference, p, rig.constants, rig.definition.control_period)
        return Setup(controller=controller, initial_qpos={"ankle": 0.0, "knee": 0.0})

    def metrics(self, result: RunResult, rig: Rig, p: Mapping[str, Any]) -> dict[str, Any]:
        tr = result.trace
        t = tr.t
        ankle_err = tr["true/ankle"] - tr["controller/ankle_reference"]
        knee_err = tr["true/knee"] - tr["controller/knee_reference"]
        switch = p["fc_switch_time"] if p["friction_compensation"] else math.inf
        end = t[-1] + 1.0
        m: dict[str, Any] = {}
        for joint, err in (("ankle", ankle_err), ("knee", knee_err)):
            m[f"mean_abs_error_{joint}_deg_before"] = mean_abs_error_deg(t, err, 0.0, switch)
            m[f"mean_abs_error_{joint}_deg_after"] = mean_abs_error_deg(t, err, switch, end)
            m[f"max_abs_error_{joint}_deg"] = float(np.degrees(np.max(np.abs(err))))
        # The seed compares the mean error before and after the switch, but the two windows cover
        # different phases of the squat, and the error varies over a cycle. The reduction is
        # therefore taken against a window of the same length starting a whole number of squat
        # periods later (same phases), the first one that starts after the switch.
        period = 1.0 / p["frequency_hz"]
        phase_start = math.ceil(switch / period - 1e-9) * period if math.isfinite(switch) else math.inf
        for joint, err in (("ankle", ankle_err), ("knee", knee_err)):
            before = m[f"mean_abs_error_{joint}_deg_before"]
            same_phase = mean_abs_error_deg(t, err, phase_start, phase_start + switch) \
                if phase_start + switch <= t[-1] + 1e-9 else math.nan
            m[f"mean_abs_error_{joint}_deg_after_same_phase"] = same_phase
            m[f"friction_comp_error_reduction_{joint}_pct"] = (
                100.0 * (before - same_phase) / before if before > 0 and math.isfinite(same_phase) else math.nan)
        m["mean_abs_error_after_deg"] = m["mean_abs_error_ankle_deg_after"] + m["mean_abs_error_knee_deg_after"]
        for joint in ("ankle", "knee"):
            torque = tr[f"commands/{joint}_torque"]
            speed = tr[f"sensors/{joint}_velocity"]
            m[f"peak_{joint}_torque_command_nm"] = float(np.max(np.abs(torque)))
            m[f"peak_{joint}_power_w"] = float(np.max(np.abs(torque * speed)))
            m[f"{joint}_drive_saturated_pct"] = 100.0 * result.drive_saturation.get(f"{joint}_torque", 0.0)
        return m

    def plots(self, result: RunResult, rig: Rig, p: Mapping[str, Any], out_dir: Path) -> list[Path]:
        from leg_testbench.plots import tracking_plot

        tr = result.trace
        seed_angles = {  # the seed's convention, as in its Fig. 5
            "ankle ψ [deg]": (180.0 - np.degrees(tr["true/ankle"]), 180.0 - np.degrees(tr["controller/ankle_reference"])),
            "knee φ [deg]": (np.degrees(tr["true/knee"]), np.degrees(tr["controller/knee_reference"])),
        }
        switch = p["fc_switch_time"] if p["friction_compensation"] else None
        torques = {"ankle torque [N m]": tr["commands/ankle_torque"], "knee torque [N m]": tr["commands/knee_torque"]}
        path = out_dir / "tracking.png"
        tracking_plot(tr.t, seed_angles, torques, path, title=f"Int²Bot squats at {p['frequency_hz']} Hz",
                      marker_time=switch, marker_label="friction compensation on")
        return [path]


EXPERIMENT = Int2BotSquat()
