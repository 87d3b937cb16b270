"""The kinematic muscle protocols' common parts (muscle-isometric, muscle-isokinetic, vmr-step-size-study).

Kinematic, as in seed 002: the joint angles q(t) and the excitations u(t) are prescribed, and the
seed-002 VMR muscle set (``muscles.vmr``) is the object under test, stepped on those prescribed
inputs at the control rate; its forces and joint torques are the protocol's measurement
(:class:`KinematicMuscles`, a probe: ``probes/force_<M>``, ``probes/torque_<joint>``, ``probes/q_<joint>``,
``probes/u_<M>``). The rig's left leg is only servoed to the same angles for the picture: controller
slot ``servo`` (``LegServo`` of controllers/gh2010_walker.py) reads the left-leg encoders and the
prescribed angles (inputs ``reference/l_hip``, ``reference/l_knee``, ``reference/l_ankle``, from
:class:`PrescribedAngles`) and writes the left-leg motors. The muscle figures do not depend on it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from leg_testbench.control import ControllerContext, SignalInfo, Slot
from leg_testbench.controllers.gh2010_walker import SERVO_JOINTS, LegServo, reference, servo_sensors
from leg_testbench.experiment import Setup
from leg_testbench.muscles import VMRMuscles, vmr_leg_muscles
from leg_testbench.sim import RunResult

VMR_JOINTS = ("hip", "knee", "ankle")  # the muscle set's joints, in its order; the rig's left leg
INPUTS = tuple(SignalInfo(reference(j), "rad", description=f"prescribed {j[2:]} angle (natural convention: "
                          f"flexion / dorsiflexion > 0)") for j in SERVO_JOINTS)
SERVO_SLOT = Slot("servo", "PD servo of the left leg to the prescribed angles (picture only; the muscle figures "
                  "come from the prescribed inputs)", servo_sensors(), SERVO_JOINTS)


class PrescribedAngles:
    """Protocol input: the prescribed hip, knee, ankle angles q(t) [rad] as ``reference/l_<joint>``."""

    infos = INPUTS

    def __init__(self, q_fun: Callable[[float], np.ndarray]):
        self.q_fun = q_fun

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        out[:] = np.asarray(self.q_fun(t), dtype=float)


class KinematicMuscles:
    """Probe: the VMR muscle set run on the prescribed joint angles q(t) and excitations u(t) at the
    control rate (``substeps`` Rosenbrock steps per ``period``), from rest at the first tick's inputs.
    Reads nothing of the plant; a new run (time not after the last tick) starts it again."""

    def __init__(self, q_fun: Callable[[float], np.ndarray], u_fun: Callable[[float], np.ndarray],
                 period: float = 1e-3, substeps: int = 5):
        self.q_fun, self.u_fun = q_fun, u_fun
        self.period, self.substeps = period, int(substeps)
        self.params = vmr_leg_muscles()
        self.muscles = VMRMuscles(self.params)
        n = self.params.names
        self.names = (tuple(f"force_{m}" for m in n) + tuple(f"torque_{j}" for j in VMR_JOINTS)
                      + tuple(f"q_{j}" for j in VMR_JOINTS) + tuple(f"u_{m}" for m in n))
        self._last: float | None = None

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        q = np.asarray(self.q_fun(t), dtype=float)
        u = np.asarray(self.u_fun(t), dtype=float)
        if self._last is None or t <= self._last:
            self.muscles.reset(q, activation=float(u.min()) if u.size else 0.0)
        self._last = t
        torque = self.muscles.step(q, u, self.period, self.substeps)
        n, J = self.params.n, len(VMR_JOINTS)
        out[:n] = self.muscles.force
        out[n:n + J] = torque
        out[n + J:n + 2 * J] = q
        out[n + 2 * J:] = u


def servo_control(ctx: ControllerContext) -> LegServo:
    """The shipped controller of slot ``servo``."""
    return LegServo(ctx.period)


def kinematic_setup(q_fun: Callable[[float], np.ndarray], u_fun: Callable[[float], np.ndarray],
                    period: float, substeps: int) -> Setup:
    """A kinematic muscle protocol: the prescribed angles as inputs, the left-leg servo, the muscle probe."""
    return Setup(controllers={"servo": servo_control}, inputs=(PrescribedAngles(q_fun),),
                 probes=(KinematicMuscles(q_fun, u_fun, period, substeps),))


def muscle_plot(result: RunResult, path: Path, title: str, angles: bool = False) -> Path:
    from leg_testbench.plots import _figure

    tr = result.trace
    names = vmr_leg_muscles().names
    plt, fig, axes = _figure(3 if angles else 2, 1, (9.0, 8.0 if angles else 6.0))
    for n in names:
        axes[0, 0].plot(tr.t, tr[f"probes/force_{n}"], lw=0.9, label=n)
    axes[0, 0].set_ylabel("muscle force [N]")
    axes[0, 0].legend(fontsize=8, ncol=6)
    for j in VMR_JOINTS:
        axes[1, 0].plot(tr.t, tr[f"probes/torque_{j}"], lw=0.9, label=j)
    axes[1, 0].set_ylabel("joint torque [N m]\n(+ flexion / dorsiflexion)")
    axes[1, 0].legend(fontsize=8)
    if angles:
        for j in VMR_JOINTS:
            axes[2, 0].plot(tr.t, np.degrees(tr[f"probes/q_{j}"]), lw=0.9, label=j)
        axes[2, 0].set_ylabel("joint angle [deg]")
        axes[2, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
