"""The controller contract (DESIGN.md "The loop") and what a rig tells its controller.

A controller sees only sensor readings and writes only actuator commands: it never touches MjData.
"""

from __future__ import annotations

import operator
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class SignalInfo:
    """One named sensor output or actuator input, in SI units."""

    name: str
    unit: str
    low: float = -np.inf
    high: float = np.inf
    description: str = ""


@dataclass(frozen=True)
class RigIO:
    """Names, units and limits of a rig's sensors (inputs to the controller) and actuators (outputs)."""

    rig: str
    sensors: tuple[SignalInfo, ...]
    actuators: tuple[SignalInfo, ...]
    constants: Mapping[str, float] = field(default_factory=dict)  # rig figures a controller may be told

    def sensor(self, name: str) -> SignalInfo:
        for s in self.sensors:
            if s.name == name:
                return s
        raise KeyError(f"rig {self.rig!r} has no sensor {name!r}; sensors: {[s.name for s in self.sensors]}")

    def actuator(self, name: str) -> SignalInfo:
        for a in self.actuators:
            if a.name == name:
                return a
        raise KeyError(f"rig {self.rig!r} has no actuator {name!r}; actuators: {[a.name for a in self.actuators]}")


@runtime_checkable
class Controller(Protocol):
    period: float  # control sample time [s]

    def reset(self, io: RigIO) -> None: ...

    def step(self, t: float, y: Mapping[str, float | np.ndarray]) -> Mapping[str, float]: ...

    def signals(self) -> Mapping[str, float]: ...

    # Optional: ``signal_values() -> np.ndarray``, the values of signals() in its key order as one
    # array, for a controller that keeps them in one (the runner then copies the array at each tick
    # instead of reading a dict; it checks the two agree after reset). Not part of the protocol.


def values_at(keys: Sequence[str]):
    """A function mapping -> tuple of its values at ``keys``, in that order (operator.itemgetter, a
    tuple for one key too): one call where a loop over the keys costs ~0.2 us a key."""
    if len(keys) == 1:
        key = keys[0]
        return lambda mapping: (mapping[key],)
    return operator.itemgetter(*keys) if keys else (lambda mapping: ())


class SignalFrame(Mapping):
    """Sensor readings of one control tick: a read-only name -> value view over one reused array.

    The runner refills ``values`` in place at every control tick, so no dict is built per step.
    Controllers that want speed may read ``frame.values[frame.index[name]]`` directly.
    """

    __slots__ = ("names", "index", "values")

    def __init__(self, names: tuple[str, ...]):
        self.names = tuple(names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.values = np.zeros(len(self.names))

    def __getitem__(self, name: str) -> float:
        return float(self.values[self.index[name]])

    def __iter__(self):
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)


@dataclass(frozen=True)
class Slot:
    """A named place for a controller in an experiment (DESIGN.md "Controller slots").

    ``sensors`` are the entries of ``y`` the slot's controller reads: rig sensors and the protocol's
    inputs (``reference/knee``, ...); ``actuators`` the commands it writes. ``None`` means all the
    rig offers. ``period`` [s] is the shipped controller's sample time (None: the rig's).
    """

    name: str
    description: str = ""
    sensors: tuple[str, ...] | None = None
    actuators: tuple[str, ...] | None = None
    period: float | None = None


@dataclass
class ControllerContext:
    """What a slot's controller factory is called with (``--controller FILE.py:NAME``)."""

    slot: str
    io: RigIO  # the slot's sensors (with the protocol's inputs) and actuators
    params: Mapping  # the experiment's and the rig's resolved parameters
    seed: int
    period: float  # the slot's period (the shipped controller's)
    _default: object = field(default=None, repr=False)

    @property
    def constants(self) -> Mapping[str, float]:
        return self.io.constants

    def default(self) -> Controller:
        """A new instance of the shipped controller of this slot (to wrap or extend)."""
        if self._default is None:
            raise RuntimeError(f"slot {self.slot!r} has no shipped controller")
        return self._default(self)
