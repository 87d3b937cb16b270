"""The GH2010 walker's shipped controllers: Geyer–Herr reflexes on 14 virtual muscles; a leg servo.

* :class:`GH2010Control` (slot ``reflex`` of ``gh2010-walker``): rig sensors → Geyer–Herr inner
  angles → :class:`~leg_testbench.controllers.reflex_geyer_herr.GeyerHerrController` (the neural
  layer and the 14 virtual GH muscles, seed 001 §III-B, as run on COMAN) → the six joint torques.
  It reads the six joint encoders, the two knee velocities, trunk pitch and its rate (a walker on its
  free mount), the vertical GRF of each leg (heel + ball points of the GH ground model, or one
  touch sensor per foot) and, where the rig has them, the heights of the heel and ball points over
  the ground; it writes the six joint motors. The leg load λ is the GRF over the HAT weight, m_HAT g
  from the rig's constants. Stance is the [MDL] contact signal, a heel or ball point at or below the
  ground (reference §4.2: "contact?" on Δy), where the rig reports the point heights, else the GRF
  above ``stance_threshold``. Its signals are the 14 stimulations
  (``stim_<l|r>_<MUSCLE>``) and the stance and double-support flags of its reflex layer.
* :class:`LegServo` (slot ``servo`` of the kinematic muscle protocols): a joint PD that holds the
  left leg on the protocol's prescribed angles (inputs ``reference/l_<joint>``), for the picture.

Pure: sensor readings in, commands out; no MuJoCo, no file I/O.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from numba import njit

from leg_testbench.control import RigIO, SignalFrame
from leg_testbench.controllers.reflex_geyer_herr import MUSCLES, GeyerHerrController, GHReflexParams, sensor_tick

# GH controller joint order; each motor is named as its joint.
JOINTS = ("l_ankle", "l_knee", "l_hip", "r_ankle", "r_knee", "r_hip")
# Natural joint angle q (hip/knee flexion, ankle dorsiflexion > 0) -> GH inner angle φ = GH_OFFSET +
# GH_SIGN q; GH torque (positive increases φ) -> motor torque τ = GH_SIGN τ_GH (the rig's convention,
# experiments/gh2010_walker/rig.py).
GH_SIGN = -1.0
GH_OFFSET = np.array([math.pi / 2, math.pi, math.pi] * 2)
STIM_NAMES = tuple(f"stim_{s}{m}" for s in ("l_", "r_") for m in MUSCLES)


def reflex_sensors(available: Sequence[str]) -> tuple[str, ...]:
    """What :class:`GH2010Control` reads, out of a rig's sensor names: the joint angles, the knee
    velocities, trunk pitch and rate (if the rig has them), each leg's vertical GRF (``<s>_grf``, or
    ``<s>_heel_grf`` + ``<s>_ball_grf``), and the contact points' heights ``<s>_heel_height``,
    ``<s>_ball_height`` [m] if the rig has them (the GH contact switch: stance while one is <= 0)."""
    names = set(available)
    out = list(JOINTS) + ["l_knee_velocity", "r_knee_velocity"]
    if "trunk_pitch" in names:
        out += ["trunk_pitch", "trunk_pitch_velocity"]
    for s in "lr":
        out += [f"{s}_grf"] if f"{s}_grf" in names else [f"{s}_heel_grf", f"{s}_ball_grf"]
    for s in "lr":  # the GH contact switches, where the rig has them (stance = a point at or below ground)
        out += [n for n in (f"{s}_heel_height", f"{s}_ball_height") if n in names]
    return tuple(out)


class GH2010Control:
    """Composition: rig sensors -> GH conventions -> GeyerHerrController -> joint torques.

    ``load_weight`` [N] normalises the leg load λ (m_HAT g); ``stance_threshold`` [N] is the GRF above
    which a leg is in stance when the rig has no contact-point heights or ``contact_switch`` is False
    (otherwise a leg is in stance while its heel or ball point is at or below the ground). The muscles
    are reset at the first step from the measured angles.
    """

    def __init__(self, params: GHReflexParams | None = None, period: float = 1e-3, substeps: int = 4,
                 stance_threshold: float = 10.0, load_weight: float = 53.5 * 9.81, contact_switch: bool = True):
        self.period = period
        self.contact_switch = contact_switch  # False: stance from the GRF even where the rig has point heights
        self.law = GeyerHerrController(params, period=period, substeps=substeps, stance_threshold=stance_threshold,
                                       load_weight=load_weight)
        self._cmd = {j: 0.0 for j in JOINTS}
        self._signals = {**{k: 0.0 for k in STIM_NAMES}, "stance_l": 0.0, "stance_r": 0.0, "ds_l": 0.0, "ds_r": 0.0}
        self._signal_array = np.zeros(len(self._signals))
        self._started = False
        self._q = np.zeros(6)
        self._phi = np.zeros(6)
        self._cmdv = np.zeros(6)

    def reset(self, io: RigIO) -> None:
        ix = [s.name for s in io.sensors].index
        missing = sorted(set(JOINTS) - {a.name for a in io.actuators})
        if missing:
            raise ValueError(f"GH2010Control needs the joint motor {missing[0]!r}")
        names = [s.name for s in io.sensors]
        iq = [ix(j) for j in JOINTS]
        ikv = [ix("l_knee_velocity"), ix("r_knee_velocity")]
        ip, ipv = (ix("trunk_pitch"), ix("trunk_pitch_velocity")) if "trunk_pitch" in names else (-1, -1)
        # vertical GRF per leg: one sensor (MuJoCo contact) or heel + ball (GH contact device)
        grf = [[ix(f"{s}_grf")] if f"{s}_grf" in names else [ix(f"{s}_heel_grf"), ix(f"{s}_ball_grf")]
               for s in "lr"]
        # contact switches: each leg's heel and ball point heights (reference §4.2 contact signal);
        # without them stance is the GRF above the threshold
        hts = [[ix(f"{s}_heel_height"), ix(f"{s}_ball_height")]
               if self.contact_switch and f"{s}_heel_height" in names and f"{s}_ball_height" in names else []
               for s in "lr"]
        # the entries read, gathered once per tick into one vector; the law's layout indexes into it
        used = sorted({*iq, *ikv, *(i for i in (ip, ipv) if i >= 0), *(i for g in grf for i in g),
                       *(i for h in hts for i in h)})
        self._used = np.array(used, dtype=np.intp)
        pos = {k: n for n, k in enumerate(used)}
        at = lambda i: pos[i] if i >= 0 else -1  # noqa: E731
        g = [[at(i) for i in ix_] + [-1] * (2 - len(ix_)) for ix_ in grf]
        self._iq = np.array([at(i) for i in iq], dtype=np.intp)
        h = [[at(i) for i in ix_] + [-1] * (2 - len(ix_)) for ix_ in hts]
        self._layout = np.array([*self._iq, at(ikv[0]), at(ikv[1]), at(ip), at(ipv), *g[0], *g[1], *h[0], *h[1]],
                                dtype=np.int64)
        self._v = np.zeros(len(used))
        self._started = False

    def step(self, t: float, y: SignalFrame) -> Mapping[str, float]:
        v = self._v
        v[:] = y.values[self._used]
        if not self._started:
            v.take(self._iq, out=self._q)
            np.multiply(self._q, GH_SIGN, out=self._phi)
            self._phi += GH_OFFSET
            self.law.reset(self._phi)
            self._started = True
        out = self.law.step_sensors(self._layout, GH_SIGN, GH_OFFSET, v, self._phi, self._cmdv)
        cmd = self._cmd
        cmd.update(zip(JOINTS, out.tolist()))  # Python floats in one call, not one numpy read per joint
        return cmd

    def compiled(self, frame: np.ndarray):
        """The tick as a compiled-loop part (leg_testbench.compiled), once the muscles have started
        (the first tick, in Python, resets them from the measured angles)."""
        if not self._started:
            return None
        from leg_testbench.compiled import Call, CompiledController, take

        law, r, m = self.law, self.law.reflex, self.law.muscles
        calls = (Call(take, (frame, self._used.astype(np.int64), self._v)),
                 Call(sensor_tick, (self._layout, GH_SIGN, GH_OFFSET, law.stance_threshold, law.load_weight, self._v,
                                    self._phi, law.x, r.K, r.fmax, r.delays, r.buf, r.state, r.alpha, r.stim,
                                    r.signals, m.P, m.C, m.G, m.lce, m.act, law.period / law.substeps, law.substeps,
                                    m.force, m.lmtu, m.arms, m.torque, self._cmdv)),
                 Call(_signal_values, (r.stim, r.signals, self._signal_array)))
        return CompiledController(calls, JOINTS, self._cmdv, self._signal_array)

    def signals(self) -> Mapping[str, float]:
        s = self._signals
        s.update(zip(STIM_NAMES, self.law.reflex.stim.tolist()))
        s["stance_l"], s["stance_r"], s["ds_l"], s["ds_r"] = self.law.reflex.signals[:4].tolist()
        return s

    def signal_values(self) -> np.ndarray:
        """:meth:`signals`' values in its key order, as one array (the runner's fast path: at a tick
        every 0.05 ms the dict costs 5 µs a tick)."""
        _signal_values(self.law.reflex.stim, self.law.reflex.signals, self._signal_array)
        return self._signal_array


@njit(cache=True)
def _signal_values(stim, reflex_signals, out):
    """GH2010Control's signals in key order: the 14 stimulations, then stance and double support."""
    n = stim.shape[0]
    for k in range(n):
        out[k] = stim[k]
    for k in range(4):
        out[n + k] = reflex_signals[k]


SERVO_JOINTS = ("l_hip", "l_knee", "l_ankle")


def reference(joint: str) -> str:
    """The protocol input carrying a joint's prescribed angle [rad]."""
    return f"reference/{joint}"


def servo_sensors(joints: Sequence[str] = SERVO_JOINTS) -> tuple[str, ...]:
    """What :class:`LegServo` reads: each joint's angle and velocity, then its reference."""
    return tuple(n for j in joints for n in (j, f"{j}_velocity")) + tuple(reference(j) for j in joints)


class LegServo:
    """Joint PD to the protocol's prescribed angles: τ = kp (q_ref − q) − kd q̇ on each joint's motor."""

    def __init__(self, period: float = 1e-3, kp: float = 400.0, kd: float = 20.0,
                 joints: Sequence[str] = SERVO_JOINTS):
        self.period, self.kp, self.kd, self.joints = period, kp, kd, tuple(joints)
        self._cmd = {j: 0.0 for j in self.joints}

    def reset(self, io: RigIO) -> None:
        ix = [s.name for s in io.sensors].index
        self._ix = [(j, ix(reference(j)), ix(j), ix(f"{j}_velocity")) for j in self.joints]
        for j in self._cmd:
            self._cmd[j] = 0.0

    def step(self, t: float, y: SignalFrame) -> Mapping[str, float]:
        v = y.values
        for j, ir, iq, iv in self._ix:
            self._cmd[j] = self.kp * (v[ir] - v[iq]) - self.kd * v[iv]
        return self._cmd

    def signals(self) -> Mapping[str, float]:
        return {}
