"""``coman-stand``: COMAN stands on the stopped treadmill, a joint PD holding a standing posture through
the SEA torque loops (seed §III-A: the controller sends torque references to the sagittal joints'
low-level PI loops, position references to the stiff joints).

Start: the posture (``hip_deg``, ``knee_deg``, ``ankle_deg`` on both legs; foot flat when
hip + knee + ankle = 0), the soles ``drop_mm`` above the belt, SEA springs relaxed. One controller
slot, ``posture`` (controllers/coman_posture.py ``PostureControl``), given the posture q_d as the
protocol's inputs ``reference/<J>`` [rad]. Sagittal joints: τ_ref = kp (q_d − q) − kd q̇ from the link
encoders; stiff joints: position reference q_d (0, elbows ``elbow_deg``). Metrics over t ≥ ``settle_s``: ``grf_mean_n`` (belt force plate Fz), ``weight_n``,
``grf_error_pct`` (mean GRF vs weight), ``grf_std_n``, ``ft_sum_mean_n`` (the two ankle F/T sensors'
fz), ``waist_height_m``, ``sea_torque_rms_error_nm`` (torque reference − true spring torque),
``fell``. Plot: GRF and SEA torques.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numba import njit

from leg_testbench.controllers.coman_posture import PostureControl
from leg_testbench.control import ControllerContext, SignalInfo, Slot
from leg_testbench.experiment import DurationNeed, Experiment, RunContext, Setup
from leg_testbench.rig import Param, Rig
from leg_testbench.sim import RunResult

from .rig import SEA_JOINTS, STIFF_JOINTS, sea_device, treadmill_device

FALL_HEIGHT = 0.35  # waist below this [m]: fallen


def posture(p: Mapping[str, Any]) -> dict[str, float]:
    """Joint angles [rad] of the standing posture (URDF convention)."""
    q = {j: 0.0 for j in SEA_JOINTS + STIFF_JOINTS}
    for s in "RL":
        q[f"{s}HipSag"] = math.radians(p["hip_deg"])
        q[f"{s}KneeSag"] = math.radians(p["knee_deg"])
        q[f"{s}AnkSag"] = math.radians(p["ankle_deg"])
        q[f"{s}Elbj"] = math.radians(p["elbow_deg"])
    return q


def gains(p: Mapping[str, Any]) -> list[float]:
    """PD stiffness per SEA joint (SEA_JOINTS order)."""
    part = {"HipSag": "hip", "KneeSag": "knee", "AnkSag": "ankle"}
    return [p[f"kp_{part[j[1:]]}"] for j in SEA_JOINTS]


def posture_infos(joints, description: str) -> tuple[SignalInfo, ...]:
    """The protocol inputs ``reference/<J>`` [rad] of a posture over ``joints``."""
    return tuple(SignalInfo(f"reference/{j}", "rad", description=description) for j in joints)


class PostureInput:
    """Protocol input: a constant posture, ``reference/<J>`` [rad] for each joint of ``infos``."""

    def __init__(self, infos: tuple[SignalInfo, ...], q: Mapping[str, float]):
        self.infos = tuple(infos)
        self._values = np.array([q[i.name[len("reference/"):]] for i in self.infos])

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        out[:] = self._values

    def compiled(self, model, data, out: np.ndarray):
        from leg_testbench.compiled import Call

        return (Call(_constant_posture, (self._values, out)),)


@njit(cache=True)
def _constant_posture(t, values, out):
    out[:] = values


STAND_INPUTS = posture_infos(SEA_JOINTS + STIFF_JOINTS, "the standing posture (hip_deg, knee_deg, ankle_deg, "
                             "elbow_deg; 0 elsewhere): the PD's set-point on the SEA joints, the stiff joints' "
                             "position reference")


def posture_controller(ctx: ControllerContext) -> PostureControl:
    """The shipped controller of slot ``posture``: JointPD (kp_hip/knee/ankle, kd) on the SEA joints."""
    return PostureControl(SEA_JOINTS, gains(ctx.params), ctx.params["kd"], ctx.period)


class StandProbe:
    """Ground truth for the metrics: belt plate Fz, true SEA spring torques, waist height."""

    def __init__(self, rig: Rig):
        self.rig = rig
        self.names = ("grf_z", "waist_z") + tuple(f"spring_{j}" for j in SEA_JOINTS)

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        f, _ = treadmill_device(self.rig).plate_wrench(data)
        out[0] = f[2]
        out[1] = data.xpos[self.rig.body_id("Waist"), 2]
        out[2:] = sea_device(self.rig).spring_torque(self.rig.model, data)


def standing_height(rig: Rig, q: Mapping[str, float], drop: float) -> float:
    """Waist height [m] that puts the lowest sole corner ``drop`` above the belt in posture ``q``."""
    data = mujoco.MjData(rig.model)
    for j, v in q.items():
        data.qpos[rig.qpos_adr(j)] = v
    mujoco.mj_kinematics(rig.model, data)
    corners = [rig.site_id(f"{s}_foot_{c}") for s in "lr" for c in ("upper_right", "upper_left", "lower_right", "lower_left")]
    lowest = min(data.site_xpos[c, 2] for c in corners)
    return float(data.xpos[rig.body_id("Waist"), 2] - lowest + drop)


class PlaceFreeBase:
    """3d mode: sets the free joint's height at reset (Rig.reset sets scalar joints only)."""

    def __init__(self, z: float):
        self.z = z

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        adr = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root")]
        data.qpos[adr + 2] = self.z
        mujoco.mj_forward(model, data)

    def control(self, model, data) -> None:
        pass


SEA_REFS = tuple(f"{j}_torque_ref" for j in SEA_JOINTS)
POSTURE_SLOT = ("joint PD on the SEA joints (torque references to their PI loops) and position references on "
                "the stiff joints, towards the standing posture reference/<J> (controllers/coman_posture.py)")


def posture_sensors(rig: Rig | None = None) -> tuple[str, ...]:
    """What PostureControl reads: SEA link encoders and rates, and the posture of the joints it holds."""
    actuators = set(rig.actuator_names()) if rig is not None else None
    held = tuple(j for j in STIFF_JOINTS if actuators is None or f"{j}_position" in actuators)
    return (SEA_JOINTS + tuple(f"{j}_velocity" for j in SEA_JOINTS)
            + tuple(f"reference/{j}" for j in SEA_JOINTS + held))


class ComanStand(Experiment):
    name = "coman-stand"
    rig = "coman"
    controller = "coman_posture (joint PD through the SEA PI torque loops)"
    description = "COMAN stands on the stopped treadmill: PD posture through the SEA torque loops"
    duration = 3.0
    min_duration = 1.5  # duration_needs(): settle_s 1 s and half a second of standing
    params = (
        Param("hip_deg", -6.0, "deg", "hip pitch of the standing posture (flexion < 0)", -60.0, 30.0),
        Param("knee_deg", 12.0, "deg", "knee of the standing posture (flexion > 0)", -5.0, 90.0),
        Param("ankle_deg", -6.0, "deg", "ankle pitch of the standing posture (dorsiflexion < 0)", -45.0, 45.0),
        Param("elbow_deg", -20.0, "deg", "elbow of the standing posture", -130.0, 0.0),
        Param("kp_hip", 200.0, "N m/rad", "posture PD stiffness, hip pitch", 0.0, 1e4),
        Param("kp_knee", 200.0, "N m/rad", "posture PD stiffness, knee", 0.0, 1e4),
        Param("kp_ankle", 600.0, "N m/rad", "posture PD stiffness, ankle pitch", 0.0, 1e4),
        Param("kd", 3.0, "N m s/rad", "posture PD damping on the SEA joints", 0.0, 1e3),
        Param("drop_mm", 2.0, "mm", "initial height of the lowest sole corner above the belt", 0.0, 100.0),
        Param("settle_s", 1.0, "s", "metrics are taken after this time", 0.0, 100.0),
    )

    inputs = STAND_INPUTS
    slots = (Slot("posture", POSTURE_SLOT, posture_sensors(), SEA_REFS + tuple(f"{j}_position" for j in STIFF_JOINTS)),)
    main_signals = ("probes/grf_z", "probes/waist_z", "probes/spring_LKneeSag")
    main_metrics = ("grf_error_pct", "grf_std_n", "waist_height_m", "sea_torque_rms_error_nm", "fell")

    def slot_table(self, rig: Rig, p: Mapping[str, Any]) -> tuple[Slot, ...]:
        """The stiff joints' position servos, or a torque-driven arm joint's motor (commanded zero)."""
        actuators = set(rig.actuator_names())
        stiff = tuple(f"{j}_position" if f"{j}_position" in actuators else f"{j}_torque" for j in STIFF_JOINTS)
        return (Slot("posture", POSTURE_SLOT, posture_sensors(rig), SEA_REFS + stiff, rig.definition.control_period),)

    def duration_needs(self, p: Mapping[str, Any]) -> tuple[DurationNeed, ...]:
        return (DurationNeed(p["settle_s"] + 0.5, ("*",), f"half a second of standing after settle_s = {p['settle_s']:g} s"),)

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        sea_device(rig).seed = seed  # the loop's torque-sensor noise follows the run's seed
        q = posture(p)
        pose, devices = dict(q), ()
        if rig.params["mount"] == "free":
            z = standing_height(rig, q, p["drop_mm"] * 1e-3)
            if rig.params["mode"] == "planar":
                pose["root_z"] = z
            else:
                devices = (PlaceFreeBase(z),)
        waist = rig.body_id("Waist")

        def fell(data: mujoco.MjData) -> str | None:
            return "fell (waist below 0.35 m)" if data.xpos[waist, 2] < FALL_HEIGHT and rig.params["mount"] == "free" else None

        return Setup(controllers={"posture": posture_controller}, inputs=(PostureInput(STAND_INPUTS, q),),
                     devices=devices, initial_qpos=pose, safety=fell, probes=(StandProbe(rig),))

    def metrics(self, run: RunContext) -> dict[str, Any]:
        result, rig, p, baseline = run.result, run.rig, run.params, run.baseline
        tr = result.trace
        w = tr.t >= p["settle_s"]
        weight = float(rig.model.body_subtreemass[rig.body_id("Waist")] * -rig.model.opt.gravity[2])
        grf = tr["probes/grf_z"][w]
        ft = tr["sensors/l_ft_fz"][w] + tr["sensors/r_ft_fz"][w]
        err = np.concatenate([tr[f"commands/{j}_torque_ref"][w] - tr[f"probes/spring_{j}"][w] for j in SEA_JOINTS])
        m = {
            "weight_n": weight,
            "grf_mean_n": float(np.mean(grf)) if grf.size else math.nan,
            "grf_std_n": float(np.std(grf)) if grf.size else math.nan,
            "ft_sum_mean_n": float(np.mean(ft)) if ft.size else math.nan,
            "waist_height_m": float(np.mean(tr["probes/waist_z"][w])) if w.any() else math.nan,
            "sea_torque_rms_error_nm": float(np.sqrt(np.mean(err**2))) if err.size else math.nan,
            "fell": result.status != "ok",
        }
        m["grf_error_pct"] = 100.0 * (m["grf_mean_n"] - weight) / weight
        return m

    def plots(self, run: RunContext, out_dir: Path) -> list[Path]:
        result, rig, p = run.result, run.rig, run.params
        import matplotlib.pyplot as plt

        tr = result.trace
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
        ax[0].plot(tr.t, tr["probes/grf_z"], label="belt plate Fz")
        ax[0].plot(tr.t, tr["sensors/l_ft_fz"] + tr["sensors/r_ft_fz"], label="F/T fz, l + r", alpha=0.7)
        ax[0].set_ylabel("force [N]")
        ax[0].legend()
        for j in ("LHipSag", "LKneeSag", "LAnkSag"):
            ax[1].plot(tr.t, tr[f"probes/spring_{j}"], label=f"{j} spring")
            ax[1].plot(tr.t, tr[f"commands/{j}_torque_ref"], "--", label=f"{j} reference")
        ax[1].set_ylabel("torque [N m]")
        ax[1].set_xlabel("time [s]")
        ax[1].legend(fontsize=7, ncol=3)
        path = out_dir / "stand.png"
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)
        return [path]


EXPERIMENT = ComanStand()
