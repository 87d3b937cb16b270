"""``coman-walk``: COMAN walks on the running treadmill under the dynamically scaled Geyer–Herr reflex
controller (seed 001 §III-B, §IV-A).

Start (seed §IV-A): the robot hangs from a rope at a hook above the torso (a one-sided spring-damper,
:class:`SuspensionRope`) in the GH2010 initial posture (reference §4.5 mapped to COMAN: left leg in
stance, right leg swinging forward), the lowest sole ``drop_mm`` above the belt; the hook is lowered at
``lower_speed`` until the rope is slack for good. A joint PD holds the posture until a foot first
loads its F/T sensor; that contact starts the reflex chain (controllers/coman_reflex.py). The robot is
at rest in the world while the belt runs, i.e. it starts at the belt speed over the belt.

Control, two slots (controllers/coman_walk.py): ``legs`` (main), the scaled GH controller (14 virtual
muscles, 4 substeps per 1 ms tick) gives the six SEA torque references; non-sagittal leg joints and the
waist track zero. ``arms``: the arms hold the protocol's posture (planar). ``mode=3d`` (which by default
brings the shipped 3d set, ``operator=true`` and ``arm_control=torque``: :meth:`ComanWalk.implied_defaults`): eq. (5) Cartesian impedance on both arms (torque-driven shoulder sagittal, lateral and
elbow; shoulder yaw held; x and J in the pelvis-origin, world-axes frame of §III-C, from the controller's
own kinematic model fed by the encoders and the IMU) and a simulated operator at each wrist, a spring in
y only (:class:`Operator`): by default (``operator_model=active``) a person's lateral balance reaction to
the trunk's roll and roll rate, 0.15 s late and limited to 60 N per wrist; ``operator_model=passive``: the
hands move at once against the waist's lateral drift (``operator_balance``); the arm-force plot of Fig. 4. The protocol's inputs ``reference/<J>`` [rad] give
both slots the posture the robot is placed in (:data:`INPUTS`). The SEA torque loops are the plant's.

Belt: ``treadmill_speed`` (0.4 m/s, the seed's simulated speed); by default self-paced
(``belt_pacing`` > 0: v = max(v0 + k x_waist, ``belt_min_speed``), the common self-paced treadmill law with
a floor of 0.2 m/s, the seed's real-robot belt speed), so the robot stays on the 1.6 m walking area while
its own gait sets the speed, and cannot stay on by standing; ``belt_pacing=0`` is the fixed belt.

Bumps (seed §III-D): with ``bump_height_m`` > 0 a trapezoidal bump (rig ``bumps``: base 0.16 m, top
0.08 m, 0.10 m wide) is placed in a foot's lane, beside the stance foot, when that foot lifts off,
and rides with the belt. During a campaign the height rises linearly from 0 to ``bump_final_m`` over
the generations (:meth:`ComanWalk.campaign_overrides`, read by leg_testbench.optimize.campaign).
With ``bump_ramp_s`` > 0 the bumps instead grow within the run, from 0 to ``bump_height_m`` over that time
(metric ``bump_height_reached_m``).

Metrics: steps (touch-downs of both feet), fell, walk_time_s, mean_speed_m_s (over the belt: waist
travel in the belt frame / time, after ``settle_s``), stride_time_s, step_length_m (speed × stride / 2),
knee_stance_min_deg (median over stances of the smallest knee flexion, seed Fig. 1 convention: 0 =
stretched, < 0 hyperextended), knee_stance_mean_deg (the knee's mean over all stance samples, both legs),
swing_knee_max_deg, foot_roll_deg (median over stances of the largest foot pitch
while loaded, toe down: the foot rolls instead of staying flat), waist_height_mean_m, cost_of_transport
(positive mechanical work of the six SEA motors / (m g distance)), metabolic_j_per_m and metabolic_cot
(virtual muscles, Umberger 2003, controllers/coman_reflex.py, as the legs' controller reports them in its
signal ``metabolic_power_w``), walk_cost (the optimiser's staged objective, :func:`staged_cost`). The
controller's time per tick is ``leg-testbench bench --rig coman``'s (a wall-clock figure is no metric:
two runs of one controller must give the same metrics).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numba import njit

from leg_testbench import kernels
from leg_testbench.compiled import mj_objectVelocity

from leg_testbench.controllers.arm_impedance import STIFFNESS as ARM_STIFFNESS
from leg_testbench.controllers.coman_reflex import HUMAN_STANCE_THRESHOLD, ComanReflex, coman_scale
from leg_testbench.controllers.coman_walk import (ARM_JOINTS, GH_ORDER, ArmKinematics, ComanArms, ComanLegs,
                                                  arms_actuators, arms_sensors, legs_actuators, legs_sensors,
                                                  robot_masses)
from leg_testbench.controllers.reflex_geyer_herr import GHReflexParams
from leg_testbench.control import ControllerContext, Slot
from leg_testbench.errors import BadInput
from leg_testbench.experiment import (DurationNeed, Experiment, RunContext, Setup, initial_perturbation_param,
                                      perturbed)
from leg_testbench.gait import detect_events
from leg_testbench.models import MODELS_DIR
from leg_testbench.rig import Param, Rig
from leg_testbench.sim import RunResult
from leg_testbench.treadmill import Treadmill

from .stand import PlaceFreeBase, PostureInput, posture_infos, standing_height
from ..gh2010_walker.walker import TUNABLE_GAINS, touchdowns
from .rig import (BUMP_HEIGHT, BUMP_HIDDEN_Z, SEA_JOINTS, STAND_HEIGHT, STIFF_JOINTS, onboard_model, sea_device,
                  treadmill_device)

MODELS = MODELS_DIR
SHIPPED_FILE = MODELS / "coman" / "coman_walk_params.json"
SHIPPED_3D_FILE = MODELS / "coman" / "coman_walk_params_3d.json"  # mode=3d's defaults (implied_defaults)
WALKER_FILE = MODELS / "gh2010_walker" / "gh2010_walker_cmaes.json"
LEG_LENGTH = STAND_HEIGHT  # hip axis (waist origin) to sole, straight leg [m]
FALL_HEIGHT = 0.6 * LEG_LENGTH  # GH2010's fall criterion (hip below 0.6 leg lengths), scaled
BELT_HALF_LENGTH = 0.75  # [m] the walking area is x in [-0.8, 0.8]; beyond this the robot left the belt
# GH2010 initial posture (reference §4.5), COMAN angles [deg]: GH ankle 85 -> -5, knee 175 -> 5, hip 175 -> -5
INITIAL_DEG = {"LAnkSag": -5.0, "LKneeSag": 5.0, "LHipSag": -5.0, "RAnkSag": 0.0, "RKneeSag": 5.0, "RHipSag": -40.0}
TARGET_SPEED = 0.5  # [m/s] seed §III-D
ARM_FORCE = "controller/arms/arm_force_{s}_{a}"  # the arms slot's signal (Fig. 4), when its controller has it


def base_gains() -> tuple[dict[str, float], str]:
    """The gain set coman-walk starts from: the shipped COMAN set if there is one, else the GH2010
    walker's CMA-ES set (the seed's procedure: a human-size set, dynamically scaled)."""
    for path in (SHIPPED_FILE, WALKER_FILE):
        if path.exists():
            return {k: float(v) for k, v in json.loads(path.read_text())["params"].items() if k in TUNABLE_GAINS}, path.name
    return {}, "code"


@functools.cache
def shipped_3d_params() -> dict[str, Any]:
    """The shipped 3d set's parameters (gains, ``mode``, ``operator``, ``arm_control``)."""
    return dict(json.loads(SHIPPED_3D_FILE.read_text())["params"])


_BASE, _BASE_SOURCE = base_gains()
_CODE = GHReflexParams()
GAIN_PARAMS = tuple(Param(k, float(_BASE.get(k, getattr(_CODE, k))), "", f"reflex parameter {k} (GH2010 units, "
                          f"scaled to COMAN by the controller); default from {_BASE_SOURCE}", lo, hi)
                    for k, (lo, hi) in TUNABLE_GAINS.items())


def reflex_params(p: Mapping[str, Any]) -> GHReflexParams:
    return GHReflexParams(**{k: float(p[k]) for k in TUNABLE_GAINS})


def staged_cost(walk_time: float, duration: float, full: bool, speed: float, energy_per_m: float,
                beta_speed: float = 20.0, beta_energy: float = 1e-4, target: float = TARGET_SPEED,
                band: float = 0.05, knee_deg: float = 0.0, knee_band_deg: float = 5.0,
                beta_knee: float = 0.0) -> float:
    """Seed 001 §III-D staged objective as one cost to minimise (each stage below the previous):

    * not walked the whole run: 3 − walk_time / duration                          ∈ [2, 3]
    * walked, |speed − target| > band: 2 − f(speed), f = exp(−β (x − x_des)²)    ∈ [1, 2)
    * within the band: 1 − f(E), x = metabolic energy per distance [J/m], x_des = 0  ∈ [0, 1)

    α = 1; β_speed = 20 s²/m² (f = 0.95 at 0.05 m/s off, 0.17 at 0.3 m/s off) and β_energy = 1e-4 m²/J²
    (f = 0.37 at 100 J/m, 0.06 at 170 J/m: the walking sets spend 150-200 J/m; 0.01 m²/J² made f = 0 for
    every walker, a stage without a gradient) are choices here (the seed gives no values).

    Not in the seed (issue 18): with ``beta_knee`` > 0 the last stage is 1 − f(E) g(k̄), g = exp(−β_knee
    max(|k̄| − knee_band_deg, 0)²) of the mean stance knee k̄ [deg]: resting on the knee's hard stop costs
    no muscle work, so the energy stage alone rewards it (the seed's robot walks with its stance knee
    near 0°). β_knee = 0 is the seed's objective as printed."""
    if not full:
        return 3.0 - min(max(walk_time / duration, 0.0), 1.0)
    if abs(speed - target) > band:
        return 2.0 - math.exp(-beta_speed * (speed - target) ** 2)
    knee = math.exp(-beta_knee * max(abs(knee_deg) - knee_band_deg, 0.0) ** 2) if beta_knee > 0 else 1.0
    return 1.0 - math.exp(-beta_energy * energy_per_m ** 2) * knee


class SuspensionRope:
    """The rope of seed §IV-A: a one-sided spring-damper from a hook ``hook_offset`` above the torso
    origin to an anchor lowered at ``lower_speed`` from its initial height (rope taut at t = 0 with the
    robot's weight on it) and unhooked once lowered ``release_depth``; pendulum-like horizontal pull T (x_anchor − x_hook)/``length``. Applied as
    xfrc_applied on the torso at every physics step; zero once slack."""

    def __init__(self, rig: Rig, lower_speed: float, stiffness: float = 2.0e4, damping: float = 600.0,
                 length: float = 1.0, hook_offset: float = 0.35, release_depth: float = 0.1):
        self.body = rig.body_id("DWYTorso")
        self.weight = float(rig.model.body_subtreemass[rig.body_id("Waist")] * 9.81)
        self.k, self.c, self.length, self.offset, self.speed = stiffness, damping, length, hook_offset, lower_speed
        self.release_time = release_depth / lower_speed  # the hook is unhooked once lowered this far
        self._state = np.zeros(2)  # tension [N], unhooked (1.0): one array, shared with the compiled loop

    tension = property(lambda self: float(self._state[0]))
    _released = property(lambda self: bool(self._state[1]))

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        mujoco.mj_kinematics(model, data)
        hook = self._hook(data)
        self.x0, self.z0 = float(hook[0]), float(hook[2]) + self.weight / self.k  # taut, carrying the weight
        self._state[:] = 0.0
        self._vel = np.zeros(6)

    def _hook(self, data: mujoco.MjData) -> np.ndarray:
        return data.xpos[self.body] + data.xmat[self.body].reshape(3, 3) @ np.array([0.0, 0.0, self.offset])

    def _args(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple:
        settings = np.array([self.release_time, self.z0, self.x0, self.speed, self.k, self.c, self.length,
                             self.offset])
        return (np.uintp(model._address), np.uintp(data._address), self.body, settings, self._state, data.xpos,
                data.xmat, data.xipos, data.xfrc_applied, np.uintp(self._vel.ctypes.data), self._vel)

    def control(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if kernels.enabled():
            _rope(data.time, *self._args(model, data))
            return
        if data.time > self.release_time:  # unhooked for good: zero the force once, then nothing
            if not self._released:
                data.xfrc_applied[self.body] = 0.0
                self._state[:] = (0.0, 1.0)
            return
        hook = self._hook(data)
        stretch = self.z0 - self.speed * data.time - hook[2]
        f = data.xfrc_applied[self.body]
        if stretch <= 0.0:
            f[:] = 0.0
            self._state[0] = 0.0
            return
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, self.body, vel, 0)
        t = max(self.k * stretch - self.c * vel[5], 0.0)
        force = np.array([t * (self.x0 - hook[0]) / self.length, 0.0, t])
        f[:3] = force
        f[3:] = np.cross(hook - data.xipos[self.body], force)
        self._state[0] = t

    def compiled_control(self, model: mujoco.MjModel, data: mujoco.MjData):
        """:meth:`control` as a compiled-loop part."""
        from leg_testbench.compiled import Call

        return (Call(_rope, self._args(model, data), with_time=True),)


_OBJ_BODY = int(mujoco.mjtObj.mjOBJ_BODY)


@njit(cache=True)
def _rope(t, mp, dp, body, settings, state, xpos, xmat, xipos, xfrc, vel_address, vel):
    """SuspensionRope.control in scalars: the hook a = p + R (0, 0, offset) (= R's third column times the
    offset, as the matrix product gives it), the one-sided spring-damper, its pull and moment a x F."""
    release, z0, x0, speed, k, c, length, offset = (settings[0], settings[1], settings[2], settings[3], settings[4],
                                                    settings[5], settings[6], settings[7])
    if t > release:
        if state[1] == 0.0:
            xfrc[body, :] = 0.0
            state[0], state[1] = 0.0, 1.0
        return
    hx = xpos[body, 0] + xmat[body, 2] * offset
    hy = xpos[body, 1] + xmat[body, 5] * offset
    hz = xpos[body, 2] + xmat[body, 8] * offset
    stretch = z0 - speed * t - hz
    if stretch <= 0.0:
        xfrc[body, :] = 0.0
        state[0] = 0.0
        return
    mj_objectVelocity(mp, dp, _OBJ_BODY, body, vel_address, 0)
    tension = k * stretch - c * vel[5]
    if 0.0 > tension:
        tension = 0.0
    fx, fz = tension * (x0 - hx) / length, tension
    rx, ry, rz = hx - xipos[body, 0], hy - xipos[body, 1], hz - xipos[body, 2]
    xfrc[body, 0], xfrc[body, 1], xfrc[body, 2] = fx, 0.0, fz
    xfrc[body, 3] = ry * fz - rz * 0.0  # np.cross(r, F), F = (fx, 0, fz)
    xfrc[body, 4] = rz * fx - rx * fz
    xfrc[body, 5] = rx * 0.0 - ry * fx
    state[0] = tension


class BeltPacer:
    """Self-paced belt: v = max(v0 + k x_waist, v_min), written over the treadmill device's speed command
    (this device runs after the rig's treadmill at every physics step). The floor v_min keeps the belt
    running, so standing still is not a way to stay on it."""

    def __init__(self, rig: Rig, v0: float, gain: float, v_min: float):
        self.v0, self.gain, self.v_min = v0, gain, v_min
        self.waist = rig.body_id("Waist")
        self.act = Treadmill.owned_actuators(rig.model)[0]

    def reset(self, model, data) -> None:
        pass

    def control(self, model, data) -> None:
        data.ctrl[self.act] = -max(self.v0 + self.gain * data.xpos[self.waist, 0], self.v_min)

    def compiled_control(self, model, data):
        from leg_testbench.compiled import Call

        return (Call(_pace_belt, (data.ctrl, data.xpos, self.act, self.waist, float(self.v0), float(self.gain),
                                  float(self.v_min))),)


@njit(cache=True)
def _pace_belt(ctrl, xpos, act, waist, v0, gain, v_min):
    """BeltPacer.control: v = max(v0 + k x_waist, v_min) (max as Python's: the first of equals)."""
    v = v0 + gain * xpos[waist, 0]
    ctrl[act] = -(v_min if v_min > v else v)


class BumpPlacer:
    """Seed §III-D bumps: when a foot lifts off (its F/T fz below ``threshold``), its lane's bump is put
    beside the stance foot (x of the stance ankle, y of the lifting foot), protruding ``height`` above
    the belt (with ``ramp`` > 0: ``height`` × min(t / ramp, 1), growing during the run), and then rides
    with the belt."""

    def __init__(self, rig: Rig, height: float, threshold: float, ramp: float = 0.0):
        m = rig.model
        self.height, self.threshold, self.ramp = height, threshold, ramp
        self.tm = treadmill_device(rig)
        self.mocap = [int(m.body_mocapid[rig.body_id(f"{s}_bump")]) for s in "lr"]
        self.ft = [rig.sensor_adr(f"{s}_leg_ft_force")[0] + 2 for s in "lr"]
        self.ankle = [rig.site_id(f"{s}_ankle") for s in "lr"]
        self.loaded = [True, True]
        self.x_belt = [0.0, 0.0]  # bump position in the belt frame (x + travel)

    def reset(self, model, data) -> None:
        for i in self.mocap:
            data.mocap_pos[i] = [0.0, 0.0, BUMP_HIDDEN_Z]
        self.loaded = [True, True]

    def control(self, model, data) -> None:
        travel = self.tm.belt_travel(data)
        for s in range(2):
            loaded = -data.sensordata[self.ft[s]] > self.threshold
            if self.loaded[s] and not loaded and -data.sensordata[self.ft[1 - s]] > self.threshold:
                other = self.ankle[1 - s]
                self.x_belt[s] = data.site_xpos[other, 0] + 0.03 + travel  # beside the stance foot's centre
                data.mocap_pos[self.mocap[s], 1] = data.site_xpos[self.ankle[s], 1]
                data.mocap_pos[self.mocap[s], 2] = self.height_at(data.time) - BUMP_HEIGHT
            self.loaded[s] = loaded
            data.mocap_pos[self.mocap[s], 0] = self.x_belt[s] - travel

    def height_at(self, t: float) -> float:
        return ramped_height(self.height, self.ramp, t)


def ramped_height(height: float, ramp: float, t: float) -> float:
    """A bump's height placed at time t: growing linearly to ``height`` over ``ramp`` s (0: at once)."""
    return height * min(t / ramp, 1.0) if ramp > 0 else height


class DelayLine:
    """A pure delay of ``n`` samples: :meth:`push` stores this step's values and returns the values pushed
    ``n`` calls before (until then, those :meth:`reset` filled it with). Pushed once per physics step it
    delays by exactly n × timestep; ``n`` = 0 passes the values through."""

    def __init__(self, n: int, values: tuple = (0.0,)):
        self.n = int(n)
        self.reset(values)

    def reset(self, values: tuple) -> None:
        self._buf = [tuple(values)] * max(self.n, 1)
        self._i = 0

    def push(self, values: tuple) -> tuple:
        if self.n == 0:
            return values
        i = self._i
        out, self._buf[i] = self._buf[i], values
        self._i = i + 1 if i + 1 < self.n else 0
        return out


class Operator:
    """Seed §IV-A: an operator holding both wrists, giving only lateral balance. Each hand holds its wrist
    with a spring-damper: stiff in world y (``stiffness``, ``damping``) towards the hand's lateral place,
    soft in x and z (``follow_stiffness``, ``follow_damping``) towards where the wrist started relative to
    the pelvis: the operator follows the robot in x and z and keeps the gripped wrists from drifting
    (with the seed's k_x = k_z = 0 the arm itself does not). The hands' lateral place is the wrists'
    initial y plus a shift s, the same for both hands:

    * passive (``active=False``): with ``balance`` > 0 the hands move sideways against the waist's lateral
      drift at once, s = −balance (y_waist − y_waist,0) − balance_rate ẏ_waist, as the seed's human did
      ("the movement of the hands, operated by the human, induced significant forces along the Ŷ
      direction", §IV-B);
    * active (``active=True``): a person's lateral balance reaction to the trunk's roll φ (waist roll about
      world x, > 0 leaning to −y) and roll rate, seen ``delay`` s late (a pure delay line at the physics
      rate, :class:`DelayLine`): s = (K_a φ(t−τ) + D_a φ̇(t−τ)) / (2 h_w k_s), sized so that the two hands'
      shift puts the roll torque K_a φ + D_a φ̇ (``roll_stiffness``, ``roll_damping``) on the robot through
      the grip k in series with the arm's eq. (5) k_y (k_s = k k_y / (k + k_y)) at the wrists' height h_w
      over the soles. The grip spring itself acts at once (the hand's intrinsic stiffness), a roll
      stiffness K_i = 2 k_s h_w² (:meth:`roll_stiffness`). The lateral force on each wrist is limited to
      ±``force_limit`` (what a person applies comfortably; the model card). ``balance`` is not used.
      ``sense="lean"`` reacts instead to the trunk's lean over the soles, −(y_waist − y_waist,0) / STAND_HEIGHT,
      and its rate (the waist also sways sideways over leaning legs under a level pelvis).
    """

    def __init__(self, rig: Rig, stiffness: float, damping: float, balance: float = 0.0, balance_rate: float = 0.0,
                 follow_stiffness: float = 0.0, follow_damping: float = 0.0, *, active: bool = False,
                 roll_stiffness: float = 0.0, roll_damping: float = 0.0, delay: float = 0.0,
                 force_limit: float = math.inf, arm_stiffness: float = ARM_STIFFNESS[1], sense: str = "roll"):
        self.sites = [rig.site_id(f"{s}_wrist") for s in "lr"]
        self.bodies = [int(rig.model.site_bodyid[i]) for i in self.sites]
        self.waist = rig.body_id("Waist")
        self.k = np.array([follow_stiffness, stiffness, follow_stiffness])
        self.c = np.array([follow_damping, damping, follow_damping])
        self.balance, self.balance_rate = balance, balance_rate
        self.active, self.roll_k, self.roll_d, self.force_limit = active, roll_stiffness, roll_damping, force_limit
        if sense not in ("lean", "roll"):
            raise ValueError(f"operator sense must be 'lean' or 'roll', got {sense!r}")
        self.sense = sense
        # series stiffness of the grip and the arm's lateral impedance [N/m]
        self.series_stiffness = stiffness * arm_stiffness / (stiffness + arm_stiffness) if stiffness > 0 else 0.0
        self.line = DelayLine(int(round(delay / rig.model.opt.timestep)), (0.0, 0.0))
        self.delay = self.line.n * rig.model.opt.timestep  # the delay as the physics rate gives it [s]
        self.force = np.zeros(2)  # lateral force on each wrist [N]
        self._vel = np.zeros(6)
        self._waist_vel = np.zeros(6)

    def reset(self, model, data) -> None:
        mujoco.mj_kinematics(model, data)
        self.offset = [data.site_xpos[s] - data.xpos[self.waist] for s in self.sites]
        self.y0 = [float(data.site_xpos[s, 1]) for s in self.sites]
        self.waist_y0 = float(data.xpos[self.waist, 1])
        # wrists' height over the soles (legs straight below the waist: STAND_HEIGHT) [m]
        sole = float(data.xpos[self.waist, 2]) - STAND_HEIGHT
        self.wrist_height = float(np.mean([data.site_xpos[s, 2] for s in self.sites])) - sole
        lever = 2.0 * self.wrist_height * self.series_stiffness  # roll torque per metre of hand shift
        self.gain_p = self.roll_k / lever if lever > 0 else 0.0  # [m/rad]
        self.gain_d = self.roll_d / lever if lever > 0 else 0.0  # [m s/rad]
        self.line.reset((0.0, 0.0))  # the robot hangs upright at rest until the operator sees otherwise

    def roll_stiffness(self) -> float:
        """Static roll stiffness [N m/rad] the operator gives (after :meth:`reset`): the grips in series with
        the arms, 2 k_s h_w², plus, active, the delayed reaction's K_a (passive: the hands' shift against
        the waist's drift, 2 k_s h_w × balance × h_waist, with h_waist = STAND_HEIGHT)."""
        grip = 2.0 * self.series_stiffness * self.wrist_height ** 2
        if self.active:
            return grip + self.roll_k
        return grip + 2.0 * self.series_stiffness * self.wrist_height * self.balance * STAND_HEIGHT

    def control(self, model, data) -> None:
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, self.waist, self._waist_vel, 0)
        waist = data.xpos[self.waist]
        if self.active:
            if self.sense == "roll":  # the pelvis' roll about world x and its rate
                R = data.xmat[self.waist]
                seen = (math.atan2(R[7], R[8]), float(self._waist_vel[0]))
            else:  # the trunk's lean over the soles: the waist's lateral drift over its height
                seen = (-(float(waist[1]) - self.waist_y0) / STAND_HEIGHT, -float(self._waist_vel[4]) / STAND_HEIGHT)
            lean, rate = self.line.push(seen)
            shift = self.gain_p * lean + self.gain_d * rate
        else:
            shift = -self.balance * (waist[1] - self.waist_y0) - self.balance_rate * self._waist_vel[4]
        for i, (s, b) in enumerate(zip(self.sites, self.bodies)):
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, s, self._vel, 0)
            hand = waist + self.offset[i]
            hand[1] = self.y0[i] + shift
            relative_velocity = self._vel[3:] - self._waist_vel[3:]
            relative_velocity[1] = self._vel[4]  # the hand follows the robot in x and z, not in y
            force = -self.k * (data.site_xpos[s] - hand) - self.c * relative_velocity
            if self.active:  # what a person applies: at most force_limit sideways
                force[1] = min(max(force[1], -self.force_limit), self.force_limit)
            data.xfrc_applied[b, :3] = force
            data.xfrc_applied[b, 3:] = np.cross(data.site_xpos[s] - data.xipos[b], force)
            self.force[i] = force[1]


class WalkProbe:
    """Ground truth for the metrics: waist pose, belt speed and travel, SEA motor power, rope tension,
    foot pitch (toe down > 0), each sole's forward speed over the belt surface (foot slip when flat)."""

    after_step = True

    def __init__(self, rig: Rig, rope: SuspensionRope | None, operator: Operator | None):
        self.rig, self.rope, self.operator = rig, rope, operator
        self.waist = rig.body_id("Waist")
        self.feet = [rig.body_id(b) for b in ("LFoot", "RFoot")]
        self.tm = treadmill_device(rig)
        self.sea = sea_device(rig)
        self._rotor_dofs = [rig.dof_adr(f"{j}_rotor") for j in SEA_JOINTS]
        self._belt_dof: int | None = None  # the belt's dof, known once the treadmill has been reset
        self._data = None  # the MjData whose array views are cached below
        self.soles = [mujoco.mj_name2id(rig.model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in ("l_foot", "r_foot")]
        self._vel = np.zeros(6)
        self.names = ("waist_x", "waist_z", "waist_pitch", "belt_speed", "belt_travel", "motor_power_pos",
                      "rope_tension", "l_foot_pitch", "r_foot_pitch", "operator_fy_l", "operator_fy_r",
                      "l_sole_over_belt", "r_sole_over_belt")

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        # Python floats and one list per MjData array: numpy's per-call cost on 3x3 rotations would
        # exceed the physics step here (this runs at every control tick)
        w = self.waist
        if self._belt_dof is None:
            self._belt = next(iter(self.tm.belts.values()))  # coman's treadmill has one belt
            self._belt_dof = self._belt.dadr
        if data is not self._data:  # MjData's array properties build a new view at every access
            self._data, self._xpos, self._xmat, self._qpos, self._qvel = data, data.xpos, data.xmat, data.qpos, data.qvel
        xmat = self._xmat
        x, _, z = self._xpos[w].tolist()
        R = xmat[w].tolist()  # row-major 3x3: R[0, 0] = R[0], R[2, 0] = R[6]
        out[0], out[1], out[2] = x, z, math.atan2(-R[6], R[0])
        qvel = self._qvel.tolist()
        belt_speed = -qvel[self._belt_dof]  # Treadmill.belt_speed, without its name lookup
        out[3] = belt_speed
        belt = self._belt
        out[4] = -(float(self._qpos[belt.qadr]) + float(self.tm.offsets[belt.index]))  # Treadmill.belt_travel
        power = 0.0  # positive SEA motor power, summed in joint order as np.sum does for six terms
        for torque, dof in zip(self.sea.motor_torque.tolist(), self._rotor_dofs):
            p = torque * qvel[dof]
            if p > 0.0:
                power += p
        out[5] = power
        out[6] = self.rope.tension if self.rope is not None else 0.0
        for i, b in enumerate(self.feet):
            Rf = xmat[b].tolist()
            out[7 + i] = math.atan2(-Rf[6], Rf[0])
        if self.operator is not None:
            out[9], out[10] = self.operator.force
        else:
            out[9] = out[10] = 0.0
        model, vel, geom = self.rig.model, self._vel, mujoco.mjtObj.mjOBJ_GEOM
        for i, g in enumerate(self.soles):  # the belt top moves at −belt_speed in x
            mujoco.mj_objectVelocity(model, data, geom, g, vel, 0)
            out[11 + i] = float(vel[3]) + belt_speed

    def compiled(self, model: mujoco.MjModel, data: mujoco.MjData, start: int, stop: int):
        """:meth:`read` as a compiled-loop part, without the active operator (its forces are Python)."""
        from leg_testbench.compiled import Call

        if self.operator is not None:
            return None
        belt = next(iter(self.tm.belts.values()))
        rope = self.rope._state if self.rope is not None else np.zeros(2)
        ints = np.array([self.waist, *self.feet, belt.dadr, belt.qadr, belt.index, *self.soles,
                         int(mujoco.mjtObj.mjOBJ_GEOM)], dtype=np.int64)
        return (Call(_walk_probe, (start, np.uintp(model._address), np.uintp(data._address), ints, data.xpos,
                                   data.xmat, data.qpos, data.qvel, self.tm.offsets, self.sea.motor_torque,
                                   np.array(self._rotor_dofs, dtype=np.int64), np.uintp(self._vel.ctypes.data),
                                   self._vel, rope)),)


@njit(cache=True)
def _walk_probe(t, row, start, mp, dp, ints, xpos, xmat, qpos, qvel, offsets, motor_torque, rotor_dofs, vel_address,
                vel, rope):
    """WalkProbe.read without the active operator: the same operations in the same order."""
    waist, l_foot, r_foot, belt_dof, belt_qadr, belt_index, l_sole, r_sole, geom = (
        ints[0], ints[1], ints[2], ints[3], ints[4], ints[5], ints[6], ints[7], ints[8])
    out = row[start:]
    out[0], out[1] = xpos[waist, 0], xpos[waist, 2]
    out[2] = math.atan2(-xmat[waist, 6], xmat[waist, 0])
    belt_speed = -qvel[belt_dof]
    out[3] = belt_speed
    out[4] = -(qpos[belt_qadr] + offsets[belt_index])
    power = 0.0
    for k in range(rotor_dofs.shape[0]):
        p = motor_torque[k] * qvel[rotor_dofs[k]]
        if p > 0.0:
            power += p
    out[5] = power
    out[6] = rope[0]
    out[7] = math.atan2(-xmat[l_foot, 6], xmat[l_foot, 0])
    out[8] = math.atan2(-xmat[r_foot, 6], xmat[r_foot, 0])
    out[9] = out[10] = 0.0
    for i in range(2):
        mj_objectVelocity(mp, dp, geom, l_sole if i == 0 else r_sole, vel_address, 0)
        out[11 + i] = vel[3] + belt_speed


def flat_foot_slip(t: np.ndarray, tr, window: np.ndarray, load: float) -> float:
    """Mean |sole speed over the belt| [m/s] while a foot is flat (pitch within 3°, turning < 0.2 rad/s)
    and carries more than ``load`` [N]: a sticking foot gives 0; MuJoCo's soft contacts let it creep."""
    slips = []
    for s in "lr":
        pitch = tr[f"probes/{s}_foot_pitch"]
        flat = (np.abs(pitch) < math.radians(3.0)) & (np.abs(np.gradient(pitch, t)) < 0.2)
        on = window & flat & (tr[f"sensors/{s}_ft_fz"] > load)
        slips.append(np.abs(tr[f"probes/{s}_sole_over_belt"][on]))
    slip = np.concatenate(slips)
    return float(np.mean(slip)) if slip.size > 10 else math.nan


class FallCheck:
    """The waist below 0.6 leg lengths (GH2010's criterion, scaled), the trunk past 60°, or the robot
    off the belt's walking area."""

    def __init__(self, rig: Rig):
        self.waist = rig.body_id("Waist")
        self.fell_at: float | None = None

    def __call__(self, data: mujoco.MjData) -> str | None:
        w = self.waist
        R = data.xmat[w].reshape(3, 3)
        reason = None
        if data.xpos[w, 2] < FALL_HEIGHT:
            reason = f"fell: waist height {data.xpos[w, 2]:.2f} m < {FALL_HEIGHT:.2f} m"
        elif R[2, 2] < 0.5:
            reason = "fell: waist tilted past 60 deg"
        elif abs(data.xpos[w, 0]) > BELT_HALF_LENGTH:
            reason = f"fell: off the belt (waist x = {data.xpos[w, 0]:.2f} m)"
        if reason is not None and self.fell_at is None:
            self.fell_at = float(data.time)
        return reason

    def compiled(self, model: mujoco.MjModel, data: mujoco.MjData):
        """The test as a compiled-loop part (True: fallen; the runner then calls this check for the reason)."""
        from leg_testbench.compiled import Call

        return (Call(_fallen, (data.xpos, data.xmat, self.waist, FALL_HEIGHT, BELT_HALF_LENGTH)),)


@njit(cache=True)
def _fallen(xpos, xmat, waist, fall_height, half_length):
    return xpos[waist, 2] < fall_height or xmat[waist, 8] < 0.5 or abs(xpos[waist, 0]) > half_length


def fell_at(result: RunResult) -> float | None:
    """The time [s] a :class:`FallCheck` stopped this run (its reasons start with ``fell:``), or None. The
    run stops at that check, so this is :attr:`FallCheck.fell_at`; read from the result, it holds for a
    baseline run too, whose setup metrics() does not get."""
    if result.status == "safety_stop" and ": fell: " in result.message:
        return float(result.sim_time)
    return None


def initial_posture(p: Mapping[str, Any]) -> dict[str, float]:
    q = {j: 0.0 for j in SEA_JOINTS + STIFF_JOINTS}
    q.update({j: math.radians(v) for j, v in INITIAL_DEG.items()})
    for s in "RL":
        q[f"{s}Elbj"] = math.radians(p["elbow_deg"])
    return q


def stance_threshold(rig: Rig) -> float:
    """The reflex controller's contact threshold, GH2010's 10 N dynamically scaled to COMAN's mass
    (controllers/coman_reflex.py): the protocol's bumps and the metrics detect lift-offs and touch-downs
    with it."""
    return HUMAN_STANCE_THRESHOLD * coman_scale(LEG_LENGTH, float(rig.model.body_subtreemass[rig.body_id("Waist")])).mass


# The protocol's inputs: the posture the robot is placed in (and hung from the rope), which the controllers
# hold until the first contact (legs) or all along (arms)
INPUTS = (posture_infos(GH_ORDER, "start posture (GH2010 reference §4.5 mapped to COMAN): the legs' joint PD "
                        "holds it until a foot first loads its F/T sensor")
          + posture_infos(ARM_JOINTS, "arm posture (elbows at elbow_deg, 0 elsewhere): held by the arms' "
                          "position servos (with the operator: ShYaw only)"))


def legs_controller(ctx: ControllerContext) -> ComanLegs:
    """The shipped controller of slot ``legs``: the scaled GH reflexes with the experiment's gains (the
    dynamic scaling's masses from the controller's own model of the robot, ``onboard_model``)."""
    p = ctx.params
    mass, upper = robot_masses(onboard_model(p))
    law = ComanReflex(reflex_params(p), coman_scale(LEG_LENGTH, mass), upper, period=ctx.period,
                      substeps=p["substeps"], ta_extra=p["ta_extra"], k_ta=p["k_ta"], phi_ta_th=p["phi_ta_th"],
                      soft_limits=p["soft_limits"])
    return ComanLegs(law, ctx.period)


def arms_controller(ctx: ControllerContext) -> ComanArms:
    """The shipped controller of slot ``arms``: the arm posture; with the operator (mode=3d), eq. (5)
    impedance on the controller's own kinematic model (``onboard_model``)."""
    p = ctx.params
    kinematics = ArmKinematics(onboard_model(p)) if operator_mode(p) else None
    return ComanArms(ctx.period, kinematics, p["arm_gravity_compensation"])


def operator_mode(p: Mapping[str, Any]) -> bool:
    """The operator holds the wrists and the arms run eq. (5) (``operator`` in mode=3d)."""
    return bool(p["operator"]) and p["mode"] == "3d"


LEGS_SLOT = ("the lower body: PD on the start posture until the first F/T contact, then the scaled Geyer-Herr "
             "reflexes (14 virtual muscles) on the six SEA joints (torque references to their PI loops); waist "
             "and non-sagittal leg joints held at 0. Optional signal metabolic_power_w [W] (the virtual "
             "muscles' metabolic rate) feeds the metabolic metrics and walk_cost")
ARMS_SLOT = ("the arm joints: the protocol's arm posture; with the operator (mode=3d, arm_control=torque), eq. (5) "
             "Cartesian impedance on ShSag, ShLat, Elbj from an onboard kinematic model fed by the encoders and "
             "the IMU. Optional signals arm_force_<l|r>_<x|y|z> [N] (the eq. (5) wrist force) feed the Fig. 4 "
             "metrics and plot")


STRIDE_S = 1.4  # the shipped gait's stride on the 0.4 m/s belt (stride_time_s: 1.397 s), for duration_needs()


class ComanWalk(Experiment):
    name = "coman-walk"
    rig = "coman"
    controller = "coman_reflex (Geyer-Herr reflexes, 14 virtual muscles scaled to COMAN, SEA torque loops)"
    description = "COMAN lowered onto the running treadmill walks with the scaled Geyer-Herr reflex controller"
    duration = 60.0
    min_duration = 6.0  # duration_needs(): settle_s 3 s and two strides (1.4 s) with a margin
    rig_defaults = {"treadmill_speed": 0.4, "bumps": True}
    params = (
        *GAIN_PARAMS,
        Param("ta_extra", True, "", "extra swing TA stimulation S_TA+ = k (phi_a - phi_a,th) (seed 001 §III-B)"),
        Param("k_ta", 4.0, "1/rad", "gain of the extra TA stimulation (seed: 4)", 0.0, 50.0),
        Param("phi_ta_th", -0.1, "rad", "ankle threshold of the extra TA stimulation (seed: -0.1 rad)", -1.0, 1.0),
        Param("soft_limits", True, "", "Geyer-Herr 2010 joint soft limits (ankle 70-130 deg, knee 175, hip 230 deg "
              "GH angles; c = 0.3 N m/deg, 1 deg/s, dynamically scaled) in the controller's virtual model"),
        Param("substeps", 4, "", "muscle integration substeps per 1 ms control step (seed: 4)", 1, 100),
        Param("belt_pacing", 1.0, "1/s", "self-paced belt gain k in v = v0 + k x_waist (0: fixed belt speed)",
              0.0, 20.0),
        Param("belt_min_speed", 0.2, "m/s", "floor of the self-paced belt speed (the seed's real-robot treadmill "
              "speed, 0.2 m/s)", 0.0, 3.0),
        Param("lower_speed", 0.3, "m/s", "speed at which the rope's hook is lowered", 0.01, 5.0),
        Param("drop_mm", 20.0, "mm", "initial height of the lowest sole point above the belt", 0.0, 200.0),
        Param("elbow_deg", -20.0, "deg", "constant elbow reference (planar)", -130.0, 0.0),
        Param("bump_height_m", 0.0, "m", "height of the swing-foot bumps (seed §III-D; 0: none)", 0.0, BUMP_HEIGHT),
        Param("bump_ramp_s", 0.0, "s", "with > 0 the bumps grow linearly from 0 to bump_height_m over this time "
              "within the run (the other reading of seed §III-D's 'their height linearly increases from 0 cm to "
              "2 cm'); 0: full height from the first step", 0.0, 1e4),
        initial_perturbation_param("root and joints of the start pose; the torque noise already makes seeds "
                                   "differ, this checks a claim against the start state itself"),
        Param("bump_final_m", 0.02, "m", "bump height a campaign reaches in its last generation (seed: 2 cm)",
              0.0, BUMP_HEIGHT),
        Param("operator", False, "", "mode=3d: operator holding the wrists (lateral springs) and eq. (5) arm "
              "impedance"),
        Param("operator_stiffness", 1000.0, "N/m", "operator's lateral grip spring per wrist (ESTIMATE, model card)", 0.0, 1e5),
        Param("operator_damping", 50.0, "N s/m", "operator's lateral damping per wrist (ESTIMATE)", 0.0, 1e4),
        Param("arm_gravity_compensation", True, "", "3d operator: add the arms' gravity torque to eq. (5), so that "
              "with k_x = k_z = 0 the wrists float where they are instead of falling (eq. (5) has no gravity term; "
              "ASSUMPTION, model card)"),
        Param("operator_follow_stiffness", 100.0, "N/m", "operator's grip in x and z towards the wrist's starting place "
              "relative to the pelvis (ESTIMATE; 0: free)", 0.0, 1e5),
        Param("operator_follow_damping", 10.0, "N s/m", "operator's grip damping in x and z, relative to the pelvis",
              0.0, 1e4),
        Param("operator_balance", 1.0, "m/m", "operator's hands move sideways by this much per metre of the waist's "
              "lateral drift, against it (0: the hands stay put, springs only)", 0.0, 100.0),
        Param("operator_balance_rate", 0.2, "s", "operator's hand shift per m/s of the waist's lateral velocity",
              0.0, 10.0),
        Param("operator_model", "active", "", "mode=3d operator: 'active', a person's delayed lateral balance "
              "reaction to the trunk's roll and roll rate with force limits (Operator; gains from the delayed "
              "roll mode's stability, model card); 'passive', the grip springs with the hands shifted at once "
              "against the waist's drift (operator_balance, operator_balance_rate)", choices=("active", "passive")),
        Param("operator_sense", "roll", "", "active operator: what the person reacts to: 'lean', the trunk's lean "
              "over the soles (waist lateral drift / its height, and its rate); 'roll', the pelvis' roll and roll rate",
              choices=("lean", "roll")),
        Param("operator_delay_s", 0.15, "s", "active operator: reaction delay, a pure delay of the roll and roll "
              "rate the operator sees (ESTIMATE within the 0.1-0.2 s of human balance reactions, model card)",
              0.0, 0.5),
        Param("operator_roll_stiffness", 75.0, "N m/rad", "active operator: delayed roll stiffness K_a on top of the "
              "grips' own 2 k_s h_w^2 (chosen for the fastest decay of the delayed roll mode at 0.15 s, model card)",
              0.0, 2000.0),
        Param("operator_roll_damping", 40.0, "N m s/rad", "active operator: delayed roll damping D_a (model card)",
              0.0, 500.0),
        Param("operator_force_limit", 60.0, "N", "active operator: largest lateral force on each wrist (ESTIMATE "
              "from ergonomic guidelines for sustained one-arm lateral force, model card)", 0.0, 1000.0),
        Param("noise_seed_offset", 0, "", "added to the run's seed for the SEA torque-sensor noise draws (a campaign "
              "sets it to the generation index)", 0, 10**9),
        Param("settle_s", 3.0, "s", "speed, stride and gait metrics are taken after this time", 0.0, 100.0),
        Param("beta_knee", 0.0, "1/deg^2", "walk_cost: weight of the mean stance knee outside +-knee_band_deg in "
              "the energy stage (not in the seed; 0: the seed's objective as printed; staged_cost)", 0.0, 10.0),
        Param("knee_band_deg", 5.0, "deg", "walk_cost: mean stance knee band around 0 deg free of the knee term",
              0.0, 90.0),
    )
    tunable = TUNABLE_GAINS
    cost_metric = "walk_cost"
    scored_statuses = ("safety_stop",)  # a fall stops the run and is scored by its walking time
    slots = (Slot("legs", LEGS_SLOT, legs_sensors(), legs_actuators()),
             Slot("arms", ARMS_SLOT, arms_sensors(False, False), arms_actuators(False)))
    inputs = INPUTS
    main_signals = ("true/LKneeSag", "true/LHipSag", "sensors/l_ft_fz", "probes/waist_x", "probes/belt_speed")
    main_metrics = ("walk_time_s", "steps", "distance_m", "mean_speed_m_s", "stride_time_s", "walk_cost")

    def implied_defaults(self, overrides: Mapping[str, Any]) -> dict[str, Any]:
        """``mode=3d`` brings its own defaults: the shipped 3d gain set with the operator at the wrists
        and torque-driven arms (``coman_walk_params_3d.json``); a planar set does not walk in 3d."""
        if str(overrides.get("mode", "")) != "3d":
            return {}
        return {k: v for k, v in shipped_3d_params().items() if k != "mode"}

    def slot_table(self, rig: Rig, p: Mapping[str, Any]) -> tuple[Slot, ...]:
        """The arms slot follows the rig's arm drives (position servos or torque motors) and the operator."""
        period = rig.definition.control_period
        torque_arms = rig.params["arm_control"] == "torque"
        impedance = operator_mode({**rig.params, **p})
        return (Slot("legs", LEGS_SLOT, legs_sensors(), legs_actuators(), period),
                Slot("arms", ARMS_SLOT, arms_sensors(torque_arms, impedance), arms_actuators(torque_arms), period))

    def campaign_overrides(self, generation: int, generations: int, fixed: Mapping[str, Any]) -> dict[str, Any]:
        """Seed §III-D: bump height rising linearly from 0 to bump_final_m over the campaign; and a new
        torque-noise realisation per generation (``noise_seed_offset`` = generation; all candidates of
        a generation share it), so that the selection over generations favours gains that walk under
        noise in general rather than under one draw of it."""
        out: dict[str, Any] = {}
        if "bump_height_m" not in fixed:
            final = float(fixed.get("bump_final_m", 0.02))
            out["bump_height_m"] = final * generation / max(generations - 1, 1)
        if "noise_seed_offset" not in fixed:
            out["noise_seed_offset"] = int(generation)
        return out

    def duration_needs(self, p: Mapping[str, Any]) -> tuple[DurationNeed, ...]:
        # stride time, swing knee: two left touchdowns / two stances after settle_s, wherever the first falls
        return (DurationNeed(p["settle_s"] + 2 * STRIDE_S + 0.2, ("*",),
                             f"two strides (about {STRIDE_S:g} s each) after settle_s = {p['settle_s']:g} s"),)

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        if rig.params["mount"] != "free":
            raise ValueError("coman-walk needs mount=free")
        sea_device(rig).seed = seed + int(p["noise_seed_offset"])
        three_d = rig.params["mode"] == "3d"
        operator = p["operator"] and three_d
        if operator and rig.params["arm_control"] != "torque":
            raise BadInput("operator=true needs torque-driven arms: add --set arm_control=torque")
        q = initial_posture(p)
        z = standing_height(rig, q, p["drop_mm"] * 1e-3)
        pose, devices = dict(q), []
        if three_d:
            devices.append(PlaceFreeBase(z))
        else:
            pose["root_z"] = z
        threshold = stance_threshold(rig)
        rope = SuspensionRope(rig, p["lower_speed"])
        devices.append(rope)
        if p["belt_pacing"] > 0:
            devices.append(BeltPacer(rig, rig.params["treadmill_speed"], p["belt_pacing"], p["belt_min_speed"]))
        if p["bump_height_m"] > 0:
            if not rig.params["bumps"]:
                raise ValueError("bump_height_m > 0 needs the rig's bumps=true")
            devices.append(BumpPlacer(rig, p["bump_height_m"], threshold, p["bump_ramp_s"]))
        op = (Operator(rig, p["operator_stiffness"], p["operator_damping"], p["operator_balance"],
                       p["operator_balance_rate"], p["operator_follow_stiffness"], p["operator_follow_damping"],
                       active=p["operator_model"] == "active", roll_stiffness=p["operator_roll_stiffness"],
                       roll_damping=p["operator_roll_damping"], delay=p["operator_delay_s"],
                       force_limit=p["operator_force_limit"], sense=p["operator_sense"])
              if operator else None)
        if op is not None:
            devices.append(op)
        return Setup(controllers={"legs": legs_controller, "arms": arms_controller},
                     inputs=(PostureInput(INPUTS, q),), devices=tuple(devices),
                     initial_qpos=perturbed(pose, p["initial_perturbation"], seed),
                     safety=FallCheck(rig), probes=(WalkProbe(rig, rope, op),),
                     state={"stance_threshold": threshold})

    def metrics(self, run: RunContext) -> dict[str, Any]:
        result, rig, p, baseline = run.result, run.rig, run.params, run.baseline
        tr, t = result.trace, result.trace.t
        fall_time = fell_at(result)
        end = float(t[-1]) if t.size else 0.0
        fell = result.status != "ok" or fall_time is not None
        walk = fall_time if fall_time is not None else end
        full = (not fell) and end >= p["duration_s"] - 2e-3
        thr = run.setup.state["stance_threshold"]
        fz = {s: tr[f"sensors/{s}_ft_fz"] for s in "lr"}
        td = {s: touchdowns(t, fz[s], thr) for s in "lr"}
        w = (t >= p["settle_s"]) & (t <= walk)
        m: dict[str, Any] = {"walk_time_s": walk, "fell": bool(fell), "full_duration": bool(full),
                             "steps": int(len(td["l"]) + len(td["r"]))}
        x_belt = tr["probes/waist_x"] + tr["probes/belt_travel"]  # waist in the belt frame
        m["distance_m"] = float(x_belt[t <= walk][-1] - x_belt[0]) if t.size else 0.0
        enough = w.sum() * rig.definition.control_period >= 1.0  # speed and height over at least 1 s of walking
        if enough:
            tw = t[w]
            m["mean_speed_m_s"] = float((x_belt[w][-1] - x_belt[w][0]) / (tw[-1] - tw[0]))
            m["mean_belt_speed_m_s"] = float(np.mean(tr["probes/belt_speed"][w]))
            m["waist_height_mean_m"] = float(np.mean(tr["probes/waist_z"][w]))
        else:
            m["mean_speed_m_s"] = m["mean_belt_speed_m_s"] = m["waist_height_mean_m"] = math.nan
        late = td["l"][(td["l"] >= p["settle_s"]) & (td["l"] <= walk)]
        m["stride_time_s"] = float(np.mean(np.diff(late))) if len(late) >= 2 else math.nan
        m["step_length_m"] = 0.5 * m["mean_speed_m_s"] * m["stride_time_s"]
        knee_min, knee_swing, roll, knee_stance = [], [], [], []
        for s, J in (("l", "LKneeSag"), ("r", "RKneeSag")):
            knee = np.degrees(tr[f"true/{J}"])
            pitch = np.degrees(tr[f"probes/{s}_foot_pitch"])
            stances = detect_events(t, fz[s], thr).stances() if len(t) >= 3 else []
            wins = [tuple(np.searchsorted(t, [a, b])) for a, b in stances if a >= p["settle_s"] and b <= walk]
            knee_min += [float(np.min(knee[a:b])) for a, b in wins]
            knee_stance += [knee[a:b] for a, b in wins if b > a]
            roll += [float(np.max(pitch[a:b])) for a, b in wins]
            knee_swing += [float(np.max(knee[b:c])) for (a, b), (c, _) in zip(wins[:-1], wins[1:])]
        m["knee_stance_min_deg"] = float(np.median(knee_min)) if knee_min else math.nan
        m["knee_stance_mean_deg"] = float(np.mean(np.concatenate(knee_stance))) if knee_stance else math.nan
        m["swing_knee_max_deg"] = float(np.median(knee_swing)) if knee_swing else math.nan
        m["foot_roll_deg"] = float(np.median(roll)) if roll else math.nan
        mass = float(rig.model.body_subtreemass[rig.body_id("Waist")])
        m["flat_foot_slip_mm_s"] = flat_foot_slip(t, tr, w, 0.5 * mass * 9.81) * 1e3
        if p["bump_height_m"] > 0:  # the bump height at the end of the walk (its fall, if it fell)
            m["bump_height_reached_m"] = ramped_height(p["bump_height_m"], p["bump_ramp_s"], walk)
        dist_w = float(x_belt[w][-1] - x_belt[w][0]) if enough else math.nan
        dt = rig.definition.control_period
        work = float(np.sum(tr["probes/motor_power_pos"][w]) * dt)
        ok = dist_w > 0.05 if math.isfinite(dist_w) else False
        # the virtual muscles' energy, as the legs' controller reports it (signal metabolic_power_w): a
        # controller without virtual muscles reports none, and its walk_cost counts 1e3 J/m
        met = "controller/metabolic_power_w" in tr and ok
        e_met = float(np.sum(tr["controller/metabolic_power_w"][w]) * dt) if met else math.nan
        m["cost_of_transport"] = work / (mass * 9.81 * dist_w) if ok else math.nan
        m["metabolic_j_per_m"] = e_met / dist_w if met else math.nan
        m["metabolic_cot"] = e_met / (mass * 9.81 * dist_w) if met else math.nan
        knee = m["knee_stance_mean_deg"]
        m["walk_cost"] = staged_cost(walk, p["duration_s"], full, m["mean_speed_m_s"] if full else 0.0,
                                     m["metabolic_j_per_m"] if met else 1e3,
                                     knee_deg=knee if math.isfinite(knee) else 90.0,
                                     knee_band_deg=p["knee_band_deg"], beta_knee=p["beta_knee"])
        if p["operator"] and ARM_FORCE.format(s="l", a="x") in tr:  # the arms' controller's eq. (5) force
            f = np.abs(np.column_stack([tr[ARM_FORCE.format(s="l", a=a)] for a in "xyz"]))[t >= p["settle_s"]]
            if len(f):
                rms = np.sqrt(np.mean(f ** 2, axis=0))
                m["arm_force_rms_l_n"] = {a: float(v) for a, v in zip("xyz", rms)}
                m["arm_lateral_to_sagittal"] = float(rms[1] / max(rms[0], rms[2], 1e-12))
        if p["operator"] and rig.params["mode"] == "3d" and "probes/operator_fy_l" in tr:
            # the operator's lateral forces on the wrists (probes operator_fy_l/r), after settle_s, while walking
            fy = np.column_stack([tr["probes/operator_fy_l"], tr["probes/operator_fy_r"]])[w]
            if len(fy):
                m["operator_fy_rms_n"] = float(np.sqrt(np.mean(fy ** 2)))
                m["operator_fy_max_n"] = float(np.max(np.abs(fy)))
        return m

    def plots(self, run: RunContext, out_dir: Path) -> list[Path]:
        result, rig, p = run.result, run.rig, run.params
        from leg_testbench.plots import _figure

        tr, t = result.trace, result.trace.t
        thr = run.setup.state["stance_threshold"]
        tdl = touchdowns(t, tr["sensors/l_ft_fz"], thr)
        tdr = touchdowns(t, tr["sensors/r_ft_fz"], thr)
        start = tdl[tdl >= p["settle_s"]] if len(tdl[tdl >= p["settle_s"]]) >= 3 else tdl
        if len(start) >= 3:
            a, b = start[0], start[2]
        else:
            a, b = max(t[-1] - 3.0, 0.0), t[-1]
        w = (t >= a) & (t <= b)
        paths = []
        plt, fig, axes = _figure(2, 3, (12.0, 6.0))
        for k, (j, lab) in enumerate((("LHipSag", "hip"), ("LKneeSag", "knee"), ("LAnkSag", "ankle"))):
            axes[0, k].plot(t[w], tr[f"true/{j}"][w], "k", lw=1.0, label="measured")
            if f"reference/{j}" in tr:  # the protocol's reference: the start posture (GH2010 §4.5)
                axes[0, k].plot(t[w], tr[f"reference/{j}"][w], "--", color="tab:orange", lw=1.0,
                                label="reference (start posture)")
            axes[0, k].set_title(f"left {lab}")
            axes[0, k].set_ylabel("joint angle [rad]")
            axes[0, k].set_xlabel("time [s]")
            axes[1, k].plot(t[w], tr[f"sensors/{j}_torque"][w], color="0.6", lw=0.6, label="sensor (noisy)")
            axes[1, k].plot(t[w], tr[f"commands/{j}_torque_ref"][w], "k", lw=1.0, label="reference (SEA loop)")
            axes[1, k].set_ylabel("torque [N m]")
            axes[1, k].set_xlabel("time [s]")
            for ax in axes[:, k]:
                for x in tdr[(tdr > a) & (tdr < b)]:
                    ax.axvline(x, color="k", ls="--", lw=0.6)
                if len(start) >= 3:
                    ax.axvline(start[1], color="k", ls="-.", lw=0.6)
        for ax in axes[:, 0]:  # the strike lines, once per legend
            ax.plot([], [], color="k", ls="--", lw=0.6, label="right strike")
            if len(start) >= 3:
                ax.plot([], [], color="k", ls="-.", lw=0.6, label="left strike")
            ax.legend(fontsize=7)
        fig.suptitle("COMAN left leg, two strides from a left strike (Fig. 7 conventions)")
        paths.append(out_dir / "joints_two_strides.png")
        fig.savefig(paths[-1], dpi=100)
        plt.close(fig)
        def one_axis(name: str, title: str, ylabel: str, tt, series) -> None:
            plt, fig, axes = _figure(1, 1, (8.0, 3.5))
            for values, color, label in series:
                axes[0, 0].plot(tt, values, color=color, lw=0.8, label=label)
            axes[0, 0].set_xlabel("time [s]")
            axes[0, 0].set_ylabel(ylabel)
            axes[0, 0].legend(fontsize=7)
            fig.suptitle(title)
            paths.append(out_dir / name)
            fig.savefig(paths[-1], dpi=100)
            plt.close(fig)

        one_axis("foot_forces.png", "vertical foot forces (Fig. 8)", "vertical force [N]", t[w],
                 [(tr[f"sensors/{s}_ft_fz"][w], c, f"{s} foot F/T fz") for s, c in (("l", "tab:blue"), ("r", "tab:red"))])
        if ARM_FORCE.format(s="l", a="x") in tr:
            ww = t >= p["settle_s"]
            one_axis("arm_forces.png", "left arm impedance forces (Fig. 4)", "left arm force [N]", t[ww],
                     [(tr[ARM_FORCE.format(s="l", a=a)][ww], c, a.upper())
                      for a, c in (("x", "tab:green"), ("y", "tab:blue"), ("z", "tab:red"))])
        return paths


EXPERIMENT = ComanWalk()
