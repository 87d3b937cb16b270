"""Belt-speed set-point follower for an instrumented treadmill: commands the protocol's belt speed.

Pure law. Reads ``reference/belt_speed`` [m/s] (the speed the protocol wants the belt at by the next
command: its perturbation profile one control period ahead) and writes it as ``belt_speed`` [m/s],
the set-point of the treadmill's drive (which ramps the belt to it over its command interval and
holds it there). This is what the seed's Simulink model does with its generator's 100 Hz samples
(seed 002 §2.1); a self-paced treadmill controller would fill the same slot with its own law.
"""

from __future__ import annotations

from collections.abc import Mapping

SENSORS = ("reference/belt_speed",)
ACTUATORS = ("belt_speed",)


class BeltSetpoint:
    def __init__(self, period: float = 0.01):
        self.period = period
        self._cmd = {"belt_speed": 0.0}

    def reset(self, io) -> None:
        pass

    def step(self, t: float, y: Mapping[str, float]) -> Mapping[str, float]:
        self._cmd["belt_speed"] = y["reference/belt_speed"]
        return self._cmd

    def signals(self) -> Mapping[str, float]:
        return {}

    def compiled(self, frame):
        """The tick as a compiled-loop part (leg_testbench.compiled): the set-point copied through."""
        import numpy as np

        from leg_testbench.compiled import Call, CompiledController, take

        self._index = np.array([0], dtype=np.int64)  # the slot's frame is its one input, reference/belt_speed
        self._command = np.zeros(1)
        if len(frame) != 1:
            return None
        return CompiledController((Call(take, (frame, self._index, self._command)),), ("belt_speed",), self._command,
                                  np.zeros(0))
