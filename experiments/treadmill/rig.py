"""``treadmill``: the instrumented treadmill alone (``models/common/treadmill.xml``), optionally with
a simple load on the belt.

The load (``load_kg`` > 0) is a box resting on the belt at ``load_x``, held in place along x by a
spring-damper tether to the world (slide joints ``load_x`` and ``load_z``, no rotation): the belt
slides under it, so its weight and the friction on it load the force plate as a standing person's
would, at a known, almost constant centre of pressure. It stands in for "a person on the belt" in
``treadmill-compensation``'s simulated mode (seed 002 §2.2); ``indego-treadmill-compensation`` runs
the same protocol under the ``indego_leg`` wearer walking.
Its figures are estimates, not from a seed.

What a controller commands: ``belt_speed`` [m/s, belt surface towards −x, 0–3.6 m/s], the speed
set-point of the treadmill's drive (:class:`BeltDrive`, a device: the plant). The belt motor and its
speed loop are the model's velocity actuator ``belt`` (owned by the drive and the engine's
``Treadmill`` device, never offered to a controller); ``belt_speed`` itself is a command register (a
MuJoCo actuator with zero gain: it puts no force anywhere) that the drive reads. On a new set-point the
drive ramps its speed reference linearly to it over its command interval (``interval``, the protocol's
sample period: the seed's 100 Hz) and holds it there; a controller that sends its profile one interval
ahead therefore gives the belt that profile, linear between the samples. The rig has no sensors of
its own: the plate is read by the experiment's probes.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import math

import mujoco
import numpy as np
from numba import njit

from leg_testbench.perturbation import V_MAX, V_MIN
from leg_testbench.rig import Param, RigDefinition
from leg_testbench.treadmill import Treadmill

LOAD_HALF_SIZE = (0.1, 0.1, 0.1)  # m, box half-sizes (estimate)
FOOT_RADIUS = 0.02  # m
TETHER_STIFFNESS = 4000.0  # N/m: μ m g = 196 N at 20 kg moves it ~5 cm (estimate)

PARAMS = (
    Param("load_kg", 0.0, "kg", "mass of a box resting on the belt (0: unloaded treadmill)", 0.0, 200.0),
    Param("load_x", 0.3, "m", "tether anchor of the box along x (walking area is ±0.8 m)", -0.6, 0.6),
)


BELT = "belt"
SETPOINT = "belt_speed"  # the command register of the belt drive [m/s]


def add_setpoint(spec: mujoco.MjSpec) -> None:
    """The ``belt_speed`` command register: an actuator on the belt slide with zero gain and bias (no force),
    its ctrl limited to the seed's 0–3.6 m/s; :class:`BeltDrive` reads it."""
    act = spec.add_actuator(name=SETPOINT, target=BELT, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.gainprm[0] = 0.0
    act.biastype = mujoco.mjtBias.mjBIAS_NONE
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.ctrlrange = [V_MIN, V_MAX]


class BeltDrive:
    """The treadmill's drive (a device): turns the ``belt_speed`` set-point into the belt motor's speed
    command (the velocity actuator ``belt``, ctrl = −speed). On a new set-point it ramps its speed
    reference linearly from where it is to the set-point over ``interval`` [s] (at most ``max_accel``
    [m/s²]; default unlimited, as the motor's force) and then holds it. It starts at the speed the
    belt runs at when it is reset (the engine's ``Treadmill`` sets that), with that speed as its
    set-point. The set-point is clipped to the register's range."""

    def __init__(self, interval: float, max_accel: float = math.inf):
        if not interval > 0:
            raise ValueError(f"belt drive interval must be > 0, got {interval}")
        self.interval, self.max_accel = float(interval), float(max_accel)

    def owned_actuators(self, model: mujoco.MjModel) -> tuple[int, ...]:
        return (model.actuator(BELT).id,)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        reg = model.actuator(SETPOINT)
        self._reg, self._act = reg.id, model.actuator(BELT).id
        self._lo, self._hi = (float(x) for x in model.actuator_ctrlrange[reg.id])
        self._dof = int(model.joint(BELT).dofadr[0])
        speed = -float(data.qvel[self._dof])  # the speed reference [m/s]
        # speed reference, set-point, ramp rate, time of the last step: one array (the compiled loop shares it)
        self._state = np.array([speed, speed, 0.0, float(data.time)])
        data.ctrl[self._reg] = speed
        data.ctrl[self._act] = -speed
        self._ctrl = data.ctrl  # one view for the run (MjData builds a new one at every access)

    speed = property(lambda self: float(self._state[0]), lambda self, v: self._state.__setitem__(0, v))
    target = property(lambda self: float(self._state[1]), lambda self, v: self._state.__setitem__(1, v))
    rate = property(lambda self: float(self._state[2]), lambda self, v: self._state.__setitem__(2, v))
    _t = property(lambda self: float(self._state[3]), lambda self, v: self._state.__setitem__(3, v))

    def compiled_control(self, model: mujoco.MjModel, data: mujoco.MjData):
        """:meth:`control` as a compiled-loop part (leg_testbench.compiled)."""
        from leg_testbench.compiled import Call, time_view

        limits = np.array([self._lo, self._hi, self.interval, self.max_accel])
        return (Call(_belt_drive, (self._state, limits, time_view(data), self._ctrl, self._reg, self._act)),)

    def control(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        t = data.time
        ctrl = self._ctrl
        target = min(max(float(ctrl[self._reg]), self._lo), self._hi)
        if target != self.target:
            self.target = target
            rate = (target - self.speed) / self.interval
            self.rate = min(max(rate, -self.max_accel), self.max_accel)
        if self.rate:
            speed = self.speed + self.rate * (t - self._t)
            if (self.rate > 0.0) == (speed >= target):
                speed, self.rate = target, 0.0
            self.speed = speed
        self._t = t
        ctrl[self._act] = -self.speed


@njit(cache=True)
def _belt_drive(state, limits, time, ctrl, reg, act):
    """BeltDrive.control on its state array (speed, target, rate, last time): the same arithmetic."""
    t = time[0]
    target = min(max(ctrl[reg], limits[0]), limits[1])
    if target != state[1]:
        state[1] = target
        rate = (target - state[0]) / limits[2]
        state[2] = min(max(rate, -limits[3]), limits[3])
    if state[2] != 0.0:
        speed = state[0] + state[2] * (t - state[3])
        if (state[2] > 0.0) == (speed >= target):
            speed = target
            state[2] = 0.0
        state[0] = speed
    state[3] = t
    ctrl[act] = -state[0]


def edit_spec(spec: mujoco.MjSpec, p: Mapping[str, Any]) -> None:
    add_setpoint(spec)
    mass = float(p["load_kg"])
    if mass <= 0:
        return
    hx, hy, hz = LOAD_HALF_SIZE
    body = spec.worldbody.add_body(name="load", pos=[p["load_x"], 0.0, hz])
    damping = 2.0 * math.sqrt(TETHER_STIFFNESS * mass)  # critically damped tether
    body.add_joint(name="load_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0],
                   stiffness=TETHER_STIFFNESS, damping=damping)
    body.add_joint(name="load_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0], damping=10.0)
    # the box is a picture; it stands on four small spheres (box-box contacts chatter on a moving belt)
    body.add_geom(name="load", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, hz - FOOT_RADIUS], pos=[0, 0, FOOT_RADIUS],
                  mass=mass, contype=0, conaffinity=0, rgba=[0.8, 0.45, 0.2, 1.0])
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        body.add_geom(name=f"load_foot{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[FOOT_RADIUS, 0, 0],
                      pos=[sx * (hx - FOOT_RADIUS), sy * (hy - FOOT_RADIUS), FOOT_RADIUS - hz], mass=0.0,
                      contype=0, conaffinity=0)
        # frictionless contact with the belt: with friction the feet chatter on the sliding belt
        # (MuJoCo soft contacts; ~470 N SD in Fz at 1.2 m/s), which no real load would do
        spec.add_pair(geomname1=f"load_foot{i}", geomname2="belt", condim=1)


RIG = RigDefinition(
    name="treadmill",
    scene=Path("common/treadmill.xml"),
    description="instrumented single-belt treadmill alone, optionally with a tethered box on the belt",
    params=PARAMS,
    edit_spec=edit_spec,
    control_period=0.01,
    # an env (envs.load("treadmill")) gets the belt and its drive at the rig's 100 Hz command rate:
    # its action is the belt_speed set-point, as an experiment's controller's is
    env_devices=lambda p: (Treadmill(0.0), BeltDrive(0.01)),
    bench_experiment="treadmill-compensation",
    actuator_units={"belt_speed": "m/s"},  # a speed set-point register (the BeltDrive device acts on it)
)
