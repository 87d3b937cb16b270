"""Joint PD servo onto references the protocol gives: τ_j = kp (reference/<j> − <j>) − kd <j>_velocity.

Pure law. For each joint ``j`` (named as its actuator) it reads the encoder ``j`` and its rate
``j_velocity`` [rad, rad/s] and the protocol input ``reference/j`` [rad], and writes ``j`` [N m]
(no feed-forward, no limit: the rig's drives clip). A replay servo: e.g. the kinematic replay of a
recorded gait trial.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence


def sensors(joints: Sequence[str]) -> tuple[str, ...]:
    """The entries of y a JointPD over ``joints`` reads."""
    return tuple(n for j in joints for n in (j, f"{j}_velocity")) + tuple(f"reference/{j}" for j in joints)


class JointPD:
    def __init__(self, joints: Sequence[str], kp: float, kd: float, period: float = 1e-3):
        self.joints, self.kp, self.kd, self.period = tuple(joints), float(kp), float(kd), period
        self._names = [(j, f"{j}_velocity", f"reference/{j}") for j in self.joints]
        self._cmd = {j: 0.0 for j in self.joints}

    def reset(self, io) -> None:
        pass

    def step(self, t: float, y: Mapping[str, float]) -> Mapping[str, float]:
        for j, rate, ref in self._names:
            self._cmd[j] = self.kp * (y[ref] - y[j]) - self.kd * y[rate]
        return self._cmd

    def signals(self) -> Mapping[str, float]:
        return {}
