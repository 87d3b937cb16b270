"""Tendon-sheath (Bowden) cable transmission physics: backlash, cable stiffness, routing-dependent friction.

A joint driven by a pair of antagonistic cables from a drive pulley (seed 000 §2: AT/TA at the ankle,
TFL/TEX at the MTPJ) is modelled in the MJCF as two MuJoCo fixed tendons, one per cable, each with
length ``L = r_d q_drive - r_j q_joint`` (or its negative) and a pull-only spring: ``springlength =
[-big, slack/2]``, so a cable pulls with ``T = k (L - slack/2)`` beyond its slack and never pushes.
Together the two give a dead band of width ``slack`` (the backlash) in ``r_d q_drive - r_j q_joint``.

What MuJoCo lacks is sheath friction that depends on the load and on the routing. A cable sliding in
its sheath around a total wrap angle Φ loses tension as a capstan does, T_out = T_in e^(-μΦ), so the
friction force is T_in (1 - e^(-μΦ)) (Kaneko et al. 1991; Do et al. 2014 [19] of the seed). This
device sets the joint's Coulomb friction (``dof_frictionloss``, solved by MuJoCo's friction
constraint, so stick and slip come out of the solver without chattering) at every physics step to

    f = f0 + r_j (T_a + T_b) (1 - e^(-μΦ))

from the cables' present tensions. The values are used by the next step's constraint build: a lag of
one physics step (0.5 ms on the running foot).

Routing schedule: the seed's Δn disturbance is a change of the tendon-sheath configuration during a
run. A :class:`Routing` gives the total wrap angle Φ [rad], the cable's free length [m] (stiffness
k = EA / L) and a shift of the dead band's centre [m] (re-routing a sheath changes the path length of
one side against the other). :class:`CableTransmission` applies each routing from its start time on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numba import njit

from .errors import BadInput

__all__ = ["Routing", "CablePair", "CableTransmission", "capstan_friction_fraction"]


def capstan_friction_fraction(mu: float, wrap_angle: float) -> float:
    """Share of the input tension lost to sheath friction around wrap angle Φ: 1 - e^(-μΦ)."""
    return 1.0 - math.exp(-mu * wrap_angle)


@dataclass(frozen=True)
class Routing:
    wrap_angle: float  # total wrap angle of the sheath path Φ [rad]
    length: float  # free cable length [m]; k = EA / length
    offset: float = 0.0  # shift of the dead band's centre [m of cable], + pulls the joint positive


@dataclass(frozen=True)
class CablePair:
    """Two antagonistic cables between a drive pulley and a joint pulley.

    ``pull_positive``: the tendon whose tension turns the joint positive (TA, TEX); ``pull_negative``
    the other (AT, TFL). ``schedule``: (start time [s], routing) in increasing time, the first at 0.
    """

    joint: str
    pull_positive: str
    pull_negative: str
    joint_radius: float  # r_j [m], the tendon's coefficient on the joint
    axial_stiffness: float  # EA [N]
    slack: float  # total backlash of the pair, in cable length [m]
    mu: float  # cable-sheath friction coefficient
    base_friction: float  # f0 [N m] at the joint: friction with slack cables (seals, bearings)
    schedule: tuple[tuple[float, Routing], ...]

    def __post_init__(self):
        if not self.schedule or self.schedule[0][0] != 0.0:
            raise BadInput(f"cable pair {self.joint!r}: the routing schedule must start at t = 0")
        times = [t for t, _ in self.schedule]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise BadInput(f"cable pair {self.joint!r}: routing times must increase, got {times}")
        for _, r in self.schedule:
            if not (r.length > 0 and r.wrap_angle >= 0):
                raise BadInput(f"cable pair {self.joint!r}: routing needs length > 0 and wrap angle >= 0")
        if self.slack < 0 or self.axial_stiffness <= 0 or self.mu < 0 or self.base_friction < 0:
            raise BadInput(f"cable pair {self.joint!r}: slack, EA, mu and base friction must be >= 0 (EA > 0)")

    def stiffness(self, routing: Routing) -> float:
        return self.axial_stiffness / routing.length

    def routing_at(self, t: float) -> Routing:
        current = self.schedule[0][1]
        for start, routing in self.schedule:
            if t >= start:
                current = routing
        return current


@njit(cache=True)
def _cable_friction(ints, floats, ten_length, frictionloss):
    """CableTransmission.control without a routing change: each pair's tension (slack cables carry
    none) and the joint friction it gives, the same arithmetic."""
    for i in range(ints.shape[0]):
        k, hi_pos, hi_neg, r_j, f0, fraction = (floats[i, 0], floats[i, 1], floats[i, 2], floats[i, 3], floats[i, 4],
                                                floats[i, 5])
        tp = ten_length[ints[i, 0]] - hi_pos
        tn = ten_length[ints[i, 1]] - hi_neg
        tension = k * ((tp if tp > 0.0 else 0.0) + (tn if tn > 0.0 else 0.0))
        frictionloss[ints[i, 2]] = f0 + r_j * tension * fraction


class _Bound:
    __slots__ = ("pair", "dof", "pos", "neg", "next_index", "fraction", "k", "hi_pos", "hi_neg", "r_j", "f0")


class CableTransmission:
    """Device (runner protocol): applies the routing schedule and the capstan friction of each pair."""

    def __init__(self, pairs: Sequence[CablePair]):
        self.pairs = tuple(pairs)
        self._bound: list[_Bound] = []
        self.model: mujoco.MjModel | None = None

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model = model
        self._bound = []
        for pair in self.pairs:
            b = _Bound()
            b.pair = pair
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, pair.joint)
            b.pos = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, pair.pull_positive)
            b.neg = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, pair.pull_negative)
            if min(jid, b.pos, b.neg) < 0:
                raise BadInput(f"cable pair {pair.joint!r}: the model lacks its joint or tendons "
                               f"{pair.pull_positive!r}/{pair.pull_negative!r}")
            b.dof = int(model.jnt_dofadr[jid])
            b.r_j, b.f0 = pair.joint_radius, pair.base_friction
            b.next_index = 0
            self._bound.append(b)
            self._apply(b, 0)
        self.control(model, data)

    def _apply(self, b: _Bound, index: int) -> None:
        """Routing ``index`` of the pair's schedule into the model (stiffness, dead band, friction share)."""
        model, pair = self.model, b.pair
        routing = pair.schedule[index][1]
        b.k = pair.stiffness(routing)
        half = 0.5 * pair.slack
        # the dead band is [-slack/2, +slack/2] in (r_d q_d - r_j q_j); an offset shifts its centre
        b.hi_pos = half - routing.offset
        b.hi_neg = half + routing.offset
        for tendon, hi in ((b.pos, b.hi_pos), (b.neg, b.hi_neg)):
            model.tendon_stiffness[tendon] = b.k
            model.tendon_lengthspring[tendon, 0] = -1e3  # never pushes
            model.tendon_lengthspring[tendon, 1] = hi
        b.fraction = capstan_friction_fraction(pair.mu, routing.wrap_angle)
        b.next_index = index + 1

    def control(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        t = data.time
        length = data.ten_length.tolist()  # Python floats: cheaper than numpy scalar indexing
        frictionloss = model.dof_frictionloss
        for b in self._bound:
            sched = b.pair.schedule
            if b.next_index < len(sched) and t >= sched[b.next_index][0] - 1e-12:
                self._apply(b, b.next_index)
            tp = length[b.pos] - b.hi_pos
            tn = length[b.neg] - b.hi_neg
            tension = b.k * ((tp if tp > 0.0 else 0.0) + (tn if tn > 0.0 else 0.0))
            frictionloss[b.dof] = b.f0 + b.r_j * tension * b.fraction

    def compiled_control(self, model: mujoco.MjModel, data: mujoco.MjData):
        """:meth:`control` as a compiled-loop part (leg_testbench.compiled), valid until the next routing
        change (a change writes the model: Python applies it, then the loop asks again)."""
        from .compiled import LATER, Call, Form

        pending = [b.pair.schedule[b.next_index][0] for b in self._bound if b.next_index < len(b.pair.schedule)]
        if pending and data.time >= min(pending) - 1e-12:
            return LATER  # due at this step

        bound = self._bound
        ints = np.array([[b.pos, b.neg, b.dof] for b in bound], dtype=np.int64).reshape(-1, 3)
        floats = np.array([[b.k, b.hi_pos, b.hi_neg, b.r_j, b.f0, b.fraction] for b in bound]).reshape(-1, 6)
        return Form((Call(_cable_friction, (ints, floats, data.ten_length, model.dof_frictionloss)),),
                    valid_until=min(pending, default=math.inf))

    # -- readings --------------------------------------------------------------------------------
    def tensions(self, data: mujoco.MjData) -> dict[str, float]:
        """Present tension [N] of every cable, by tendon name."""
        out = {}
        for b in self._bound:
            for tendon, hi, name in ((b.pos, b.hi_pos, b.pair.pull_positive), (b.neg, b.hi_neg, b.pair.pull_negative)):
                out[name] = b.k * max(0.0, float(data.ten_length[tendon]) - hi)
        return out
