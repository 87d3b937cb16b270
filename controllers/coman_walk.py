"""The shipped controllers of ``coman-walk`` (seed 001 §III-B, §III-C), one per controller slot.

* :class:`ComanLegs` (slot ``legs``): a joint PD holds the start posture (the protocol's inputs
  ``reference/<J>``) until a foot first loads its F/T sensor; that contact starts the scaled Geyer–Herr
  reflexes (:class:`~leg_testbench.controllers.coman_reflex.ComanReflex`) on the six SEA joints
  (torque references). The non-sagittal leg joints and the waist track zero (position references).
* :class:`ComanArms` (slot ``arms``): the arm joints hold the protocol's arm posture
  (``reference/<J>``); with the operator (torque-driven arms), eq. (5) Cartesian impedance on
  ShSag, ShLat, Elbj of both arms (``ArmImpedance``), x and J from :class:`ArmKinematics`, the arm
  controller's own onboard model fed from its encoders and the IMU, plus the arms' gravity torque.

Pure: sensor readings in, commands out; no MuJoCo plant data (the arm kinematics run on the
controller's own MjModel/MjData, as a robot's onboard model would).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np
from numba import njit

from leg_testbench.controllers.arm_impedance import ArmImpedance
from leg_testbench.controllers.coman_posture import JointPD
from leg_testbench.controllers.coman_reflex import FAST_TWITCH_PCT, ComanReflex, coman_start, coman_step

# ComanReflex joint order: (l_ankle, l_knee, l_hip, r_ankle, r_knee, r_hip)
GH_ORDER = ("LAnkSag", "LKneeSag", "LHipSag", "RAnkSag", "RKneeSag", "RHipSag")
SEA_JOINTS = ("RHipSag", "RKneeSag", "RAnkSag", "LHipSag", "LKneeSag", "LAnkSag")
WAIST_JOINTS = ("WaistLat", "WaistSag", "WaistYaw")
LEG_STIFF_JOINTS = tuple(f"{s}{j}" for s in "RL" for j in ("HipLat", "HipYaw", "AnkLat"))
ARM_JOINTS = tuple(f"{s}{j}" for s in "RL" for j in ("ShSag", "ShLat", "ShYaw", "Elbj"))
IMPEDANCE_JOINTS = ("ShSag", "ShLat", "Elbj")  # eq. (5) joints of each arm; ShYaw is held
IMU_QUAT = tuple(f"imu_quat_{a}" for a in "wxyz")
IMU_GYRO = tuple(f"imu_gyro_{a}" for a in "xyz")


def reference(joint: str) -> str:
    """The protocol input carrying a joint's posture reference [rad]."""
    return f"reference/{joint}"


def robot_masses(model: mujoco.MjModel) -> tuple[float, float]:
    """(robot mass [kg], weight above the hips [N]) from the controller's own model of COMAN: the
    dynamic scaling's mass and the GH HAT weight the load signal is normalised by."""
    def subtree(name: str) -> float:
        return float(model.body_subtreemass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)])

    mass = subtree("Waist")
    legs = sum(model.body_subtreemass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b)]
               for b in ("RHipMot", "LHipMot"))
    return mass, float(mass - legs) * 9.81


def legs_sensors() -> tuple[str, ...]:
    """What :class:`ComanLegs` reads: sagittal encoders, F/T fz, the IMU orientation and rate, the
    waist pitch joint, and the start posture inputs."""
    return (GH_ORDER + tuple(f"{j}_velocity" for j in GH_ORDER) + ("l_ft_fz", "r_ft_fz") + IMU_QUAT + IMU_GYRO
            + ("WaistSag", "WaistSag_velocity") + tuple(reference(j) for j in GH_ORDER))


def legs_actuators() -> tuple[str, ...]:
    return tuple(f"{j}_torque_ref" for j in SEA_JOINTS) + tuple(f"{j}_position" for j in WAIST_JOINTS + LEG_STIFF_JOINTS)


class ComanLegs:
    """Slot ``legs``: start-posture PD until the first contact, then the scaled GH reflexes."""

    def __init__(self, law: ComanReflex, period: float, pd_kp: float = 200.0, pd_kd: float = 3.0):
        self.period, self.law = period, law
        self.pd = JointPD(pd_kp, pd_kd)
        self._cmd = {f"{j}_torque_ref": 0.0 for j in SEA_JOINTS}
        self._cmd_keys = tuple(f"{j}_torque_ref" for j in GH_ORDER)  # in the law's output order
        self._cmd.update({f"{j}_position": 0.0 for j in WAIST_JOINTS + LEG_STIFF_JOINTS})
        self.active = False

    def reset(self, io) -> None:
        ix = [s.name for s in io.sensors].index
        self._iq = np.array([ix(j) for j in GH_ORDER])
        self._iv = np.array([ix(f"{j}_velocity") for j in GH_ORDER])
        self._iref = np.array([ix(reference(j)) for j in GH_ORDER])
        # coman_tick's layout (indices into this slot's frame): 6 angles, 2 knee rates, 2 fz, quat start,
        # gyro start, WaistSag, WaistSag rate, 6 rates
        self.layout = np.array([*self._iq, ix("LKneeSag_velocity"), ix("RKneeSag_velocity"), ix("l_ft_fz"),
                                ix("r_ft_fz"), ix("imu_quat_w"), ix("imu_gyro_x"), ix("WaistSag"),
                                ix("WaistSag_velocity"), *self._iv], dtype=np.int64)
        # the law reads these entries (the quaternion and gyro blocks through their first index)
        used = sorted({*self.layout.tolist(), *(ix(n) for n in IMU_QUAT + IMU_GYRO)})
        self._used = np.array(used, dtype=np.intp)
        pos = {k: i for i, k in enumerate(used)}
        self._layout_used = np.array([pos[k] for k in self.layout.tolist()], dtype=np.int64)
        if [pos[ix(n)] for n in IMU_QUAT] != list(range(pos[ix("imu_quat_w")], pos[ix("imu_quat_w")] + 4)) or \
                [pos[ix(n)] for n in IMU_GYRO] != list(range(pos[ix("imu_gyro_x")], pos[ix("imu_gyro_x")] + 3)):
            raise ValueError("the legs slot must list imu_quat_w..z and imu_gyro_x..z in order")
        self._ifz = (ix("l_ft_fz"), ix("r_ft_fz"))
        actuators = {a.name for a in io.actuators}
        missing = sorted(set(self._cmd) - actuators)
        if missing:
            raise ValueError(f"the legs slot has no actuator {missing[0]!r}")
        for key in self._cmd:
            self._cmd[key] = 0.0
        self.active = False

    def step(self, t: float, y) -> Mapping[str, float]:
        v = y.values
        if not self.active and max(v[self._ifz[0]], v[self._ifz[1]]) > self.law.stance_threshold:
            self.law.reset(np.asarray(v[self._iq]))
            self.active = True
        if self.active:
            tau = self.law.step(self._layout_used, np.asarray(v[self._used]))
        else:
            tau = self.pd.torque(np.asarray(v[self._iref]), np.asarray(v[self._iq]), np.asarray(v[self._iv]))
        cmd = self._cmd
        cmd.update(zip(self._cmd_keys, tau.tolist()))
        return cmd

    def signals(self) -> Mapping[str, float]:
        sig, stim = self.law.law.reflex.signals, self.law.law.reflex.stim
        return {"reflex_on": float(self.active), "stance_l": sig[0], "stance_r": sig[1],
                "metabolic_power_w": self.law.metabolic_power if self.active else 0.0,
                "stim_l_TA": stim[1], "stim_r_TA": stim[8]}

    def compiled(self, frame: np.ndarray):
        """The tick as a compiled-loop part (leg_testbench.compiled): the start-up PD, the first contact's
        start of the reflexes, then the reflexes."""
        from leg_testbench.compiled import Call, CompiledController

        law, reflex, muscles = self.law.law, self.law.law.reflex, self.law.law.muscles
        names = tuple(self._cmd)
        command = np.array(list(self._cmd.values()))
        slots = np.array([names.index(k) for k in self._cmd_keys], dtype=np.int64)  # where the 6 torques go
        self._metabolic = np.array([self.law.metabolic_power])
        self._active = np.array([float(self.active)])
        self._signal_array = np.zeros(6)
        v, q = np.zeros(len(self._used)), np.zeros(6)
        c, pd = self.law, self.pd
        index = np.array([*self._ifz, *self._iq, *self._iref, *self._iv], dtype=np.int64)
        pd_law = np.array([float(pd.kp), float(pd.kd), pd.limit])
        calls = (Call(_legs_start_or_pd, (frame, self._active, index, law.stance_threshold, pd_law, q, c.cmd,
                                          muscles.G, muscles.P, muscles.lmtu, muscles.arms, muscles.lce, muscles.act,
                                          muscles.force, muscles.torque, reflex.buf, reflex.state, reflex.stim,
                                          reflex.signals, float(reflex.params.stim_min))),
                 Call(_legs_reflexes, (self._active, frame, self._used.astype(np.int64), v, self._layout_used,
                                       law.stance_threshold, law.load_weight, c.phi, law.x, reflex.K, reflex.fmax,
                                       reflex.delays, reflex.buf, reflex.state, reflex.alpha, reflex.stim,
                                       reflex.signals, muscles.P, muscles.C, muscles.G, muscles.lce, muscles.act,
                                       law.period / law.substeps, law.substeps, muscles.force, muscles.lmtu,
                                       muscles.arms, muscles.torque, c.cmd, c.r_rel, c.k_ta, c.phi_ta_th, c.soft,
                                       c._lce_prev, law.period, FAST_TWITCH_PCT, c._muscle_mass, self._metabolic)),
                 Call(_legs_out, (c.cmd, slots, command, reflex.signals, reflex.stim, self._metabolic, self._active,
                                  self._signal_array)))
        return CompiledController(calls, names, command, self._signal_array, sync=self._sync)

    def _sync(self) -> None:
        self.active = bool(self._active[0])
        self.law.metabolic_power = float(self._metabolic[0])
        self._cmd.update(zip(self._cmd_keys, self.law.cmd.tolist()))


@njit(cache=True)
def _legs_start_or_pd(frame, active, index, threshold, pd, q, tau, G, P, lmtu, arms, lce, act, force, torque, buf,
                      state, stim, signals, stim_min):
    """ComanLegs.step before the reflexes run: the first contact (a foot's F/T fz above the threshold)
    starts them; until then the joint PD on the start posture (JointPD.torque, GH order)."""
    if active[0] != 0.0:
        return
    fz = max(frame[index[0]], frame[index[1]])
    if fz > threshold:
        for j in range(6):
            q[j] = frame[index[2 + j]]
        coman_start(q, G, P, lmtu, arms, lce, act, force, torque, buf, state, stim, signals, stim_min)
        active[0] = 1.0
        return
    kp, kd, limit = pd[0], pd[1], pd[2]
    for j in range(6):
        x = kp * (frame[index[8 + j]] - frame[index[2 + j]]) - kd * frame[index[14 + j]]
        tau[j] = -limit if x < -limit else (limit if x > limit else x)


@njit(cache=True)
def _legs_reflexes(active, frame, used, v, layout, thr, w, phi, x, K, fmax, delays, buf, state, alpha, stim, signals,
                   P, C, G, lce, act, dt, nsub, force, lmtu, arms, torque, cmd, r_rel, k_ta, phi_ta_th, soft, lce_prev,
                   period, ft, mass, metabolic):
    if active[0] != 0.0:
        coman_step(frame, used, v, layout, thr, w, phi, x, K, fmax, delays, buf, state, alpha, stim, signals, P, C, G,
                   lce, act, dt, nsub, force, lmtu, arms, torque, cmd, r_rel, k_ta, phi_ta_th, soft, lce_prev, period,
                   ft, mass, metabolic)


@njit(cache=True)
def _legs_out(tau, slots, command, reflex_signals, stim, metabolic, active, signals):
    """ComanLegs' command (the 6 torque references into their places) and signals in key order."""
    for k in range(slots.shape[0]):
        command[slots[k]] = tau[k]
    signals[0] = active[0]
    signals[1], signals[2] = reflex_signals[0], reflex_signals[1]
    signals[3] = metabolic[0] if active[0] != 0.0 else 0.0
    signals[4], signals[5] = stim[1], stim[8]


class ArmKinematics:
    """The arm controller's onboard model: its own MjModel/MjData of COMAN, fed from the encoders (waist
    and arm joints) and the IMU's orientation at every tick, as a robot's arm controller computes by
    forward kinematics. Gives the wrist position and Jacobian in the seed's base frame of eq. (5), "with
    the origin at the pelvis of the robot and oriented as the inertial base" (§III-C), so k_y acts in
    world y whatever the trunk's roll or yaw; and the arm's gravity torque. The legs stay at zero in
    this model (they do not move the wrists relative to the pelvis)."""

    def __init__(self, model: mujoco.MjModel, imu_site: str = "imu", waist: str = "Waist",
                 wrist_sites: Sequence[str] = ("l_wrist", "r_wrist")):
        m = self.model = model
        d = self.data = mujoco.MjData(m)

        def jid(name):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)

        root = jid("root")
        if root < 0 or int(m.jnt_type[root]) != int(mujoco.mjtJoint.mjJNT_FREE):
            raise ValueError("ArmKinematics needs the floating-base model (mode=3d, free joint 'root')")
        self._root = int(m.jnt_qposadr[root])
        self.sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s) for s in wrist_sites]
        self.waist = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, waist)
        self._q_waist = np.array([m.jnt_qposadr[jid(j)] for j in WAIST_JOINTS], dtype=np.intp)
        self._q_arm = np.array([m.jnt_qposadr[jid(j)] for j in ARM_JOINTS], dtype=np.intp)
        self.dofs = [[int(m.jnt_dofadr[jid(f"{s}{j}")]) for j in IMPEDANCE_JOINTS] for s in "LR"]
        joints = [[jid(f"{s}{j}") for j in IMPEDANCE_JOINTS] for s in "LR"]
        self.joint_bodies = [[int(m.jnt_bodyid[j]) for j in js] for js in joints]
        self.joints = joints
        self.subtree_weight = [np.outer(m.body_subtreemass[b], m.opt.gravity) for b in self.joint_bodies]  # [N]
        self._jp = np.zeros((3, m.nv))
        # the IMU's orientation in the waist frame (a fixed mount): waist = imu ⊗ rel⁻¹
        mujoco.mj_kinematics(m, d)
        imu = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, imu_site)
        rel = np.zeros(4)
        mujoco.mju_mat2Quat(rel, (d.xmat[self.waist].reshape(3, 3).T @ d.site_xmat[imu].reshape(3, 3)).ravel())
        self._rel_inv = np.zeros(4)
        mujoco.mju_negQuat(self._rel_inv, rel)
        self._quat = np.zeros(4)

    def update(self, q_waist, q_arms, imu_quat) -> None:
        """Measured waist joints (WaistLat, WaistSag, WaistYaw), arm joints (ARM_JOINTS order) [rad] and
        the IMU orientation (w, x, y, z) in; forward kinematics of the onboard model."""
        m, d = self.model, self.data
        d.qpos[self._q_waist] = q_waist
        d.qpos[self._q_arm] = q_arms
        mujoco.mju_mulQuat(self._quat, np.asarray(imu_quat, dtype=float), self._rel_inv)
        d.qpos[self._root + 3:self._root + 7] = self._quat
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)

    def wrist(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Wrist ``i`` (0 left, 1 right) relative to the pelvis in world axes [m], and its 3×3 position
        Jacobian over (ShSag, ShLat, Elbj) [m/rad]."""
        d = self.data
        mujoco.mj_jacSite(self.model, d, self._jp, None, self.sites[i])
        return d.site_xpos[self.sites[i]] - d.xpos[self.waist], self._jp[:, self.dofs[i]]

    def gravity_torque(self, i: int) -> np.ndarray:
        """Joint torques [N m] that hold arm ``i``'s own weight: for each hinge, the weight of everything it
        carries (its body's subtree) acting at that subtree's centre of mass, −a · ((c − p) × m g)."""
        d = self.data
        tau = np.empty(3)
        for k, (j, b) in enumerate(zip(self.joints[i], self.joint_bodies[i])):
            lever = d.subtree_com[b] - d.xanchor[j]
            tau[k] = -float(np.dot(d.xaxis[j], np.cross(lever, self.subtree_weight[i][k])))
        return tau


def arms_sensors(torque_arms: bool, impedance: bool) -> tuple[str, ...]:
    """What :class:`ComanArms` reads: the held joints' references; with eq. (5), also the waist and arm
    encoders, the impedance joints' rates and the IMU orientation."""
    held = tuple(j for j in ARM_JOINTS if not (torque_arms and j[1:] in IMPEDANCE_JOINTS))
    out = tuple(reference(j) for j in held)
    if impedance:
        out = (WAIST_JOINTS + ARM_JOINTS + tuple(f"{s}{j}_velocity" for s in "LR" for j in IMPEDANCE_JOINTS)
               + IMU_QUAT + out)
    return out


def arms_actuators(torque_arms: bool) -> tuple[str, ...]:
    if not torque_arms:
        return tuple(f"{j}_position" for j in ARM_JOINTS)
    return (tuple(f"{s}{j}_torque" for s in "LR" for j in IMPEDANCE_JOINTS)
            + tuple(f"{s}ShYaw_position" for s in "RL"))


class ComanArms:
    """Slot ``arms``: position references on the held arm joints from the protocol's posture inputs; the
    torque-driven joints either at zero torque or, with ``kinematics``, under eq. (5) impedance about the
    wrists' first measured place (plus the arms' gravity torque with ``gravity``)."""

    def __init__(self, period: float, kinematics: ArmKinematics | None = None, gravity: bool = True,
                 impedance: ArmImpedance | None = None):
        self.period = period
        self.arms = kinematics
        self.arm_gravity = gravity
        self.impedance = impedance or ArmImpedance()
        self.arm_force = np.zeros((2, 3))
        self._cmd: dict[str, float] = {}

    def reset(self, io) -> None:
        ix = [s.name for s in io.sensors].index
        acts = [a.name for a in io.actuators]
        self._held = [a for a in acts if a.endswith("_position")]
        self._iref = np.array([ix(reference(a[:-len("_position")])) for a in self._held], dtype=np.intp)
        self._torque = [a for a in acts if a.endswith("_torque")]
        self._cmd = {a: 0.0 for a in acts}
        self.arm_force[:] = 0.0
        self._x_des = None
        if self.arms is not None:
            if sorted(self._torque) != sorted(f"{s}{j}_torque" for s in "LR" for j in IMPEDANCE_JOINTS):
                raise ValueError("eq. (5) arm impedance needs torque-driven arms (arm_control=torque)")
            self._iw = np.array([ix(j) for j in WAIST_JOINTS], dtype=np.intp)
            self._ia = np.array([ix(j) for j in ARM_JOINTS], dtype=np.intp)
            self._iquat = np.array([ix(n) for n in IMU_QUAT], dtype=np.intp)
            self._arm_v = [np.array([ix(f"{s}{j}_velocity") for j in IMPEDANCE_JOINTS], dtype=np.intp) for s in "LR"]

    def step(self, t: float, y) -> Mapping[str, float]:
        v = y.values
        cmd = self._cmd
        for name, q in zip(self._held, np.asarray(v[self._iref]).tolist()):
            cmd[name] = q
        if self.arms is not None:
            self._impedance(v)
        return cmd

    def _impedance(self, v) -> None:
        arms = self.arms
        arms.update(np.asarray(v[self._iw]), np.asarray(v[self._ia]), np.asarray(v[self._iquat]))
        if self._x_des is None:
            self._x_des = [arms.wrist(i)[0].copy() for i in range(2)]
        for i, s in enumerate("LR"):
            x, jac = arms.wrist(i)
            qd = np.asarray(v[self._arm_v[i]])
            tau = self.impedance.torque(jac, x, self._x_des[i], qd)
            self.arm_force[i] = self.impedance.wrist_force(jac, x, self._x_des[i], qd)  # Fig. 4
            if self.arm_gravity:
                tau = tau + arms.gravity_torque(i)
            for j, val in zip(IMPEDANCE_JOINTS, tau.tolist()):
                self._cmd[f"{s}{j}_torque"] = val

    def compiled(self, frame: np.ndarray):
        """The tick as a compiled-loop part without the eq. (5) impedance (held arms: the posture's
        references; torque-driven joints at zero); None with it."""
        if self.arms is not None:
            return None
        from leg_testbench.compiled import Call, CompiledController

        names = tuple(self._cmd)
        command = np.array(list(self._cmd.values()))
        slots = np.array([names.index(a) for a in self._held], dtype=np.int64)
        return CompiledController((Call(_held_arms, (frame, self._iref.astype(np.int64), slots, command)),), names,
                                  command, np.zeros(0), sync=lambda: self._cmd.update(zip(names, command.tolist())))

    def signals(self) -> Mapping[str, float]:
        if self.arms is None:
            return {}
        return {f"arm_force_{s}_{ax}": self.arm_force[i, k] for i, s in enumerate("lr") for k, ax in enumerate("xyz")}


@njit(cache=True)
def _held_arms(frame, index, slots, command):
    """ComanArms.step without impedance: each held joint's posture reference as its position command."""
    for k in range(index.shape[0]):
        command[slots[k]] = frame[index[k]]
