"""``coman-friction``: the seed's sim-to-real gap (seed 001 §IV-C): Coulomb joint friction added to the
plant only — the six sagittal leg joints' ``frictionloss`` (rig ``joint_friction``, link side), the
controller unchanged and unaware — and its effect on walking speed, step length and swing knee flexion.

One run is ``coman-walk`` with the rig's ``joint_friction`` (default here 0.3 N m: an ESTIMATE, the seed
gives no figure) on the gait this study was measured on, the former default set ``coman_walk_params_fast.json``
(0.6 m/s; it falls during its start with 0.5 N m and more, model card): coman-walk's default set since issue
18 (0.5 m/s) falls with 0.3 N m (measured: 20 s, seed 0); ``--params`` or ``--set`` choose another. The baseline is the same seed with
``joint_friction = 0`` (the seed's frictionless simulation). Metrics: the walk metrics of
both (``*_frictionless`` for the baseline) and the changes ``speed_change_pct``,
``step_length_change_pct``, ``swing_knee_change_deg`` (seed §IV-C: on the real robot the swing knee
never stretches, steps are shorter and slower, speed halves from 0.4 to 0.2 m/s).
"""

from __future__ import annotations

from dataclasses import replace

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from leg_testbench.experiment import RunContext

from .walk import MODELS, ComanWalk

FRICTION_SET = MODELS / "coman" / "coman_walk_params_fast.json"  # the gait the friction study is measured on

COMPARED = ("walk_time_s", "steps", "mean_speed_m_s", "step_length_m", "stride_time_s", "swing_knee_max_deg",
            "knee_stance_min_deg", "fell")


class ComanFriction(ComanWalk):
    name = "coman-friction"
    description = "coman-walk with joint friction in the plant only vs frictionless (seed §IV-C)"
    duration = 20.0
    rig_defaults = {**ComanWalk.rig_defaults, "joint_friction": 0.3}
    tunable = {}
    cost_metric = None

    def implied_defaults(self, overrides: Mapping[str, Any]) -> dict[str, Any]:
        """Planar: the former default set (FRICTION_SET), on which the study was measured."""
        out = super().implied_defaults(overrides)
        if str(overrides.get("mode", "")) != "3d":
            out.update(json.loads(FRICTION_SET.read_text())["params"])
        return out

    def baseline(self, p: Mapping[str, Any]) -> Mapping[str, Any] | None:
        return {"joint_friction": 0.0}

    def metrics(self, run: RunContext) -> dict[str, Any]:
        rig, baseline = run.rig, run.baseline
        m = super().metrics(run)
        out = {k: m[k] for k in COMPARED}
        out["joint_friction_nm"] = rig.params["joint_friction"]
        if baseline is not None:
            # the walk metrics read the result and the trace (a fall from the result's status); of the
            # setup only the stance threshold, which the frictionless robot shares (same masses)
            b = super().metrics(replace(run, result=baseline, baseline=None))
            out.update({f"{k}_frictionless": b[k] for k in COMPARED})

            def pct(a, z):
                return 100.0 * (a - z) / z if (isinstance(a, float) and isinstance(z, float) and z and
                                               math.isfinite(a) and math.isfinite(z)) else math.nan
            out["speed_change_pct"] = pct(m["mean_speed_m_s"], b["mean_speed_m_s"])
            out["step_length_change_pct"] = pct(m["step_length_m"], b["step_length_m"])
            out["swing_knee_change_deg"] = m["swing_knee_max_deg"] - b["swing_knee_max_deg"]
        return out

    def plots(self, run: RunContext, out_dir: Path) -> list[Path]:
        return super().plots(run, out_dir)


EXPERIMENT = ComanFriction()
