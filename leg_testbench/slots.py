"""Several slot controllers as the one controller the runner calls (DESIGN.md "Controller slots").

Each slot sees only its own sensors and protocol inputs, in a frame of its own (refilled from the
runner's frame by one ``np.take`` at each of its ticks), runs at its own period and writes only its
own actuators. The bank ticks at the shortest slot period; a slot whose period is a multiple of it
steps at every n-th tick and its commands are held in between.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .control import RigIO, SignalFrame, Slot
from .errors import BadInput, ControllerFault


def slot_io(io: RigIO, slot: Slot) -> RigIO:
    """The part of a rig's IO (sensors and protocol inputs, actuators) that a slot is given."""
    sensors = io.sensors if slot.sensors is None else tuple(io.sensor(n) for n in slot.sensors)
    actuators = io.actuators if slot.actuators is None else tuple(io.actuator(n) for n in slot.actuators)
    return RigIO(rig=io.rig, sensors=sensors, actuators=actuators, constants=io.constants)


@dataclass
class _Entry:
    slot: Slot
    controller: object
    io: RigIO
    frame: SignalFrame
    index: np.ndarray  # positions of the slot's sensors in the runner's frame
    every: int  # steps at every n-th bank tick
    actuators: tuple[str, ...]
    prefix: str


class SlotBank:
    """The controllers of all slots behind the Controller protocol."""

    def __init__(self, slots: Sequence[Slot], controllers: Sequence, io: RigIO):
        self.period = min(float(c.period) for c in controllers)
        names = [s.name for s in io.sensors]
        self._entries: list[_Entry] = []
        owner: dict[str, str] = {}
        for k, (slot, controller) in enumerate(zip(slots, controllers)):
            sub = slot_io(io, slot)
            ratio = float(controller.period) / self.period
            every = int(round(ratio))
            if abs(ratio - every) > 1e-6:
                raise BadInput(f"slot {slot.name!r}: period {controller.period} s is not a multiple of the "
                               f"shortest slot period {self.period} s")
            acts = tuple(a.name for a in sub.actuators)
            for a in acts:
                if a in owner:
                    raise BadInput(f"actuator {a!r} is in slots {owner[a]!r} and {slot.name!r}")
                owner[a] = slot.name
            frame = SignalFrame(tuple(s.name for s in sub.sensors))
            index = np.array([names.index(n) for n in frame.names], dtype=np.intp)
            # the main slot's signals keep the plain controller/<key> names
            prefix = "" if k == 0 else f"{slot.name}/"
            self._entries.append(_Entry(slot, controller, sub, frame, index, every, acts, prefix))
        self._command: dict[str, float] = {a.name: 0.0 for a in io.actuators}
        self._signals: dict[str, float] = {}
        self._signal_names: list[list[tuple[str, str]]] = []
        self._tick = 0
        # one slot over a subset of the sensors: its command is the whole command (the runner checks
        # the names), its signals are the controller's own
        self._single = self._entries[0] if len(self._entries) == 1 and len(self._command) == len(
            self._entries[0].actuators) else None

    def reset(self, io: RigIO) -> None:
        self._tick = 0
        for key in self._command:
            self._command[key] = 0.0
        for e in self._entries:
            e.controller.reset(e.io)
        self._signals = self._collect()

    @staticmethod
    def _step(e: _Entry, t: float, y: SignalFrame) -> Mapping[str, float]:
        y.values.take(e.index, out=e.frame.values)  # the method: np.take adds two Python frames
        try:
            return e.controller.step(t, e.frame)
        except Exception as exc:  # noqa: BLE001 - the slot's own fault, named as such
            raise ControllerFault(f"slot {e.slot.name!r} at t={t:.4f} s: {type(exc).__name__}: {exc}") from exc

    def step(self, t: float, y: SignalFrame) -> Mapping[str, float]:
        if self._single is not None:
            return self._step(self._single, t, y)
        command = self._command
        for e in self._entries:
            if self._tick % e.every:
                continue
            out = self._step(e, t, y)
            try:
                for name in e.actuators:
                    command[name] = out[name]
            except (KeyError, TypeError):
                raise ControllerFault(command_problem(out, e.actuators, f"slot {e.slot.name!r}")) from None
            if len(out) != len(e.actuators):
                raise ControllerFault(command_problem(out, e.actuators, f"slot {e.slot.name!r}"))
        self._tick += 1
        return command

    @property
    def signal_values(self):
        """The single slot's ``signal_values`` (see the runner), else None: a bank of several slots
        merges dicts."""
        if self._single is None:
            return None
        return getattr(self._single.controller, "signal_values", None)

    def compiled(self, frame: np.ndarray):
        """The slots' compiled forms (leg_testbench.compiled) behind the gathers of their frames, or None
        (a slot's controller without one; slots at different periods) or LATER (one is not ready)."""
        from .compiled import LATER, Call, CompiledController, own_compiled_form, scatter, take

        inner = []
        for e in self._entries:
            form = e.controller.compiled(e.frame.values) if own_compiled_form(e.controller, "compiled") else None
            if form is None or form is LATER:
                return form
            inner.append(form)
        if self._single is not None:
            e, form = self._single, inner[0]
            gather = Call(take, (frame, e.index.astype(np.int64), e.frame.values))
            return CompiledController((gather,) + tuple(form.calls), form.command_names, form.command, form.signals,
                                      form.sync)
        if any(e.every != 1 for e in self._entries):
            return None  # slots stepping at every n-th tick: Python
        names = tuple(self._command)
        command = np.array(list(self._command.values()))
        signals = np.zeros(sum(len(f.signals) for f in inner))
        calls, start, syncs = [], 0, []
        for e, form in zip(self._entries, inner):
            if set(form.command_names) != set(e.actuators):
                return None
            calls.append(Call(take, (frame, e.index.astype(np.int64), e.frame.values)))
            calls += form.calls
            where = np.array([names.index(n) for n in form.command_names], dtype=np.int64)
            calls.append(Call(scatter, (form.command, where, command)))
            n = len(form.signals)
            calls.append(Call(scatter, (form.signals, np.arange(start, start + n, dtype=np.int64), signals)))
            start += n
            if form.sync is not None:
                syncs.append(form.sync)

        def sync():
            for fn in syncs:
                fn()
            self._command.update(zip(names, command.tolist()))

        return CompiledController(tuple(calls), names, command, signals, sync)

    def signals(self) -> Mapping[str, float]:
        if self._single is not None:
            return self._single.controller.signals()
        signals = self._signals
        for e, names in zip(self._entries, self._signal_names):
            own = e.controller.signals()
            for full, key in names:
                signals[full] = own[key]
        return signals

    def _collect(self) -> dict[str, float]:
        self._signal_names = [[(e.prefix + k, k) for k in e.controller.signals()] for e in self._entries]
        return {full: 0.0 for names in self._signal_names for full, _ in names}


def command_problem(command, actuators: Sequence[str], who: str) -> str:
    """One line naming what is wrong with a controller's command mapping."""
    if not isinstance(command, Mapping):
        return f"{who}: step() returned {type(command).__name__}, not a mapping of actuator name -> command"
    unknown = sorted(set(command) - set(actuators))
    if unknown:
        return f"{who}: unknown actuator {unknown[0]!r}; actuators: {', '.join(actuators)}"
    missing = [a for a in actuators if a not in command]
    return f"{who}: no command for actuator {missing[0]!r}; actuators: {', '.join(actuators)}"
