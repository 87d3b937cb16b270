"""The protocol side of the Int²Bot's tracking controller (controllers/int2bot_tracking.py): its slot,
the protocol's inputs to it and the friction-compensation switch.

A protocol gives a reference as any function of time returning (q_d, q̇_d, q̈_d) in the seed's
convention [rad, rad/s, rad/s²]; :class:`ReferenceInput` hands it to the controller as
``reference/ankle``, ``reference/knee`` and their ``*_velocity``/``*_acceleration`` in the rig's natural
convention (ankle = π - ψ, knee = φ). :class:`FrictionSwitch` gives
``protocol/friction_compensation_on``: 0 before the protocol's ``fc_switch_time``, 1 from then on.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np
from numba import njit

from leg_testbench.control import ControllerContext, SignalInfo, Slot
from leg_testbench.controllers.int2bot_tracking import PARAMS as TRACKING_PARAMS
from leg_testbench.controllers.int2bot_tracking import READS, WRITES, Int2BotTrackingController
from leg_testbench.rig import Param

from . import rig  # (not `from .rig import RIG`: the package scan would find the rig twice)

Reference = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]

PROTOCOL_PARAMS = (
    Param("friction_compensation", True, "", "switch friction compensation on at fc_switch_time"),
    Param("fc_switch_time", 2.25, "s", "time friction compensation is switched on (seed Fig. 5)", 0.0, 1e6),
)
# The parameters an experiment with this controller offers: the controller's own and the switch.
CONTROL_PARAMS = TRACKING_PARAMS[:3] + PROTOCOL_PARAMS + TRACKING_PARAMS[3:]

REFERENCE_INPUTS = (
    SignalInfo("reference/ankle", "rad", description="ankle reference angle (dorsiflexion > 0, 0 upright)"),
    SignalInfo("reference/knee", "rad", description="knee reference angle (flexion > 0, 0 straight)"),
    SignalInfo("reference/ankle_velocity", "rad/s", description="ankle reference velocity"),
    SignalInfo("reference/knee_velocity", "rad/s", description="knee reference velocity"),
    SignalInfo("reference/ankle_acceleration", "rad/s^2", description="ankle reference acceleration"),
    SignalInfo("reference/knee_acceleration", "rad/s^2", description="knee reference acceleration"),
)
SWITCH_INPUTS = (
    SignalInfo("protocol/friction_compensation_on", "", 0.0, 1.0,
               description="1 while the protocol has friction compensation on (from fc_switch_time), else 0"),
)
INPUTS = REFERENCE_INPUTS + SWITCH_INPUTS

SLOT = Slot("joints", "computed torque + fuzzy friction compensation on ankle and knee (seed §IV)",
            sensors=READS, actuators=WRITES, period=rig.RIG.control_period)


def tracking_controller(ctx: ControllerContext) -> Int2BotTrackingController:
    """The shipped controller of the ``joints`` slot (its gains from the run's parameters)."""
    return Int2BotTrackingController(ctx.params, ctx.constants, ctx.period)


class ReferenceInput:
    """The protocol's reference (seed convention) as the controller's ``reference/*`` inputs (natural)."""

    infos = REFERENCE_INPUTS

    def __init__(self, reference: Reference):
        self.reference = reference
        self._values = getattr(reference, "values", None)  # floats, where the reference offers them

    def read(self, t: float, data, out: np.ndarray) -> None:
        if self._values is not None:
            q0, q1, qd0, qd1, qdd0, qdd1 = self._values(t)
        else:
            q, qd, qdd = self.reference(t)
            q0, q1, qd0, qd1, qdd0, qdd1 = q[0], q[1], qd[0], qd[1], qdd[0], qdd[1]
        # ankle = π - ψ: exact for ψ in [π/2, 2π] (Sterbenz), so π - ankle gives ψ back bit for bit
        out[0], out[1] = math.pi - q0, q1
        out[2], out[3] = -qd0, qd1
        out[4], out[5] = -qdd0, qdd1


    def compiled(self, model, data, out: np.ndarray):
        """As a compiled-loop part, where the reference offers a kernel of its values."""
        fn = getattr(self.reference, "compiled", None)
        return fn(out) if fn is not None else None


@njit(cache=True)
def _switch(t, switch_time, out):
    out[0] = 1.0 if t >= switch_time else 0.0


class FrictionSwitch:
    """``protocol/friction_compensation_on``: 1 from ``switch_time`` on (never when it is inf)."""

    infos = SWITCH_INPUTS

    def __init__(self, switch_time: float):
        self.switch_time = switch_time

    def read(self, t: float, data, out: np.ndarray) -> None:
        out[0] = 1.0 if t >= self.switch_time else 0.0

    def compiled(self, model, data, out: np.ndarray):
        from leg_testbench.compiled import Call

        return (Call(_switch, (float(self.switch_time), out)),)


def switch_time(p: Mapping) -> float:
    """When the protocol switches the compensation on (inf: never)."""
    return p["fc_switch_time"] if p["friction_compensation"] else math.inf
