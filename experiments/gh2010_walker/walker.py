"""``gh2010-walker``: the Geyer & Herr (2010) reflex walker, driven only by the reflex controller.

Controller slot ``reflex`` (the only one; ``GH2010Control`` of controllers/gh2010_walker.py): the
14 virtual GH muscles and the reflex layer (controllers/reflex_geyer_herr.py) run in the controller,
as on COMAN; the walker's six joint motors receive the muscle torques. The slot's period is
``control_period``, 0.05 ms, one muscle step per tick (``substeps``): the muscles see the joint
angles and their torques are held only for that period. In [MDL] the muscles are part of the
body's continuous dynamics; with COMAN's 1 ms period (4 substeps) the held angles and tendon forces
slow the gait to 1.10 m/s (1.08 m/s on the former 0.25 ms step), where it converges at 1.35 m/s
(models/gh2010_walker/README.md). The slot reads the joint encoders, the knee velocities, trunk
pitch and its rate, each leg's vertical GRF and the foot points' heights
(:func:`~leg_testbench.controllers.gh2010_walker.reflex_sensors`), and writes the six motors; the
protocol gives it no inputs (the start state is the plant's).

Sensors: joint and trunk-pitch encoders (near-ideal), vertical GRF per leg (heel + ball points of the
rig's GH ground model, or MuJoCo touch sensors with ``contact=mujoco``; load factor λ = GRF /
(m_HAT g), the reference's port of the thigh load sensor, §3.2/§4.3), and with ``contact=gh`` the
heel and ball points' heights over the ground. Stance (``stance_signal=contact``, default) is
[MDL]'s contact signal, a heel or ball point at or below the ground (reference §4.2); ``grf``: the
leg's GRF above ``stance_threshold_n`` (10 N; the only choice with ``contact=mujoco``). The GH
normal force is zero while a point in the ground rises at ≥ v_y,max, so a GRF threshold reads
spurious lift-offs (1.3/s at a 0.1 ms step, 5/s at 0.25–0.5 ms) whose re-touch-downs set the other
leg's double-support flag; that, not the gains, made the nominal set fall (models/gh2010_walker/README.md).
Initial state reference §4.5: left leg stance (GH ankle 85°, knee 175°, hip 175°), right leg swing
(90°, 175°, 140°), all segments at 1.3 m/s forward, the left foot flat on the ground as [MDL]'s
"Left Ball IC" leaves it, so the HAT leans 5° forward (:func:`initial_pose`); ``initial_perturbation``
adds a seeded perturbation of that size to every initial position (the rig has no noise: without
it every seed runs the same trajectory). Gains: ``nominal`` (= ``code``, Geyer's [CTRL], default),
SCONE's paper proxy (``paper``), the CMA-ES set (``found``).

``--set ground=treadmill`` puts the walker on the common treadmill (belt at ``treadmill_speed``,
default 1.3 m/s; the walker starts at 1.3 m/s over the belt, i.e. initial_speed − belt speed in the
world), with the GH ground forces acting between the feet and the belt.

Metrics: walk_time_s (until the hip drops below 0.6 m or the trunk pitches past 60°, or the end),
fell, mean_speed_m_s (mean forward hip speed over the walk, relative to the ground or belt), stride_time_s (mean interval between left
touch-downs after the first 2 s), steps, effort (mean Σ S² of the 14 muscles: the stimulations a muscle-driven
controller reports as its signals ``stim_<l|r>_<MUSCLE>``, as the shipped one does; None for a controller
that reports none), gh_cost (the optimiser's staged cost, see :func:`staged_cost`; None for a full walk
without effort); plots: left-leg muscle stimulations (or, without them, the left joint torques)
over the normalised gait cycle, and ``gait_traces.png`` (GRF, joint angles, stance (the controller's
signals, or GRF above the threshold) and double support, stimulations or joint torques over the last 3 s).

Optimisation: ``tunable`` = 20 reflex gains/offsets (TUNABLE_GAINS, bounds around the code set),
``cost_metric`` = ``gh_cost``; campaigns need ``--set fall_stops=false`` (the optimiser scores a
stopped run as failed, flat). ``gains=found`` runs the set shipped in
``models/gh2010_walker/gh2010_walker_cmaes.json`` (which also names the command that found it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from leg_testbench.control import ControllerContext, Slot
from leg_testbench.controllers.gh2010_walker import JOINTS as CONTROL_JOINTS
from leg_testbench.controllers.gh2010_walker import STIM_NAMES, GH2010Control, reflex_sensors
from leg_testbench.controllers.reflex_geyer_herr import MUSCLES, GHReflexParams
from leg_testbench.errors import BadInput
from leg_testbench.experiment import (DurationNeed, Experiment, RunContext, Setup, initial_perturbation_param,
                                      perturbed)
from leg_testbench.gait import detect_events
from leg_testbench.models import MODELS_DIR
from leg_testbench.rig import Param, Rig
from leg_testbench.sim import RunResult

from .rig import JOINTS, from_gh

# reference §4.5, GH inner angles [deg]
INITIAL_GH_DEG = {"l_ankle": 85.0, "l_knee": 175.0, "l_hip": 175.0, "r_ankle": 90.0, "r_knee": 175.0, "r_hip": 140.0}


# Tunable reflex gains and offsets (the quantities Geyer's parameterised [CTRL] copy scales,
# reference §3.4); defaults: the code column. Bounds around the nominal set for CMA-ES.
_CODE = GHReflexParams()
TUNABLE_GAINS = {
    "S0_VAS": (0.0, 0.2), "G_SOL": (0.6, 2.0), "G_SOLTA": (0.1, 0.8), "G_TA": (0.5, 2.0), "loff_TA": (0.6, 0.8),
    "G_GAS": (0.5, 2.0), "G_VAS": (0.6, 2.0), "k_phi": (0.5, 4.0), "k_p": (0.8, 3.5), "k_d": (0.05, 0.5),
    "theta_ref": (0.0, 0.2), "S0_BAL": (0.0, 0.15), "delta_S": (0.05, 0.5), "G_HFL": (0.1, 1.0),
    "loff_HFL": (0.5, 0.8), "k_lean": (0.3, 2.5), "G_HAMHFL": (1.0, 8.0), "loff_HAM": (0.7, 1.0),
    "G_HAM": (0.2, 1.3), "G_GLU": (0.1, 1.0),
}
GAIN_PARAMS = tuple(Param(k, float(getattr(_CODE, k)), "", f"reflex parameter {k} (controllers.reflex_geyer_herr."
                          f"GHReflexParams; the base set's value unless set)", lo, hi)
                    for k, (lo, hi) in TUNABLE_GAINS.items())
FOUND_FILE = MODELS_DIR / "gh2010_walker" / "gh2010_walker_cmaes.json"


def reflex_params(p: Mapping[str, Any]) -> GHReflexParams:
    """The base set (``gains``) with every gain parameter that differs from the code default applied."""
    if p["gains"] == "found":
        import json
        base = GHReflexParams(**{k: float(v) for k, v in json.loads(FOUND_FILE.read_text())["params"].items()
                                 if k in TUNABLE_GAINS})
    else:
        base = GHReflexParams.variant(p["gains"])
    set_ = {k: float(p[k]) for k in TUNABLE_GAINS if k in p and float(p[k]) != float(getattr(_CODE, k))}
    return replace(base, **set_)


def reflex_control(ctx: ControllerContext) -> GH2010Control:
    """The shipped controller of slot ``reflex``: the gain set of the run's parameters (:func:`reflex_params`),
    ``substeps`` and ``stance_threshold_n``, the load normalised by the rig's m_HAT g."""
    p = ctx.params
    return GH2010Control(reflex_params(p), ctx.period, p["substeps"], p["stance_threshold_n"],
                         ctx.constants["m_hat"] * ctx.constants["g"],
                         contact_switch=p["stance_signal"] == "contact")


def reflex_period(control_period: float, step: float) -> float:
    """The reflex slot's period [s]: ``control_period`` as a whole number of physics steps (the runner
    ticks at most once a step, so a period below the step is the step, e.g. on the hanging mount's
    0.5 ms); BadInput if it is above the step and not a multiple of it."""
    n = round(control_period / step)
    if n <= 1:
        return step
    if abs(n * step - control_period) > 1e-6 * step:
        raise BadInput(f"control_period {control_period:g} s is not a multiple of the physics step {step:g} s")
    return n * step


REFLEX_SLOT = "Geyer–Herr reflexes on 14 virtual muscles: joint encoders, knee rates, trunk pitch, GRF -> joint torques"


def rig_sensor_names(rig: Rig) -> tuple[str, ...]:
    """The names of the rig's sensor outputs (encoder velocities included)."""
    out = []
    for spec in rig.sensor_specs:
        out.append(spec.name)
        if getattr(spec, "velocity", None):
            out.append(spec.velocity)
    return tuple(out)


def stimulations(trace) -> np.ndarray | None:
    """(n, 14) stimulations the main slot's controller reported (signals ``stim_<l|r>_<MUSCLE>``), or None."""
    names = [f"controller/{k}" for k in STIM_NAMES]
    if not all(n in trace for n in names):
        return None
    return np.column_stack([trace[n] for n in names])


def belt_speed(rig: Rig) -> float:
    """The treadmill's belt speed [m/s] (0 on the floor); the walker's speed over the belt is its world
    speed plus this."""
    return float(rig.params["treadmill_speed"]) if rig.params.get("ground") == "treadmill" else 0.0


class InitialVelocity:
    """Sets the root's forward velocity at reset (reference §4.5: all segments at v_x0)."""

    def __init__(self, speed: float):
        self.speed = speed

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root_x")
        data.qvel[model.jnt_dofadr[j]] = self.speed
        mujoco.mj_forward(model, data)

    def control(self, model, data) -> None:
        pass

    def compiled_control(self, model, data) -> tuple:
        return ()  # nothing to do after reset


def initial_pose(rig: Rig) -> dict[str, float]:
    """Reference §4.5 joint angles; on the free mount the left (stance) foot flat on the ground.

    [MDL] roots the chain at the left ball with no initial rotation ("Left Ball IC" sets only the
    ball's x, y and v_x = v_x0; every segment is drawn along x in the assembly, so the foot starts
    horizontal, ball and heel at y = 0), and the trunk's pitch follows from the joint angles: with
    the left ankle 85°, knee 175°, hip 175° the HAT leans 5° forward (root_pitch = q_hip − q_knee +
    q_ankle of the left leg, natural angles). An upright HAT would tip the stance foot 5° toe-up,
    the ball 1.7 cm above the ground."""
    q = from_gh(np.radians([INITIAL_GH_DEG[j] for j in JOINTS]))
    pose = {j: float(v) for j, v in zip(JOINTS, q)}
    if rig.params["mount"] != "free":
        return pose
    pose["root_pitch"] = pose["l_hip"] - pose["l_knee"] + pose["l_ankle"]
    data = mujoco.MjData(rig.model)
    for j, v in pose.items():
        data.qpos[rig.qpos_adr(j)] = v
    mujoco.mj_kinematics(rig.model, data)
    if rig.params["contact"] == "gh":  # GH contact points on the foot line, at the ground
        sites = [mujoco.mj_name2id(rig.model, mujoco.mjtObj.mjOBJ_SITE, f"l_{c}_pt") for c in ("heel", "ball")]
        pose["root_z"] = -min(data.site_xpos[s][2] for s in sites)
        return pose
    lowest = min(data.geom_xpos[mujoco.mj_name2id(rig.model, mujoco.mjtObj.mjOBJ_GEOM, g)][2]
                 - rig.model.geom_size[mujoco.mj_name2id(rig.model, mujoco.mjtObj.mjOBJ_GEOM, g)][0]
                 for g in ("l_heel", "l_ball"))
    pose["root_z"] = -lowest + 1e-4
    return pose


class FallCheck:
    """Safety check: the hip below 0.6 m or the trunk past 60°. ``stops``: the fall ends the run;
    otherwise the first fall time is kept in ``fell_at`` and the run goes on."""

    def __init__(self, rig: Rig, stops: bool = True):
        self.hat, self.pitch, self.stops = rig.body_id("hat"), rig.qpos_adr("root_pitch"), stops
        self.fell_at: float | None = None

    def __call__(self, data: mujoco.MjData) -> str | None:
        reason = None
        if data.xpos[self.hat, 2] < 0.6:
            reason = f"fell: hip height {data.xpos[self.hat, 2]:.2f} m < 0.6 m"
        elif abs(data.qpos[self.pitch]) > math.radians(60):
            reason = f"fell: trunk pitch {math.degrees(data.qpos[self.pitch]):.0f} deg"
        if reason is not None and self.fell_at is None:
            self.fell_at = float(data.time)
        return reason if self.stops else None


def fall_check(rig: Rig, stops: bool = True) -> FallCheck:
    return FallCheck(rig, stops)


def staged_cost(walk_time: float, duration: float, full: bool, speed: float, effort: float,
                target_speed: float = 1.3) -> float:
    """Seed 001 §III-D staged objective as one scalar: walking time first (a run that does not walk
    the full ``duration`` costs 100 + 10 s⁻¹ × the time it fell short, so falling earlier is always
    worse and any fall costs more than 100), then, among walkers, 10 s/m × |speed − 1.3 m/s| + effort
    (mean Σ S² over the 14 muscles), capped below 100."""
    if not full:
        return 100.0 + 10.0 * max(duration - walk_time, 0.0)
    return min(99.0, 10.0 * abs(speed - target_speed) + effort)


def foot_grf(trace, side: str) -> np.ndarray:
    """Vertical GRF of one leg [N] from the trace: the leg's touch sensor or its heel + ball points."""
    if f"sensors/{side}_grf" in trace:
        return trace[f"sensors/{side}_grf"]
    return trace[f"sensors/{side}_heel_grf"] + trace[f"sensors/{side}_ball_grf"]


def touchdowns(t: np.ndarray, grf: np.ndarray, threshold: float, min_swing: float = 0.1) -> np.ndarray:
    """Times where the GRF rises above ``threshold`` after the foot has been unloaded for at least
    ``min_swing`` seconds (or from the start): contact chatter at toe-off or heel strike, a brief
    re-contact after lift-off, is not a new touch-down."""
    if len(t) < 3:
        return np.array([])
    return detect_events(t, grf, threshold, min_contact=0.0, min_gap=min_swing).heel_strikes


class GH2010Walker(Experiment):
    name = "gh2010-walker"
    rig = "gh2010_walker"
    controller = "gh2010_walker (Geyer–Herr reflexes + 14 virtual muscles)"
    description = "Geyer–Herr 2010 reflex walker: 14 virtual muscles, reflexes only, nominal gains"
    duration = 30.0
    min_duration = 4.8  # duration_needs(): stride_time_s needs two left touch-downs after 2 s
    params = (
        Param("gains", "nominal", "", "base gain set: 'nominal' (= 'code', Geyer's released code [CTRL]), SCONE's "
              "paper proxy, or the CMA-ES set found in MuJoCo (models/gh2010_walker/gh2010_walker_cmaes.json)",
              choices=("nominal", "code", "paper", "found")),
        *GAIN_PARAMS,
        Param("fall_stops", True, "", "a fall ends the run (status safety_stop); false: the fall time is "
              "recorded and the run goes on (for the optimiser, which scores failed runs flat)"),
        Param("control_period", 0.00005, "s", "period of the reflex slot: the neural layer's tick, and the step of "
              "the virtual muscles and the hold of their torques ([MDL] integrates them with the body; at 1 ms, "
              "COMAN's period, the gait is 20 % slower, see models/gh2010_walker/README.md); a multiple of the "
              "physics step (a period below the step is the step)", 1e-5, 0.001),
        Param("substeps", 1, "", "muscle integration substeps per control period (seed 001: 4 per 1 ms on COMAN)",
              1, 1000),
        Param("stance_signal", "contact", "", "'contact': a leg is in stance while its heel or ball point is at or "
              "below the ground ([MDL]'s contact signal, reference §4.2; contact=gh); 'grf': while its vertical "
              "GRF exceeds stance_threshold_n (the only choice with contact=mujoco)", choices=("contact", "grf")),
        Param("stance_threshold_n", 10.0, "N", "vertical GRF above which a leg is in stance (stance_signal=grf, "
              "or contact=mujoco)", 0.0, 1000.0),
        Param("initial_speed", 1.3, "m/s", "forward speed of all segments at t = 0 (reference §4.5)", 0.0, 5.0),
        initial_perturbation_param("root and joints; the rig has no noise, so this is what makes seeds differ"),
    )

    tunable = TUNABLE_GAINS
    cost_metric = "gh_cost"
    slots = (Slot("reflex", REFLEX_SLOT, reflex_sensors(()), CONTROL_JOINTS),)
    main_signals = ("true/root_x", "true/root_pitch", "true/l_hip", "true/l_knee", "true/l_ankle")
    main_metrics = ("walk_time_s", "mean_speed_m_s", "steps", "effort", "gh_cost")

    def duration_needs(self, p: Mapping[str, Any]) -> tuple[DurationNeed, ...]:
        # the nominal stride is 1.06 s (models/gh2010_walker/README.md): two left touch-downs after 2 s
        return (DurationNeed(self.min_duration, ("stride_time_s",),
                             "two left touch-downs after the first 2 s, a stride of about 1.1 s"),)

    def slot_table(self, rig: Rig, p: Mapping[str, Any]) -> tuple[Slot, ...]:
        """The GRF sensors follow the contact model, the trunk-pitch encoder the mount; the period is
        :func:`reflex_period`."""
        return (Slot("reflex", REFLEX_SLOT, reflex_sensors(rig_sensor_names(rig)), CONTROL_JOINTS,
                     reflex_period(p["control_period"], float(rig.model.opt.timestep))),)

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        free = rig.params["mount"] == "free"
        fall = fall_check(rig, p["fall_stops"]) if free else None
        pose = initial_pose(rig)
        pose = perturbed(pose, p["initial_perturbation"], seed)
        return Setup(controllers={"reflex": reflex_control}, initial_qpos=pose,
                     devices=(InitialVelocity(p["initial_speed"] - belt_speed(rig)),) if free else (),
                     safety=fall, state={"fall": fall})  # metrics() of this run reads its fall time

    def metrics(self, run: RunContext) -> dict[str, Any]:
        result, rig, p, baseline = run.result, run.rig, run.params, run.baseline
        tr = result.trace
        t = tr.t
        fall = run.setup.state.get("fall")
        # walk time: the first fall, else the end of the trace (data.time can be reset by MuJoCo on a
        # divergence, the trace's last tick cannot)
        end = float(t[-1]) if t.size else 0.0
        walk = fall.fell_at if (fall is not None and fall.fell_at is not None) else end
        fell = result.status != "ok" or (fall is not None and fall.fell_at is not None)
        full = (not fell) and end >= p["duration_s"] - 2e-3
        m: dict[str, Any] = {"walk_time_s": float(walk), "fell": fell, "full_duration": full}
        if "true/root_x" in tr:
            x, w = tr["true/root_x"], t <= walk
            m["distance_m"] = float(x[w][-1] - x[0])
            # speed over the ground surface: on a treadmill the belt speed is added
            m["mean_speed_m_s"] = float((x[w][-1] - x[0]) / max(t[w][-1] - t[0], 1e-9)) + belt_speed(rig)
        stim = stimulations(tr)
        if stim is not None:
            stim = stim[t <= walk]
            m["effort"] = float(np.mean(np.sum(stim ** 2, axis=1))) if len(stim) else math.nan
        else:  # a controller without muscles (or one that does not report them)
            m["effort"] = math.nan
        # a fall is scored on its walking time alone; a full walk needs the effort
        m["gh_cost"] = (staged_cost(walk, p["duration_s"], full, m.get("mean_speed_m_s", 0.0), m["effort"])
                        if stim is not None or not full else math.nan)
        td = touchdowns(t, foot_grf(tr, "l"), p["stance_threshold_n"])
        td_r = touchdowns(t, foot_grf(tr, "r"), p["stance_threshold_n"])
        m["steps"] = int(len(td) + len(td_r))
        late = td[td > 2.0]
        m["stride_time_s"] = float(np.mean(np.diff(late))) if len(late) >= 2 else math.nan
        return m

    def plots(self, run: RunContext, out_dir: Path) -> list[Path]:
        result, rig, p = run.result, run.rig, run.params
        from leg_testbench.plots import _figure

        tr = result.trace
        t = tr.t
        td = touchdowns(t, foot_grf(tr, "l"), p["stance_threshold_n"])
        # drawn at 1 kHz at most: the 0.05 ms reflex period gives 20,000 samples a second, which the
        # picture cannot show and which took matplotlib 10 s for a 30 s walk
        every = max(1, int(round(1e-3 / float(np.median(np.diff(t))))) if len(t) > 1 else 1)
        t = t[::every]
        channels = [(label, s[::every]) for label, s in leg_channels(tr, "l")]
        stim = stimulations(tr) is not None
        plt, fig, axes = _figure(len(channels), 1, (6.0, 10.0 if stim else 6.0))
        grid = np.linspace(0, 100, 101)
        cycles = [(a, b) for a, b in zip(td[:-1], td[1:]) if b - a < 3.0]
        for i, (label, s) in enumerate(channels):
            ax = axes[i, 0]
            if cycles:
                for a, b in cycles:
                    w = (t >= a) & (t < b)
                    ax.plot(100 * (t[w] - a) / (b - a), s[w], color="0.75", lw=0.6)
                mean = np.mean([np.interp(grid, 100 * (t[(t >= a) & (t < b)] - a) / (b - a), s[(t >= a) & (t < b)])
                                for a, b in cycles], axis=0)
                ax.plot(grid, mean, color="k", lw=1.5)
                ax.set_xlim(0, 100)
            else:
                ax.plot(t, s, color="k", lw=0.8)
            ax.set_ylabel(label)
            if stim:
                ax.set_ylim(0, 1.05)
        axes[-1, 0].set_xlabel("% gait cycle (left touch-down)" if cycles else "time [s] (no full gait cycle)")
        what = "stimulations" if stim else "joint torques"
        fig.suptitle(f"GH2010 walker, left-leg {what} ({len(cycles)} cycles)")
        path = out_dir / ("stimulation_per_cycle.png" if stim else "torque_per_cycle.png")
        fig.savefig(path, dpi=100)
        plt.close(fig)
        return [path, self._plot_traces(result, p, out_dir)]

    @staticmethod
    def _plot_traces(result: RunResult, p: Mapping[str, Any], out_dir: Path, window: float = 3.0) -> Path:
        """The last ``window`` seconds (up to the fall or the end): vertical GRF per leg, joint angles
        (natural convention) and trunk pitch, stance (the controller's signals, else GRF above the
        threshold) and double support, the stimulations (or joint torques) of both legs."""
        from leg_testbench.plots import _figure

        tr = result.trace
        t = tr.t
        w = t >= t[-1] - window
        thr = p["stance_threshold_n"]
        # the controller's stance signals (delayed contact switches) where it reports them, else GRF > threshold
        ctl = all(f"controller/stance_{s}" in tr for s in "lr")
        stance = {s: (tr[f"controller/stance_{s}"] if ctl else (foot_grf(tr, s) > thr).astype(float)) for s in "lr"}
        plt, fig, axes = _figure(5, 1, (9.0, 12.0))
        for s, c in (("l", "tab:blue"), ("r", "tab:red")):
            axes[0, 0].plot(t[w], foot_grf(tr, s)[w], color=c, lw=0.8, label=f"{s} GRF")
            for j, ls in (("hip", "-"), ("knee", "--"), ("ankle", ":")):
                if f"true/{s}_{j}" in tr:
                    axes[1, 0].plot(t[w], np.degrees(tr[f"true/{s}_{j}"][w]), color=c, ls=ls, lw=0.8, label=f"{s}_{j}")
            axes[2, 0].plot(t[w], stance[s][w] + (0.02 if s == "r" else 0.0), color=c, lw=0.8,
                            label=f"stance {s}" + (" (controller)" if ctl else " (GRF)"))
            for label, x in leg_channels(tr, s):
                axes[3 if s == "l" else 4, 0].plot(t[w], x[w], lw=0.8, label=label)
        axes[2, 0].plot(t[w], 0.5 * (stance["l"] * stance["r"])[w], color="k", ls="--", lw=0.8,
                        label="both in stance (x0.5)")
        if "true/root_pitch" in tr:
            axes[1, 0].plot(t[w], np.degrees(tr["true/root_pitch"][w]), color="k", lw=0.8, label="trunk pitch")
        unit = "S" if stimulations(tr) is not None else "torque [N m]"
        for ax, lab in zip(axes[:, 0], ("GRF z [N]", "angle [deg]", "flags", f"{unit} left", f"{unit} right")):
            ax.set_ylabel(lab)
            ax.legend(fontsize=6, ncol=4, loc="upper left")
        axes[-1, 0].set_xlabel("time [s]")
        fig.suptitle(f"GH2010 walker, last {window:.0f} s ({result.status})")
        path = out_dir / "gait_traces.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        return path


def leg_channels(trace, side: str) -> list[tuple[str, np.ndarray]]:
    """One leg's muscle stimulations (label, values), when the controller reports them, else the leg's
    commanded joint torques [N m]."""
    if stimulations(trace) is not None:
        return [(f"S {m}", trace[f"controller/stim_{side}_{m}"]) for m in MUSCLES]
    return [(f"τ {side}_{j} [N m]", trace[f"commands/{side}_{j}"]) for j in ("hip", "knee", "ankle")
            if f"commands/{side}_{j}" in trace]


EXPERIMENT = GH2010Walker()
