"""Joint-space posture law for COMAN: PD torque references for the SEA joints, position references
for the stiff joints. Pure: arrays in, arrays out (no MuJoCo, no I/O).

:class:`PostureControl` is the shipped controller of ``coman-stand`` (slot ``posture``): the posture
comes from the protocol's inputs ``reference/<J>`` [rad], the joint angles and rates from the link
encoders of the SEA joints."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np


class JointPD:
    """τ_ref = kp (q_d − q) − kd q̇ [N m], element-wise; optional torque bound ±limit."""

    def __init__(self, kp, kd, limit: float = np.inf):
        self.kp = np.asarray(kp, dtype=float)
        self.kd = np.asarray(kd, dtype=float)
        self.limit = float(limit)

    def torque(self, q_des: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        tau = self.kp * (np.asarray(q_des) - q) - self.kd * qd
        return np.clip(tau, -self.limit, self.limit)


class PostureControl:
    """JointPD on the SEA joints (``<J>_torque_ref``, through the drives' PI torque loops) towards
    ``reference/<J>``; ``<J>_position`` references for the stiff joints from ``reference/<J>``; a
    torque-driven joint (``<J>_torque``) gets zero. ``kp`` per SEA joint (``sea_joints`` order)."""

    def __init__(self, sea_joints: Sequence[str], kp, kd: float, period: float = 1e-3):
        self.period = period
        self.sea_joints = tuple(sea_joints)
        self.law = JointPD(kp, kd)
        self._cmd: dict[str, float] = {}
        self._tau = np.zeros(len(self.sea_joints))

    def reset(self, io) -> None:
        ix = [s.name for s in io.sensors].index
        self._iq = np.array([ix(j) for j in self.sea_joints])
        self._iv = np.array([ix(f"{j}_velocity") for j in self.sea_joints])
        self._iref = np.array([ix(f"reference/{j}") for j in self.sea_joints])
        acts = [a.name for a in io.actuators]
        self._held = [a for a in acts if a.endswith("_position")]
        self._iheld = np.array([ix(f"reference/{a[:-len('_position')]}") for a in self._held], dtype=np.intp)
        self._cmd = {a: 0.0 for a in acts}
        missing = [j for j in self.sea_joints if f"{j}_torque_ref" not in self._cmd]
        if missing:
            raise ValueError(f"the posture slot has no actuator {missing[0]}_torque_ref")

    def step(self, t: float, y) -> Mapping[str, float]:
        v = y.values
        self._tau = self.law.torque(np.asarray(v[self._iref]), np.asarray(v[self._iq]), np.asarray(v[self._iv]))
        cmd = self._cmd
        for j, tau in zip(self.sea_joints, self._tau.tolist()):
            cmd[f"{j}_torque_ref"] = tau
        for name, q in zip(self._held, np.asarray(v[self._iheld]).tolist()):
            cmd[name] = q
        return cmd

    def signals(self) -> Mapping[str, float]:
        return {}
