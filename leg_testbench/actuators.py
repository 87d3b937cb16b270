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
    """Writes held actuator commands into data.ctrl, clipped to each drive's speed-dependent limit.

    Rigs have a handful of drives, so a loop over Python floats beats numpy's per-call overhead
    here (this runs at every physics step); drives without limits are a plain copy.
    """

    def __init__(self, model: mujoco.MjModel, drives):
        self._limited: list[tuple[int, int, int, float, float]] = []  # (slot, actuator, dof, torque, power)
        self._free: list[tuple[int, int]] = []  # (slot, actuator)
        ids = []
        for slot, drive in enumerate(drives):
            aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, drive.actuator)
            if aid < 0:
                raise ValueError(f"drive {drive.actuator!r}: no such actuator in the model")
            ids.append(aid)
            if drive.peak_torque == math.inf and drive.peak_power == math.inf:
                self._free.append((slot, aid))
                continue
            if int(model.actuator_trntype[aid]) != int(mujoco.mjtTrn.mjTRN_JOINT):
                raise ValueError(f"drive {drive.actuator!r}: only joint actuators are supported")
            joint = int(model.actuator_trnid[aid, 0])
            self._limited.append((slot, aid, int(model.jnt_dofadr[joint]), float(drive.peak_torque),
                                  float(drive.peak_power)))
        self.actuator_ids = np.array(ids, dtype=np.intp)
        self.saturated_steps = np.zeros(len(ids), dtype=np.int64)
        # the unlimited copy in one numpy call, a slice where commands and ctrl entries line up:
        # per-element writes cost ~0.2 us each, 23 of them more than a COMAN tick's sensors
        slots = [slot for slot, _ in self._free]
        free_ids = [aid for _, aid in self._free]
        self._free_slots, self._free_ids = np.array(slots, dtype=np.intp), np.array(free_ids, dtype=np.intp)
        n = len(slots)
        lined_up = n > 0 and slots == list(range(n)) and free_ids == list(range(free_ids[0], free_ids[0] + n))
        self._free_slice = (slice(0, n), slice(free_ids[0], free_ids[0] + n)) if lined_up else None

    @classmethod
    def for_actuators(cls, model: mujoco.MjModel, names, drives) -> "DriveLimits":
        """Limits for ``names`` in that order: each actuator's declared drive, else no limit."""
        by_name = {d.actuator: d for d in drives}
        return cls(model, [by_name.get(n, PowerLimitedDrive(n, math.inf)) for n in names])

    def __len__(self) -> int:
        return len(self.actuator_ids)

    @property
    def limited(self) -> tuple:
        """The speed-limited drives, which need :meth:`apply_limited` at every physics step."""
        return tuple(self._limited)

    def apply(self, data: mujoco.MjData, command: np.ndarray) -> None:
        """Write ``command`` (one value per drive, in drive order) into data.ctrl."""
        self.apply_unlimited(data, command)
        self.apply_limited(data, command)

    def apply_unlimited(self, data: mujoco.MjData, command: np.ndarray) -> None:
        """The drives without limits: a copy, needed only when the command changes (ctrl persists)."""
        if self._free_slice is not None:
            commands, entries = self._free_slice
            data.ctrl[entries] = command[commands]
        elif self._free:
            data.ctrl[self._free_ids] = command[self._free_slots]

    def apply_limited(self, data: mujoco.MjData, command: np.ndarray) -> None:
        """The speed-limited drives: at every physics step, as the limit moves with the joint speed."""
        if not self._limited:
            return
        ctrl, qvel = data.ctrl, data.qvel
        for slot, aid, dof, peak_torque, peak_power in self._limited:
            speed = abs(qvel[dof])
            limit = peak_torque if speed * peak_torque <= peak_power else peak_power / speed
            value = command[slot]
            if value > limit:
                value = limit
                self.saturated_steps[slot] += 1
            elif value < -limit:
                value = -limit
                self.saturated_steps[slot] += 1
            ctrl[aid] = value
