"""``muscle-isometric``: seed 002 §3.2 (Fig. 3.4/3.5) and §5.1/5.3 (Fig. 5.1) isometric protocols on
the seed-002 leg muscle set (VAS, SOL, TA, RF, HAM, GAS; Rosenbrock VMR form, ``muscles.vmr``).

Kinematic, as in the seed: the joint angles are prescribed and are the muscle model's input (MTU
lengths from constant moment arms); the model's forces and joint torques are the output. The rig's
left leg is servoed to the same angles for the picture. The experiment sets the rig's
``mount=hanging`` by default (``rig_defaults``: the walker's HAT is fixed in the air); ``--set
mount=free`` still works, the body then just falls, which does not change the muscle figures, they
depend only on the prescribed inputs.

Timeline (natural convention: hip/knee flexion and ankle dorsiflexion positive):

* 0–6 s, all joints at 0° (Fig. 3.5): muscle i (VAS, SOL, TA, RF, HAM, GAS) fully excited (u = 1)
  during [i + 0.2, i + 0.7) s, all others at 0.
* 6–10 s, hip 0°, knee 45° (Fig. 5.1): ankle 0° with the plantarflexors (SOL, GAS) on [6.2, 6.7),
  dorsiflexor (TA) on [7.2, 7.7); ankle 25° PF with PF on [8.2, 8.7), DF on [9.2, 9.7).

Metrics: per muscle, the joint torques at the end of its excitation window (``<M>_<joint>_torque_nm``),
``torque_signs_ok`` (every torque has the sign its group implies: Fig. 3.5 logic), and the PF/DF ankle
torques at 0° and 25° PF (``pf_ankle_torque_0deg_nm`` ...). The seed shows these only as plots.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from leg_testbench.control import RigIO, SignalFrame
from leg_testbench.experiment import Experiment, RunContext, Setup
from leg_testbench.muscles import VMRMuscles, vmr_leg_muscles
from leg_testbench.rig import Param, Rig
from leg_testbench.sim import RunResult

VMR_JOINTS = ("hip", "knee", "ankle")
# Expected torque sign per (muscle, joint) in the natural convention: Fig. 3.5 logic.
EXPECTED_SIGNS = {"VAS": (0, -1, 0), "SOL": (0, 0, -1), "TA": (0, 0, +1), "RF": (+1, -1, 0), "HAM": (-1, +1, 0),
                  "GAS": (0, +1, -1)}


class KinematicMuscleControl:
    """Runs a VMR muscle set on prescribed joint angles q(t) and excitations u(t) at the control rate
    (``substeps`` Rosenbrock steps per period); servoes the rig's left leg to q(t) for the picture."""

    def __init__(self, q_fun: Callable[[float], np.ndarray], u_fun: Callable[[float], np.ndarray],
                 period: float = 1e-3, substeps: int = 5, kp: float = 400.0, kd: float = 20.0):
        self.period, self.substeps = period, int(substeps)
        self.q_fun, self.u_fun, self.kp, self.kd = q_fun, u_fun, kp, kd
        self.params = vmr_leg_muscles()
        self.muscles = VMRMuscles(self.params)
        names = self.params.names
        self._signals = {**{f"force_{n}": 0.0 for n in names}, **{f"torque_{j}": 0.0 for j in VMR_JOINTS},
                         **{f"q_{j}": 0.0 for j in VMR_JOINTS}, **{f"u_{n}": 0.0 for n in names}}
        self._cmd: dict[str, float] = {}
        self._started = False

    def reset(self, io: RigIO) -> None:
        names = [s.name for s in io.sensors]
        self._leg = {j: (names.index(f"l_{j}"), names.index(f"l_{j}_velocity")) for j in VMR_JOINTS}
        self._cmd = {a.name: 0.0 for a in io.actuators}
        self._started = False

    def step(self, t: float, y: SignalFrame) -> Mapping[str, float]:
        q = np.asarray(self.q_fun(t), dtype=float)
        u = np.asarray(self.u_fun(t), dtype=float)
        if not self._started:
            self.muscles.reset(q, activation=float(u.min()) if u.size else 0.0)
            self._started = True
        torque = self.muscles.step(q, u, self.period, self.substeps)
        v = y.values
        for k, j in enumerate(VMR_JOINTS):
            iq, iv = self._leg[j]
            self._cmd[f"l_{j}"] = self.kp * (q[k] - v[iq]) - self.kd * v[iv]
        s = self._signals
        for i, n in enumerate(self.params.names):
            s[f"force_{n}"] = self.muscles.force[i]
            s[f"u_{n}"] = u[i]
        for k, j in enumerate(VMR_JOINTS):
            s[f"torque_{j}"] = torque[k]
            s[f"q_{j}"] = q[k]
        return self._cmd

    def signals(self) -> Mapping[str, float]:
        return self._signals


def isometric_inputs(names):
    n = len(names)
    pf = [names.index("SOL"), names.index("GAS")]
    df = [names.index("TA")]

    def q_fun(t):
        if t < 6.0:
            return np.zeros(3)
        return np.array([0.0, math.radians(45.0), 0.0 if t < 8.0 else math.radians(-25.0)])

    def u_fun(t):
        u = np.zeros(n)
        if t < 6.0:
            i = int(t)
            if 0.2 <= t - i < 0.7:
                u[i] = 1.0
            return u
        frac = t - math.floor(t)
        if 0.2 <= frac < 0.7:
            u[pf if int(t) in (6, 8) else df] = 1.0
        return u

    return q_fun, u_fun


def value_at(result: RunResult, name: str, time: float) -> float:
    t = result.trace.t
    return float(result.trace[name][min(np.searchsorted(t, time - 1e-9), len(t) - 1)])


class MuscleIsometric(Experiment):
    name = "muscle-isometric"
    rig = "gh2010_walker"
    controller = "vmr muscles (kinematic)"
    description = "Seed 002 isometric protocols (Fig. 3.5, 5.1): step excitations, joints held, VMR muscle set"
    duration = 10.0
    rig_defaults = {"mount": "hanging"}
    params = (Param("substeps", 5, "", "Rosenbrock steps per 1 ms control period (5: 0.2 ms)", 1, 1000),)

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        q_fun, u_fun = isometric_inputs(vmr_leg_muscles().names)
        return Setup(controller=KinematicMuscleControl(q_fun, u_fun, rig.definition.control_period, p["substeps"]))

    def metrics(self, run: RunContext) -> dict[str, Any]:
        result, rig, p, baseline = run.result, run.rig, run.params, run.baseline
        names = vmr_leg_muscles().names
        m: dict[str, Any] = {}
        ok = True
        for i, n in enumerate(names):
            if i + 0.69 > result.sim_time:
                break
            m[f"{n}_peak_force_n"] = float(np.max(result.trace[f"controller/force_{n}"][
                (result.trace.t >= i) & (result.trace.t < i + 1)]))
            for k, j in enumerate(VMR_JOINTS):
                tau = value_at(result, f"controller/torque_{j}", i + 0.69)
                rest = value_at(result, f"controller/torque_{j}", i + 0.19)
                m[f"{n}_{j}_torque_nm"] = tau
                s = EXPECTED_SIGNS[n][k]
                ok &= (s * (tau - rest) > 1.0) if s else abs(tau - rest) < 1.0
        m["torque_signs_ok"] = bool(ok)
        for label, t0 in (("pf_ankle_torque_0deg_nm", 6.69), ("df_ankle_torque_0deg_nm", 7.69),
                          ("pf_ankle_torque_25deg_pf_nm", 8.69), ("df_ankle_torque_25deg_pf_nm", 9.69)):
            if t0 < result.sim_time:
                m[label] = value_at(result, "controller/torque_ankle", t0)
        return m

    def plots(self, run: RunContext, out_dir: Path) -> list[Path]:
        result, rig, p = run.result, run.rig, run.params
        return [muscle_plot(result, out_dir / "forces_torques.png", "Isometric: step excitations (seed 002 Fig. 3.5/5.1)")]


def muscle_plot(result: RunResult, path: Path, title: str, angles: bool = False) -> Path:
    from leg_testbench.plots import _figure

    tr = result.trace
    names = vmr_leg_muscles().names
    plt, fig, axes = _figure(3 if angles else 2, 1, (9.0, 8.0 if angles else 6.0))
    for n in names:
        axes[0, 0].plot(tr.t, tr[f"controller/force_{n}"], lw=0.9, label=n)
    axes[0, 0].set_ylabel("muscle force [N]")
    axes[0, 0].legend(fontsize=8, ncol=6)
    for j in VMR_JOINTS:
        axes[1, 0].plot(tr.t, tr[f"controller/torque_{j}"], lw=0.9, label=j)
    axes[1, 0].set_ylabel("joint torque [N m]\n(+ flexion / dorsiflexion)")
    axes[1, 0].legend(fontsize=8)
    if angles:
        for j in VMR_JOINTS:
            axes[2, 0].plot(tr.t, np.degrees(tr[f"controller/q_{j}"]), lw=0.9, label=j)
        axes[2, 0].set_ylabel("joint angle [deg]")
        axes[2, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


EXPERIMENT = MuscleIsometric()
