"""``gh2010-walker``: the Geyer & Herr (2010) reflex walker, driven only by the reflex controller.

The 14 virtual GH muscles (4 substeps per 1 ms control period, seed 001 §III-B) and the reflex
layer run in the controller (controllers/reflex_geyer_herr.py); the walker's joints receive the
muscle torques. Sensors: joint and trunk-pitch encoders (near-ideal), foot touch sensors (vertical
GRF; stance when > 10 N, load factor λ = GRF / (m_total g)). Initial state reference §4.5: left leg
stance (GH ankle 85°, knee 175°, hip 175°), right leg swing (90°, 175°, 140°), all segments at
1.3 m/s forward, HAT upright, left foot on the ground. Nominal gains: Geyer's code ([CTRL],
``gains=code``) or SCONE's paper proxy (``gains=paper``).

Metrics: walk_time_s (until the hip drops below 0.6 m or the trunk pitches past 60°, or the end),
fell, mean_speed_m_s (mean forward hip speed over the walk), stride_time_s (mean interval between left
touch-downs after the first 2 s), steps; plot: left-leg muscle stimulations over the normalised
gait cycle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from controllers.reflex_geyer_herr import MUSCLES, GeyerHerrController, GHReflexParams
from leg_testbench.control import RigIO, SignalFrame
from leg_testbench.experiment import Experiment, Setup
from leg_testbench.rig import Param, Rig
from leg_testbench.sim import RunResult

from .rigs.gh2010_walker import GH_SIGN, JOINTS, M_TOTAL, from_gh, to_gh

# reference §4.5, GH inner angles [deg]
INITIAL_GH_DEG = {"l_ankle": 85.0, "l_knee": 175.0, "l_hip": 175.0, "r_ankle": 90.0, "r_knee": 175.0, "r_hip": 140.0}
STIM_NAMES = tuple(f"stim_{s}{m}" for s in ("l_", "r_") for m in MUSCLES)


class GH2010Control:
    """Composition: rig sensors -> GH conventions -> GeyerHerrController -> actuator torques."""

    def __init__(self, p: Mapping[str, Any], period: float = 1e-3):
        self.period = period
        self.law = GeyerHerrController(GHReflexParams.variant(p["gains"]), period=period, substeps=p["substeps"],
                                       stance_threshold=p["stance_threshold_n"], load_weight=M_TOTAL * 9.81)
        self._cmd = {j: 0.0 for j in JOINTS}
        self._signals = {**{k: 0.0 for k in STIM_NAMES}, "stance_l": 0.0, "stance_r": 0.0, "ds_l": 0.0, "ds_r": 0.0}
        self._started = False
        self._q = np.zeros(6)
        self._phi = np.zeros(6)

    def reset(self, io: RigIO) -> None:
        names = [s.name for s in io.sensors]
        self._iq = np.array([names.index(j) for j in JOINTS])
        self._iv = np.array([names.index(f"{j}_velocity") for j in JOINTS])
        self._ip = names.index("trunk_pitch") if "trunk_pitch" in names else -1
        self._ipv = names.index("trunk_pitch_velocity") if "trunk_pitch" in names else -1
        self._ig = (names.index("l_grf"), names.index("r_grf"))
        self._started = False

    def step(self, t: float, y: SignalFrame) -> Mapping[str, float]:
        v = y.values
        np.take(v, self._iq, out=self._q)
        phi = self._phi
        np.multiply(self._q, GH_SIGN, out=phi)
        phi += _GH_OFFSET
        if not self._started:
            self.law.reset(phi)
            self._started = True
        theta = v[self._ip] if self._ip >= 0 else 0.0
        theta_rate = v[self._ipv] if self._ipv >= 0 else 0.0
        tq = self.law.step(phi, (GH_SIGN * v[self._iv[1]], GH_SIGN * v[self._iv[4]]),
                           (v[self._ig[0]], v[self._ig[1]]), theta, theta_rate)
        cmd = self._cmd
        for i, j in enumerate(JOINTS):
            cmd[j] = GH_SIGN * tq[i]
        return cmd

    def signals(self) -> Mapping[str, float]:
        s, stim, sig = self._signals, self.law.reflex.stim, self.law.reflex.signals
        for i, k in enumerate(STIM_NAMES):
            s[k] = stim[i]
        s["stance_l"], s["stance_r"], s["ds_l"], s["ds_r"] = sig[0], sig[1], sig[2], sig[3]
        return s


_GH_OFFSET = to_gh(np.zeros(6))


class InitialVelocity:
    """Sets the root's forward velocity at reset (reference §4.5: all segments at v_x0)."""

    def __init__(self, speed: float):
        self.speed = speed

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root_x")
        data.qvel[model.jnt_dofadr[j]] = self.speed
        mujoco.mj_forward(model, data)

    def control(self, model, data) -> None:
        pass


def initial_pose(rig: Rig) -> dict[str, float]:
    q = from_gh(np.radians([INITIAL_GH_DEG[j] for j in JOINTS]))
    pose = {j: float(v) for j, v in zip(JOINTS, q)}
    if rig.params["mount"] != "free":
        return pose
    data = mujoco.MjData(rig.model)
    for j, v in pose.items():
        data.qpos[rig.qpos_adr(j)] = v
    mujoco.mj_kinematics(rig.model, data)
    lowest = min(data.geom_xpos[mujoco.mj_name2id(rig.model, mujoco.mjtObj.mjOBJ_GEOM, g)][2]
                 - rig.model.geom_size[mujoco.mj_name2id(rig.model, mujoco.mjtObj.mjOBJ_GEOM, g)][0]
                 for g in ("l_heel", "l_ball"))
    pose["root_z"] = -lowest + 1e-4
    return pose


def fall_check(rig: Rig):
    hat = rig.body_id("hat")
    pitch = rig.qpos_adr("root_pitch")

    def check(data: mujoco.MjData) -> str | None:
        if data.xpos[hat, 2] < 0.6:
            return f"fell: hip height {data.xpos[hat, 2]:.2f} m < 0.6 m"
        if abs(data.qpos[pitch]) > math.radians(60):
            return f"fell: trunk pitch {math.degrees(data.qpos[pitch]):.0f} deg"
        return None

    return check


def touchdowns(t: np.ndarray, grf: np.ndarray, threshold: float, debounce: float = 0.1) -> np.ndarray:
    on = grf > threshold
    rises = np.flatnonzero(on[1:] & ~on[:-1]) + 1
    out, last = [], -np.inf
    for i in rises:
        if t[i] - last >= debounce:
            out.append(t[i])
            last = t[i]
    return np.array(out)


class GH2010Walker(Experiment):
    name = "gh2010-walker"
    rig = "gh2010_walker"
    controller = "reflex_geyer_herr"
    description = "Geyer–Herr 2010 reflex walker: 14 virtual muscles, reflexes only, nominal gains"
    duration = 30.0
    params = (
        Param("gains", "code", "", "nominal gain set: Geyer's released code or SCONE's paper proxy",
              choices=("code", "paper")),
        Param("substeps", 4, "", "muscle integration substeps per 1 ms control period (seed 001: 4)", 1, 1000),
        Param("stance_threshold_n", 10.0, "N", "vertical GRF above which a leg is in stance", 0.0, 1000.0),
        Param("initial_speed", 1.3, "m/s", "forward speed of all segments at t = 0 (reference §4.5)", 0.0, 5.0),
    )

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        free = rig.params["mount"] == "free"
        return Setup(controller=GH2010Control(p, rig.definition.control_period), initial_qpos=initial_pose(rig),
                     devices=(InitialVelocity(p["initial_speed"]),) if free else (),
                     safety=fall_check(rig) if free else None)

    def metrics(self, result: RunResult, rig: Rig, p: Mapping[str, Any],
                baseline: RunResult | None = None) -> dict[str, Any]:
        tr = result.trace
        t = tr.t
        fell = result.status != "ok"
        m: dict[str, Any] = {"walk_time_s": float(result.sim_time), "fell": fell,
                             "full_duration": (not fell) and result.sim_time >= p["duration_s"] - 1e-6}
        if "true/root_x" in tr:
            x = tr["true/root_x"]
            m["distance_m"] = float(x[-1] - x[0])
            m["mean_speed_m_s"] = float((x[-1] - x[0]) / max(t[-1] - t[0], 1e-9))
        td = touchdowns(t, tr["sensors/l_grf"], p["stance_threshold_n"])
        td_r = touchdowns(t, tr["sensors/r_grf"], p["stance_threshold_n"])
        m["steps"] = int(len(td) + len(td_r))
        late = td[td > 2.0]
        m["stride_time_s"] = float(np.mean(np.diff(late))) if len(late) >= 2 else math.nan
        return m

    def plots(self, result: RunResult, rig: Rig, p: Mapping[str, Any], out_dir: Path) -> list[Path]:
        from leg_testbench.plots import _figure

        tr = result.trace
        t = tr.t
        td = touchdowns(t, tr["sensors/l_grf"], p["stance_threshold_n"])
        plt, fig, axes = _figure(len(MUSCLES), 1, (6.0, 10.0))
        grid = np.linspace(0, 100, 101)
        cycles = [(a, b) for a, b in zip(td[:-1], td[1:]) if b - a < 3.0]
        for i, mname in enumerate(MUSCLES):
            ax = axes[i, 0]
            s = tr[f"controller/stim_l_{mname}"]
            if cycles:
                for a, b in cycles:
                    w = (t >= a) & (t < b)
                    ax.plot(100 * (t[w] - a) / (b - a), s[w], color="0.75", lw=0.6)
                mean = np.mean([np.interp(grid, 100 * (t[(t >= a) & (t < b)] - a) / (b - a), s[(t >= a) & (t < b)])
                                for a, b in cycles], axis=0)
                ax.plot(grid, mean, color="k", lw=1.5)
                ax.set_xlim(0, 100)
            else:
                ax.plot(t, s, color="k", lw=0.8)
            ax.set_ylabel(f"S {mname}")
            ax.set_ylim(0, 1.05)
        axes[-1, 0].set_xlabel("% gait cycle (left touch-down)" if cycles else "time [s] (no full gait cycle)")
        fig.suptitle(f"GH2010 walker, left-leg stimulations ({len(cycles)} cycles)")
        path = out_dir / "stimulation_per_cycle.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        return [path]


EXPERIMENT = GH2010Walker()
