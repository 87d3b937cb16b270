"""``treadmill-compensation``: inertial compensation of the treadmill pitch moment (seed 002 §2.2–2.3).

Two modes.

**Files** (``--set calibration=FILE --set trial=FILE``, the format of the seed's published unloaded
trials, see :func:`leg_testbench.inertial_compensation.load_trial`): eq. 2.1 is calibrated on the
first file and applied to the second. The same file twice means *held-back halves*: calibrated on
its first half, applied to its second. With neither key set (``mode=auto`` or ``files``), the experiment
uses the halves of the slow unloaded trial that ships with the package
(``leg_testbench/data/treadmill_unloaded/RandomSlowSpeed1.txt.gz``, CSU, Apache-2.0), whatever the
working directory. ``summary.json`` names each file read with its SHA-256 (``input_files``). In
this mode the simulation that every run makes is only the idle treadmill for ``--duration``.

**Simulation** (no files, or ``--set mode=sim``): two simulated trials of the treadmill driven by the
seed's perturbation generator (§2.1/§2.2: ``speed`` ± ``speed_sd``, high-pass cut-off 0.2069 Hz),
with the device's roller pitch inertia ``pitch_inertia`` (the artifact My = −J dv/dt) and white
measurement noise on the pitch moment. The calibration trial is unloaded with perturbation seed
``seed + 1`` (the baseline run); the compensated trial uses seed ``seed`` and carries a
``load_kg`` box on the belt (rig ``treadmill``), whose true pitch moment (the plate reading without
the artifact) is the reference: the statistics are of the error against it. Both trials last
``--duration`` (default 120 s). The same protocol with the ``indego_leg`` wearer walking on the
belt instead of the box: ``indego-treadmill-compensation``.

Controller slot ``belt`` (main): the treadmill drive's belt-speed set-point ``belt_speed`` [m/s] (rig
``treadmill``'s ``BeltDrive`` ramps the belt to it over the sample period), from the protocol input
``reference/belt_speed``, the perturbation profile (files mode: the constant ``speed``) one sample
period ahead. The shipped controller (``controllers.belt_setpoint.BeltSetpoint``) passes it through,
which gives the belt the generator's profile, linear between its 100 Hz samples. In files mode the
metrics are the files' (the simulated idle treadmill does not enter them), so a controller changes
nothing there; in simulation it moves the belt, hence the artifact and everything measured.

Metrics (as the seed's calculate_statistics.m): ``rms_before_nm``, ``rms_after_nm``,
``reduction_pct``, ``r2_pct``; also the model's θ and static gain. Seed Table 2.1: 1.2 m/s R² 72.08 %,
2.77 → 1.46 N·m (47.37 %); 2.0 m/s R² 96.75 %, 11.51 → 2.07 N·m (81.98 %).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from leg_testbench.control import SignalInfo, Slot
from leg_testbench.controllers import belt_setpoint
from leg_testbench.controllers.belt_setpoint import BeltSetpoint
from leg_testbench.errors import BadInput
from leg_testbench.experiment import DurationNeed, Experiment, RunContext, Setup
from leg_testbench.inertial_compensation import (PACKAGED_TRIALS, TRIM_S, Compensation, Trial, calibrate_and_apply,
                                                 load_trial)
from leg_testbench.perturbation import SEED_CUTOFF_HZ, V_MAX, V_MIN, RandomSpeed, calibrate
from leg_testbench.rig import Param, Rig
from leg_testbench.sim import RunResult
from leg_testbench.treadmill import Treadmill, as_profile, profile_table, profile_value

from .rig import BeltDrive

# |static gain| of eq. 2.1 fitted on the shared unloaded files: 2.7–2.9 kg·m at 1.2 and 2.0 m/s
PITCH_INERTIA = 2.75
# raw white noise on the pitch moment; after the 6 Hz filter ~1.5 N·m, near the residual the model
# leaves on the shared slow file (1.42 N·m) (estimate)
MOMENT_NOISE = 4.0
NOISE_STREAM = 0x6E6F6973  # seed-sequence key of the measurement noise


class BeltSetpointInput:
    """Protocol input ``reference/belt_speed``: the belt-speed profile one control period ``lead`` ahead,
    the set-point the drive is to reach by the next command (the generator's next 100 Hz sample)."""

    infos = (SignalInfo("reference/belt_speed", "m/s", V_MIN, V_MAX,
                        "the protocol's belt speed one control period ahead (the perturbation generator's next "
                        "sample): the set-point for the end of this period"),)

    def __init__(self, profile, lead: float):
        self.profile, self.lead = profile, float(lead)

    def read(self, t: float, data, out: np.ndarray) -> None:
        out[0] = self.profile(t + self.lead)

    def compiled(self, model, data, out: np.ndarray):
        """As a compiled-loop part, for a constant or generated (RandomSpeed) profile; None for others."""
        table = profile_table(self.profile)
        if table is None:
            return None
        from leg_testbench.compiled import Call

        return (Call(_profile_ahead, (*table, self.lead, out)),)


@njit(cache=True)
def _profile_ahead(t, kind, values, rate, lead, out):
    """BeltSetpointInput.read: the profile one lead ahead."""
    out[0] = profile_value(t + lead, kind, values, rate)


BELT_SLOT = Slot("belt", "the treadmill drive's belt-speed set-point, from the protocol's belt-speed profile",
                 sensors=belt_setpoint.SENSORS, actuators=belt_setpoint.ACTUATORS)


class _PlateProbe:
    """The plate, sampled at each control tick: pitch moment as measured (with the artifact and white
    noise of SD ``noise`` from its own seeded generator), as it is without noise, the artifact alone,
    and the belt speed.

    Also a device: the force/torque sensors and ``qacc`` are computed in the acceleration stage of
    ``mj_step``, after the control callback in which probes are read, so a probe would pair the
    previous step's sensors with this step's kinematics (a 24 N·m spike at every belt wrap).
    ``control`` keeps the belt speed of the state being stepped and ``post_step`` reads the plate of
    that same state; ``read`` hands out the latest pair. Only the step before a tick is read (the
    runner's ``post_step_before_tick``): the plate's wrench after every 2 ms step cost 40 % of the run."""

    names = ("pitch_moment_measured", "pitch_moment", "artifact", "belt_speed")
    post_step_before_tick = True

    def __init__(self, treadmill: Treadmill, noise: float, seed: tuple[int, ...]):
        self.treadmill, self.noise = treadmill, float(noise)
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self._speed = self._pending = 0.0
        self._moment = self._artifact = 0.0

    def reset(self, model, data) -> None:
        self.rng = np.random.default_rng(self.seed)
        self._speed = self._pending = self.treadmill.belt_speed(data, "belt")
        self._moment = self._artifact = 0.0
        self._qvel, self._dof = data.qvel, self.treadmill.belts["belt"].dadr  # one view, not one per step

    def control(self, model, data) -> None:
        self._pending = -float(self._qvel[self._dof])  # Treadmill.belt_speed without its name lookup

    def post_step(self, model, data) -> None:
        tm = self.treadmill
        b = tm.belts["belt"]
        self._moment = float(tm.plate_wrench(data, "belt")[1][1])
        self._artifact = b.pitch_inertia * float(data.qacc[b.dadr])  # = -J dv/dt (treadmill module)
        self._speed = self._pending

    def read(self, t: float, data, out: np.ndarray) -> None:
        out[0] = self._moment + self.noise * self.rng.standard_normal()
        out[1] = self._moment
        out[2] = self._artifact
        out[3] = self._speed

    # -- the compiled loop's parts (leg_testbench.compiled): the state (pending speed, moment, artifact,
    # speed) in one array, written back to the attributes when the loop hands back to Python
    def compiled_control(self, model, data):
        from leg_testbench.compiled import Call, Form

        self._fast = np.array([self._pending, self._moment, self._artifact, self._speed])
        return Form((Call(_plate_pending, (self._fast, self._qvel, self._dof)),), sync=self._sync)

    def _sync(self) -> None:
        self._pending, self._moment, self._artifact, self._speed = self._fast.tolist()

    def compiled_post_step(self, model, data):
        from leg_testbench.compiled import Call

        tm, b = self.treadmill, self.treadmill.belts["belt"]
        g = model.opt.gravity
        ints = np.array([b.site, b.force_adr, b.torque_adr, b.plate, b.body, b.joint, b.dadr], dtype=np.int64)
        floats = np.array([float(model.body_subtreemass[b.plate]), float(g[0]), float(g[1]), float(g[2]),
                           float(model.body_mass[b.body]), b.pitch_inertia])
        return (Call(_plate_pitch, (self._fast, ints, floats, data.site_xmat, data.sensordata, data.site_xpos,
                                    data.subtree_com, data.qacc, data.xaxis, data.xipos)),)

    def compiled(self, model, data, start: int, stop: int):
        from leg_testbench.compiled import Call, Form

        block, cursor = np.zeros(4096), np.zeros(2, dtype=np.int64)

        def refill():  # the generator's next draws, as many scalar draws would give them
            block[:] = self.rng.standard_normal(block.size)
            cursor[:] = (0, block.size)

        return Form((Call(_plate_read, (start, self._fast, self.noise, block, cursor)),), ((cursor, refill),))


@njit(cache=True)
def _plate_pending(state, qvel, dof):
    state[0] = -qvel[dof]


@njit(cache=True)
def _plate_pitch(state, ints, floats, site_xmat, sensordata, site_xpos, subtree_com, qacc, xaxis, xipos):
    """_PlateProbe.post_step: Treadmill.plate_wrench's pitch moment (its _raw and _zeroed, the same
    operations in the same order), the artifact J a and the pending speed."""
    site, force_adr, torque_adr, plate, body, joint, dof = ints[0], ints[1], ints[2], ints[3], ints[4], ints[5], ints[6]
    r = site_xmat[site]
    t0, t1, t2 = sensordata[torque_adr], sensordata[torque_adr + 1], sensordata[torque_adr + 2]
    my = r[3] * t0 + r[4] * t1 + r[5] * t2
    ox, oz = site_xpos[site, 0], site_xpos[site, 2]
    mass = floats[0]
    wx, wz = -mass * floats[1], -mass * floats[3]
    cx, cz = subtree_com[plate, 0] - ox, subtree_com[plate, 2] - oz
    my -= cz * wx - cx * wz
    a = qacc[dof]
    if a != 0.0:
        ma = floats[4] * a
        ax, az = ma * xaxis[joint, 0], ma * xaxis[joint, 2]
        px, pz = xipos[body, 0] - ox, xipos[body, 2] - oz
        my -= pz * ax - px * az
        my += floats[5] * a
    state[1] = my
    state[2] = floats[5] * qacc[dof]
    state[3] = state[0]


@njit(cache=True)
def _plate_read(t, row, start, state, noise, block, cursor):
    row[start] = state[1] + noise * block[cursor[0]]
    row[start + 1], row[start + 2], row[start + 3] = state[1], state[2], state[3]
    cursor[0] += 1




def file_mode(p: Mapping[str, Any]) -> tuple[Path, Path] | None:
    """(calibration, trial) files, or None for the simulation."""
    cal, trial, mode = p["calibration"], p["trial"], p["mode"]
    if mode == "sim":
        if cal or trial:
            raise BadInput("--set mode=sim takes no calibration/trial files")
        return None
    if bool(cal) != bool(trial):
        raise BadInput("give both --set calibration=FILE and --set trial=FILE (the same file twice: "
                       "calibrate on its first half, compensate its second)")
    if cal:
        return Path(cal), Path(trial)
    packaged = PACKAGED_TRIALS["Slow"]
    return packaged, packaged


def compensate(calibration: Trial, trial: Trial, p: Mapping[str, Any], reference: np.ndarray | None = None
               ) -> Compensation:
    """Eq. 2.1 calibrated on ``calibration`` and applied to ``trial`` with the experiment's filter and fit
    settings (``lowpass_hz``, ``zero_phase``, ``fit``)."""
    return calibrate_and_apply(calibration, trial, cutoff_hz=p["lowpass_hz"], zero_phase=p["zero_phase"],
                               method=p["fit"], reference=reference)


def compensate_files(cal_path: Path, trial_path: Path, p: Mapping[str, Any]) -> Compensation:
    cal = load_trial(cal_path)
    if cal_path.resolve() == trial_path.resolve():
        half = cal.duration / 2
        cal, trial = cal.part(0.0, half), cal.part(half, cal.duration)
    else:
        trial = load_trial(trial_path)
    return compensate(cal, trial, p)


def sim_duration_needs(p: Mapping[str, Any]) -> tuple[DurationNeed, ...]:
    """What the simulated trials' fit needs: the filter's trim (+ 10 samples) at least; the output-error fit
    one period of the perturbation's high-pass cut-off (shorter trials give no stable fit, or none at all),
    and about four for a fit that is stable whatever the seed."""
    trim = TRIM_S * (2.0 if p["zero_phase"] else 1.0)
    floor = trim + 10.0 * p["sample_period_s"]
    if p["fit"] != "output_error":
        return (DurationNeed(floor, why=f"the {trim:g} s the low-pass filter trims, and 10 samples", fatal=True),)
    period = 1.0 / p["cutoff_hz"]
    return (DurationNeed(max(floor, period), why=f"the output-error fit of eq. 2.1 needs one period ({period:.3g} s) "
                         f"of the perturbation's {p['cutoff_hz']:.4g} Hz high-pass cut-off", fatal=True),
            DurationNeed(max(floor, 4.0 * period), why=f"with less than four periods of the {p['cutoff_hz']:.4g} Hz "
                         "cut-off the output-error fit finds no stable model for some seeds (seed 2 at 9.7 s)"))


def _sim_trial(result: RunResult, p: Mapping[str, Any], name: str) -> tuple[Trial, np.ndarray]:
    """(measured trial, true pitch moment without the artifact) of a simulated run."""
    tr = result.trace
    true = tr["probes/pitch_moment"] - tr["probes/artifact"]
    return Trial(tr["probes/pitch_moment_measured"], tr["probes/belt_speed"], 1.0 / p["sample_period_s"], name), true


class TreadmillCompensation(Experiment):
    name = "treadmill-compensation"
    rig = "treadmill"
    controller = "belt-speed set-point = the perturbation profile (controllers.belt_setpoint)"
    description = "inertial pitch-moment compensation of a perturbed treadmill, eq. 2.1 (seed 002 §2.2)"
    duration = 120.0
    params = (
        Param("calibration", "", "", "unloaded calibration trial file (seed data format)"),
        Param("trial", "", "", "trial file to compensate (the calibration file again: its held-back second half)"),
        Param("mode", "auto", "", "auto/files: the given files, else the packaged CSU slow trial; sim: simulated trials",
              choices=("auto", "files", "sim")),
        Param("lowpass_hz", 6.0, "Hz", "2nd-order Butterworth low-pass on moment and speed (seed: 6 Hz)", 0.1, 49.0),
        Param("zero_phase", False, "", "filter forwards and backwards (the seed's code filters causally)"),
        Param("fit", "output_error", "", "least-squares criterion of eq. 2.2", choices=("output_error", "equation_error")),
        Param("speed", 1.2, "m/s", "simulated mean belt speed (seed §2.2: 1.2 or 2.0)", 0.0, 3.6),
        Param("speed_sd", 0.10, "m/s", "simulated belt-speed SD (seed §2.2: 0.10 at 1.2, 0.50 at 2.0)", 0.001, 1.0),
        Param("cutoff_hz", SEED_CUTOFF_HZ, "Hz", "high-pass cut-off of the perturbation generator", 0.01, 10.0),
        Param("pitch_inertia", PITCH_INERTIA, "kg m", "roller/belt-loop pitch inertia J of the simulated treadmill", 0.0, 100.0),
        Param("moment_noise_nm", MOMENT_NOISE, "N m", "white noise on the simulated pitch moment", 0.0, 100.0),
        Param("sample_period_s", 0.01, "s", "sampling of the simulated plate (seed: 100 Hz)", 0.002, 0.1),
        Param("role", "trial", "", "internal: which simulated trial this run is", choices=("trial", "calibration")),
    )
    rig_defaults = {"load_kg": 20.0}
    # files mode (the default) compensates the files, whatever the duration; mode=sim: sim_duration_needs()
    min_duration = 0.0

    slots = (BELT_SLOT,)
    inputs = BeltSetpointInput.infos
    main_signals = ("probes/belt_speed", "probes/pitch_moment", "probes/artifact")
    main_metrics = ("rms_before_nm", "rms_after_nm", "reduction_pct", "r2_pct", "belt_speed_sd_mps")

    def slot_table(self, rig: Rig, p: Mapping[str, Any]) -> tuple[Slot, ...]:
        return (replace(BELT_SLOT, period=p["sample_period_s"]),)

    def duration_needs(self, p: Mapping[str, Any]) -> tuple[DurationNeed, ...]:
        return () if file_mode(p) is not None else sim_duration_needs(p)

    def setup(self, rig: Rig, p: Mapping[str, Any], seed: int) -> Setup:
        files = file_mode(p)
        state: dict[str, Any] = {}
        timing: dict[str, float] = {}
        if files is not None:
            # the files' figures do not depend on the simulation: computed now, so that a file the
            # fit cannot use is bad input before the run, not after it
            t0 = time.perf_counter()
            state["compensation"] = compensate_files(*files, p)
            timing["calibration"] = time.perf_counter() - t0
            profile, inertia = as_profile(p["speed"]), 0.0
        else:
            perturbation_seed = seed + 1 if p["role"] == "calibration" else seed
            settings = calibrate(p["speed"], p["speed_sd"], p["cutoff_hz"])
            profile = RandomSpeed(settings, p["duration_s"] + 1.0, perturbation_seed)
            inertia = p["pitch_inertia"]
        # the belt starts at the profile's first speed; from then on the drive follows the belt slot's set-point
        treadmill = Treadmill(float(profile(0.0)), pitch_inertia=inertia)
        drive = BeltDrive(p["sample_period_s"])
        # its own stream: the generator's default_rng(seed) would repeat the acceleration samples
        noise_seed = (NOISE_STREAM, seed, 1 if p["role"] == "calibration" else 0)
        probe = _PlateProbe(treadmill, p["moment_noise_nm"], noise_seed)
        return Setup(controllers={"belt": lambda ctx: BeltSetpoint(ctx.period)},
                     inputs=[BeltSetpointInput(profile, p["sample_period_s"])],
                     devices=[treadmill, drive, probe], probes=[probe], files=sorted(set(files or ())), state=state,
                     timing=timing)

    def baseline(self, p: Mapping[str, Any]) -> Mapping[str, Any] | None:
        if file_mode(p) is not None:
            return None
        return {"role": "calibration", "load_kg": 0.0}

    def compensation(self, result: RunResult, p: Mapping[str, Any], baseline: RunResult | None) -> Compensation:
        """Calibrate and compensate: the files', or the simulated trials' (see the module docstring)."""
        files = file_mode(p)
        if files is not None:
            return compensate_files(*files, p)
        if baseline is None or baseline.status != "ok":
            raise BadInput("the simulated calibration trial did not run")
        cal, _ = _sim_trial(baseline, p, "simulated calibration (unloaded)")
        trial, true = _sim_trial(result, p, "simulated trial (loaded)")
        return compensate(cal, trial, p, reference=true)

    def metrics(self, run: RunContext) -> dict[str, Any]:
        result, rig, p, baseline = run.result, run.rig, run.params, run.baseline
        c = run.setup.state.get("compensation") or self.compensation(result, p, baseline)
        m = c.metrics()
        m["samples_compensated"] = int(c.moment.size)
        if file_mode(p) is None:
            m["belt_speed_sd_mps"] = float(np.std(result.trace["probes/belt_speed"]))
        run.setup.state["compensation"] = c  # for plots(): this run's, no other's
        return m

    def plots(self, run: RunContext, out_dir: Path) -> list[Path]:
        c = run.setup.state.get("compensation")
        if c is None:
            c = self.compensation(run.result, run.params, run.baseline)
        return [compensation_plot(c, out_dir)]


def compensation_plot(c: Compensation, out_dir: Path, what: str = "") -> Path:
    """Seed Fig. 2.4: measured vs eq. 2.1's prediction, and the moment before/after compensation
    (the first 20 s of the compensated trial)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(c.moment.size) / c.rate_hz
    window = t < min(t[-1], 20.0)
    against = "" if c.reference is None else " − true moment"
    fig, ax = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    ax[0].plot(t[window], c.error_before[window], "k:", lw=1.2, label=f"measured{against} (6 Hz low-pass)")
    ax[0].plot(t[window], c.predicted[window], "r", lw=1.0, label=f"predicted artifact, eq. 2.1 (R² {c.stats.r2_pct:.1f} %)")
    ax[0].set_ylabel("pitch moment [N m]")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(t[window], c.error_before[window], color="0.6", lw=1.0, label=f"before (RMS {c.stats.rms_before:.2f} N m)")
    ax[1].plot(t[window], c.error_after[window], "b", lw=1.0, label=f"after (RMS {c.stats.rms_after:.2f} N m)")
    ax[1].set_ylabel(f"pitch moment{against} [N m]")
    ax[1].set_xlabel("time in the compensated trial [s]")
    ax[1].legend(loc="upper right", fontsize=8)
    title = "treadmill pitch moment before/after inertial compensation (seed Fig. 2.4)"
    fig.suptitle(f"{title}, {what}" if what else title)
    fig.tight_layout()
    path = out_dir / "pitch_moment_compensation.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


EXPERIMENT = TreadmillCompensation()
