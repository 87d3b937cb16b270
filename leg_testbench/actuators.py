"""Drive-train limits: what a geared DC motor and its amplifier can deliver at the link.

MuJoCo's ``forcerange`` is a constant; a real drive's torque falls with speed. A
:class:`PowerLimitedDrive` limits the link torque to ``min(peak_torque, peak_power / |ω|)`` at every
physics step (the amplifier saturates continuously, not at the control rate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class PowerLimitedDrive:
    """A torque-mode drive on one joint actuator, limits referred to the link side."""

    actuator: str
    peak_torque: float  # [N m]
    peak_power: float = math.inf  # [W] mechanical output
    source: str = ""  # where the figures come from, for the model card

    def torque_limit(self, speed: float) -> float:
        if self.peak_power == math.inf or speed == 0.0:
            return self.peak_torque
        return min(self.peak_torque, self.peak_power / abs(speed))


class DriveLimits:
    """Clips held actuator commands to each drive's speed-dependent torque limit, vectorised."""

    def __init__(self, model: mujoco.MjModel, drives):
        ids, dofs, peak_torque, peak_power = [], [], [], []
        for drive in drives:
            aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, drive.actuator)
            if aid < 0:
                raise ValueError(f"drive {drive.actuator!r}: no such actuator in the model")
            if int(model.actuator_trntype[aid]) != int(mujoco.mjtTrn.mjTRN_JOINT):
                raise ValueError(f"drive {drive.actuator!r}: only joint actuators are supported")
            joint = int(model.actuator_trnid[aid, 0])
            ids.append(aid)
            dofs.append(int(model.jnt_dofadr[joint]))
            peak_torque.append(drive.peak_torque)
            peak_power.append(drive.peak_power)
        self.actuator_ids = np.array(ids, dtype=np.intp)
        self._dofs = np.array(dofs, dtype=np.intp)
        self._peak_torque = np.array(peak_torque, dtype=float)
        self._peak_power = np.array(peak_power, dtype=float)
        self._limit = np.zeros(len(ids))
        self._speed = np.zeros(len(ids))
        self.saturated_steps = np.zeros(len(ids), dtype=np.int64)

    def __len__(self) -> int:
        return len(self.actuator_ids)

    def apply(self, data: mujoco.MjData, command: np.ndarray) -> None:
        """Write ``command`` (one value per drive) into data.ctrl, limited at the current speed."""
        speed = self._speed
        np.abs(data.qvel[self._dofs], out=speed)
        np.maximum(speed, 1e-9, out=speed)
        np.divide(self._peak_power, speed, out=self._limit)
        np.minimum(self._limit, self._peak_torque, out=self._limit)
        saturated = np.abs(command) > self._limit
        if saturated.any():
            self.saturated_steps += saturated
            data.ctrl[self.actuator_ids] = np.clip(command, -self._limit, self._limit)
        else:
            data.ctrl[self.actuator_ids] = command
