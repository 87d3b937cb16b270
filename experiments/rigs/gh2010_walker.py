"""Geyer & Herr (2010) planar seven-segment human walker (reference ``geyer_herr_2010.md`` §4).

Segments, masses and inertias §4.1; joint soft limits §4.4 (a rig device, as in [MDL] they are part
of the body, not of the controller); ground contact by MuJoCo (ball and heel spheres; the [MDL]
spring-damper/stick-slip model of §4.2 is not reproduced, see models/gh2010_walker/README.md).

Convention: MJCF joints are natural (hip and knee flexion > 0, ankle dorsiflexion > 0, 0 upright,
foot at right angles). Geyer–Herr inner angles: φ_ankle = π/2 − q_ankle, φ_knee = π − q_knee,
φ_hip = π − q_hip; a GH torque (positive increases φ) is τ_MJ = −τ_GH. :func:`to_gh` / :data:`GH_SIGN`
are the one place that converts. Trunk pitch θ (forward lean > 0) is the root hinge angle.

``mount="hanging"`` removes the root joints and hangs the HAT 0.5 m above the floor: a fixed-base leg
rig for the kinematic muscle protocols (muscle-isometric, muscle-isokinetic, vmr-step-size-study).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from leg_testbench.rig import Param, RigDefinition, spec_element
from leg_testbench.sensing import Encoder, ForceSensor

JOINTS = ("l_ankle", "l_knee", "l_hip", "r_ankle", "r_knee", "r_hip")  # GH controller order
GH_OFFSET = np.array([math.pi / 2, math.pi, math.pi] * 2)
GH_SIGN = -1.0  # φ_GH = GH_OFFSET + GH_SIGN q, τ_MJ = GH_SIGN τ_GH, φ̇_GH = GH_SIGN q̇
M_TOTAL, M_HAT = 80.0, 53.5
LEG_MASS = 8.5 + 3.5 + 1.25


def to_gh(q: np.ndarray) -> np.ndarray:
    """Natural joint angles (JOINTS order) [rad] -> Geyer–Herr inner angles [rad]."""
    return GH_OFFSET + GH_SIGN * np.asarray(q)


def from_gh(phi: np.ndarray) -> np.ndarray:
    return (np.asarray(phi) - GH_OFFSET) / GH_SIGN


PARAMS = (
    Param("mount", "free", "", "'free': planar walker on the floor; 'hanging': HAT fixed 0.5 m above it",
          choices=("free", "hanging")),
    Param("soft_limits", True, "", "Geyer–Herr soft joint limits (reference §4.4)"),
    Param("ground_friction", 0.8, "", "foot-ground sliding friction (reference §4.2: μ_slide 0.8, μ_stick 0.9)",
          0.05, 3.0),
    Param("contact_timeconst", 0.005, "s", "MuJoCo solref time constant of the foot contacts (estimate)",
          0.001, 0.1),
    Param("encoder_counts", 1_000_000, "1/rev", "joint and trunk-pitch encoder resolution (near-ideal; GH "
          "senses exactly)", 16, 10**9),
    Param("velocity_cutoff_hz", 500.0, "Hz", "encoder velocity low-pass (estimate)", 1.0, 1e5),
)


def edit_spec(spec: mujoco.MjSpec, p: Mapping[str, Any]) -> None:
    if p["mount"] == "hanging":
        for name in ("root_x", "root_z", "root_pitch"):
            spec.delete(spec_element(spec, "joint", name))
        spec_element(spec, "body", "hat").pos = [0.0, 0.0, 1.55]
    for s in "lr":
        for part in ("heel", "ball"):
            g = spec_element(spec, "geom", f"{s}_{part}")
            g.friction[0] = p["ground_friction"]
            g.solref[0] = p["contact_timeconst"]
    spec_element(spec, "geom", "floor").friction[0] = p["ground_friction"]


def sensors(p: Mapping[str, Any]) -> tuple:
    n, fc = p["encoder_counts"], p["velocity_cutoff_hz"]
    out = [Encoder(j, j, n, velocity=f"{j}_velocity", velocity_cutoff_hz=fc) for j in JOINTS]
    if p["mount"] == "free":
        out.append(Encoder("trunk_pitch", "root_pitch", n, velocity="trunk_pitch_velocity", velocity_cutoff_hz=fc))
    out += [ForceSensor("l_grf", "l_touch"), ForceSensor("r_grf", "r_touch")]
    return tuple(out)


class SoftJointLimits:
    """Reference §4.4 ([MECH] §1.6): beyond a limit, M = −c (φ − φ_lim)(1 ± φ̇/ω_max) while the joint
    is not already returning faster than ω_max; c = 0.3 N m/deg, ω_max = 1°/s. GH angles: ankle
    [70°, 130°], knee ≤ 175°, hip ≤ 230°. Applied as generalized forces on the natural joints."""

    c = 0.3 / math.radians(1.0)
    w_max = math.radians(1.0)
    limits = {"ankle": (math.radians(70), math.radians(130)), "knee": (None, math.radians(175)),
              "hip": (None, math.radians(230))}

    def __init__(self):
        self._dofs = self._qpos = None

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in JOINTS]
        self._qpos = np.array([model.jnt_qposadr[i] for i in ids])
        self._dofs = np.array([model.jnt_dofadr[i] for i in ids])
        self._lo = np.array([self.limits[j[2:]][0] or -np.inf for j in JOINTS])
        self._hi = np.array([self.limits[j[2:]][1] or np.inf for j in JOINTS])

    def torque_gh(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        c, w = self.c, self.w_max
        up = np.where((phi > self._hi) & (dphi > -w), -c * (phi - self._hi) * (1 + dphi / w), 0.0)
        lo = np.where((phi < self._lo) & (dphi < w), -c * (phi - self._lo) * (1 - dphi / w), 0.0)
        return up + lo

    def control(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        phi = GH_OFFSET + GH_SIGN * data.qpos[self._qpos]
        dphi = GH_SIGN * data.qvel[self._dofs]
        data.qfrc_applied[self._dofs] = GH_SIGN * self.torque_gh(phi, dphi)


def devices(p: Mapping[str, Any]) -> tuple:
    return (SoftJointLimits(),) if p["soft_limits"] else ()


def constants(p: Mapping[str, Any]) -> dict[str, float]:
    return {"m_total": M_TOTAL, "m_hat": M_HAT, "g": 9.81, "leg_length": 1.0}


RIG = RigDefinition(
    name="gh2010_walker",
    scene="gh2010_walker/scene.xml",
    description="Geyer & Herr (2010) planar 7-segment human walker, reflex-driven by 14 virtual muscles",
    params=PARAMS,
    edit_spec=edit_spec,
    sensors=sensors,
    devices=devices,
    constants=constants,
    control_period=0.001,
    bench_experiment="gh2010-walker",
)
